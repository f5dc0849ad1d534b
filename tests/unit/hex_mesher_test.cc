// The hexahedral (quadrilateral) pipeline on synthetic phantoms: every Jacobian at the corners,
// edge midpoints, face centres and centre positive, conforming faces and interfaces, material
// volumes, box closing, determinism.
#include "mesher/elements/hex_builder.h"
#include "mesher/elements/hex_conformity.h"
#include "mesher/elements/hex_pinches.h"
#include "mesher/quality/hex_quality.h"
#include "mesher/volume/phantoms.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

namespace labelmesh {
namespace {

template <int dim>
std::map<Label, std::size_t> voxel_counts(const LabelVolume<dim>& v) {
  std::map<Label, std::size_t> counts;
  for (const Label l : v.labels)
    ++counts[l];
  return counts;
}

template <int dim>
double voxel_measure(const LabelVolume<dim>& v) {
  double m = 1;
  for (int d = 0; d < dim; ++d)
    m *= v.spacing[d];
  return m;
}

// Valid, conforming, and every meshed region over 1000 voxels within the tolerance of its voxel
// volume.
template <int dim>
CubeMesh<dim> expect_valid_cubes(const LabelVolume<dim>& volume, MeshingParameters parameters = {},
                                 double volume_tolerance = 0.03) {
  SimplexBuildStatistics statistics;
  const auto mesh = mesh_cubes<dim>(volume, parameters, nullptr, &statistics);
  EXPECT_GT(mesh.n_cells(), 0u);
  const auto conformity = check_conformity(mesh);
  EXPECT_TRUE(conformity.ok()) << conformity.summary();
  std::size_t non_positive = 0;
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    for (const auto& corner : cube_quality<dim>(cell_points(mesh, c)).at)
      non_positive += !(corner.jacobian > 0);
  EXPECT_EQ(non_positive, 0u);
  std::size_t invalid = 0; // also at the edge midpoints and face centres
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    invalid += !cube_is_valid<dim>(cell_points(mesh, c));
  EXPECT_EQ(invalid, 0u);
  const auto stats = compute_statistics(mesh);
  const auto counts = voxel_counts(volume);
  for (const auto& [label, material] : stats.materials) {
    EXPECT_GT(material.volume, 0);
    if (counts.at(label) > 1000)
      EXPECT_NEAR(material.volume / (double(counts.at(label)) * voxel_measure(volume)), 1.0,
                  volume_tolerance)
          << "label " << label;
  }
  return mesh;
}

MeshingParameters with_background() {
  MeshingParameters parameters;
  parameters.mesh_background = true;
  return parameters;
}

TEST(HexMesher, NestedSpheres) {
  const auto volume = phantoms::nested_spheres<3>(40);
  const auto mesh = expect_valid_cubes(volume);
  const auto stats = compute_statistics(mesh);
  const double core = phantoms::ball_measure<3>(0.25);
  EXPECT_NEAR(stats.materials.at(1).volume / core, 1.0, 0.03);
  // One hex per meshed grid point.
  std::size_t meshed = 0;
  for (const Label l : volume.labels)
    meshed += l != 0;
  EXPECT_EQ(mesh.n_cells(), meshed);
}

TEST(HexMesher, WholeBoxIsClosedOnTheBoxFaces) {
  const auto mesh = expect_valid_cubes(phantoms::nested_spheres<3>(24), with_background());
  const auto stats = compute_statistics(mesh);
  EXPECT_NEAR(stats.total_volume, 1.0, 1e-9);
  EXPECT_NEAR(stats.boundary_area, 6.0, 1e-9);
  for (const auto id : mesh.boundary_ids)
    EXPECT_LT(id, 6u);
}

TEST(HexMesher, FourMaterialsVoronoiSheetsIslandsBoxNoise) {
  expect_valid_cubes(phantoms::four_materials_along_line(32), with_background());
  expect_valid_cubes(phantoms::voronoi_polycrystal(32, 12, 7));
  expect_valid_cubes(phantoms::thin_sheets(32));
  expect_valid_cubes(phantoms::islands(24, 3));
  expect_valid_cubes(phantoms::touching_box(32));
  for (std::uint32_t seed : {1u, 2u})
    expect_valid_cubes(phantoms::random_noise<3>(12, 4, seed), with_background());
}

TEST(HexMesher, CoarserLeavesStayValid) {
  MeshingParameters parameters;
  parameters.size = 2.0 / 48;
  expect_valid_cubes(phantoms::nested_spheres<3>(48), parameters, 0.05);
  parameters.size = 4.0 / 48;
  expect_valid_cubes(phantoms::voronoi_polycrystal(48, 8, 5), parameters, 0.10);
}

TEST(HexMesher, MirroredDirectionKeepsOrientation) {
  auto volume = phantoms::nested_spheres<3>(16);
  volume.direction(0, 0) = -1;
  expect_valid_cubes(volume);
  auto flat = phantoms::nested_spheres<2>(32);
  flat.direction(1, 1) = -1;
  expect_valid_cubes(flat);
}

TEST(HexMesher, DeterministicForAnyThreadCount) {
  const auto volume = phantoms::voronoi_polycrystal(24, 6, 11);
  MeshingParameters parameters;
  parameters.threads = 1;
  const auto a = mesh_hexahedra(volume, parameters);
  parameters.threads = 3;
  const auto b = mesh_hexahedra(volume, parameters);
  EXPECT_EQ(a.cells, b.cells);
  EXPECT_EQ(a.vertices, b.vertices);
}

TEST(QuadMesher, DiscsQuadrantsNoise) {
  const auto discs = expect_valid_cubes(phantoms::nested_spheres<2>(96));
  EXPECT_NEAR(compute_statistics(discs).materials.at(1).volume / phantoms::ball_measure<2>(0.25),
              1.0, 0.02);
  const auto quadrants =
      expect_valid_cubes(phantoms::four_materials_at_point(40), with_background());
  EXPECT_NEAR(compute_statistics(quadrants).total_volume, 1.0, 1e-9);
  EXPECT_NEAR(compute_statistics(quadrants).boundary_area, 4.0, 1e-9);
  expect_valid_cubes(phantoms::random_noise<2>(30, 5, 9), with_background());
}

TEST(HexPinches, SplittingKeepsTheMeshConforming) {
  for (std::uint32_t seed : {1u, 4u}) {
    auto mesh = mesh_hexahedra(phantoms::random_noise<3>(12, 4, seed), {});
    const auto before = count_pinches(mesh);
    EXPECT_GT(before.vertices, 0u);
    EXPECT_EQ(split_pinched_vertices(mesh), before.extra_vertices);
    auto report = check_conformity(mesh);
    EXPECT_EQ(report.duplicate_vertices, before.extra_vertices);
    report.duplicate_vertices = 0;
    EXPECT_TRUE(report.ok()) << report.summary();
    EXPECT_EQ(count_pinches(mesh).vertices, 0u);
  }
  auto quads = mesh_quadrilaterals(phantoms::random_noise<2>(24, 4, 3), {});
  EXPECT_GT(split_pinched_vertices(quads), 0u);
  EXPECT_EQ(count_pinches(quads).vertices, 0u);
}

TEST(HexConformityCheck, DetectsDefects) {
  const auto good = mesh_hexahedra(phantoms::four_materials_along_line(8), with_background());
  ASSERT_TRUE(check_conformity(good).ok()) << check_conformity(good).summary();

  auto inverted = good;
  std::swap(inverted.cells[5][0], inverted.cells[5][1]);
  EXPECT_GE(check_conformity(inverted).non_positive_cells, 1u);

  auto missing = good;
  missing.cells.erase(missing.cells.begin() + 100);
  missing.materials.erase(missing.materials.begin() + 100);
  EXPECT_GT(check_conformity(missing).open_facets, 0u);

  auto doubled = good;
  doubled.cells.push_back(doubled.cells[7]);
  doubled.materials.push_back(doubled.materials[7]);
  EXPECT_GT(check_conformity(doubled).over_shared_facets, 0u);

  auto relabelled = good;
  relabelled.materials[3] = 99;
  EXPECT_GT(check_conformity(relabelled).interface_mismatches, 0u);

  auto flipped = good;
  std::reverse(flipped.boundary_facets[0].begin(), flipped.boundary_facets[0].end());
  EXPECT_EQ(check_conformity(flipped).misoriented_boundary_facets, 1u);
}

TEST(HexQuality, UnitCubeAndShapes) {
  CubePoints<3, double> x;
  for (int k = 0; k < 8; ++k)
    x[k] = Point<3>((k & 1) * 2.0, ((k >> 1) & 1) * 1.0, ((k >> 2) & 1) * 1.0);
  auto q = cube_quality<3>(x);
  EXPECT_NEAR(q.volume, 2.0, 1e-12);
  EXPECT_NEAR(q.min_scaled_jacobian, 1.0, 1e-12);
  EXPECT_NEAR(q.min_jacobian, 2.0, 1e-12);
  // A box 2 x 1 x 1: condition number (|J||J^-1|)/3 = sqrt(6) sqrt(2.25) / 3.
  EXPECT_NEAR(q.max_condition, std::sqrt(6.0) * std::sqrt(2.25) / 3, 1e-12);
  for (int k = 0; k < 8; ++k)
    x[k] = Point<3>(k & 1, (k >> 1) & 1, (k >> 2) & 1);
  q = cube_quality<3>(x);
  EXPECT_NEAR(q.max_condition, 1.0, 1e-12);
  EXPECT_NEAR(q.max_oddy, 0.0, 1e-12);
  // Shear the top face: the scaled Jacobian is the cosine of the shear angle's complement.
  for (int k = 4; k < 8; ++k)
    x[k][0] += 1.0;
  q = cube_quality<3>(x);
  EXPECT_NEAR(q.min_scaled_jacobian, 1 / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(q.volume, 1.0, 1e-12);
  // Collapse a corner through the opposite face: inverted there.
  x[7] = Point<3>(-0.5, -0.5, -0.5);
  q = cube_quality<3>(x);
  EXPECT_LT(q.min_jacobian, 0);
  EXPECT_EQ(q.max_condition, cube_metric_huge);
}

// The trilinear (bilinear) map at reference point xi.
template <int dim>
Point<dim> map_at(const CubePoints<dim, double>& x, const std::array<double, dim>& xi) {
  Point<dim> p = Point<dim>::Zero();
  for (int k = 0; k < (1 << dim); ++k) {
    double w = 1;
    for (int d = 0; d < dim; ++d)
      w *= ((k >> d) & 1) ? xi[d] : 1 - xi[d];
    p += w * x[k];
  }
  return p;
}

// det J at the 3^dim points {0, 1/2, 1}^dim straight from the map (linear along each axis, so
// column d is the difference across the cell).
template <int dim>
std::vector<double> jacobians_from_map(const CubePoints<dim, double>& x) {
  std::vector<double> det;
  for (int a = 0; a < cube_subcell_points<dim>; ++a) {
    std::array<double, dim> xi;
    for (int d = 0, t = a; d < dim; ++d, t /= 3)
      xi[d] = 0.5 * (t % 3);
    Matrix<dim> j;
    for (int d = 0; d < dim; ++d) {
      auto lo = xi, hi = xi;
      lo[d] = 0;
      hi[d] = 1;
      j.col(d) = map_at<dim>(x, hi) - map_at<dim>(x, lo);
    }
    det.push_back(j.determinant());
  }
  return det;
}

// det J at corner `at` (or the centre) as the quality figures compute it.
double jacobian_at(const CubePoints<3, double>& x, int at) {
  return determinant_of<double, 3>(cube_jacobian<3, double>(x, at));
}

TEST(HexQuality, SubcellJacobiansMatchTheMap) {
  // A distorted (valid or not, it does not matter) hexahedron and quadrilateral.
  CubePoints<3, double> x;
  for (int k = 0; k < 8; ++k)
    x[k] = Point<3>((k & 1) + 0.3 * std::sin(3.0 * k), ((k >> 1) & 1) + 0.2 * std::cos(5.0 * k),
                    ((k >> 2) & 1) + 0.25 * std::sin(7.0 * k + 1));
  const auto det = cube_subcell_jacobians<3, double>(x);
  const auto expected = jacobians_from_map<3>(x);
  for (int a = 0; a < 27; ++a)
    EXPECT_NEAR(det[a], expected[a], 1e-12) << "point " << a;
  // The corners and the centre are those of cube_jacobian.
  for (int k = 0; k < 8; ++k)
    EXPECT_NEAR(det[(k & 1) * 2 + ((k >> 1) & 1) * 6 + ((k >> 2) & 1) * 18], jacobian_at(x, k),
                1e-12);
  EXPECT_NEAR(det[13], jacobian_at(x, 8), 1e-12);

  CubePoints<2, double> q;
  for (int k = 0; k < 4; ++k)
    q[k] = Point<2>((k & 1) + 0.3 * std::sin(3.0 * k), ((k >> 1) & 1) + 0.2 * std::cos(5.0 * k));
  const auto det2 = cube_subcell_jacobians<2, double>(q);
  const auto expected2 = jacobians_from_map<2>(q);
  for (int a = 0; a < 9; ++a)
    EXPECT_NEAR(det2[a], expected2[a], 1e-12) << "point " << a;

  // A box and a sheared cube: det J is the same everywhere.
  for (int k = 0; k < 8; ++k)
    x[k] = Point<3>((k & 1) * 2.0 + ((k >> 2) & 1) * 0.7, ((k >> 1) & 1), ((k >> 2) & 1));
  for (const double d : cube_subcell_jacobians<3, double>(x))
    EXPECT_NEAR(d, 2.0, 1e-12);
  EXPECT_TRUE(cube_is_valid<3>(x));
  // A NaN coordinate (one corner Jacobian is still finite and positive): invalid.
  x[7][2] = std::nan("");
  EXPECT_FALSE(cube_is_valid<3>(x));
  EXPECT_TRUE((std::isnan(cube_min_subcell_jacobian<3, double>(x))));
}

// Issue 4: a hexahedron whose 8 corner Jacobians and centre Jacobian are positive (the old
// validity test) but whose trilinear map folds at the midpoint of the edge from vertex 6 to 7:
// the unit cube with vertex 2 pulled out to (0, 3, 0) and vertex 5 to (1, 0.5, 3). One refinement
// would give it children with negative Jacobians; it is invalid.
TEST(HexQuality, FoldAtAnEdgeMidpointIsInvalid) {
  CubePoints<3, double> x;
  for (int k = 0; k < 8; ++k)
    x[k] = Point<3>(k & 1, (k >> 1) & 1, (k >> 2) & 1);
  x[2] = Point<3>(0, 3, 0);
  x[5] = Point<3>(1, 0.5, 3);
  // The old test: the corners and the centre.
  const auto q = cube_quality<3>(x);
  EXPECT_GT(q.min_jacobian, 0);
  EXPECT_NEAR(q.min_jacobian, 0.5, 1e-12);
  EXPECT_GT(cube_min_jacobian<3>(x), 0);
  EXPECT_GT(q.min_scaled_jacobian, 0);
  EXPECT_GT(q.volume, 0);
  // The new one: negative at (1/2, 1, 1), point 1 + 2 * 3 + 2 * 9.
  const auto det = cube_subcell_jacobians<3, double>(x);
  EXPECT_NEAR(det[25], -0.25, 1e-12);
  EXPECT_NEAR((cube_min_subcell_jacobian<3, double>(x)), -0.25, 1e-12);
  EXPECT_FALSE(cube_is_valid<3>(x));
  // Child 6 of 8 (the octant at xi = (0..1/2, 1/2..1, 1/2..1)) has this point as its corner 7:
  // its corner Jacobian there is negative (1/8 of the parent's).
  CubePoints<3, double> child;
  for (int k = 0; k < 8; ++k)
    child[k] =
        map_at<3>(x, {0.5 * (k & 1), 0.5 + 0.5 * ((k >> 1) & 1), 0.5 + 0.5 * ((k >> 2) & 1)});
  EXPECT_NEAR(jacobian_at(child, 7), -0.25 / 8, 1e-12);
  EXPECT_LT(cube_min_jacobian<3>(child), 0);

  // In a mesh: counted as inverted by the summary and the conformity check.
  CubeMesh<3> mesh;
  mesh.vertices.assign(x.begin(), x.end());
  mesh.cells.push_back({{0, 1, 2, 3, 4, 5, 6, 7}});
  mesh.materials.push_back(1);
  EXPECT_EQ(summarize_quality(mesh).n_inverted, 1u);
  EXPECT_EQ(check_conformity(mesh).non_positive_cells, 1u);
  // The unit cube is not.
  for (int k = 0; k < 8; ++k)
    mesh.vertices[k] = Point<3>(k & 1, (k >> 1) & 1, (k >> 2) & 1);
  EXPECT_EQ(summarize_quality(mesh).n_inverted, 0u);
  EXPECT_EQ(check_conformity(mesh).non_positive_cells, 0u);
}

} // namespace
} // namespace labelmesh
