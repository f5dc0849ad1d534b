// Quad and hex meshes through every output format: each file is read back by an independent
// parser and must give exactly the same vertices, the same cells (after undoing the format's own
// vertex order: VTK, gmsh, Medit and Abaqus all number a hex bottom face counter-clockwise, then
// the top face), the same material ids and the same boundary facets with their ids.
#include "mesher/elements/hex_builder.h"
#include "mesher/elements/hex_conformity.h"
#include "mesher/improvement/hex/improve_hex_mesh.h"
#include "mesher/output/write_mesh.h"
#include "mesher/volume/phantoms.h"

#include "tests/temp_dir.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace labelmesh {
namespace {

namespace fs = std::filesystem;

std::string slurp(const std::string& filename) {
  std::ifstream in(filename, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Lexicographic cell from the format's cyclic order.
template <int dim>
typename CubeMesh<dim>::Cell from_cyclic(const std::vector<std::uint32_t>& written) {
  typename CubeMesh<dim>::Cell cell{};
  EXPECT_EQ(written.size(), std::size_t(1 << dim));
  for (int i = 0; i < (1 << dim) && i < int(written.size()); ++i)
    cell[cube_cyclic_order<dim>()[i]] = written[i];
  return cell;
}

template <int dim>
std::multiset<std::pair<std::vector<std::uint32_t>, BoundaryId>>
boundary_set(const CubeMesh<dim>& mesh) {
  std::multiset<std::pair<std::vector<std::uint32_t>, BoundaryId>> s;
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f) {
    const auto c = canonical_facet(mesh.boundary_facets[f]);
    s.emplace(std::vector<std::uint32_t>(c.begin(), c.end()), mesh.boundary_ids[f]);
  }
  return s;
}

template <int dim>
void expect_same(const CubeMesh<dim>& expected, const CubeMesh<dim>& back, bool facet_order) {
  ASSERT_EQ(back.vertices.size(), expected.vertices.size());
  for (std::size_t v = 0; v < expected.vertices.size(); ++v)
    ASSERT_EQ(back.vertices[v], expected.vertices[v]) << "vertex " << v;
  EXPECT_EQ(back.cells, expected.cells);
  EXPECT_EQ(back.materials, expected.materials);
  if (facet_order) {
    // Same facets in the same cyclic direction (as the writers keep them).
    EXPECT_EQ(boundary_set(back), boundary_set(expected));
  } else {
    std::multiset<std::pair<std::vector<std::uint32_t>, BoundaryId>> a, b;
    for (const auto& [f, id] : boundary_set(back)) {
      auto s = f;
      std::sort(s.begin(), s.end());
      a.emplace(s, id);
    }
    for (const auto& [f, id] : boundary_set(expected)) {
      auto s = f;
      std::sort(s.begin(), s.end());
      b.emplace(s, id);
    }
    EXPECT_EQ(a, b);
  }
}

template <int dim>
CubeMesh<dim> read_vtu(const std::string& filename) {
  const std::string text = slurp(filename);
  CubeMesh<dim> m;
  const auto attribute = [&](const std::string& name, const std::string& key) -> std::size_t {
    const auto at = text.find("Name=\"" + name + "\"");
    const auto k = text.find(key + "=\"", at);
    return std::stoull(text.substr(k + key.size() + 2));
  };
  const auto piece = text.find("<Piece");
  const std::size_t n_points = std::stoull(text.substr(text.find("NumberOfPoints=\"", piece) + 16));
  const std::size_t n_cells = std::stoull(text.substr(text.find("NumberOfCells=\"", piece) + 15));
  const char* data = text.data() + text.find('_', text.find("<AppendedData")) + 1;
  const auto block = [&](const std::string& name) {
    return data + attribute(name, "offset") + sizeof(std::uint64_t);
  };
  const double* points = reinterpret_cast<const double*>(block("Points"));
  for (std::size_t v = 0; v < n_points; ++v) {
    Point<dim> p;
    for (int d = 0; d < dim; ++d)
      p[d] = points[3 * v + d];
    m.vertices.push_back(p);
  }
  const std::int32_t* connectivity = reinterpret_cast<const std::int32_t*>(block("connectivity"));
  const std::int64_t* offsets = reinterpret_cast<const std::int64_t*>(block("offsets"));
  const std::uint8_t* types = reinterpret_cast<const std::uint8_t*>(block("types"));
  const std::int32_t* materials = reinterpret_cast<const std::int32_t*>(block("MaterialID"));
  std::int64_t start = 0;
  for (std::size_t c = 0; c < n_cells; ++c) {
    EXPECT_EQ(types[c], dim == 3 ? 12 : 9);
    std::vector<std::uint32_t> written(connectivity + start, connectivity + offsets[c]);
    start = offsets[c];
    m.cells.push_back(from_cyclic<dim>(written));
    m.materials.push_back(materials[c]);
  }
  return m;
}

template <int dim>
CubeMesh<dim> read_msh(const std::string& filename) {
  std::ifstream in(filename);
  CubeMesh<dim> m;
  std::string line;
  std::map<int, std::map<int, int>> physical; // entity dim -> entity tag -> physical tag
  std::size_t n_cells = 0;
  std::vector<std::pair<std::size_t, typename CubeMesh<dim>::Facet>> facets;
  std::vector<int> facet_ids;
  while (std::getline(in, line)) {
    if (line == "$Entities") {
      std::size_t counts[4];
      in >> counts[0] >> counts[1] >> counts[2] >> counts[3];
      for (int d = 0; d < 4; ++d)
        for (std::size_t e = 0; e < counts[d]; ++e) {
          std::getline(in >> std::ws, line);
          std::istringstream s(line);
          int tag, n_tags, tag0 = 0;
          double box;
          s >> tag;
          for (int k = 0; k < (d == 0 ? 3 : 6); ++k)
            s >> box;
          s >> n_tags;
          if (n_tags > 0)
            s >> tag0;
          physical[d][tag] = tag0;
        }
    } else if (line == "$Nodes") {
      std::size_t blocks, n, lo, hi;
      in >> blocks >> n >> lo >> hi;
      for (std::size_t b = 0; b < blocks; ++b) {
        int edim, etag, parametric;
        std::size_t count;
        in >> edim >> etag >> parametric >> count;
        std::vector<std::size_t> tags(count);
        for (auto& t : tags)
          in >> t;
        m.vertices.resize(n);
        for (std::size_t i = 0; i < count; ++i) {
          double x[3];
          in >> x[0] >> x[1] >> x[2];
          for (int d = 0; d < dim; ++d)
            m.vertices[tags[i] - 1][d] = x[d];
        }
      }
    } else if (line == "$Elements") {
      std::size_t blocks, n, lo, hi;
      in >> blocks >> n >> lo >> hi;
      std::map<std::size_t, std::pair<std::vector<std::uint32_t>, Label>> cells;
      for (std::size_t b = 0; b < blocks; ++b) {
        int edim, etag, type;
        std::size_t count;
        in >> edim >> etag >> type >> count;
        const int nodes = type == 5 ? 8 : type == 3 ? 4 : type == 1 ? 2 : 0;
        EXPECT_GT(nodes, 0) << "element type " << type;
        for (std::size_t i = 0; i < count; ++i) {
          std::size_t tag;
          in >> tag;
          std::vector<std::uint32_t> v(nodes);
          for (auto& x : v) {
            in >> x;
            --x;
          }
          if (edim == dim)
            cells[tag] = {v, physical[edim][etag]};
          else {
            typename CubeMesh<dim>::Facet f;
            std::copy(v.begin(), v.end(), f.begin());
            facets.emplace_back(tag, f);
            facet_ids.push_back(physical[edim][etag]);
          }
        }
      }
      n_cells = cells.size();
      for (const auto& [tag, cell] : cells) {
        EXPECT_EQ(tag, m.cells.size() + 1);
        m.cells.push_back(from_cyclic<dim>(cell.first));
        m.materials.push_back(cell.second);
      }
    }
  }
  for (std::size_t i = 0; i < facets.size(); ++i) {
    EXPECT_GT(facets[i].first, n_cells);
    m.boundary_facets.push_back(facets[i].second);
    m.boundary_ids.push_back(static_cast<BoundaryId>(facet_ids[i]));
  }
  return m;
}

template <int dim>
CubeMesh<dim> read_medit(const std::string& filename) {
  std::ifstream in(filename);
  CubeMesh<dim> m;
  std::string word;
  const std::string cells = dim == 3 ? "Hexahedra" : "Quadrilaterals";
  const std::string facets = dim == 3 ? "Quadrilaterals" : "Edges";
  while (in >> word) {
    std::size_t n;
    if (word == "Vertices") {
      in >> n;
      for (std::size_t v = 0; v < n; ++v) {
        Point<dim> p;
        int ref;
        for (int d = 0; d < dim; ++d)
          in >> p[d];
        in >> ref;
        m.vertices.push_back(p);
      }
    } else if (word == cells) {
      in >> n;
      for (std::size_t c = 0; c < n; ++c) {
        std::vector<std::uint32_t> v(1 << dim);
        for (auto& x : v) {
          in >> x;
          --x;
        }
        Label ref;
        in >> ref;
        m.cells.push_back(from_cyclic<dim>(v));
        m.materials.push_back(ref);
      }
    } else if (word == facets) {
      in >> n;
      for (std::size_t f = 0; f < n; ++f) {
        typename CubeMesh<dim>::Facet facet;
        for (auto& x : facet) {
          in >> x;
          --x;
        }
        BoundaryId ref;
        in >> ref;
        m.boundary_facets.push_back(facet);
        m.boundary_ids.push_back(ref);
      }
    }
  }
  return m;
}

template <int dim>
CubeMesh<dim> read_abaqus(const std::string& filename) {
  std::ifstream in(filename);
  CubeMesh<dim> m;
  std::string line;
  std::map<std::size_t, std::pair<std::vector<std::uint32_t>, Label>> cells;
  enum { none, nodes, elements, surface } mode = none;
  Label label = 0;
  BoundaryId id = 0;
  std::vector<std::pair<std::size_t, int>> faces;
  std::vector<BoundaryId> face_ids;
  const auto number_after = [](const std::string& s, const std::string& key) {
    const auto at = s.find(key);
    std::string digits = s.substr(at + key.size());
    return digits[0] == 'M' ? -std::stol(digits.substr(1)) : std::stol(digits);
  };
  while (std::getline(in, line)) {
    if (line.empty())
      continue;
    if (line[0] == '*') {
      mode = none;
      if (line.rfind("*NODE", 0) == 0)
        mode = nodes;
      else if (line.rfind("*ELEMENT", 0) == 0) {
        mode = elements;
        EXPECT_NE(line.find(dim == 3 ? "TYPE=C3D8" : "TYPE=CPS4"), std::string::npos) << line;
        label = static_cast<Label>(number_after(line, "ELSET=MAT_"));
      } else if (line.rfind("*SURFACE", 0) == 0) {
        mode = surface;
        id = static_cast<BoundaryId>(number_after(line, "NAME=BOUNDARY_"));
      }
      continue;
    }
    for (char& c : line)
      if (c == ',')
        c = ' ';
    std::istringstream s(line);
    if (mode == nodes) {
      std::size_t v;
      Point<dim> p;
      s >> v;
      for (int d = 0; d < dim; ++d)
        s >> p[d];
      if (m.vertices.size() < v)
        m.vertices.resize(v);
      m.vertices[v - 1] = p;
    } else if (mode == elements) {
      std::size_t e;
      s >> e;
      std::vector<std::uint32_t> v(1 << dim);
      for (auto& x : v) {
        s >> x;
        --x;
      }
      cells[e] = {v, label};
    } else if (mode == surface) {
      std::size_t e;
      std::string face;
      s >> e >> face;
      faces.emplace_back(e, std::stoi(face.substr(1)));
      face_ids.push_back(id);
    }
  }
  for (const auto& [e, cell] : cells) {
    EXPECT_EQ(e, m.cells.size() + 1);
    m.cells.push_back(from_cyclic<dim>(cell.first));
    m.materials.push_back(cell.second);
  }
  // Abaqus faces by 1-based node positions (Abaqus order).
  const std::vector<std::vector<int>> hex_faces = {{1, 2, 3, 4}, {5, 8, 7, 6}, {1, 5, 6, 2},
                                                   {2, 6, 7, 3}, {3, 7, 8, 4}, {4, 8, 5, 1}};
  const std::vector<std::vector<int>> quad_faces = {{1, 2}, {2, 3}, {3, 4}, {4, 1}};
  for (std::size_t i = 0; i < faces.size(); ++i) {
    const auto& written = cells.at(faces[i].first).first;
    const auto& local = (dim == 3 ? hex_faces : quad_faces)[faces[i].second - 1];
    typename CubeMesh<dim>::Facet f;
    for (std::size_t k = 0; k < f.size(); ++k)
      f[k] = written[local[k] - 1];
    m.boundary_facets.push_back(f);
    m.boundary_ids.push_back(face_ids[i]);
  }
  return m;
}

template <int dim>
void round_trip(const CubeMesh<dim>& mesh) {
  ASSERT_TRUE(check_conformity(mesh).ok());
  TempDir dir;
  for (const char* name : {"m.vtu", "m.msh", "m.mesh", "m.inp"})
    write_mesh(mesh, dir.file(name));
  {
    SCOPED_TRACE("vtu");
    auto expected = mesh;
    expected.boundary_facets.clear(); // VTU holds cells only
    expected.boundary_ids.clear();
    expect_same(expected, read_vtu<dim>(dir.file("m.vtu")), true);
  }
  {
    SCOPED_TRACE("msh");
    expect_same(mesh, read_msh<dim>(dir.file("m.msh")), true);
  }
  {
    SCOPED_TRACE("medit");
    expect_same(mesh, read_medit<dim>(dir.file("m.mesh")), true);
  }
  {
    SCOPED_TRACE("abaqus");
    // Abaqus names faces by (element, S1 .. S6): compare them as vertex sets.
    expect_same(mesh, read_abaqus<dim>(dir.file("m.inp")), false);
  }
}

TEST(HexOutput, EveryFormatRoundTrips) {
  MeshingParameters parameters;
  parameters.mesh_background = true;
  round_trip(mesh_hexahedra(phantoms::four_materials_along_line(10), parameters));
  round_trip(mesh_hexahedra(phantoms::nested_spheres<3>(12), {}));
  round_trip(mesh_quadrilaterals(phantoms::four_materials_at_point(12), parameters));
  round_trip(mesh_quadrilaterals(phantoms::nested_spheres<2>(16), {}));
  // After pillowing, flow and optimization (new sheet cells and vertices, moved vertices).
  auto voronoi = mesh_hexahedra(phantoms::voronoi_polycrystal(10, 5, 3), {});
  HexImprovementParameters improvement;
  improve_hex_mesh(voronoi, improvement);
  round_trip(voronoi);
  auto noise = mesh_quadrilaterals(phantoms::random_noise<2>(16, 4, 3), parameters);
  improve_hex_mesh(noise, improvement);
  round_trip(noise);
}

TEST(HexOutput, CellTypesAndCounts) {
  const auto mesh = mesh_hexahedra(phantoms::nested_spheres<3>(8), {});
  TempDir dir;
  write_mesh(mesh, dir.file("m.msh"));
  write_mesh(mesh, dir.file("m.inp"));
  write_mesh(mesh, dir.file("m.mesh"));
  EXPECT_NE(slurp(dir.file("m.inp")).find("TYPE=C3D8"), std::string::npos);
  EXPECT_NE(slurp(dir.file("m.mesh")).find("Hexahedra\n" + std::to_string(mesh.n_cells())),
            std::string::npos);
  EXPECT_NE(slurp(dir.file("m.mesh"))
                .find("Quadrilaterals\n" + std::to_string(mesh.boundary_facets.size())),
            std::string::npos);
}

} // namespace
} // namespace labelmesh
