// The hex pipeline on a piece of a real map: the cerebellum of the MNI152 segmentation (grey
// matter folded against CSF and white matter), where the full map at 1.47 mm had its worst cells.
// A crop of 48^3 voxels meshed at 2 voxels reproduces them in seconds.
#include "mesher/elements/hex_builder.h"
#include "mesher/elements/hex_conformity.h"
#include "mesher/improvement/hex_improvement.h"
#include "mesher/quality/hex_quality.h"
#include "mesher/volume/crop_volume.h"
#include "mesher/volume/read_label_volume.h"

#include <gtest/gtest.h>

#include <iostream>

namespace labelmesh {
namespace {

// Sheet cells next to a cell with a nearly flat corner are thin as well. When the local passes
// let the condition number lead every move next to a thin cell, such a corner was never raised:
// this crop ended at a worst scaled Jacobian of 0.019 and a condition number of 701 (the full map
// at 0.021; 0.076 before thin cells were judged). With the scaled Jacobian leading where the
// condition-led move is refused: 0.16 and 50.
TEST(RealMapHex, MniCerebellumCornersAreRaisedNextToThinCells) {
  const auto volume =
      read_label_volume<3>(std::string(LABELMESH_DATA_DIR) + "/mni152_pveseg/mni152_pveseg.nii.gz");
  ASSERT_EQ(volume.size[0], 207u);
  const auto part = crop_volume<3>(volume, {6, 28, 0}, {54, 76, 48});
  MeshingParameters parameters;
  parameters.threads = 2;
  parameters.size = 2 * part.spacing[0];
  CubeMesh<3> mesh = mesh_cubes<3>(part, parameters);
  hex::HexImprovementParameters improvement;
  improvement.threads = 2;
  const auto report = hex::improve_cubes(mesh, improvement);
  std::cout << report.to_text();
  EXPECT_TRUE(check_conformity(mesh).ok());
  double worst = 1, max_condition = 0;
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    const auto x = cell_points(mesh, c);
    ASSERT_TRUE(cube_is_valid<3>(x)) << c;
    const auto q = cube_quality<3>(x);
    worst = std::min(worst, q.min_scaled_jacobian);
    max_condition = std::max(max_condition, q.max_condition);
  }
  EXPECT_GT(worst, 0.1);
  EXPECT_LT(max_condition, 100.0);
  EXPECT_EQ(hex::count_boundary_defects(mesh).cells_with_two_boundary_faces, 0u);
}

} // namespace
} // namespace labelmesh
