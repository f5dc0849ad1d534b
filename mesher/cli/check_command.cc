#include "mesher/cli/check_command.h"

#include "mesher/elements/conformity.h"
#include "mesher/elements/hex_conformity.h"
#include "mesher/elements/mesh_statistics.h"
#include "mesher/input/read_mesh.h"
#include "mesher/input/rebuild_facets.h"
#include "mesher/quality/hex_quality.h"
#include "mesher/quality/quality_summary.h"
#include "mesher/report/json_text.h"

#include <cmath>
#include <iostream>
#include <sstream>

namespace labelmesh {

namespace {

template <typename Mesh>
struct MeshKind;
template <int dim>
struct MeshKind<SimplexMesh<dim>> {
  static constexpr const char* name = dim == 2 ? "triangle" : "tetrahedron";
  static constexpr const char* plural = dim == 2 ? "triangles" : "tetrahedra";
  static constexpr bool cube = false;
};
template <int dim>
struct MeshKind<CubeMesh<dim>> {
  static constexpr const char* name = dim == 2 ? "quadrilateral" : "hexahedron";
  static constexpr const char* plural = dim == 2 ? "quadrilaterals" : "hexahedra";
  static constexpr bool cube = true;
};

// What the report says and the exit status depends on.
struct Findings {
  std::size_t inverted = 0, zero_volume = 0;
  ConformityReport conformity;

  // One phrase per problem ("3 inverted cells"), empty if the mesh is valid and conforming.
  std::vector<std::string> problems(bool cube) const {
    std::vector<std::string> p;
    const auto add = [&](std::size_t n, const std::string& what) {
      if (n > 0)
        p.push_back(std::to_string(n) + " " + what);
    };
    const ConformityReport& c = conformity;
    add(inverted, inverted == 1 ? "inverted cell" : "inverted cells");
    add(zero_volume, zero_volume == 1 ? "zero-volume cell" : "zero-volume cells");
    if (cube && c.non_positive_cells > inverted + zero_volume)
      add(c.non_positive_cells - inverted - zero_volume,
          "cells with a non-positive Jacobian inside");
    add(c.over_shared_facets, "facets shared by more than two cells");
    add(c.open_facets, "open facets (faces of one cell not listed as boundary)");
    add(c.unmatched_boundary_facets, "listed boundary facets that are no face of one cell");
    add(c.misoriented_boundary_facets, "misoriented boundary facets");
    add(c.interface_mismatches, "interface mismatches");
    add(c.duplicate_vertices, "duplicate vertices");
    add(c.unused_vertices, "unused vertices");
    return p;
  }
};

template <typename Mesh>
int check_mesh(const std::string& path, const MeshFile& file, Mesh& mesh, bool json) {
  using Kind = MeshKind<Mesh>;
  rebuild_facets(mesh, !file.boundary_in_file);
  Findings findings;
  double total = 0;
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    total += std::abs(cell_measure(mesh, c));
  // Zero volume: flat to round-off, relative to the mean cell.
  const double flat = 1e-12 * total / double(mesh.n_cells());
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    const double m = cell_measure(mesh, c);
    if (!(std::abs(m) > flat))
      ++findings.zero_volume;
    else if (m < 0)
      ++findings.inverted;
  }
  findings.conformity = check_conformity(mesh);
  const MeshStatistics statistics = compute_statistics(mesh);
  const QualitySummary quality = summarize_quality(mesh);
  const std::vector<std::string> problems = findings.problems(Kind::cube);
  const ConformityReport& c = findings.conformity;
  const std::string boundary_source =
      file.boundary_in_file ? "file" : "rebuilt from the cells (the format stores none)";

  std::ostringstream s;
  s.imbue(std::locale::classic());
  s << std::setprecision(8);
  if (json) {
    s << "{\n  \"file\": " << json_string(path) << ",\n  \"format\": " << json_string(file.format)
      << ",\n  \"cell_type\": \"" << Kind::name << "\",\n  \"cells\": " << mesh.n_cells()
      << ",\n  \"vertices\": " << mesh.n_vertices()
      << ",\n  \"boundary_facets\": " << mesh.boundary_facets.size()
      << ",\n  \"boundary_facets_from\": \"" << (file.boundary_in_file ? "file" : "cells")
      << "\",\n  \"interface_facets\": " << mesh.interface_facets.size()
      << ",\n  \"total_volume\": " << json_number(statistics.total_volume)
      << ",\n  \"materials\": [";
    bool first = true;
    for (const auto& [label, m] : statistics.materials) {
      s << (first ? "\n" : ",\n") << "    {\"label\": " << label << ", \"cells\": " << m.cells
        << ", \"volume\": " << json_number(m.volume) << "}";
      first = false;
    }
    s << "\n  ],\n  \"validity\": {\"inverted_cells\": " << findings.inverted
      << ", \"zero_volume_cells\": " << findings.zero_volume
      << ", \"non_positive_cells\": " << c.non_positive_cells << "},\n  \"conformity\": {"
      << "\"over_shared_facets\": " << c.over_shared_facets
      << ", \"open_facets\": " << c.open_facets
      << ", \"unmatched_boundary_facets\": " << c.unmatched_boundary_facets
      << ", \"misoriented_boundary_facets\": " << c.misoriented_boundary_facets
      << ", \"interface_mismatches\": " << c.interface_mismatches
      << ", \"duplicate_vertices\": " << c.duplicate_vertices
      << ", \"unused_vertices\": " << c.unused_vertices
      << ", \"interior_facets\": " << c.interior_facets
      << "},\n  \"ok\": " << (problems.empty() ? "true" : "false") << ",\n  \"problems\": [";
    for (std::size_t i = 0; i < problems.size(); ++i)
      s << (i ? ", " : "") << json_string(problems[i]);
    s << "],\n  \"quality\": " << to_json(quality) << "\n}\n";
  } else {
    s << "file        " << path << ", " << file.format << "\n"
      << "cells       " << mesh.n_cells() << ' '
      << (mesh.n_cells() == 1 ? Kind::name : Kind::plural) << ", " << mesh.n_vertices()
      << " vertices\n"
      << "facets      " << mesh.boundary_facets.size() << " boundary (" << boundary_source << "), "
      << mesh.interface_facets.size() << " interface (rebuilt from the cells), "
      << c.interior_facets << " interior\n"
      << "volume      " << statistics.total_volume << "\n\n"
      << "    material        cells          volume\n";
    for (const auto& [label, m] : statistics.materials)
      s << std::setw(12) << label << std::setw(13) << m.cells << std::setw(16) << m.volume << '\n';
    s << "\nvalidity    " << findings.inverted << " inverted, " << findings.zero_volume
      << " zero-volume cells";
    if (Kind::cube)
      s << ", " << c.non_positive_cells << " with a non-positive Jacobian somewhere";
    s << "\nconformity  " << (problems.empty() ? "ok" : "FAILED") << " (" << c.summary() << ")\n"
      << "\nquality     figure                  min             p01            mean\n";
    for (const FigureSummary& f : quality.figures)
      s << "            " << std::left << std::setw(16) << f.name << std::right << std::setw(16)
        << f.min << std::setw(16) << f.p01 << std::setw(16) << f.mean << '\n';
  }
  std::cout << s.str() << std::flush;
  if (!problems.empty()) {
    std::string line = path + ":";
    for (std::size_t i = 0; i < problems.size(); ++i)
      line += (i ? ", " : " ") + problems[i];
    throw Error(line);
  }
  return 0;
}

} // namespace

int run_check_command(int argc, char** argv) {
  std::string path;
  bool json = false;
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--json")
      json = true;
    else if (arg.rfind("--", 0) == 0)
      throw Error("unknown option '" + arg + "' for check (MESH, --json)");
    else if (!path.empty())
      throw Error("more than one mesh file given ('" + path + "', '" + arg + "')");
    else
      path = arg;
  }
  if (path.empty())
    throw Error("no mesh file given (labelmesh check MESH)");
  MeshFile file = read_mesh_file(path);
  return std::visit([&](auto& mesh) { return check_mesh(path, file, mesh, json); }, file.mesh);
}

} // namespace labelmesh
