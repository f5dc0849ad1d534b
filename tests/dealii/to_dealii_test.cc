// The deal.II adapter: cells, material ids, boundary ids, the checks that reject bad meshes, the
// round trip, and Poisson solves that P1 must reproduce exactly on the handed-over meshes.
#include "mesher/dealii/to_dealii.h"

#include "tests/dealii/poisson_check.h"

#include <deal.II/grid/grid_tools.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_iterator.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>

using namespace labelmesh;

namespace {

// Facet opposite vertex k of a positive cell, outward oriented: (v_k, facet) is positive, and
// moving v_k to the front of the cell takes k transpositions.
template <int dim>
std::array<std::uint32_t, dim> outward_facet(const std::array<std::uint32_t, dim + 1>& cell,
                                             const int k) {
  std::array<std::uint32_t, dim> f;
  for (int i = 0, j = 0; i <= dim; ++i)
    if (i != k)
      f[j++] = cell[i];
  if (k % 2 == 1)
    std::swap(f[0], f[1]);
  return f;
}

// Adds the facets that belong to one cell only, with the box face id from their centre.
template <int dim>
void close_box(SimplexMesh<dim>& m, const Point<dim>& size) {
  std::map<std::array<std::uint32_t, dim>, std::pair<int, std::array<std::uint32_t, dim>>> faces;
  for (const auto& c : m.cells)
    for (int k = 0; k <= dim; ++k) {
      const auto f = outward_facet<dim>(c, k);
      auto key = f;
      std::sort(key.begin(), key.end());
      auto& entry = faces[key];
      ++entry.first;
      entry.second = f;
    }
  for (const auto& [key, entry] : faces)
    if (entry.first == 1) {
      Point<dim> centre = Point<dim>::Zero();
      for (const std::uint32_t v : entry.second)
        centre += m.vertices[v] / dim;
      int id = -1;
      for (int d = 0; d < dim; ++d)
        if (std::abs(centre[d]) < 1e-12)
          id = 2 * d;
        else if (std::abs(centre[d] - size[d]) < 1e-12)
          id = 2 * d + 1;
      ASSERT_GE(id, 0);
      m.boundary_facets.push_back(entry.second);
      m.boundary_ids.push_back(id);
    }
}

// The box [0, size] as nx x ny x nz cubes, each split into the 6 Kuhn tets around its
// diagonal (conforming between cubes), labelled by the cell centre.
TetMesh kuhn_box(const int nx, const int ny, const int nz, const Point<3>& size,
                 const std::function<Label(const Point<3>&)>& label) {
  const std::array<int, 3> n = {{nx, ny, nz}};
  TetMesh m;
  const auto index = [&](int i, int j, int k) {
    return std::uint32_t((k * (n[1] + 1) + j) * (n[0] + 1) + i);
  };
  for (int k = 0; k <= n[2]; ++k)
    for (int j = 0; j <= n[1]; ++j)
      for (int i = 0; i <= n[0]; ++i)
        m.vertices.emplace_back(size[0] * i / n[0], size[1] * j / n[1], size[2] * k / n[2]);
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  const bool odd[6] = {false, true, true, false, false, true};
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i)
        for (int p = 0; p < 6; ++p) {
          // The path 0 -> e_a -> e_a + e_b -> (1,1,1); its orientation is the permutation's sign.
          std::array<int, 3> corner = {{0, 0, 0}};
          std::array<std::uint32_t, 4> c;
          c[0] = index(i, j, k);
          for (int s = 0; s < 3; ++s) {
            corner[perms[p][s]] = 1;
            c[s + 1] = index(i + corner[0], j + corner[1], k + corner[2]);
          }
          if (odd[p])
            std::swap(c[1], c[2]);
          Point<3> centre = Point<3>::Zero();
          for (const std::uint32_t v : c)
            centre += m.vertices[v] / 4;
          m.cells.push_back(c);
          m.materials.push_back(label(centre));
        }
  close_box<3>(m, size);
  return m;
}

// The rectangle [0, size] as nx x ny squares, each split along its (0,0)-(1,1) diagonal.
TriMesh tri_box(const int nx, const int ny, const Point<2>& size,
                const std::function<Label(const Point<2>&)>& label) {
  const std::array<int, 2> n = {{nx, ny}};
  TriMesh m;
  const auto index = [&](int i, int j) { return std::uint32_t(j * (n[0] + 1) + i); };
  for (int j = 0; j <= n[1]; ++j)
    for (int i = 0; i <= n[0]; ++i)
      m.vertices.emplace_back(size[0] * i / n[0], size[1] * j / n[1]);
  for (int j = 0; j < n[1]; ++j)
    for (int i = 0; i < n[0]; ++i)
      for (const std::array<std::uint32_t, 3> c :
           {std::array<std::uint32_t, 3>{{index(i, j), index(i + 1, j), index(i + 1, j + 1)}},
            std::array<std::uint32_t, 3>{{index(i, j), index(i + 1, j + 1), index(i, j + 1)}}}) {
        const Point<2> centre = (m.vertices[c[0]] + m.vertices[c[1]] + m.vertices[c[2]]) / 3;
        m.cells.push_back(c);
        m.materials.push_back(label(centre));
      }
  close_box<2>(m, size);
  return m;
}

Label split_label(const double x) {
  return x < 0.5 ? 3 : 40;
}

TetMesh unit_cube() {
  return kuhn_box(1, 1, 1, Point<3>(1, 1, 1), [](const Point<3>& c) {
    return c[0] < c[2] ? 3 : 40; // cells 0-2 get 40, cells 3-5 get 3
  });
}

// Box face id of a boundary face, from its centre (the box is [0, 1]^dim).
template <int dim>
int box_face(const dealii::Point<dim>& centre) {
  int id = -1;
  for (int d = 0; d < dim; ++d) {
    if (std::abs(centre[d]) < 1e-12)
      id = 2 * d;
    if (std::abs(centre[d] - 1) < 1e-12)
      id = 2 * d + 1;
  }
  return id;
}

template <int dim>
void expect_matches(const SimplexMesh<dim>& mesh, const dealii::Triangulation<dim>& tria) {
  ASSERT_EQ(tria.n_active_cells(), mesh.n_cells());
  EXPECT_EQ(tria.n_vertices(), mesh.n_vertices());
  double total = 0;
  unsigned int n_boundary_faces = 0;
  for (const auto& cell : tria.active_cell_iterators()) {
    const unsigned int c = cell->index();
    EXPECT_TRUE(cell->reference_cell() == dealii::ReferenceCells::get_simplex<dim>());
    EXPECT_EQ(cell->material_id(), static_cast<unsigned int>(mesh.materials[c])) << c;
    for (int i = 0; i <= dim; ++i)
      EXPECT_EQ(cell->vertex_index(i), mesh.cells[c][i]) << c;
    EXPECT_GT(cell->measure(), 0.) << c;
    total += cell->measure();
    for (const unsigned int f : cell->face_indices())
      if (cell->face(f)->at_boundary()) {
        ++n_boundary_faces;
        EXPECT_EQ(static_cast<int>(cell->face(f)->boundary_id()),
                  box_face<dim>(cell->face(f)->center()));
      }
  }
  EXPECT_NEAR(total, 1., 1e-14);
  EXPECT_EQ(n_boundary_faces, mesh.boundary_facets.size());
}

// Facets compared as oriented simplices: a cyclic rotation keeps a triangle's orientation, so
// rotate the smallest index to the front; an edge stays as it is.
template <int dim>
std::vector<std::pair<std::array<std::uint32_t, dim>, BoundaryId>>
oriented_facets(const SimplexMesh<dim>& m) {
  std::vector<std::pair<std::array<std::uint32_t, dim>, BoundaryId>> list;
  for (std::size_t f = 0; f < m.boundary_facets.size(); ++f) {
    auto facet = m.boundary_facets[f];
    if (dim == 3)
      std::rotate(facet.begin(), std::min_element(facet.begin(), facet.end()), facet.end());
    list.emplace_back(facet, m.boundary_ids[f]);
  }
  std::sort(list.begin(), list.end());
  return list;
}

template <int dim>
void expect_round_trip(const SimplexMesh<dim>& mesh) {
  dealii::Triangulation<dim> tria;
  to_dealii(mesh, tria);
  const SimplexMesh<dim> back = from_dealii(tria);
  EXPECT_EQ(back.vertices, mesh.vertices);
  EXPECT_EQ(back.cells, mesh.cells);
  EXPECT_EQ(back.materials, mesh.materials);
  EXPECT_EQ(oriented_facets(back), oriented_facets(mesh));
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no Error)";
}

} // namespace

TEST(ToDealii, UnitCubeTets) {
  const TetMesh mesh = unit_cube();
  ASSERT_EQ(mesh.n_cells(), 6u);
  ASSERT_EQ(mesh.boundary_facets.size(), 12u);
  EXPECT_EQ(std::count(mesh.materials.begin(), mesh.materials.end(), 3), 3);
  dealii::Triangulation<3> tria;
  to_dealii(mesh, tria);
  expect_matches(mesh, tria);
  EXPECT_EQ(tria.get_boundary_ids(), (std::vector<dealii::types::boundary_id>{0, 1, 2, 3, 4, 5}));
  // deal.II's own orientation check agrees: nothing to invert.
  dealii::Triangulation<3> copy;
  copy.copy_triangulation(tria);
  std::vector<dealii::CellData<3>> cells;
  for (const auto& cell : copy.active_cell_iterators()) {
    dealii::CellData<3> c(4);
    for (unsigned int i = 0; i < 4; ++i)
      c.vertices[i] = cell->vertex_index(i);
    cells.push_back(c);
  }
  EXPECT_EQ(dealii::GridTools::invert_cells_with_negative_measure(copy.get_vertices(), cells), 0u);
}

TEST(ToDealii, UnitSquareTriangles) {
  const TriMesh mesh =
      tri_box(2, 2, Point<2>(1, 1), [](const Point<2>& c) { return split_label(c[0]); });
  ASSERT_EQ(mesh.n_cells(), 8u);
  ASSERT_EQ(mesh.boundary_facets.size(), 8u);
  dealii::Triangulation<2> tria;
  to_dealii(mesh, tria);
  expect_matches(mesh, tria);
  EXPECT_EQ(tria.get_boundary_ids(), (std::vector<dealii::types::boundary_id>{0, 1, 2, 3}));
}

TEST(ToDealii, RejectsBadLabelsAndCells) {
  dealii::Triangulation<3> tria;
  TetMesh mesh = unit_cube();
  mesh.materials[2] = -3;
  EXPECT_THROW(to_dealii(mesh, tria), Error);
  EXPECT_EQ(
      error_of([&] { to_dealii(mesh, tria); }).rfind("label -3 cannot be a deal.II material_id", 0),
      0u);

  mesh = unit_cube();
  std::swap(mesh.cells[4][0], mesh.cells[4][1]); // inverted
  EXPECT_THROW(to_dealii(mesh, tria), Error);
  const std::string inverted = error_of([&] { to_dealii(mesh, tria); });
  EXPECT_NE(inverted.find("cell 4 (material 3)"), std::string::npos) << inverted;
  EXPECT_NE(inverted.find("-0.166667"), std::string::npos) << inverted;

  mesh = unit_cube();
  mesh.vertices[7] = Point<3>(0.5, 0.5, 0); // every tet through 0 and 7 now flat or inverted
  EXPECT_THROW(to_dealii(mesh, tria), Error);

  TriMesh tri = tri_box(2, 2, Point<2>(1, 1), [](const Point<2>& c) { return split_label(c[0]); });
  std::swap(tri.cells[5][1], tri.cells[5][2]);
  EXPECT_NE(error_of([&] {
              dealii::Triangulation<2> t2;
              to_dealii(tri, t2);
            }).find("cell 5"),
            std::string::npos);

  mesh = unit_cube();
  mesh.cells[0][3] = 8;
  EXPECT_THROW(to_dealii(mesh, tria), Error);
  mesh = unit_cube();
  mesh.materials.pop_back();
  EXPECT_THROW(to_dealii(mesh, tria), Error);
  EXPECT_THROW(to_dealii(TetMesh(), tria), Error);
}

TEST(ToDealii, RejectsOpenOrWrongBoundary) {
  dealii::Triangulation<3> tria;
  TetMesh mesh = unit_cube();
  mesh.boundary_facets.pop_back();
  mesh.boundary_ids.pop_back();
  const std::string open = error_of([&] { to_dealii(mesh, tria); });
  EXPECT_NE(open.find("the mesh is not closed"), std::string::npos) << open;

  mesh = unit_cube();
  mesh.boundary_facets.push_back({{0, 1, 7}}); // an interior face
  mesh.boundary_ids.push_back(6);
  const std::string interior = error_of([&] { to_dealii(mesh, tria); });
  EXPECT_NE(interior.find("is not a boundary face"), std::string::npos) << interior;

  mesh = unit_cube();
  mesh.boundary_facets.push_back(mesh.boundary_facets[0]);
  mesh.boundary_ids.push_back(0);
  EXPECT_NE(error_of([&] { to_dealii(mesh, tria); }).find("listed twice"), std::string::npos);

  mesh = unit_cube();
  mesh.boundary_ids[0] = dealii::numbers::internal_face_boundary_id;
  EXPECT_THROW(to_dealii(mesh, tria), Error);
}

TEST(ToDealii, RoundTrip) {
  expect_round_trip(unit_cube());
  expect_round_trip(
      kuhn_box(2, 1, 3, Point<3>(1, 1, 1), [](const Point<3>& c) { return split_label(c[0]); }));
  expect_round_trip(
      tri_box(3, 2, Point<2>(1, 1), [](const Point<2>& c) { return split_label(c[0]); }));

  // Through a refined triangulation: from_dealii gives a closed, positive, outward mesh that
  // to_dealii takes back with the same boundary ids.
  dealii::Triangulation<3> tria;
  to_dealii(unit_cube(), tria);
  tria.refine_global(1);
  const TetMesh fine = from_dealii(tria);
  EXPECT_EQ(fine.n_cells(), 48u);
  EXPECT_EQ(fine.boundary_facets.size(), 48u);
  dealii::Triangulation<3> again;
  to_dealii(fine, again);
  expect_matches(fine, again);
}

TEST(ToDealii, PoissonLinearIsExactOnTets) {
  dealii::Triangulation<3> tria;
  to_dealii(unit_cube(), tria);
  tria.refine_global(2);
  EXPECT_EQ(tria.n_active_cells(), 6u * 64);
  EXPECT_LT(poisson_linear_exactness_error(tria), 1e-10);
}

TEST(ToDealii, PoissonLinearIsExactOnTriangles) {
  dealii::Triangulation<2> tria;
  to_dealii(tri_box(2, 2, Point<2>(1, 1), [](const Point<2>&) { return 7; }), tria);
  tria.refine_global(3);
  EXPECT_LT(poisson_linear_exactness_error(tria), 1e-10);
}

TEST(ToDealii, LayeredCoefficientIsExact) {
  // Labels 3 (x < 0.5, k = 1) and 40 (x > 0.5, k = 10); u = g(x) + 2y + 3z with k g' = 1 on both
  // sides is continuous with continuous flux, so P1 on the aligned mesh reproduces it.
  const double k1 = 1., k2 = 10.;
  const auto coefficient = [&](dealii::types::material_id m) { return m == 3 ? k1 : k2; };
  const auto g = [&](double x) { return x < 0.5 ? x / k1 : 0.5 / k1 + (x - 0.5) / k2; };
  const dealii::ScalarFunctionFromFunctionObject<3> exact(
      [&](const dealii::Point<3>& p) { return g(p[0]) + 2 * p[1] + 3 * p[2]; });

  dealii::Triangulation<3> tria;
  to_dealii(
      kuhn_box(2, 1, 1, Point<3>(1, 1, 1), [](const Point<3>& c) { return split_label(c[0]); }),
      tria);
  tria.refine_global(2);
  EXPECT_LT(poisson_exactness_error<3>(tria, exact, coefficient), 1e-8);
  // The material ids matter: a constant coefficient misses the kink.
  EXPECT_GT(poisson_exactness_error<3>(tria, exact, [](dealii::types::material_id) { return 1.; }),
            1e-2);

  // The same in 2D.
  const dealii::ScalarFunctionFromFunctionObject<2> exact2(
      [&](const dealii::Point<2>& p) { return g(p[0]) + 2 * p[1]; });
  dealii::Triangulation<2> tri;
  to_dealii(tri_box(4, 3, Point<2>(1, 1), [](const Point<2>& c) { return split_label(c[0]); }),
            tri);
  tri.refine_global(2);
  EXPECT_LT(poisson_exactness_error<2>(tri, exact2, coefficient), 1e-8);
}
