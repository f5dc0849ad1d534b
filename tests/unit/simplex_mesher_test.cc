// The simplex pipeline on synthetic phantoms: validity, conformity, volumes, determinism.
#include "mesher/elements/conformity.h"
#include "mesher/elements/mesh_statistics.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/volume/phantoms.h"

#include <gtest/gtest.h>

#include <map>

namespace labelmesh {
namespace {

template <int dim>
std::map<Label, double> voxel_volumes(const LabelVolume<dim>& v) {
  double voxel = 1;
  for (int d = 0; d < dim; ++d)
    voxel *= v.spacing[d];
  std::map<Label, double> volumes;
  for (const Label l : v.labels)
    volumes[l] += voxel;
  return volumes;
}

template <int dim>
std::map<Label, std::size_t> voxel_counts(const LabelVolume<dim>& v) {
  std::map<Label, std::size_t> counts;
  for (const Label l : v.labels)
    ++counts[l];
  return counts;
}

// Valid, conforming, and every meshed region over 1000 voxels within 2% of its voxel volume.
template <int dim>
SimplexMesh<dim> expect_valid_mesh(const LabelVolume<dim>& volume,
                                   MeshingParameters parameters = {},
                                   double volume_tolerance = 0.02) {
  SimplexBuildStatistics statistics;
  const auto mesh = mesh_simplices<dim>(volume, parameters, nullptr, &statistics);
  EXPECT_GT(mesh.n_cells(), 0u);
  const auto conformity = check_conformity(mesh);
  EXPECT_TRUE(conformity.ok()) << conformity.summary();
  const auto stats = compute_statistics(mesh);
  const auto counts = voxel_counts(volume);
  const auto volumes = voxel_volumes(volume);
  for (const auto& [label, material] : stats.materials) {
    EXPECT_GT(material.volume, 0);
    if (counts.at(label) > 1000)
      EXPECT_NEAR(material.volume / volumes.at(label), 1.0, volume_tolerance) << "label " << label;
  }
  return mesh;
}

TEST(SimplexMesher, NestedSpheresMatchAnalyticVolumes) {
  const auto volume = phantoms::nested_spheres<3>(64);
  const auto mesh = expect_valid_mesh(volume);
  const auto stats = compute_statistics(mesh);
  const double core = phantoms::ball_measure<3>(0.25);
  const double shell = phantoms::ball_measure<3>(0.40) - core;
  EXPECT_NEAR(stats.materials.at(1).volume / core, 1.0, 0.01);
  EXPECT_NEAR(stats.materials.at(2).volume / shell, 1.0, 0.01);
  // The core's surface is the sphere of radius 0.25: edge midpoints leave it a little bumpy.
  const double sphere = 4 * M_PI * 0.25 * 0.25;
  EXPECT_NEAR(stats.interface_areas.at({1, 2}) / sphere, 1.0, 0.05);

  // Interface points at the smoothed indicators' crossing give a smoother surface.
  MeshingParameters smoothed;
  smoothed.smoothed_interface_positions = true;
  const auto smooth = compute_statistics(expect_valid_mesh(volume, smoothed));
  EXPECT_NEAR(smooth.materials.at(1).volume / core, 1.0, 0.01);
  EXPECT_NEAR(smooth.materials.at(2).volume / shell, 1.0, 0.01);
  EXPECT_NEAR(smooth.interface_areas.at({1, 2}) / sphere, 1.0, 0.025);
  EXPECT_LT(smooth.interface_areas.at({1, 2}), stats.interface_areas.at({1, 2}));
}

TEST(SimplexMesher, ThinSheetsKeepTheirVolumeAtMidpoints) {
  // One- and two-voxel sheets: midpoints keep the voxel volume to 2% (smoothing would not).
  const auto volume = phantoms::thin_sheets(48);
  const auto mesh = expect_valid_mesh(volume);
  const auto stats = compute_statistics(mesh);
  const auto volumes = voxel_volumes(volume);
  for (const Label l : {1, 2, 3})
    EXPECT_NEAR(stats.materials.at(l).volume / volumes.at(l), 1.0, 0.02) << "label " << l;
}

TEST(SimplexMesher, WholeBoxIsMeshedExactly) {
  const auto volume = phantoms::nested_spheres<3>(24);
  MeshingParameters parameters;
  parameters.mesh_background = true;
  const auto mesh = expect_valid_mesh(volume, parameters);
  EXPECT_NEAR(compute_statistics(mesh).total_volume, 1.0, 1e-9);
  // The boundary facets lie on the six box faces and cover them.
  EXPECT_NEAR(compute_statistics(mesh).boundary_area, 6.0, 1e-9);
}

// Statistics in fixed blocks of cells: the same bits on 1 and 3 threads, and the box's volume
// and area whatever the number (a mesh of several blocks, with background and boundary).
TEST(MeshStatistics, SameOnAnyNumberOfThreads) {
  MeshingParameters parameters;
  parameters.mesh_background = true;
  const auto mesh = mesh_tetrahedra(phantoms::nested_spheres<3>(40), parameters);
  ASSERT_GT(mesh.n_cells(), 3u << 16);
  const MeshStatistics one = compute_statistics(mesh, 1), three = compute_statistics(mesh, 3);
  EXPECT_EQ(one.total_volume, three.total_volume);
  EXPECT_EQ(one.boundary_area, three.boundary_area);
  ASSERT_EQ(one.materials.size(), 3u);
  std::size_t cells = 0;
  for (const auto& [label, m] : one.materials) {
    const MaterialStatistics& t = three.materials.at(label);
    EXPECT_EQ(m.cells, t.cells);
    EXPECT_EQ(m.volume, t.volume);
    EXPECT_EQ(m.surface_area, t.surface_area);
    cells += m.cells;
  }
  EXPECT_EQ(cells, mesh.n_cells());
  EXPECT_NEAR(one.total_volume, 1.0, 1e-9);
  EXPECT_NEAR(one.boundary_area, 6.0, 1e-9);
  // The background's surface: the box and the outer sphere.
  EXPECT_NEAR(one.materials.at(0).surface_area, 6.0 + one.interface_areas.at({0, 2}), 1e-9);
}

TEST(SimplexMesher, FourMaterialsAlongALine) {
  MeshingParameters parameters;
  parameters.mesh_background = true;
  const auto mesh = expect_valid_mesh(phantoms::four_materials_along_line(32), parameters);
  EXPECT_NEAR(compute_statistics(mesh).total_volume, 1.0, 1e-9);
}

TEST(SimplexMesher, VoronoiPolycrystal) {
  const auto mesh = expect_valid_mesh(phantoms::voronoi_polycrystal(32, 12, 7));
  EXPECT_EQ(compute_statistics(mesh).materials.size(), 12u);
}

TEST(SimplexMesher, ThinSheetsIslandsAndBoxContact) {
  expect_valid_mesh(phantoms::thin_sheets(32));
  expect_valid_mesh(phantoms::islands(24, 3));
  expect_valid_mesh(phantoms::touching_box(32));
}

TEST(SimplexMesher, RandomNoise) {
  MeshingParameters parameters;
  parameters.mesh_background = true;
  for (std::uint32_t seed : {1u, 2u}) {
    const auto mesh = expect_valid_mesh(phantoms::random_noise<3>(12, 4, seed), parameters);
    EXPECT_NEAR(compute_statistics(mesh).total_volume, 1.0, 1e-9);
  }
}

TEST(SimplexMesher, CoarserLeavesStayValid) {
  MeshingParameters parameters;
  // Volumes are only promised at the voxel size; coarser leaves stay close.
  parameters.size = 2.0 / 48; // two voxels
  expect_valid_mesh(phantoms::nested_spheres<3>(48), parameters, 0.05);
  parameters.size = 4.0 / 48;
  expect_valid_mesh(phantoms::voronoi_polycrystal(48, 8, 5), parameters, 0.10);
}

TEST(SimplexMesher, MirroredDirectionKeepsOrientation) {
  auto volume = phantoms::nested_spheres<3>(16);
  volume.direction(0, 0) = -1; // as in a radiological NIfTI header
  expect_valid_mesh(volume);
}

TEST(SimplexMesher, DeterministicForAnyThreadCount) {
  const auto volume = phantoms::voronoi_polycrystal(24, 6, 11);
  MeshingParameters parameters;
  parameters.threads = 1;
  const auto a = mesh_tetrahedra(volume, parameters);
  parameters.threads = 2;
  const auto b = mesh_tetrahedra(volume, parameters);
  parameters.threads = 3;
  const auto c = mesh_tetrahedra(volume, parameters);
  EXPECT_EQ(a.cells, b.cells);
  EXPECT_EQ(a.cells, c.cells);
  EXPECT_EQ(a.materials, b.materials);
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (std::size_t v = 0; v < a.vertices.size(); ++v) {
    EXPECT_EQ(a.vertices[v], b.vertices[v]);
    EXPECT_EQ(a.vertices[v], c.vertices[v]);
  }
}

TEST(SimplexMesher, SoftSegmentationVolumes) {
  const auto volume = phantoms::nested_spheres<3>(32, 0.25, 0.40, true);
  MeshingParameters parameters;
  parameters.indicator_smoothing_passes = 0;
  const auto mesh = mesh_tetrahedra(volume, parameters);
  EXPECT_TRUE(check_conformity(mesh).ok());
  const auto stats = compute_statistics(mesh);
  const double core = phantoms::ball_measure<3>(0.25);
  EXPECT_NEAR(stats.materials.at(1).volume / core, 1.0, 0.01);
}

TEST(TriangleMesher, DiscsAndQuadrants) {
  const auto discs = phantoms::nested_spheres<2>(128);
  const auto mesh = expect_valid_mesh(discs);
  const auto stats = compute_statistics(mesh);
  EXPECT_NEAR(stats.materials.at(1).volume / phantoms::ball_measure<2>(0.25), 1.0, 0.01);
  MeshingParameters parameters;
  parameters.mesh_background = true;
  const auto quadrants = expect_valid_mesh(phantoms::four_materials_at_point(40), parameters);
  EXPECT_NEAR(compute_statistics(quadrants).total_volume, 1.0, 1e-9);
  EXPECT_NEAR(compute_statistics(quadrants).boundary_area, 4.0, 1e-9);
  expect_valid_mesh(phantoms::random_noise<2>(30, 5, 9), parameters);
}

TEST(SimplexMesher, RejectsNothingToMesh) {
  auto volume = phantoms::nested_spheres<3>(8);
  std::fill(volume.labels.begin(), volume.labels.end(), 0);
  EXPECT_THROW(mesh_tetrahedra(volume, {}), Error);
  MeshingParameters absent;
  absent.meshed_labels = {5};
  EXPECT_THROW(mesh_tetrahedra(phantoms::nested_spheres<3>(8), absent), Error);
}

TEST(SimplexMesher, RejectsTooSmallAndAbsurdSizes) {
  auto volume = phantoms::nested_spheres<3>(8);
  volume.size = {8, 8, 1};
  volume.labels.resize(64);
  EXPECT_THROW(mesh_tetrahedra(volume, {}), Error);
  MeshingParameters huge;
  huge.size = 1e6;
  EXPECT_THROW(mesh_tetrahedra(phantoms::nested_spheres<3>(8), huge), Error);
  MeshingParameters negative;
  negative.size = -1;
  EXPECT_THROW(mesh_tetrahedra(phantoms::nested_spheres<3>(8), negative), Error);
}

} // namespace
} // namespace labelmesh

namespace labelmesh {
namespace {

// The conformity check itself must catch each kind of defect.
TEST(ConformityCheck, DetectsDefects) {
  // The check runs vertex ranges on threads: the same report on 1 and 3.
  const auto check_conformity = [](const TetMesh& mesh) {
    const auto one = labelmesh::check_conformity(mesh, 1);
    EXPECT_EQ(one.summary(), labelmesh::check_conformity(mesh, 3).summary());
    return one;
  };
  MeshingParameters parameters;
  parameters.mesh_background = true;
  const auto good = mesh_tetrahedra(phantoms::four_materials_along_line(8), parameters);
  ASSERT_TRUE(check_conformity(good).ok());

  auto inverted = good;
  std::swap(inverted.cells[5][0], inverted.cells[5][1]);
  EXPECT_EQ(check_conformity(inverted).non_positive_cells, 1u);

  auto missing = good;
  missing.cells.erase(missing.cells.begin() + 100);
  missing.materials.erase(missing.materials.begin() + 100);
  EXPECT_GT(check_conformity(missing).open_facets, 0u);

  auto doubled = good;
  doubled.cells.push_back(doubled.cells[7]);
  doubled.materials.push_back(doubled.materials[7]);
  EXPECT_GT(check_conformity(doubled).over_shared_facets, 0u);

  auto relabelled = good;
  relabelled.materials[3] = 99; // its facets become unlisted interfaces
  EXPECT_GT(check_conformity(relabelled).interface_mismatches, 0u);

  auto flipped = good;
  std::swap(flipped.boundary_facets[0][0], flipped.boundary_facets[0][1]);
  EXPECT_EQ(check_conformity(flipped).misoriented_boundary_facets, 1u);

  auto duplicated = good;
  duplicated.vertices.push_back(duplicated.vertices[0]);
  duplicated.cells[0][0] = static_cast<std::uint32_t>(duplicated.vertices.size() - 1);
  EXPECT_GT(check_conformity(duplicated).duplicate_vertices, 0u);
}

} // namespace
} // namespace labelmesh

#include "mesher/report/cross_section.h"

#include <filesystem>
#include <fstream>
#include <sstream>

namespace labelmesh {
namespace {

// The cross-section picture draws one polygon per cut tetrahedron, each filled by material.
TEST(CrossSection, DrawsEveryCutTetrahedron) {
  const auto mesh = mesh_tetrahedra(phantoms::nested_spheres<3>(16), {});
  const auto file = std::filesystem::temp_directory_path() / "labelmesh-section-test.svg";
  write_cross_section_svg(mesh, file.string());
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  const std::string svg = text.str();
  std::size_t polygons = 0;
  for (auto at = svg.find("<polygon"); at != std::string::npos; at = svg.find("<polygon", at + 1))
    ++polygons;
  // Tets crossing the middle plane of the bounding box (vertices on it count as above).
  double lo = 1e300, hi = -1e300;
  for (const auto& x : mesh.vertices) {
    lo = std::min(lo, x[2]);
    hi = std::max(hi, x[2]);
  }
  const double plane = 0.5 * (lo + hi);
  std::size_t cut = 0;
  for (const auto& cell : mesh.cells) {
    int below = 0;
    for (const auto v : cell)
      below += mesh.vertices[v][2] - plane < 0.0;
    cut += below > 0 && below < 4;
  }
  EXPECT_GT(cut, 0u);
  EXPECT_EQ(polygons, cut);
  // The same picture, byte for byte, from the cut on several threads.
  const auto threaded = std::filesystem::temp_directory_path() / "labelmesh-section-test-3.svg";
  write_cross_section_svg(mesh, threaded.string(), 2, 3);
  std::ifstream in3(threaded);
  std::stringstream text3;
  text3 << in3.rdbuf();
  EXPECT_EQ(text3.str(), svg);
  std::filesystem::remove(file);
  std::filesystem::remove(threaded);
}

} // namespace
} // namespace labelmesh
