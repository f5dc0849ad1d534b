// The tetrahedral pipeline on every bundled real label map (copies of ../shared/data): valid,
// conforming, and per-material volumes within 2% of the voxel volumes at the default size; after
// the improvement stage at 2 voxels, the quality targets of issue 3 (the voxel size meets them
// too, measured by the benchmark; it is too slow for the test run).
#include "mesher/elements/conformity.h"
#include "mesher/elements/label_pieces.h"
#include "mesher/elements/mesh_statistics.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/pipeline/make_tet_mesh.h"
#include "mesher/report/mesh_report.h"
#include "mesher/volume/read_label_volume.h"
#include "tests/quality_floors.h"

#include <gtest/gtest.h>

namespace labelmesh {
namespace {

struct RealMap {
  const char* file;
  std::size_t n_labels; // non-background labels in the map
};

void PrintTo(const RealMap& map, std::ostream* out) {
  *out << map.file;
}

class RealMapMeshing : public ::testing::TestWithParam<RealMap> {};

void expect_valid_and_volume_preserving(const LabelVolume<3>& volume, const TetMesh& mesh,
                                        double tolerance, std::size_t n_labels) {
  const auto conformity = check_conformity(mesh);
  EXPECT_TRUE(conformity.ok()) << conformity.summary();
  EXPECT_EQ(conformity.non_positive_cells, 0u);
  const auto statistics = compute_statistics(mesh);
  EXPECT_EQ(statistics.materials.size(), n_labels);
  const auto counts = count_voxels(volume);
  const double voxel = volume.spacing[0] * volume.spacing[1] * volume.spacing[2];
  for (const auto& [label, material] : statistics.materials) {
    EXPECT_GT(material.volume, 0) << "label " << label;
    if (counts.at(label) > 1000)
      EXPECT_NEAR(material.volume / (double(counts.at(label)) * voxel), 1.0, tolerance)
          << "label " << label << " (" << counts.at(label) << " voxels)";
  }
}

TEST_P(RealMapMeshing, DefaultSizeIsValidConformingAndKeepsVolumes) {
  const auto volume = read_label_volume<3>(std::string(LABELMESH_DATA_DIR) + "/" + GetParam().file);
  MeshingParameters parameters;
  parameters.threads = 2;
  const auto mesh = mesh_tetrahedra(volume, parameters);
  expect_valid_and_volume_preserving(volume, mesh, 0.02, GetParam().n_labels);
}

TEST_P(RealMapMeshing, TwoVoxelLeavesAreValidAndConforming) {
  const auto volume = read_label_volume<3>(std::string(LABELMESH_DATA_DIR) + "/" + GetParam().file);
  MeshingParameters parameters;
  parameters.threads = 2;
  parameters.size = 2 * std::cbrt(volume.spacing[0] * volume.spacing[1] * volume.spacing[2]);
  SimplexBuildStatistics statistics;
  const auto mesh = mesh_tetrahedra(volume, parameters, nullptr, &statistics);
  EXPECT_EQ(statistics.leaf_level, 1u);
  const auto conformity = check_conformity(mesh);
  EXPECT_TRUE(conformity.ok()) << conformity.summary();
}

TEST_P(RealMapMeshing, TwoVoxelLeavesAfterImprovementMeetTheQualityTargets) {
  const auto volume = read_label_volume<3>(std::string(LABELMESH_DATA_DIR) + "/" + GetParam().file);
  MeshingParameters parameters;
  parameters.threads = 2;
  parameters.size = 2 * std::cbrt(volume.spacing[0] * volume.spacing[1] * volume.spacing[2]);
  SimplexBuildStatistics build;
  auto mesh = mesh_tetrahedra(volume, parameters, nullptr, &build);
  const auto before = compute_statistics(mesh);
  improve_as_the_cli_does(mesh, build);
  expect_quality_floors(mesh);
  // Surface diffusion keeps the volumes: each material's volume moves by under 0.5% (measured:
  // at most 0.1%).
  const auto after = compute_statistics(mesh);
  for (const auto& [label, material] : before.materials)
    if (material.volume > 1000 * volume.spacing[0] * volume.spacing[1] * volume.spacing[2])
      EXPECT_NEAR(after.materials.at(label).volume / material.volume, 1.0, 0.005)
          << "label " << label;
}

// The adaptive octree at the voxel size (interfaces at the voxel size, coarse leaves inside):
// valid, conforming, volumes within 1%, every piece of every label kept.
TetMesh expect_valid_adaptive_mesh(const LabelVolume<3>& volume, std::size_t n_labels,
                                   SimplexBuildStatistics& build) {
  MeshingParameters parameters;
  parameters.threads = 2;
  parameters.adaptivity.enabled = true;
  auto mesh = mesh_tetrahedra(volume, parameters, nullptr, &build);
  EXPECT_GE(build.leaves_per_level.size(), 3u);
  EXPECT_EQ(build.n_components_lost, 0u);
  expect_valid_and_volume_preserving(volume, mesh, 0.01, n_labels);
  for (const auto& [label, pieces] : count_label_pieces(volume, mesh, build.meshed_labels))
    EXPECT_EQ(pieces.in_mesh, pieces.in_image) << "label " << label;
  return mesh;
}

TEST_P(RealMapMeshing, AdaptiveIsValidAndKeepsVolumesAndEveryPiece) {
  const auto volume = read_label_volume<3>(std::string(LABELMESH_DATA_DIR) + "/" + GetParam().file);
  SimplexBuildStatistics build;
  expect_valid_adaptive_mesh(volume, GetParam().n_labels, build);
}

// The whole pipeline as the CLI runs it (improvement, and meshing again with the finest leaves
// around elements it left below the floors): the quality targets across the level changes, the
// volumes and every piece (the other maps meet them too, measured by the benchmark: too slow for
// the test run).
TEST(RealMapMeshingAdaptive, BrodmannAfterImprovementMeetsTheQualityTargets) {
  const auto volume =
      read_label_volume<3>(std::string(LABELMESH_DATA_DIR) + "/brodmann/brodmann.nii.gz");
  TetMeshParameters parameters;
  parameters.meshing.threads = 2;
  parameters.meshing.adaptivity.enabled = true;
  const auto [mesh, report] = make_tet_mesh(volume, parameters);
  EXPECT_GE(report.build.leaves_per_level.size(), 3u);
  expect_quality_floors(mesh);
  expect_valid_and_volume_preserving(volume, mesh, 0.01, 41);
  for (const auto& [label, pieces] : report.pieces)
    EXPECT_EQ(pieces.in_mesh, pieces.in_image) << "label " << label;
  ASSERT_TRUE(report.build.volume_matching);
  EXPECT_LT(report.build.volume_matching->largest_error_after, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(BundledMaps, RealMapMeshing,
                         ::testing::Values(RealMap{"brodmann/brodmann.nii.gz", 41},
                                           RealMap{"mni152_pveseg/mni152_pveseg.nii.gz", 3},
                                           RealMap{"frogtissue/frogtissue.mhd", 25}),
                         [](const auto& info) {
                           const std::string f = info.param.file;
                           return f.substr(0, f.find('/'));
                         });

} // namespace
} // namespace labelmesh
