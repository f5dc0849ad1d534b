// The mesh readers of mesher/input/ (what `labelmesh check` reads): meshes of phantoms written
// in every format and read back give the same vertices (exactly: every format stores the
// shortest round-trip text or raw doubles), cells, materials and boundary facets with their
// ids; the facets rebuilt from the cells make a conforming mesh again; broken files are refused
// with one line. And the per-label connected components of `labelmesh info`.
#include "mesher/elements/conformity.h"
#include "mesher/elements/facet_buckets.h"
#include "mesher/elements/hex_builder.h"
#include "mesher/elements/hex_conformity.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/input/read_mesh.h"
#include "mesher/input/rebuild_facets.h"
#include "mesher/output/write_mesh.h"
#include "mesher/volume/label_components.h"
#include "mesher/volume/phantoms.h"

#include "tests/temp_dir.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <queue>
#include <set>
#include <sstream>

namespace labelmesh {
namespace {

const std::vector<std::string> formats = {".vtu", ".msh", ".mesh", ".inp"};

// A facet as its vertex set and orientation: rotation-free for both kinds of facet.
template <std::size_t n>
std::pair<std::array<std::uint32_t, n>, bool> oriented(std::array<std::uint32_t, n> f, bool cube) {
  if (cube) {
    bool forward = true;
    f = canonical_facet(f, &forward);
    return {f, forward};
  }
  const bool even = sort_with_parity(f);
  return {f, even};
}

template <typename Mesh>
std::multiset<std::pair<std::pair<std::vector<std::uint32_t>, bool>, BoundaryId>>
boundary_set(const Mesh& mesh, bool cube) {
  std::multiset<std::pair<std::pair<std::vector<std::uint32_t>, bool>, BoundaryId>> s;
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f) {
    const auto [vertices, even] = oriented(mesh.boundary_facets[f], cube);
    s.insert({{std::vector<std::uint32_t>(vertices.begin(), vertices.end()), even},
              mesh.boundary_ids[f]});
  }
  return s;
}

template <typename Mesh>
void expect_round_trip(const Mesh& mesh, bool cube, const std::string& what) {
  ASSERT_GT(mesh.n_cells(), 0u) << what;
  TempDir dir;
  for (const std::string& extension : formats) {
    SCOPED_TRACE(what + " " + extension);
    const std::string path = dir.file("m" + extension);
    write_mesh(mesh, path);
    MeshFile file = read_mesh_file(path);
    ASSERT_TRUE(std::holds_alternative<Mesh>(file.mesh));
    Mesh& back = std::get<Mesh>(file.mesh);
    ASSERT_EQ(back.vertices.size(), mesh.vertices.size());
    for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
      ASSERT_EQ(back.vertices[v], mesh.vertices[v]) << "vertex " << v;
    EXPECT_EQ(back.cells, mesh.cells);
    EXPECT_EQ(back.materials, mesh.materials);
    EXPECT_EQ(file.boundary_in_file, extension != ".vtu");
    if (extension == ".vtu")
      EXPECT_TRUE(back.boundary_facets.empty());
    else if (extension == ".inp")
      // Abaqus lists facets per boundary id as faces of cells: same facets, same orientation.
      EXPECT_EQ(boundary_set(back, cube), boundary_set(mesh, cube));
    else {
      EXPECT_EQ(back.boundary_facets, mesh.boundary_facets);
      EXPECT_EQ(back.boundary_ids, mesh.boundary_ids);
    }
    EXPECT_TRUE(back.interface_facets.empty());
    rebuild_facets(back, !file.boundary_in_file);
    const ConformityReport report = check_conformity(back);
    EXPECT_TRUE(report.ok()) << report.summary();
    EXPECT_EQ(back.interface_facets.size(), mesh.interface_facets.size());
    EXPECT_EQ(back.boundary_facets.size(), mesh.boundary_facets.size());
  }
}

TEST(MeshInput, TetrahedraRoundTripEveryFormat) {
  expect_round_trip(mesh_tetrahedra(phantoms::nested_spheres<3>(12), {}), false, "spheres");
  expect_round_trip(mesh_tetrahedra(phantoms::four_materials_along_line(10), {}), false, "four");
}

TEST(MeshInput, TrianglesRoundTripEveryFormat) {
  expect_round_trip(mesh_triangles(phantoms::nested_spheres<2>(16), {}), false, "discs");
  expect_round_trip(mesh_triangles(phantoms::four_materials_at_point(12), {}), false, "four");
}

TEST(MeshInput, HexahedraRoundTripEveryFormat) {
  expect_round_trip(mesh_hexahedra(phantoms::nested_spheres<3>(10), {}), true, "spheres");
  expect_round_trip(mesh_hexahedra(phantoms::voronoi_polycrystal(8, 4, 3), {}), true, "grains");
}

TEST(MeshInput, QuadrilateralsRoundTripEveryFormat) {
  expect_round_trip(mesh_quadrilaterals(phantoms::nested_spheres<2>(16), {}), true, "discs");
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void spit(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

// The file is refused with Error: one line naming it, containing `expected` if given.
void expect_refused(const std::string& path, const std::string& expected = "") {
  try {
    read_mesh_file(path);
    ADD_FAILURE() << path << " was read";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find(expected), std::string::npos) << what;
  }
}

TEST(MeshInput, TruncatedFilesAreRefused) {
  TempDir dir;
  const TetMesh tets = mesh_tetrahedra(phantoms::nested_spheres<3>(10), {});
  const HexMesh hexes = mesh_hexahedra(phantoms::nested_spheres<3>(8), {});
  for (const std::string& extension : formats)
    for (const bool cube : {false, true}) {
      const std::string path = dir.file(std::string(cube ? "h" : "t") + extension);
      cube ? write_mesh(hexes, path) : write_mesh(tets, path);
      const std::string bytes = slurp(path);
      std::vector<std::size_t> lengths;
      for (const double keep : {0.0, 0.01, 0.3, 0.5, 0.9, 0.999})
        lengths.push_back(std::size_t(double(bytes.size()) * keep));
      // Right after a section's first line: the section is announced but holds nothing.
      for (const std::string keyword :
           {"*NODE", "*ELEMENT", "$Nodes", "$Elements", "Vertices", "Tetrahedra", "Hexahedra"})
        if (const auto at = bytes.find(keyword + "\n"); at != std::string::npos)
          lengths.push_back(at + keyword.size() + 1);
        else if (const auto at = bytes.find(keyword + ","); at != std::string::npos)
          lengths.push_back(bytes.find('\n', at) + 1);
      for (const std::size_t length : lengths) {
        SCOPED_TRACE(path + " cut to " + std::to_string(length) + " bytes");
        const std::string cut = dir.file("cut" + extension);
        spit(cut, bytes.substr(0, length));
        expect_refused(cut);
      }
    }
}

// A copy of the file `from` with the word at `at` (up to the next space or comma) replaced:
// written as `name` in dir, which must be refused naming `expected`.
void expect_corrupt_refused(const TempDir& dir, const std::string& from, std::size_t at,
                            const std::string& word, const std::string& name,
                            const std::string& expected) {
  std::string bytes = slurp(dir.file(from));
  ASSERT_LT(at, bytes.size());
  bytes.replace(at, bytes.find_first_of(" ,\n", at) - at, word);
  spit(dir.file(name), bytes);
  expect_refused(dir.file(name), expected);
}

// Where the line after the line after `keyword` starts (the first item of a Medit section).
std::size_t first_item(const std::string& text, const std::string& keyword) {
  return text.find('\n', text.find(keyword + "\n") + keyword.size() + 1) + 1;
}

TEST(MeshInput, IndicesOutOfRangeAndBadNumbersAreRefused) {
  TempDir dir;
  const TriMesh mesh = mesh_triangles(phantoms::nested_spheres<2>(12), {});
  const std::string big = std::to_string(mesh.n_vertices() + 7);
  // Medit: the first triangle's first vertex, a coordinate, the vertex count.
  write_mesh(mesh, dir.file("a.mesh"));
  const std::string medit = slurp(dir.file("a.mesh"));
  expect_corrupt_refused(dir, "a.mesh", first_item(medit, "Triangles"), big, "index.mesh",
                         "out of range");
  expect_corrupt_refused(dir, "a.mesh", first_item(medit, "Vertices"), "nan", "nan.mesh",
                         "not a finite number");
  expect_corrupt_refused(dir, "a.mesh", medit.find("Vertices\n") + 9, "99999999999", "count.mesh",
                         "bytes left");
  // Gmsh: the first node of the first element (after the section and block headers and its tag).
  write_mesh(mesh, dir.file("a.msh"));
  const std::string msh = slurp(dir.file("a.msh"));
  const std::size_t block = msh.find('\n', msh.find('\n', msh.find("$Elements\n") + 10) + 1) + 1;
  expect_corrupt_refused(dir, "a.msh", msh.find(' ', block) + 1, big, "index.msh", "out of range");
  // Abaqus: the first node of the first element.
  write_mesh(mesh, dir.file("a.inp"));
  const std::string inp = slurp(dir.file("a.inp"));
  expect_corrupt_refused(dir, "a.inp", inp.find(", ", inp.find('\n', inp.find("*ELEMENT"))) + 2,
                         big, "index.inp", "refers to node");
  // VTU: a connectivity entry (raw Int32 after the 8-byte block header).
  write_mesh(mesh, dir.file("a.vtu"));
  {
    std::string b = slurp(dir.file("a.vtu"));
    const std::string key = "Name=\"connectivity\" format=\"appended\" offset=\"";
    const std::size_t at = b.find(key) + key.size();
    const std::size_t offset = std::stoul(b.substr(at, b.find('"', at) - at));
    const std::size_t data = b.find('_', b.find("<AppendedData")) + 1 + offset + 8;
    const std::int32_t v = std::int32_t(mesh.n_vertices() + 3);
    std::memcpy(b.data() + data, &v, sizeof v);
    spit(dir.file("index.vtu"), b);
    expect_refused(dir.file("index.vtu"), "refers to point");
  }
  spit(dir.file("x.stl"), "solid\n");
  expect_refused(dir.file("x.stl"), "unknown mesh format");
  expect_refused(dir.file("missing.msh"), "cannot open");
  spit(dir.file("binary.msh"), "$MeshFormat\n4.1 1 8\n$EndMeshFormat\n");
  expect_refused(dir.file("binary.msh"), "binary");
}

// Reference: breadth-first search over face neighbours.
template <int dim>
std::map<Label, std::size_t> reference_components(const LabelVolume<dim>& v) {
  std::map<Label, std::size_t> count;
  std::vector<char> seen(v.n_points(), 0);
  for (std::size_t start = 0; start < v.n_points(); ++start) {
    if (seen[start])
      continue;
    ++count[v.labels[start]];
    std::queue<std::size_t> queue;
    queue.push(start);
    seen[start] = 1;
    while (!queue.empty()) {
      const std::size_t p = queue.front();
      queue.pop();
      std::array<std::ptrdiff_t, dim> i;
      std::size_t rest = p;
      for (int d = 0; d < dim; ++d) {
        i[d] = std::ptrdiff_t(rest % v.size[d]);
        rest /= v.size[d];
      }
      for (int d = 0; d < dim; ++d)
        for (const int step : {-1, 1}) {
          auto j = i;
          j[d] += step;
          if (j[d] < 0 || j[d] >= std::ptrdiff_t(v.size[d]))
            continue;
          const std::size_t q = v.linear_index(j);
          if (!seen[q] && v.labels[q] == v.labels[start]) {
            seen[q] = 1;
            queue.push(q);
          }
        }
    }
  }
  return count;
}

TEST(LabelComponents, KnownIslands) {
  LabelVolume<3> v;
  v.size = {6, 6, 6};
  v.spacing = {1, 1, 1};
  v.labels.assign(216, 0);
  const auto set = [&](std::ptrdiff_t x, std::ptrdiff_t y, std::ptrdiff_t z, Label l) {
    v.labels[v.linear_index({x, y, z})] = l;
  };
  // Label 1: four single voxels apart; label 2: two voxels touching at a corner only (two
  // pieces under 6-connectivity); label 3: a bar of three voxels (one piece).
  set(1, 1, 1, 1);
  set(3, 1, 1, 1);
  set(1, 3, 1, 1);
  set(3, 3, 3, 1);
  set(4, 4, 4, 2);
  set(5, 5, 5, 2);
  set(0, 5, 2, 3);
  set(0, 5, 3, 3);
  set(0, 5, 4, 3);
  const auto c = label_components(v);
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c.at(0).components, 1u);
  EXPECT_EQ(c.at(1).components, 4u);
  EXPECT_EQ(c.at(2).components, 2u);
  EXPECT_EQ(c.at(3).components, 1u);
  EXPECT_EQ(c.at(1).lower, (std::array<std::size_t, 3>{1, 1, 1}));
  EXPECT_EQ(c.at(1).upper, (std::array<std::size_t, 3>{3, 3, 3}));
  EXPECT_EQ(c.at(3).lower, (std::array<std::size_t, 3>{0, 5, 2}));
  EXPECT_EQ(c.at(3).upper, (std::array<std::size_t, 3>{0, 5, 4}));
  EXPECT_EQ(c.at(0).lower, (std::array<std::size_t, 3>{0, 0, 0}));
  EXPECT_EQ(c.at(0).upper, (std::array<std::size_t, 3>{5, 5, 5}));
}

TEST(LabelComponents, CheckerboardIn2DIsAllSingleVoxels) {
  LabelVolume<2> v;
  v.size = {5, 7};
  v.spacing = {1, 1};
  for (std::size_t j = 0; j < 7; ++j)
    for (std::size_t i = 0; i < 5; ++i)
      v.labels.push_back(Label((i + j) % 2));
  const auto c = label_components(v);
  EXPECT_EQ(c.at(0).components, 18u);
  EXPECT_EQ(c.at(1).components, 17u);
}

TEST(LabelComponents, PhantomsMatchBreadthFirstSearch) {
  const auto spheres = label_components(phantoms::nested_spheres<3>(20));
  for (const Label l : {0, 1, 2})
    EXPECT_EQ(spheres.at(l).components, 1u) << l;
  const auto islands = phantoms::islands(24, 7);
  const auto c = label_components(islands);
  const auto reference = reference_components(islands);
  ASSERT_EQ(c.size(), reference.size());
  for (const auto& [label, n] : reference)
    EXPECT_EQ(c.at(label).components, n) << label;
  EXPECT_GT(c.at(1).components, 10u); // scattered islands, not one blob
  const auto noise2 = phantoms::random_noise<2>(40, 3, 5);
  const auto c2 = label_components(noise2);
  for (const auto& [label, n] : reference_components(noise2))
    EXPECT_EQ(c2.at(label).components, n) << label;
}

// Runs of layers on threads find the same pieces, numbered alike, as one pass; and pieces that
// cross the runs' borders (the noise's, the spheres') are one piece each.
TEST(LabelComponents, TheSamePiecesOnAnyNumberOfThreads) {
  const auto check = [](const auto& volume) {
    const VoxelComponents one = voxel_components(volume, 1);
    const auto reference = reference_components(volume);
    std::size_t total = 0;
    for (const auto& [label, n] : reference)
      total += n;
    EXPECT_EQ(one.label.size(), total);
    for (const unsigned int threads : {2u, 3u, 7u}) {
      const VoxelComponents many = voxel_components(volume, threads);
      EXPECT_EQ(many.of_voxel, one.of_voxel) << threads;
      EXPECT_EQ(many.label, one.label) << threads;
      EXPECT_EQ(many.n_voxels, one.n_voxels) << threads;
      EXPECT_EQ(many.first_voxel, one.first_voxel) << threads;
    }
  };
  check(phantoms::random_noise<3>(23, 3, 11));
  check(phantoms::nested_spheres<3>(20));
  check(phantoms::random_noise<2>(41, 4, 5));
}

} // namespace
} // namespace labelmesh
