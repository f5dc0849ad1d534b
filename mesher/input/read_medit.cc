// Medit ASCII (.mesh) as medit_writer.cc writes it: Dimension, Vertices (coordinates and a
// reference), then the cells (Triangles / Tetrahedra / Quadrilaterals / Hexahedra) with their
// material label as reference, and the boundary facets (Edges / Triangles / Quadrilaterals) with
// their boundary id. Indices are 1-based; '#' starts a comment. Binary .meshb is not read.
#include "mesher/input/mesh_input.h"

#include <limits>
#include <map>

namespace labelmesh::input {

namespace {

struct Section {
  std::vector<std::uint32_t> indices;
  std::vector<std::int64_t> refs;
};

} // namespace

RawMesh read_medit(const std::string& path, const std::string& bytes) {
  TextReader r(path, bytes, '#');
  RawMesh raw;
  raw.format = "Medit (.mesh)";
  raw.has_boundary = true;
  if (r.at_end() || r.word("MeshVersionFormatted") != "MeshVersionFormatted")
    r.fail("not a Medit ASCII file (no MeshVersionFormatted)");
  r.integer("the format version");
  const std::map<std::string, int> element_nodes = {
      {"Edges", 2}, {"Triangles", 3}, {"Quadrilaterals", 4}, {"Tetrahedra", 4}, {"Hexahedra", 8}};
  std::map<std::string, Section> sections;
  bool have_vertices = false, ended = false;
  while (!r.at_end()) {
    const std::string keyword(r.word("a keyword"));
    if (keyword == "End") {
      ended = true;
      break;
    }
    if (keyword == "Dimension") {
      if (raw.dim != 0)
        r.fail("Dimension given twice");
      const std::int64_t d = r.integer("the dimension");
      if (d != 2 && d != 3)
        r.fail("dimension " + std::to_string(d) + " is not 2 or 3");
      raw.dim = static_cast<int>(d);
    } else if (keyword == "Vertices") {
      if (raw.dim == 0)
        r.fail("Vertices before Dimension");
      if (have_vertices)
        r.fail("Vertices given twice");
      have_vertices = true;
      const std::size_t n = r.count("the number of vertices", raw.dim + 1);
      raw.coordinates.assign(3 * n, 0.0);
      for (std::size_t v = 0; v < n; ++v) {
        for (int d = 0; d < raw.dim; ++d)
          raw.coordinates[3 * v + d] = r.real("a vertex coordinate");
        r.integer("a vertex reference");
      }
    } else if (const auto kind = element_nodes.find(keyword); kind != element_nodes.end()) {
      if (!have_vertices)
        r.fail(keyword + " before Vertices");
      Section& s = sections[keyword];
      if (!s.refs.empty())
        r.fail(keyword + " given twice");
      const int k = kind->second;
      const std::size_t n = r.count("the number of " + keyword, k + 1);
      s.indices.reserve(n * k);
      s.refs.reserve(n);
      for (std::size_t e = 0; e < n; ++e) {
        for (int i = 0; i < k; ++i)
          s.indices.push_back(r.index("vertex", raw.n_vertices()));
        s.refs.push_back(r.integer("a reference"));
      }
    } else
      r.fail("unknown keyword '" + keyword.substr(0, 40) + "'");
  }
  if (!ended)
    r.fail("the file ends without End (truncated?)");
  if (!have_vertices)
    r.fail("no Vertices");

  const bool tets = sections.count("Tetrahedra"), hexes = sections.count("Hexahedra");
  const bool triangles = sections.count("Triangles"), quads = sections.count("Quadrilaterals");
  std::string cells, facets;
  if (raw.dim == 3) {
    if (tets && hexes)
      r.fail("both Tetrahedra and Hexahedra; labelmesh writes one cell type per mesh");
    raw.cube = hexes;
    cells = hexes ? "Hexahedra" : "Tetrahedra";
    facets = hexes ? "Quadrilaterals" : "Triangles";
    if ((hexes && triangles) || (tets && quads))
      r.fail(cells + " with boundary " + (hexes ? "Triangles" : "Quadrilaterals"));
  } else {
    if (triangles && quads)
      r.fail("both Triangles and Quadrilaterals; labelmesh writes one cell type per mesh");
    if (tets || hexes)
      r.fail("3D cells in a 2D mesh");
    raw.cube = quads;
    cells = quads ? "Quadrilaterals" : "Triangles";
    facets = "Edges";
  }
  Section& c = sections[cells];
  raw.cells = std::move(c.indices);
  for (const std::int64_t ref : c.refs) {
    if (ref < std::numeric_limits<Label>::min() || ref > std::numeric_limits<Label>::max())
      r.fail("material reference " + std::to_string(ref) + " is no 32-bit label");
    raw.materials.push_back(static_cast<Label>(ref));
  }
  Section& f = sections[facets];
  raw.facets = std::move(f.indices);
  for (const std::int64_t ref : f.refs) {
    if (ref < 0 || ref > std::numeric_limits<std::int32_t>::max())
      r.fail("boundary reference " + std::to_string(ref) + " is out of range");
    raw.facet_ids.push_back(static_cast<BoundaryId>(ref));
  }
  return raw;
}

} // namespace labelmesh::input
