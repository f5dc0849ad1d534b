// The mesh and surface writers: every format is parsed back by a small reader below and must give
// the same vertices, cells, material ids and boundary facets; failures must leave no file behind.
#include "mesher/output/atomic_file.h"
#include "mesher/output/removal_on_signal.h"
#include "mesher/output/surface_writer.h"
#include "mesher/output/write_mesh.h"
#include "mesher/quality/quality_summary.h"

#include "tests/temp_dir.h"
#include <Eigen/Geometry>
#include <Eigen/LU>

#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>

namespace labelmesh {
namespace {

namespace fs = std::filesystem;

// A fresh directory, removed with everything in it at the end of the test.
std::string read_file(const std::string& filename) {
  std::ifstream in(filename, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

template <int dim>
double signed_measure(const SimplexMesh<dim>& mesh, const std::array<std::uint32_t, dim + 1>& c) {
  Matrix<dim> edges;
  for (int i = 0; i < dim; ++i)
    edges.col(i) = mesh.vertices[c[i + 1]] - mesh.vertices[c[0]];
  return edges.determinant();
}

// Boundary facets of a mesh of the lattice box [0,1]^dim (before the affine map to world
// coordinates): every cell face whose vertices share a box coordinate, oriented outward, with the
// box-face boundary id 2d (lower) or 2d+1 (upper).
template <int dim>
void add_box_boundary(SimplexMesh<dim>& mesh,
                      const std::vector<Eigen::Matrix<int, dim, 1>>& lattice, int n) {
  for (const auto& cell : mesh.cells)
    for (int opposite = 0; opposite <= dim; ++opposite) {
      std::array<std::uint32_t, dim> facet;
      for (int i = 0, j = 0; i <= dim; ++i)
        if (i != opposite)
          facet[j++] = cell[i];
      for (int d = 0; d < dim; ++d)
        for (const int side : {0, n}) {
          if (!std::all_of(facet.begin(), facet.end(),
                           [&](std::uint32_t v) { return lattice[v][d] == side; }))
            continue;
          // Outward (the orientation the cell induces): the facet followed by the opposite
          // vertex is a positive triangle in 2D and a negative tetrahedron in 3D.
          SimplexMesh<dim> probe;
          probe.vertices = mesh.vertices;
          std::array<std::uint32_t, dim + 1> simplex;
          std::copy(facet.begin(), facet.end(), simplex.begin());
          simplex[dim] = cell[opposite];
          if ((signed_measure(probe, simplex) > 0) == (dim == 3))
            std::swap(facet[0], facet[1]);
          mesh.boundary_facets.push_back(facet);
          mesh.boundary_ids.push_back(2 * d + (side == n ? 1 : 0));
        }
    }
}

// A box cut into 6 positively oriented tets (Kuhn), labels 0 and 7, with odd world coordinates so
// that a writer that rounds is caught.
TetMesh make_cube() {
  TetMesh mesh;
  std::vector<Eigen::Vector3i> lattice;
  const Point<3> origin(0.1, -2.5, 1.0 / 3.0);
  const Point<3> spacing(0.7, 1.3e5, 1e-3 / 7.0);
  for (int i = 0; i < 8; ++i) {
    lattice.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
    mesh.vertices.push_back(origin + spacing.cwiseProduct(lattice.back().cast<double>()));
  }
  std::array<int, 3> axes = {0, 1, 2};
  int k = 0;
  do {
    const std::uint32_t a = 0;
    const std::uint32_t b = a | (1u << axes[0]);
    const std::uint32_t c = b | (1u << axes[1]);
    std::array<std::uint32_t, 4> tet = {a, b, c, 7};
    if (signed_measure(mesh, tet) < 0)
      std::swap(tet[2], tet[3]);
    mesh.cells.push_back(tet);
    mesh.materials.push_back(k++ < 3 ? 0 : 7);
  } while (std::next_permutation(axes.begin(), axes.end()));
  add_box_boundary<3>(mesh, lattice, 1);
  return mesh;
}

// A 2x2-square grid, each square cut into two triangles, labels 0 and 3.
TriMesh make_square() {
  TriMesh mesh;
  std::vector<Eigen::Vector2i> lattice;
  for (int j = 0; j <= 2; ++j)
    for (int i = 0; i <= 2; ++i) {
      lattice.emplace_back(i, j);
      mesh.vertices.emplace_back(-1.0 + 0.1 * i, 2.0 / 3.0 * j);
    }
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      const std::uint32_t v = 3 * j + i;
      const Label label = (i + j) % 2 == 0 ? 0 : 3;
      mesh.cells.push_back({v, v + 1, v + 4});
      mesh.cells.push_back({v, v + 4, v + 3});
      mesh.materials.insert(mesh.materials.end(), 2, label);
    }
  add_box_boundary<2>(mesh, lattice, 2);
  return mesh;
}

// What a reader got back from a file, in the writer's vertex numbering (0-based).
template <int dim>
struct ReadBack {
  std::vector<Point<dim>> vertices;
  std::vector<std::array<std::uint32_t, dim + 1>> cells;
  std::vector<Label> materials;
  // Boundary facets as sorted vertex sets; orientation is checked where the format keeps it.
  std::multimap<std::vector<std::uint32_t>, BoundaryId> boundary;
  std::vector<std::array<std::uint32_t, dim>> oriented_facets;
  std::vector<BoundaryId> oriented_ids;
};

template <int dim>
std::multimap<std::vector<std::uint32_t>, BoundaryId> boundary_of(const SimplexMesh<dim>& mesh) {
  std::multimap<std::vector<std::uint32_t>, BoundaryId> boundary;
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f) {
    std::vector<std::uint32_t> key(mesh.boundary_facets[f].begin(), mesh.boundary_facets[f].end());
    std::sort(key.begin(), key.end());
    boundary.emplace(key, mesh.boundary_ids[f]);
  }
  return boundary;
}

template <int dim>
void expect_same_volume(const SimplexMesh<dim>& mesh, const ReadBack<dim>& back) {
  ASSERT_EQ(back.vertices.size(), mesh.vertices.size());
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
    for (int d = 0; d < dim; ++d)
      EXPECT_EQ(back.vertices[v][d], mesh.vertices[v][d]) << "vertex " << v;
  EXPECT_EQ(back.cells, mesh.cells);
  EXPECT_EQ(back.materials, mesh.materials);
}

// --- readers -----------------------------------------------------------------------------------

template <int dim>
ReadBack<dim> read_vtu(const std::string& filename) {
  const std::string text = read_file(filename);
  ReadBack<dim> back;
  const std::size_t marker = text.find("<AppendedData encoding=\"raw\">");
  EXPECT_NE(marker, std::string::npos);
  const std::size_t base = text.find('_', marker) + 1;
  const std::string xml = text.substr(0, marker);
  EXPECT_NE(xml.find("byte_order=\"LittleEndian\""), std::string::npos);
  EXPECT_NE(xml.find("header_type=\"UInt64\""), std::string::npos);

  std::smatch piece;
  EXPECT_TRUE(std::regex_search(xml, piece,
                                std::regex("NumberOfPoints=\"(\\d+)\" NumberOfCells=\"(\\d+)\"")));
  const std::size_t n_points = std::stoull(piece[1]);
  const std::size_t n_cells = std::stoull(piece[2]);

  std::map<std::string, std::pair<std::string, std::string>> arrays; // name -> (type, bytes)
  const std::regex array_tag("<DataArray type=\"(\\w+)\" Name=\"(\\w+)\"[^>]*offset=\"(\\d+)\"");
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), array_tag);
       it != std::sregex_iterator(); ++it) {
    const std::size_t at = base + std::stoull((*it)[3]);
    std::uint64_t n_bytes = 0;
    std::memcpy(&n_bytes, text.data() + at, sizeof(n_bytes));
    arrays[(*it)[2]] = {(*it)[1], text.substr(at + sizeof(n_bytes), n_bytes)};
  }
  const auto values = [&](const std::string& name, const std::string& type, auto zero) {
    std::vector<decltype(zero)> result;
    EXPECT_EQ(arrays[name].first, type) << name;
    const std::string& bytes = arrays[name].second;
    result.resize(bytes.size() / sizeof(zero));
    std::memcpy(result.data(), bytes.data(), result.size() * sizeof(zero));
    return result;
  };

  const auto points = values("Points", "Float64", 0.0);
  const auto connectivity = values("connectivity", "Int32", std::int32_t(0));
  const auto offsets = values("offsets", "Int64", std::int64_t(0));
  const auto types = values("types", "UInt8", std::uint8_t(0));
  back.materials = values("MaterialID", "Int32", std::int32_t(0));
  EXPECT_EQ(points.size(), 3 * n_points);
  EXPECT_EQ(connectivity.size(), (dim + 1) * n_cells);
  EXPECT_EQ(offsets.size(), n_cells);
  for (std::size_t v = 0; v < n_points; ++v) {
    Point<dim> p;
    for (int d = 0; d < dim; ++d)
      p[d] = points[3 * v + d];
    if (dim == 2) {
      EXPECT_EQ(points[3 * v + 2], 0.0);
    }
    back.vertices.push_back(p);
  }
  for (std::size_t c = 0; c < n_cells; ++c) {
    EXPECT_EQ(offsets[c], static_cast<std::int64_t>((dim + 1) * (c + 1)));
    EXPECT_EQ(types[c], dim == 2 ? 5 : 10);
    std::array<std::uint32_t, dim + 1> cell;
    for (int i = 0; i <= dim; ++i)
      cell[i] = connectivity[(dim + 1) * c + i];
    back.cells.push_back(cell);
  }
  EXPECT_NE(text.find("</AppendedData>\n</VTKFile>", base), std::string::npos);
  return back;
}

template <int dim>
ReadBack<dim> read_medit(const std::string& filename) {
  std::ifstream in(filename);
  ReadBack<dim> back;
  std::string keyword;
  in >> keyword;
  EXPECT_EQ(keyword, "MeshVersionFormatted");
  int version = 0, file_dim = 0;
  in >> version >> keyword >> file_dim;
  EXPECT_EQ(version, 2);
  EXPECT_EQ(keyword, "Dimension");
  EXPECT_EQ(file_dim, dim);
  const std::string cell_keyword = dim == 2 ? "Triangles" : "Tetrahedra";
  const std::string facet_keyword = dim == 2 ? "Edges" : "Triangles";
  while (in >> keyword && keyword != "End") {
    std::size_t n = 0;
    in >> n;
    for (std::size_t i = 0; i < n; ++i) {
      if (keyword == "Vertices") {
        Point<dim> p;
        int ref = -1;
        for (int d = 0; d < dim; ++d)
          in >> p[d];
        in >> ref;
        EXPECT_EQ(ref, 0);
        back.vertices.push_back(p);
      } else if (keyword == cell_keyword) {
        std::array<std::uint32_t, dim + 1> cell;
        for (auto& v : cell) {
          in >> v;
          --v;
        }
        Label ref;
        in >> ref;
        back.cells.push_back(cell);
        back.materials.push_back(ref);
      } else if (keyword == facet_keyword) {
        std::array<std::uint32_t, dim> facet;
        for (auto& v : facet) {
          in >> v;
          --v;
        }
        BoundaryId ref;
        in >> ref;
        back.oriented_facets.push_back(facet);
        back.oriented_ids.push_back(ref);
      } else {
        ADD_FAILURE() << "unexpected section " << keyword;
        return back;
      }
    }
  }
  EXPECT_EQ(keyword, "End");
  return back;
}

template <int dim>
ReadBack<dim> read_abaqus(const std::string& filename) {
  // C3D4 / CPS3 faces S1, S2, ... by 0-based local node.
  const std::vector<std::vector<int>> faces =
      dim == 3 ? std::vector<std::vector<int>>{{0, 1, 2}, {0, 3, 1}, {1, 3, 2}, {2, 3, 0}}
               : std::vector<std::vector<int>>{{0, 1}, {1, 2}, {2, 0}};
  std::ifstream in(filename);
  ReadBack<dim> back;
  std::map<std::size_t, std::array<std::uint32_t, dim + 1>> elements;
  std::map<std::size_t, Label> element_material;
  std::string line, section, set;
  const auto fields = [](const std::string& text) {
    std::vector<std::string> result;
    std::stringstream stream(text);
    std::string field;
    while (std::getline(stream, field, ','))
      result.push_back(std::regex_replace(field, std::regex("^\\s+|\\s+$"), ""));
    return result;
  };
  while (std::getline(in, line)) {
    if (line.empty())
      continue;
    if (line[0] == '*') {
      const auto keyword = fields(line);
      section = keyword[0];
      set.clear();
      for (const auto& option : keyword) {
        if (option.rfind("ELSET=", 0) == 0 || option.rfind("NAME=", 0) == 0)
          set = option.substr(option.find('=') + 1);
        if (section == "*ELEMENT" && option.rfind("TYPE=", 0) == 0) {
          EXPECT_EQ(option, dim == 3 ? "TYPE=C3D4" : "TYPE=CPS3");
        }
      }
      continue;
    }
    const auto values = fields(line);
    if (section == "*NODE") {
      EXPECT_EQ(values.size(), std::size_t(dim + 1));
      EXPECT_EQ(std::stoull(values[0]), back.vertices.size() + 1);
      Point<dim> p;
      for (int d = 0; d < dim; ++d)
        p[d] = std::stod(values[d + 1]);
      back.vertices.push_back(p);
    } else if (section == "*ELEMENT") {
      EXPECT_EQ(values.size(), std::size_t(dim + 2));
      std::array<std::uint32_t, dim + 1> cell;
      for (int i = 0; i <= dim; ++i)
        cell[i] = std::stoul(values[i + 1]) - 1;
      EXPECT_EQ(set.rfind("MAT_", 0), 0u);
      elements[std::stoull(values[0])] = cell;
      element_material[std::stoull(values[0])] = std::stoi(set.substr(4));
    } else if (section == "*ELSET") {
      EXPECT_EQ(set, "ALL_CELLS");
      std::set<Label> expected;
      for (const auto& entry : element_material)
        expected.insert(entry.second);
      std::set<Label> listed;
      for (const auto& name : values)
        listed.insert(std::stoi(name.substr(4)));
      EXPECT_EQ(listed, expected);
    } else if (section == "*SURFACE") {
      EXPECT_EQ(set.rfind("BOUNDARY_", 0), 0u);
      const auto& cell = elements.at(std::stoull(values[0]));
      const int face = std::stoi(values[1].substr(1)) - 1;
      std::vector<std::uint32_t> key;
      for (const int i : faces.at(face))
        key.push_back(cell[i]);
      std::sort(key.begin(), key.end());
      back.boundary.emplace(key, std::stoul(set.substr(9)));
    } else if (section != "*HEADING") {
      ADD_FAILURE() << "unexpected section " << section;
    }
  }
  // Element numbers are cell numbers + 1.
  std::size_t expected_number = 1;
  for (const auto& [number, cell] : elements) {
    EXPECT_EQ(number, expected_number++);
    back.cells.push_back(cell);
    back.materials.push_back(element_material[number]);
  }
  return back;
}

// MSH 4.1 as gmsh defines it: entities with physical tags, node and element blocks.
template <int dim>
ReadBack<dim> read_msh(const std::string& filename) {
  std::ifstream in(filename);
  ReadBack<dim> back;
  std::string section;
  std::map<std::pair<int, int>, int> physical; // (entity dim, tag) -> physical tag or 0
  std::map<std::size_t, std::uint32_t> node_index;
  std::map<std::size_t, std::pair<std::array<std::uint32_t, dim + 1>, Label>> cells;
  while (in >> section) {
    if (section == "$MeshFormat") {
      std::string version;
      int binary = 1, size = 0;
      in >> version >> binary >> size;
      EXPECT_EQ(version, "4.1");
      EXPECT_EQ(binary, 0);
    } else if (section == "$Entities") {
      std::array<int, 4> n;
      in >> n[0] >> n[1] >> n[2] >> n[3];
      for (int d = 0; d < 4; ++d)
        for (int i = 0; i < n[d]; ++i) {
          int tag, n_physical, physical_tag = 0, n_bounding, ignored;
          double box[6];
          in >> tag;
          for (int b = 0; b < (d == 0 ? 3 : 6); ++b)
            in >> box[b];
          in >> n_physical;
          EXPECT_LE(n_physical, 1);
          for (int p = 0; p < n_physical; ++p) {
            in >> physical_tag;
            EXPECT_GT(physical_tag, 0);
          }
          physical[{d, tag}] = physical_tag;
          if (d > 0) {
            in >> n_bounding;
            for (int b = 0; b < n_bounding; ++b)
              in >> ignored;
          }
        }
    } else if (section == "$Nodes") {
      std::size_t n_blocks, n_nodes, min_tag, max_tag;
      in >> n_blocks >> n_nodes >> min_tag >> max_tag;
      back.vertices.resize(n_nodes);
      for (std::size_t b = 0; b < n_blocks; ++b) {
        int entity_dim, entity_tag, parametric;
        std::size_t n;
        in >> entity_dim >> entity_tag >> parametric >> n;
        EXPECT_TRUE(physical.count({entity_dim, entity_tag}));
        EXPECT_EQ(parametric, 0);
        std::vector<std::size_t> tags(n);
        for (auto& tag : tags)
          in >> tag;
        for (const std::size_t tag : tags) {
          double xyz[3];
          in >> xyz[0] >> xyz[1] >> xyz[2];
          EXPECT_TRUE(tag >= 1 && tag <= n_nodes);
          for (int d = 0; d < dim; ++d)
            back.vertices[tag - 1][d] = xyz[d];
          if (dim == 2) {
            EXPECT_EQ(xyz[2], 0.0);
          }
        }
      }
    } else if (section == "$Elements") {
      std::size_t n_blocks, n_elements, min_tag, max_tag;
      in >> n_blocks >> n_elements >> min_tag >> max_tag;
      for (std::size_t b = 0; b < n_blocks; ++b) {
        int entity_dim, entity_tag, type;
        std::size_t n;
        in >> entity_dim >> entity_tag >> type >> n;
        EXPECT_TRUE(physical.count({entity_dim, entity_tag}));
        const int id = physical[{entity_dim, entity_tag}];
        for (std::size_t e = 0; e < n; ++e) {
          std::size_t tag;
          in >> tag;
          if (entity_dim == dim) {
            EXPECT_EQ(type, dim == 2 ? 2 : 4);
            std::array<std::uint32_t, dim + 1> cell;
            for (auto& v : cell) {
              in >> v;
              --v;
            }
            cells[tag] = {cell, id};
          } else {
            EXPECT_EQ(entity_dim, dim - 1);
            EXPECT_EQ(type, dim == 2 ? 1 : 2);
            std::array<std::uint32_t, dim> facet;
            for (auto& v : facet) {
              in >> v;
              --v;
            }
            back.oriented_facets.push_back(facet);
            back.oriented_ids.push_back(id);
          }
        }
      }
    }
  }
  // Element tags are cell numbers + 1.
  std::size_t expected_tag = 1;
  for (const auto& [tag, cell] : cells) {
    EXPECT_EQ(tag, expected_tag++);
    back.cells.push_back(cell.first);
    back.materials.push_back(cell.second);
  }
  return back;
}

template <int dim>
void expect_same_oriented_boundary(const SimplexMesh<dim>& mesh, const ReadBack<dim>& back) {
  std::multimap<std::array<std::uint32_t, dim>, BoundaryId> expected, got;
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f)
    expected.emplace(mesh.boundary_facets[f], mesh.boundary_ids[f]);
  for (std::size_t f = 0; f < back.oriented_facets.size(); ++f)
    got.emplace(back.oriented_facets[f], back.oriented_ids[f]);
  EXPECT_EQ(got, expected);
}

void expect_no_temporary_files(const TempDir& dir) {
  for (const auto& name : dir.entries())
    EXPECT_EQ(name.find(".tmp"), std::string::npos) << name;
}

// --- tests -------------------------------------------------------------------------------------

TEST(OutputTest, TestMeshesAreValid) {
  const TetMesh cube = make_cube();
  ASSERT_EQ(cube.n_cells(), 6u);
  ASSERT_EQ(cube.boundary_facets.size(), 12u);
  for (const auto& cell : cube.cells)
    EXPECT_GT(signed_measure(cube, cell), 0);
  std::map<BoundaryId, int> per_face;
  for (const BoundaryId id : cube.boundary_ids)
    ++per_face[id];
  EXPECT_EQ(per_face, (std::map<BoundaryId, int>{{0, 2}, {1, 2}, {2, 2}, {3, 2}, {4, 2}, {5, 2}}));

  const TriMesh square = make_square();
  ASSERT_EQ(square.n_cells(), 8u);
  ASSERT_EQ(square.boundary_facets.size(), 8u);
  for (const auto& cell : square.cells)
    EXPECT_GT(signed_measure(square, cell), 0);
}

template <int dim>
void check_all_formats(const SimplexMesh<dim>& mesh) {
  TempDir dir;
  for (const std::string name : {"mesh.vtu", "mesh.msh", "mesh.mesh", "mesh.inp"})
    write_mesh(mesh, dir.file(name));
  EXPECT_EQ(dir.entries(),
            (std::vector<std::string>{"mesh.inp", "mesh.mesh", "mesh.msh", "mesh.vtu"}));
  expect_no_temporary_files(dir);

  {
    SCOPED_TRACE("vtu");
    expect_same_volume(mesh, read_vtu<dim>(dir.file("mesh.vtu")));
  }
  {
    SCOPED_TRACE("msh");
    const auto back = read_msh<dim>(dir.file("mesh.msh"));
    expect_same_volume(mesh, back);
    expect_same_oriented_boundary(mesh, back);
  }
  {
    SCOPED_TRACE("medit");
    const auto back = read_medit<dim>(dir.file("mesh.mesh"));
    expect_same_volume(mesh, back);
    expect_same_oriented_boundary(mesh, back);
  }
  {
    SCOPED_TRACE("abaqus");
    const auto back = read_abaqus<dim>(dir.file("mesh.inp"));
    expect_same_volume(mesh, back);
    EXPECT_EQ(back.boundary, boundary_of(mesh));
  }
}

TEST(OutputTest, TetMeshRoundTripsThroughEveryFormat) {
  check_all_formats(make_cube());
}

TEST(OutputTest, TriMeshRoundTripsThroughEveryFormat) {
  check_all_formats(make_square());
}

TEST(OutputTest, MshWritesLabelZeroWithoutPhysicalTag) {
  TempDir dir;
  write_mesh(make_cube(), dir.file("cube.msh"));
  const std::string text = read_file(dir.file("cube.msh"));
  // Material entities: label 0 has no physical tag, label 7 has physical tag 7; the 6 box faces
  // are boundary entities, face 0 without a physical tag.
  EXPECT_NE(text.find("$Entities\n0 0 6 2\n"), std::string::npos);
  EXPECT_NE(text.find("$PhysicalNames\n6\n3 7 \"material_7\"\n2 1 \"boundary_1\"\n"),
            std::string::npos);
}

TEST(OutputTest, MshRejectsNegativeLabel) {
  TempDir dir;
  TetMesh mesh = make_cube();
  mesh.materials[2] = -4;
  EXPECT_THROW(write_mesh(mesh, dir.file("cube.msh")), Error);
  EXPECT_TRUE(dir.entries().empty());
  // Abaqus spells it in the set name instead.
  write_mesh(mesh, dir.file("cube.inp"));
  EXPECT_NE(read_file(dir.file("cube.inp")).find("ELSET=MAT_M4\n"), std::string::npos);
}

TEST(OutputTest, ExtensionsAreRecognized) {
  for (const std::string name : {"a.vtu", "dir.x/b.MSH", ".mesh", "c.inp", "/tmp/d.Vtu"})
    EXPECT_TRUE(is_supported_mesh_extension(name)) << name;
  for (const std::string name : {"a.stl", "vtu", "dir.vtu/b", "c.mesh.gz", "", "a.vtu/"})
    EXPECT_FALSE(is_supported_mesh_extension(name)) << name;
  EXPECT_EQ(file_extension("dir.x/b.MSH"), ".msh");
  EXPECT_EQ(file_extension("dir.x/b"), "");
  EXPECT_TRUE(is_supported_surface_extension("s.STL"));
  EXPECT_FALSE(is_supported_surface_extension("s.vtu"));
}

TEST(OutputTest, UnknownExtensionThrowsAndWritesNothing) {
  TempDir dir;
  try {
    write_mesh(make_cube(), dir.file("mesh.xyz"));
    FAIL() << "no exception";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "unknown output format '.xyz' (use .vtu, .msh, .mesh or .inp)");
  }
  EXPECT_THROW(write_mesh(make_square(), dir.file("mesh")), Error);
  EXPECT_THROW(write_surface({}, {}, dir.file("s.vtu")), Error);
  EXPECT_TRUE(dir.entries().empty());
}

TEST(OutputTest, UnwritableLocationThrowsAndWritesNothing) {
  for (const std::string name : {"x.vtu", "x.msh", "x.mesh", "x.inp"}) {
    const std::string filename = "/proc/nonexistent/" + name;
    try {
      write_mesh(make_cube(), filename);
      FAIL() << "no exception for " << filename;
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()).rfind("cannot write " + filename + ": ", 0), 0u) << e.what();
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
    }
    EXPECT_FALSE(fs::exists(filename));
  }
  // A directory that is a regular file (fails for root too).
  TempDir dir;
  std::ofstream(dir.file("plain")) << "x";
  EXPECT_THROW(write_mesh(make_square(), dir.file("plain") + "/x.msh"), Error);
  EXPECT_THROW(write_surface({}, {}, dir.file("plain") + "/x.stl"), Error);
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"plain"});
}

TEST(OutputTest, ReadOnlyDirectoryThrowsAndWritesNothing) {
  TempDir dir;
  fs::permissions(dir.path(), fs::perms::owner_read | fs::perms::owner_exec);
  if (access(dir.path().c_str(), W_OK) == 0)
    GTEST_SKIP() << "running as root: a read-only directory is still writable";
  EXPECT_THROW(write_mesh(make_cube(), dir.file("mesh.vtu")), Error);
  EXPECT_TRUE(dir.entries().empty());
}

TEST(OutputTest, FailedWriteThrowsAndLeavesNoFile) {
  // A file size limit makes write() fail with EFBIG part way, as a full disk would.
  TempDir dir;
  TetMesh big = make_cube();
  for (int copy = 0; copy < 2000; ++copy) {
    big.cells.push_back(big.cells[copy % 6]);
    big.materials.push_back(7);
  }
  rlimit saved;
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &saved), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = saved;
  small.rlim_cur = 4096;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string message;
  for (const std::string name : {"big.vtu", "big.msh", "big.mesh", "big.inp"}) {
    try {
      write_mesh(big, dir.file(name));
    } catch (const Error& e) {
      message += std::string(e.what()) + "\n";
    }
  }
  setrlimit(RLIMIT_FSIZE, &saved);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_EQ(std::count(message.begin(), message.end(), '\n'), 4) << message;
  EXPECT_NE(message.find("cannot write " + dir.file("big.msh") + ": File too large"),
            std::string::npos)
      << message;
  EXPECT_TRUE(dir.entries().empty());
}

TEST(OutputTest, AtomicFileWithoutCommitLeavesNothing) {
  TempDir dir;
  {
    AtomicFile file(dir.file("a.txt"));
    file.stream() << "partial";
    EXPECT_EQ(dir.entries().size(), 1u);
    EXPECT_EQ(dir.entries()[0].rfind("a.txt.tmp-", 0), 0u);
  }
  EXPECT_TRUE(dir.entries().empty());
  {
    AtomicFile file(dir.file("a.txt"));
    file.stream() << "complete";
    file.commit();
  }
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"a.txt"});
  EXPECT_EQ(read_file(dir.file("a.txt")), "complete");
  // Replaces an existing file as a whole.
  {
    AtomicFile file(dir.file("a.txt"));
    file.stream() << "new";
    file.commit();
  }
  EXPECT_EQ(read_file(dir.file("a.txt")), "new");
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"a.txt"});
}

// The report's quality histograms go through AtomicFile too: a disk that fills while they are
// written (here a file size limit) leaves no truncated picture.
TEST(OutputTest, FailedHistogramWriteLeavesNoFile) {
  TempDir dir;
  TetMesh big = make_cube();
  const QualitySummary summary = summarize_quality(big);
  rlimit saved;
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &saved), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = saved;
  small.rlim_cur = 512;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  bool failed = false;
  try {
    write_histogram_svg(summary, dir.file("r.svg"));
  } catch (const Error& e) {
    failed = std::string(e.what()).find("File too large") != std::string::npos;
  }
  setrlimit(RLIMIT_FSIZE, &saved);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_TRUE(failed);
  EXPECT_TRUE(dir.entries().empty());
  write_histogram_svg(summary, dir.file("r.svg")); // and with room, it is whole
  EXPECT_NE(read_file(dir.file("r.svg")).find("</svg>"), std::string::npos);
}

// A child process is interrupted while it writes: the temporary and the registered output of the
// unfinished run are removed, and the child ends by the signal (what a shell or scheduler sees).
TEST(OutputTest, SignalsRemoveTemporariesAndUnfinishedOutputs) {
  for (const int signal : {SIGINT, SIGTERM}) {
    TempDir dir;
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      {
        AtomicFile done(dir.file("mesh.vtu"));
        done.stream() << "complete";
        done.commit();
      }
      remove_on_signal(dir.file("mesh.vtu")); // the run is not complete yet
      AtomicFile file(dir.file("report.json"));
      file.stream() << std::string(1 << 21, 'x'); // past the buffer: bytes on disk
      file.stream().flush();
      std::raise(signal);
      _exit(0); // not reached
    }
    int status = 0;
    ASSERT_EQ(waitpid(child, &status, 0), child);
    EXPECT_TRUE(WIFSIGNALED(status)) << status;
    if (WIFSIGNALED(status))
      EXPECT_EQ(WTERMSIG(status), signal);
    EXPECT_TRUE(dir.entries().empty()) << dir.entries().size() << " files left, first "
                                       << (dir.entries().empty() ? "" : dir.entries()[0]);
  }
}

// Committed and forgotten files stay.
TEST(OutputTest, ForgottenFilesSurviveSignals) {
  TempDir dir;
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    AtomicFile file(dir.file("kept.txt"));
    file.stream() << "kept";
    file.commit();
    forget_file(remove_on_signal(dir.file("kept.txt")));
    std::raise(SIGTERM);
    _exit(0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"kept.txt"});
}

TEST(OutputTest, SurfaceRoundTripsThroughEveryFormat) {
  const TetMesh cube = make_cube();
  std::vector<std::array<std::uint32_t, 3>> triangles(cube.boundary_facets.begin(),
                                                      cube.boundary_facets.end());
  TempDir dir;
  for (const std::string name : {"s.stl", "s.ply", "s.obj"})
    write_surface(cube.vertices, triangles, dir.file(name));
  expect_no_temporary_files(dir);

  {
    SCOPED_TRACE("stl");
    const std::string bytes = read_file(dir.file("s.stl"));
    ASSERT_EQ(bytes.size(), 84 + 50 * triangles.size());
    std::uint32_t n = 0;
    std::memcpy(&n, bytes.data() + 80, 4);
    EXPECT_EQ(n, triangles.size());
    for (std::size_t t = 0; t < n; ++t) {
      float record[12];
      std::memcpy(record, bytes.data() + 84 + 50 * t, sizeof(record));
      const Point<3> normal =
          (cube.vertices[triangles[t][1]] - cube.vertices[triangles[t][0]])
              .cross(cube.vertices[triangles[t][2]] - cube.vertices[triangles[t][0]])
              .normalized();
      for (int d = 0; d < 3; ++d) {
        EXPECT_NEAR(record[d], normal[d], 1e-6);
        for (int i = 0; i < 3; ++i)
          EXPECT_EQ(record[3 + 3 * i + d], static_cast<float>(cube.vertices[triangles[t][i]][d]));
      }
    }
  }
  {
    SCOPED_TRACE("ply");
    std::ifstream in(dir.file("s.ply"));
    std::string line;
    std::size_t n_vertices = 0, n_faces = 0;
    while (std::getline(in, line) && line != "end_header") {
      std::sscanf(line.c_str(), "element vertex %zu", &n_vertices);
      std::sscanf(line.c_str(), "element face %zu", &n_faces);
    }
    ASSERT_EQ(n_vertices, cube.vertices.size());
    ASSERT_EQ(n_faces, triangles.size());
    for (const auto& p : cube.vertices) {
      double x, y, z;
      in >> x >> y >> z;
      EXPECT_EQ(Point<3>(x, y, z), p);
    }
    for (const auto& t : triangles) {
      int count;
      std::array<std::uint32_t, 3> read;
      in >> count >> read[0] >> read[1] >> read[2];
      EXPECT_EQ(count, 3);
      EXPECT_EQ(read, t);
    }
  }
  {
    SCOPED_TRACE("obj");
    std::ifstream in(dir.file("s.obj"));
    std::string line;
    std::vector<Point<3>> vertices;
    std::vector<std::array<std::uint32_t, 3>> faces;
    while (std::getline(in, line)) {
      std::istringstream fields(line);
      std::string kind;
      fields >> kind;
      if (kind == "v") {
        Point<3> p;
        fields >> p[0] >> p[1] >> p[2];
        vertices.push_back(p);
      } else if (kind == "f") {
        std::array<std::uint32_t, 3> f;
        fields >> f[0] >> f[1] >> f[2];
        faces.push_back({f[0] - 1, f[1] - 1, f[2] - 1});
      }
    }
    EXPECT_EQ(vertices, cube.vertices);
    EXPECT_EQ(faces, triangles);
  }
}

TEST(OutputTest, PolylinesAreWritten) {
  const std::vector<Point<2>> vertices = {{0, 0}, {1, 0}, {1, 1}, {0.25, 2.0 / 3.0}};
  const std::vector<std::vector<std::uint32_t>> lines = {{0, 1, 2, 0}, {2, 3}};
  TempDir dir;
  write_polylines(vertices, lines, dir.file("l.obj"));
  write_polylines(vertices, lines, dir.file("l.vtu"));
  EXPECT_THROW(write_polylines(vertices, lines, dir.file("l.stl")), Error);
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"l.obj", "l.vtu"}));
  const std::string obj = read_file(dir.file("l.obj"));
  EXPECT_NE(obj.find("v 0.25 0.6666666666666666 0\n"), std::string::npos);
  EXPECT_NE(obj.find("l 1 2 3 1\nl 3 4\n"), std::string::npos);
  const std::string vtu = read_file(dir.file("l.vtu"));
  EXPECT_NE(vtu.find("NumberOfPoints=\"4\" NumberOfCells=\"2\""), std::string::npos);
  EXPECT_NE(vtu.find("format=\"ascii\">\n4\n6\n"), std::string::npos);
}

TEST(OutputTest, InconsistentMeshIsRejected) {
  TempDir dir;
  TetMesh mesh = make_cube();
  mesh.cells[0][1] = 99;
  EXPECT_THROW(write_mesh(mesh, dir.file("m.vtu")), Error);
  mesh = make_cube();
  mesh.materials.pop_back();
  EXPECT_THROW(write_mesh(mesh, dir.file("m.msh")), Error);
  EXPECT_TRUE(dir.entries().empty());
}

} // namespace
} // namespace labelmesh
