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

#include <array>
#include <iostream>
#include <map>

namespace labelmesh {
namespace {

// The raw hexes of a box of voxels [lo, hi) of a shipped map, at 2 voxels.
CubeMesh<3> hexes_of_crop(const std::string& map, unsigned int size_x,
                          const std::array<std::size_t, 3>& lo,
                          const std::array<std::size_t, 3>& hi) {
  const auto volume = read_label_volume<3>(std::string(LABELMESH_DATA_DIR) + "/" + map);
  EXPECT_EQ(volume.size[0], size_x) << map << " is not the shipped map";
  const auto part = crop_volume<3>(volume, lo, hi);
  MeshingParameters parameters;
  parameters.threads = 2;
  parameters.size = 2 * part.spacing[0];
  return mesh_cubes<3>(part, parameters);
}

// Sheet cells next to a cell with a nearly flat corner are thin as well. When the local passes
// let the condition number lead every move next to a thin cell, such a corner was never raised:
// this crop ended at a worst scaled Jacobian of 0.019 and a condition number of 701 (the full map
// at 0.021; 0.076 before thin cells were judged). With the scaled Jacobian leading where the
// condition-led move is refused: 0.16 and 50.
TEST(RealMapHex, MniCerebellumCornersAreRaisedNextToThinCells) {
  CubeMesh<3> mesh =
      hexes_of_crop("mni152_pveseg/mni152_pveseg.nii.gz", 207, {6, 28, 0}, {54, 76, 48});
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

// Brodmann areas at 2 voxels: many cells below 0.5 sit in a star whose worst cell is worst at a
// corner the moving vertex does not shape. The shortfall moves raise those cells (the star's worst
// kept); the full map went from 11,732 cells below 0.5 to 6,817, and its worst from 0.143 to 0.242.
TEST(RealMapHex, BrodmannShortfallMovesRaiseTheCellsBelowHalf) {
  const CubeMesh<3> start =
      hexes_of_crop("brodmann/brodmann.nii.gz", 181, {30, 70, 70}, {90, 130, 130});
  std::map<bool, std::pair<double, std::size_t>> result; // worst, cells below 0.5
  for (const bool shortfall_moves : {false, true}) {
    CubeMesh<3> mesh = start;
    hex::HexImprovementParameters improvement;
    improvement.threads = 2;
    improvement.shortfall_moves = shortfall_moves;
    const auto report = hex::improve_cubes(mesh, improvement);
    EXPECT_TRUE(check_conformity(mesh).ok());
    EXPECT_EQ(hex::count_boundary_defects(mesh).cells_with_two_boundary_faces, 0u);
    double worst = 1;
    std::size_t below = 0;
    for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
      const auto x = cell_points(mesh, c);
      ASSERT_TRUE(cube_is_valid<3>(x)) << c;
      const double sj = cube_min_scaled_jacobian<3>(x);
      worst = std::min(worst, sj);
      below += sj < 0.5;
    }
    result[shortfall_moves] = {worst, below};
    std::cout << "shortfall moves " << shortfall_moves << ": " << mesh.n_cells()
              << " hexahedra, worst " << worst << ", " << below << " below 0.5\n";
  }
  EXPECT_GE(result[true].first, result[false].first);
  EXPECT_LT(result[true].second, 0.8 * result[false].second);
}

} // namespace
} // namespace labelmesh
