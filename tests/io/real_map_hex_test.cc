// The hex pipeline on a piece of a real map: the cerebellum of the MNI152 segmentation (grey
// matter folded against CSF and white matter), where the full map at 1.47 mm had its worst cells.
// A crop of 48^3 voxels meshed at 2 voxels reproduces them in seconds.
#include "mesher/elements/hex_builder.h"
#include "mesher/elements/hex_conformity.h"
#include "mesher/improvement/hex/improve_hex_mesh.h"
#include "mesher/quality/hex_quality.h"
#include "mesher/volume/crop_volume.h"
#include "mesher/volume/read_label_volume.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <iostream>
#include <map>

namespace labelmesh {
namespace {

// A box of voxels [lo, hi) of a shipped map.
LabelVolume<3> crop_of(const std::string& map, unsigned int size_x,
                       const std::array<std::size_t, 3>& lo, const std::array<std::size_t, 3>& hi) {
  const auto volume = read_label_volume<3>(std::string(LABELMESH_DATA_DIR) + "/" + map);
  EXPECT_EQ(volume.size[0], size_x) << map << " is not the shipped map";
  return crop_volume<3>(volume, lo, hi);
}

// Its raw hexes at 2 voxels.
CubeMesh<3> hexes_of(const LabelVolume<3>& part, bool one_piece_blocks = true) {
  MeshingParameters parameters;
  parameters.threads = 2;
  parameters.size = 2 * part.spacing[0];
  parameters.one_piece_blocks = one_piece_blocks;
  return mesh_cubes<3>(part, parameters);
}

CubeMesh<3> hexes_of_crop(const std::string& map, unsigned int size_x,
                          const std::array<std::size_t, 3>& lo,
                          const std::array<std::size_t, 3>& hi) {
  return hexes_of(crop_of(map, size_x, lo, hi));
}

// Sheet cells next to a cell with a nearly flat corner are thin as well. When the local passes
// let the condition number lead every move next to a thin cell, such a corner was never raised:
// this crop ended at a worst scaled Jacobian of 0.019 and a condition number of 701 (the full map
// at 0.021; 0.076 before thin cells were judged). With the scaled Jacobian leading where the
// condition-led move is refused: 0.16 and 50.
TEST(RealMapHex, MniCerebellumCornersAreRaisedNextToThinCells) {
  CubeMesh<3> mesh =
      hexes_of_crop("mni152_pveseg/mni152_pveseg.nii.gz", 207, {6, 28, 0}, {54, 76, 48});
  HexImprovementParameters improvement;
  improvement.threads = 2;
  const auto report = improve_hex_mesh(mesh, improvement);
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

// Thin grey matter at 2 voxels touches itself at many junctions of CSF, grey and white matter
// (grid points of one material on diagonals of a leaf block holding three labels). Each piece
// there is a convex corner whose sheet cells share one inward edge, below 0.58 even when
// right-angled: in this crop 591 of the 1,028 cells below 0.5 had their worst corner at such a
// point. Relabelling grid points until every material is one piece in such blocks leaves 562
// cells below 0.5, 8 of them worst there, the worst cell as before (0.169), and the volumes as
// close to the voxels (grey matter -11.9% -> -7.4% at this coarse size).
TEST(RealMapHex, MniOnePieceBlocksRemoveTheBadCornerCells) {
  std::map<bool, HexImprovementReport> reports;
  std::map<bool, double> worst, volume_error;
  const auto crop = crop_of("mni152_pveseg/mni152_pveseg.nii.gz", 207, {6, 28, 0}, {54, 76, 48});
  std::map<Label, std::size_t> voxels;
  for (const Label l : crop.labels)
    ++voxels[l];
  for (const bool one_piece : {false, true}) {
    CubeMesh<3> mesh = hexes_of(crop, one_piece);
    HexImprovementParameters improvement;
    improvement.threads = 2;
    reports[one_piece] = improve_hex_mesh(mesh, improvement);
    EXPECT_TRUE(check_conformity(mesh).ok());
    EXPECT_EQ(hex::count_boundary_defects(mesh).cells_with_two_boundary_faces, 0u);
    worst[one_piece] = 1;
    std::map<Label, double> volume;
    for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
      const auto x = cell_points(mesh, c);
      ASSERT_TRUE(cube_is_valid<3>(x)) << c;
      worst[one_piece] = std::min(worst[one_piece], cube_min_scaled_jacobian<3>(x));
      volume[mesh.materials[c]] += cell_measure(mesh, c);
    }
    // Against the voxels of the crop (each 0.7375^3), materials with over 1000 voxels.
    volume_error[one_piece] = 0;
    for (const auto& [label, v] : volume)
      if (voxels[label] > 1000)
        volume_error[one_piece] =
            std::max(volume_error[one_piece],
                     std::abs(v / (voxels[label] * std::pow(crop.spacing[0], 3)) - 1));
    std::cout << "one piece blocks " << one_piece << ": " << mesh.n_cells() << " hexahedra, worst "
              << worst[one_piece] << ", " << reports[one_piece].cells_below_0_5
              << " below 0.5, largest volume difference " << volume_error[one_piece] << "\n"
              << reports[one_piece].to_text();
  }
  const auto at_junctions = [&](bool one_piece) {
    for (const auto& [why, n] : reports[one_piece].below_0_5_by_reason)
      if (why.find("triple lines meet") != std::string::npos)
        return n;
    return std::size_t(0);
  };
  EXPECT_GT(at_junctions(false), 200u);
  EXPECT_LT(at_junctions(true), at_junctions(false) / 10);
  EXPECT_LT(reports[true].cells_below_0_5, 0.8 * reports[false].cells_below_0_5);
  EXPECT_GT(worst[true], worst[false] - 0.01);
  EXPECT_LE(volume_error[true], volume_error[false] + 0.01);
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
    HexImprovementParameters improvement;
    improvement.threads = 2;
    improvement.shortfall_moves = shortfall_moves;
    const auto report = improve_hex_mesh(mesh, improvement);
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
