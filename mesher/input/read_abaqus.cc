// Abaqus input (.inp) as abaqus_writer.cc writes it: *NODE (id, x, y[, z]), one *ELEMENT block
// per material (TYPE=CPS3, CPS4, C3D4 or C3D8; ELSET=MAT_<label>, MAT_M<n> for -n), and one
// *SURFACE, TYPE=ELEMENT, NAME=BOUNDARY_<id> per boundary id listing (element, S<face>). Node and
// element ids must be 1..N (labelmesh writes vertex v as v + 1, cell c as c + 1). Keywords it does
// not write are skipped with their data lines; '**' lines are comments.
#include "mesher/input/mesh_input.h"

#include "mesher/output/abaqus_faces.h"

#include <algorithm>
#include <cctype>
#include <limits>
#include <map>

namespace labelmesh::input {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front())))
    s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back())))
    s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> fields(std::string_view line) {
  std::vector<std::string_view> out;
  while (true) {
    const auto comma = line.find(',');
    out.push_back(trim(line.substr(0, comma)));
    if (comma == std::string_view::npos)
      return out;
    line.remove_prefix(comma + 1);
  }
}

std::string upper(std::string_view s) {
  std::string out(s);
  for (char& c : out)
    c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

// The number after prefix in a set name (MAT_3, MAT_M2 for -2, BOUNDARY_6), or false.
bool set_number(const TextReader& r, const std::string& name, const std::string& prefix,
                std::int64_t& number) {
  if (name.compare(0, prefix.size(), prefix) != 0 || name.size() == prefix.size())
    return false;
  std::string_view digits = std::string_view(name).substr(prefix.size());
  const bool negative = digits.front() == 'M';
  if (negative)
    digits.remove_prefix(1);
  if (digits.empty() ||
      !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return false;
  number = r.to_integer(digits.substr(0, 12), "set name " + name);
  if (negative)
    number = -number;
  return true;
}

// Appends the nodes of Abaqus face S<face> (1-based, checked) of a cell given in Abaqus' order.
template <auto table>
void add_face(std::vector<std::uint32_t>& facets, const std::uint32_t* cell, std::int64_t face) {
  static constexpr auto faces = table();
  for (const int p : faces[std::size_t(face - 1)])
    facets.push_back(cell[p]);
}

struct ElementType {
  int dim;
  bool cube;
};

} // namespace

RawMesh read_abaqus(const std::string& path, const std::string& bytes) {
  TextReader r(path, bytes);
  RawMesh raw;
  raw.format = "Abaqus (.inp)";
  raw.has_boundary = true;
  static const std::map<std::string, ElementType> types = {
      {"CPS3", {2, false}}, {"CPS4", {2, true}}, {"C3D4", {3, false}}, {"C3D8", {3, true}}};

  enum class Mode { skip, node, element, surface } mode = Mode::skip;
  std::string element_type;
  Label material = 0;
  BoundaryId boundary = 0;
  std::vector<std::int64_t> node_ids, element_ids, element_nodes;
  std::vector<double> coordinates;
  std::vector<Label> materials;
  std::vector<std::pair<std::int64_t, std::int64_t>> surface_faces; // (element id, face)
  std::vector<BoundaryId> surface_ids;
  bool any_keyword = false;
  while (!r.at_end()) {
    const std::string_view line = trim(r.line());
    if (line.empty() || line.compare(0, 2, "**") == 0)
      continue;
    if (line[0] == '*') {
      any_keyword = true;
      const auto parts = fields(line);
      const std::string keyword = upper(parts[0]);
      std::map<std::string, std::string> parameters;
      for (std::size_t i = 1; i < parts.size(); ++i) {
        const auto eq = parts[i].find('=');
        parameters[upper(trim(parts[i].substr(0, eq)))] =
            eq == std::string_view::npos ? "" : upper(trim(parts[i].substr(eq + 1)));
      }
      mode = Mode::skip;
      if (keyword == "*NODE")
        mode = Mode::node;
      else if (keyword == "*ELEMENT") {
        const std::string type = parameters["TYPE"];
        const auto t = types.find(type);
        if (t == types.end())
          r.fail("element type '" + type + "' is not CPS3, CPS4, C3D4 or C3D8");
        if (!element_type.empty() && type != element_type)
          r.fail("mixed element types (" + element_type + " and " + type +
                 "); labelmesh writes one type per mesh");
        element_type = type;
        raw.dim = t->second.dim;
        raw.cube = t->second.cube;
        std::int64_t m = 0;
        if (!set_number(r, parameters["ELSET"], "MAT_", m))
          r.fail("element set '" + parameters["ELSET"] +
                 "' does not name a material (MAT_<label>)");
        if (m < std::numeric_limits<Label>::min() || m > std::numeric_limits<Label>::max())
          r.fail("material " + std::to_string(m) + " is no 32-bit label");
        material = static_cast<Label>(m);
        mode = Mode::element;
      } else if (keyword == "*SURFACE") {
        std::int64_t id = 0;
        if (parameters["TYPE"] != "ELEMENT")
          r.fail("surface of type '" + parameters["TYPE"] + "' (labelmesh writes TYPE=ELEMENT)");
        if (!set_number(r, parameters["NAME"], "BOUNDARY_", id) || id < 0 ||
            id > std::numeric_limits<std::int32_t>::max())
          r.fail("surface '" + parameters["NAME"] + "' does not name a boundary (BOUNDARY_<id>)");
        boundary = static_cast<BoundaryId>(id);
        mode = Mode::surface;
      }
      continue;
    }
    if (!any_keyword)
      r.fail("not an Abaqus input file (data before the first keyword)");
    if (mode == Mode::skip)
      continue;
    const auto values = fields(line);
    if (mode == Mode::node) {
      if (values.size() != 3 && values.size() != 4)
        r.fail("a node line needs an id and 2 or 3 coordinates, it has " +
               std::to_string(values.size()) + " fields");
      node_ids.push_back(r.to_integer(values[0], "node id"));
      for (std::size_t d = 1; d < 4; ++d)
        coordinates.push_back(d < values.size() ? r.to_real(values[d], "node coordinate") : 0.0);
    } else if (mode == Mode::element) {
      const std::size_t k = raw.cube ? std::size_t(1) << raw.dim : std::size_t(raw.dim) + 1;
      if (values.size() != k + 1)
        r.fail("a " + element_type + " line needs an id and " + std::to_string(k) +
               " nodes, it has " + std::to_string(values.size()) + " fields");
      element_ids.push_back(r.to_integer(values[0], "element id"));
      for (std::size_t i = 1; i <= k; ++i)
        element_nodes.push_back(r.to_integer(values[i], "element node"));
      materials.push_back(material);
    } else {
      if (values.size() != 2 || values[1].size() < 2 ||
          (values[1][0] != 'S' && values[1][0] != 's'))
        r.fail("a surface line needs an element and a face S<k>");
      surface_faces.emplace_back(r.to_integer(values[0], "surface element"),
                                 r.to_integer(values[1].substr(1), "surface face"));
      surface_ids.push_back(boundary);
    }
  }
  if (element_type.empty() || element_ids.empty())
    r.fail(element_type.empty() ? "no *ELEMENT block" : "no elements (truncated?)");

  // Nodes and elements by id: each must be a permutation of 1..N.
  const auto positions = [&](const std::vector<std::int64_t>& ids, const std::string& what) {
    std::vector<std::uint32_t> position(ids.size(), ~std::uint32_t(0));
    for (std::size_t i = 0; i < ids.size(); ++i) {
      if (ids[i] < 1 || std::uint64_t(ids[i]) > ids.size())
        throw Error(path + ": " + what + " id " + std::to_string(ids[i]) + " is out of range (1.." +
                    std::to_string(ids.size()) + ")");
      auto& p = position[std::size_t(ids[i] - 1)];
      if (p != ~std::uint32_t(0))
        throw Error(path + ": " + what + " id " + std::to_string(ids[i]) + " appears twice");
      p = static_cast<std::uint32_t>(i);
    }
    return position;
  };
  const std::vector<std::uint32_t> node_at = positions(node_ids, "node");
  const std::vector<std::uint32_t> element_at = positions(element_ids, "element");
  const std::size_t n_nodes = node_ids.size(), n_cells = element_ids.size();
  const std::size_t k = element_nodes.size() / n_cells;

  raw.coordinates.resize(3 * n_nodes);
  for (std::size_t v = 0; v < n_nodes; ++v)
    std::copy_n(coordinates.begin() + 3 * node_at[v], 3, raw.coordinates.begin() + 3 * v);
  raw.cells.resize(n_cells * k);
  raw.materials.resize(n_cells);
  for (std::size_t c = 0; c < n_cells; ++c) {
    const std::size_t e = element_at[c];
    raw.materials[c] = materials[e];
    for (std::size_t i = 0; i < k; ++i) {
      const std::int64_t id = element_nodes[e * k + i];
      if (id < 1 || std::uint64_t(id) > n_nodes)
        throw Error(path + ": element " + std::to_string(c + 1) + " refers to node " +
                    std::to_string(id) + " of " + std::to_string(n_nodes));
      raw.cells[c * k + i] = static_cast<std::uint32_t>(id - 1);
    }
  }
  // Boundary facets: the face's nodes; their orientation comes from the cell (read_mesh.cc).
  for (std::size_t f = 0; f < surface_faces.size(); ++f) {
    const auto [element, face] = surface_faces[f];
    const std::size_t n_faces = raw.cube ? 2 * raw.dim : raw.dim + 1;
    if (element < 1 || std::uint64_t(element) > n_cells)
      throw Error(path + ": surface BOUNDARY_" + std::to_string(surface_ids[f]) +
                  " names element " + std::to_string(element) + " of " + std::to_string(n_cells));
    if (face < 1 || std::uint64_t(face) > n_faces)
      throw Error(path + ": surface face S" + std::to_string(face) + " of a " + element_type +
                  " (S1..S" + std::to_string(n_faces) + ")");
    const std::size_t c = std::size_t(element - 1);
    const std::uint32_t* cell = raw.cells.data() + c * k;
    if (raw.cube)
      raw.dim == 2 ? add_face<internal::abaqus_cube_faces<2>>(raw.facets, cell, face)
                   : add_face<internal::abaqus_cube_faces<3>>(raw.facets, cell, face);
    else
      raw.dim == 2 ? add_face<internal::abaqus_faces<2>>(raw.facets, cell, face)
                   : add_face<internal::abaqus_faces<3>>(raw.facets, cell, face);
    raw.facet_cells.push_back(static_cast<std::uint32_t>(c));
    raw.facet_ids.push_back(surface_ids[f]);
  }
  return raw;
}

} // namespace labelmesh::input
