// Meshes written as .msh must come back through deal.II's GridIn::read_msh(std::istream&) with the
// same cells, material ids (label 0 included) and boundary ids, and must be accepted by gmsh.
#include "mesher/output/write_mesh.h"

#include <deal.II/grid/grid_in.h>
#include <deal.II/grid/tria.h>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace labelmesh {
namespace {

namespace fs = std::filesystem;

class TempDir {
public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "labelmesh-readback-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr)
      throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

private:
  fs::path path_;
};

// A cell or facet identified by its sorted vertex coordinates, independent of any numbering.
using Key = std::vector<std::array<double, 3>>;

template <int dim, typename Simplex>
Key key_of(const SimplexMesh<dim>& mesh, const Simplex& simplex) {
  Key key;
  for (const std::uint32_t v : simplex) {
    std::array<double, 3> x{};
    for (int d = 0; d < dim; ++d)
      x[d] = mesh.vertices[v][d];
    key.push_back(x);
  }
  std::sort(key.begin(), key.end());
  return key;
}

template <typename Accessor>
Key key_of(const Accessor& object) {
  Key key;
  for (unsigned int v = 0; v < object->n_vertices(); ++v) {
    std::array<double, 3> x{};
    for (unsigned int d = 0; d < Accessor::AccessorType::space_dimension; ++d)
      x[d] = object->vertex(v)[d];
    key.push_back(x);
  }
  std::sort(key.begin(), key.end());
  return key;
}

template <int dim>
double signed_measure(const std::array<Point<dim>, dim + 1>& x) {
  Matrix<dim> edges;
  for (int i = 0; i < dim; ++i)
    edges.col(i) = x[i + 1] - x[0];
  return edges.determinant();
}

// An n^dim lattice of boxes, each cut into dim! positive simplices (Kuhn), with three labels
// (0 included) in slabs and box-face boundary ids 0 .. 2*dim-1 on the outer facets.
template <int dim>
SimplexMesh<dim> make_lattice_mesh(int n) {
  SimplexMesh<dim> mesh;
  const int stride = n + 1;
  const int n_points = dim == 2 ? stride * stride : stride * stride * stride;
  std::vector<Eigen::Matrix<int, dim, 1>> lattice;
  for (int i = 0; i < n_points; ++i) {
    Eigen::Matrix<int, dim, 1> l;
    for (int d = 0, rest = i; d < dim; ++d, rest /= stride)
      l[d] = rest % stride;
    lattice.push_back(l);
    Point<dim> x;
    for (int d = 0; d < dim; ++d)
      x[d] = 0.1 + (d + 1) * l[d] / 3.0;
    mesh.vertices.push_back(x);
  }
  const auto index = [&](const Eigen::Matrix<int, dim, 1>& l) {
    int i = 0;
    for (int d = dim - 1; d >= 0; --d)
      i = i * stride + l[d];
    return static_cast<std::uint32_t>(i);
  };
  const int n_boxes = dim == 2 ? n * n : n * n * n;
  for (int b = 0; b < n_boxes; ++b) {
    Eigen::Matrix<int, dim, 1> corner;
    for (int d = 0, rest = b; d < dim; ++d, rest /= n)
      corner[d] = rest % n;
    const Label label = corner[0] == 0 ? 0 : (corner[0] == 1 ? 7 : 12);
    std::array<int, dim> axes;
    for (int d = 0; d < dim; ++d)
      axes[d] = d;
    do {
      std::array<std::uint32_t, dim + 1> cell;
      Eigen::Matrix<int, dim, 1> l = corner;
      cell[0] = index(l);
      for (int k = 0; k < dim; ++k) {
        ++l[axes[k]];
        cell[k + 1] = index(l);
      }
      std::array<Point<dim>, dim + 1> x;
      for (int i = 0; i <= dim; ++i)
        x[i] = mesh.vertices[cell[i]];
      if (signed_measure<dim>(x) < 0)
        std::swap(cell[0], cell[1]);
      mesh.cells.push_back(cell);
      mesh.materials.push_back(label);
    } while (std::next_permutation(axes.begin(), axes.end()));
  }
  for (const auto& cell : mesh.cells)
    for (int opposite = 0; opposite <= dim; ++opposite) {
      std::array<std::uint32_t, dim> facet;
      for (int i = 0, j = 0; i <= dim; ++i)
        if (i != opposite)
          facet[j++] = cell[i];
      for (int d = 0; d < dim; ++d)
        for (const int side : {0, n})
          if (std::all_of(facet.begin(), facet.end(),
                          [&](std::uint32_t v) { return lattice[v][d] == side; })) {
            mesh.boundary_facets.push_back(facet); // orientation does not matter to deal.II
            mesh.boundary_ids.push_back(2 * d + (side == n ? 1 : 0));
          }
    }
  return mesh;
}

template <int dim>
void check_dealii_readback(int n) {
  const SimplexMesh<dim> mesh = make_lattice_mesh<dim>(n);
  TempDir dir;
  const std::string filename = dir.file("mesh.msh");
  write_mesh(mesh, filename);

  dealii::Triangulation<dim> tria;
  dealii::GridIn<dim> grid_in(tria);
  std::ifstream in(filename);
  ASSERT_TRUE(in);
  grid_in.read_msh(in);

  ASSERT_EQ(tria.n_active_cells(), mesh.n_cells());
  std::map<Key, Label> expected_material;
  std::multiset<Label> expected_labels(mesh.materials.begin(), mesh.materials.end());
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    expected_material[key_of(mesh, mesh.cells[c])] = mesh.materials[c];
  std::map<Key, BoundaryId> expected_boundary;
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f)
    expected_boundary[key_of(mesh, mesh.boundary_facets[f])] = mesh.boundary_ids[f];

  std::multiset<Label> labels;
  std::size_t n_boundary_faces = 0;
  for (const auto& cell : tria.active_cell_iterators()) {
    ASSERT_EQ(cell->n_vertices(), unsigned(dim + 1));
    labels.insert(static_cast<Label>(cell->material_id()));
    const auto found = expected_material.find(key_of(cell));
    ASSERT_NE(found, expected_material.end());
    EXPECT_EQ(cell->material_id(), static_cast<dealii::types::material_id>(found->second));

    std::array<Point<dim>, dim + 1> x;
    for (int i = 0; i <= dim; ++i)
      for (int d = 0; d < dim; ++d)
        x[i][d] = cell->vertex(i)[d];
    const double volume = signed_measure<dim>(x) / (dim == 2 ? 2 : 6);
    EXPECT_GT(volume, 0);
    EXPECT_GT(cell->measure(), 0);
    EXPECT_NEAR(cell->measure(), volume, 1e-12);

    for (const unsigned int f : cell->face_indices())
      if (cell->face(f)->at_boundary()) {
        ++n_boundary_faces;
        const auto face = expected_boundary.find(key_of(cell->face(f)));
        ASSERT_NE(face, expected_boundary.end());
        EXPECT_EQ(cell->face(f)->boundary_id(), face->second);
      }
  }
  EXPECT_EQ(labels, expected_labels);
  EXPECT_EQ(n_boundary_faces, mesh.boundary_facets.size());
}

TEST(ReadbackTest, TetMeshThroughDealIIReadMsh) {
  check_dealii_readback<3>(3);
}

TEST(ReadbackTest, TriMeshThroughDealIIReadMsh) {
  check_dealii_readback<2>(3);
}

// Elements of a gmsh MSH 2.2 file: type -> physical tags in file order.
std::map<int, std::vector<int>> read_msh22_elements(const std::string& filename) {
  std::ifstream in(filename);
  std::map<int, std::vector<int>> elements;
  std::string line;
  while (std::getline(in, line) && line != "$Elements") {
  }
  std::size_t n = 0;
  in >> n;
  std::getline(in, line);
  for (std::size_t e = 0; e < n && std::getline(in, line); ++e) {
    std::istringstream fields(line);
    int tag, type, n_tags, physical = -1;
    fields >> tag >> type >> n_tags;
    if (n_tags > 0)
      fields >> physical;
    elements[type].push_back(physical);
  }
  std::getline(in, line);
  EXPECT_EQ(line, "$EndElements");
  return elements;
}

template <int dim>
void check_gmsh_readback(int n) {
  if (std::system("command -v gmsh > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "gmsh is not on PATH";
  const SimplexMesh<dim> mesh = make_lattice_mesh<dim>(n);
  TempDir dir;
  write_mesh(mesh, dir.file("mesh.msh"));
  const int cell_type = dim == 2 ? 2 : 4;
  const int facet_type = dim == 2 ? 1 : 2;

  // -save_all keeps every element (label 0 and boundary id 0 have no physical group) but writes
  // physical tag 0 for all of them.
  const std::string gmsh = "timeout 300 gmsh -nopopup " + dir.file("mesh.msh") + " -save ";
  ASSERT_EQ(std::system((gmsh + "-save_all -format msh22 -o " + dir.file("all.msh") + " > " +
                         dir.file("all.log") + " 2>&1")
                            .c_str()),
            0);
  auto elements = read_msh22_elements(dir.file("all.msh"));
  EXPECT_EQ(elements[cell_type].size(), mesh.n_cells());
  EXPECT_EQ(elements[facet_type].size(), mesh.boundary_facets.size());

  // Without it gmsh keeps the elements of physical groups, tagged with the label / boundary id.
  ASSERT_EQ(std::system((gmsh + "-format msh22 -o " + dir.file("physical.msh") + " > " +
                         dir.file("physical.log") + " 2>&1")
                            .c_str()),
            0);
  elements = read_msh22_elements(dir.file("physical.msh"));
  std::multiset<int> expected_cells, expected_facets;
  for (const Label label : mesh.materials)
    if (label > 0)
      expected_cells.insert(label);
  for (const BoundaryId id : mesh.boundary_ids)
    if (id > 0)
      expected_facets.insert(static_cast<int>(id));
  EXPECT_EQ(std::multiset<int>(elements[cell_type].begin(), elements[cell_type].end()),
            expected_cells);
  EXPECT_EQ(std::multiset<int>(elements[facet_type].begin(), elements[facet_type].end()),
            expected_facets);
}

TEST(ReadbackTest, TetMeshThroughGmsh) {
  check_gmsh_readback<3>(3);
}

TEST(ReadbackTest, TriMeshThroughGmsh) {
  check_gmsh_readback<2>(3);
}

} // namespace
} // namespace labelmesh
