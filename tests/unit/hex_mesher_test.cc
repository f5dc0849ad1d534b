// The hexahedral (quadrilateral) pipeline on synthetic phantoms: every corner and centre Jacobian
// positive, conforming faces and interfaces, material volumes, box closing, determinism.
#include "mesher/elements/hex_builder.h"
#include "mesher/elements/hex_conformity.h"
#include "mesher/elements/hex_pinches.h"
#include "mesher/quality/hex_quality.h"
#include "mesher/volume/phantoms.h"

#include <gtest/gtest.h>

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

} // namespace
} // namespace labelmesh
