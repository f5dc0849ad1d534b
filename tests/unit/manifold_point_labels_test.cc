// Folded blocks (a material's boundary touching itself at a point or along an edge of the grid)
// and split ones (a material in two pieces) are found, and the relabelling removes them with few
// flips; on a checkerboard-rich phantom the hex pillowing then leaves no cell with two faces on
// its material boundary.
#include "mesher/elements/hex_builder.h"
#include "mesher/hermite/manifold_point_labels.h"
#include "mesher/improvement/hex/improve_hex_mesh.h"
#include "mesher/volume/phantoms.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace labelmesh {
namespace {

constexpr unsigned int all3 = 0xff, all2 = 0xf;

TEST(FoldedBlock, Configurations3D) {
  EXPECT_FALSE(folded_block<3>(all3, 0x00));
  EXPECT_FALSE(folded_block<3>(all3, 0xff));
  EXPECT_FALSE(folded_block<3>(all3, 0x01));               // one corner: a convex corner
  EXPECT_FALSE(folded_block<3>(all3, 0xfe));               // seven: a concave corner
  EXPECT_FALSE(folded_block<3>(all3, 0x0f));               // a half space
  EXPECT_FALSE(folded_block<3>(all3, 0x81));               // two separate corners: two groups
  EXPECT_TRUE(folded_block<3>(all3, 0xff & ~0x81));        // six, the others meet at a point
  EXPECT_TRUE(folded_block<3>(all3, 0xff & ~0x09));        // six, the others meet along an edge
  EXPECT_FALSE(folded_block<3>(all3, 0x01 | 0x02 | 0x80)); // an edge pair and the far corner
  EXPECT_FALSE(folded_block<3>(0x0f, 0x01));               // half a block on the box face
  EXPECT_FALSE(folded_block<3>(0x0f, 0x09));               // diagonal on the box face: 2 groups
  EXPECT_FALSE(folded_block<3>(0x0f, 0x0f & ~0x09));       // the other diagonal
}

TEST(SplitBlock, Configurations) {
  EXPECT_FALSE(split_block<3>(all3, 0x00));
  EXPECT_FALSE(split_block<3>(all3, 0x01));
  EXPECT_FALSE(split_block<3>(all3, 0x0f));
  EXPECT_FALSE(split_block<3>(all3, 0x17));        // a corner and its three face neighbours
  EXPECT_TRUE(split_block<3>(all3, 0x81));         // opposite corners: touching at a point
  EXPECT_TRUE(split_block<3>(all3, 0x09));         // face diagonal: touching along an edge
  EXPECT_TRUE(split_block<3>(all3, 0x68));         // three corners, pairwise diagonal
  EXPECT_FALSE(split_block<3>(0x0f, 0x03));        // half a block on the box face, one piece
  EXPECT_TRUE(split_block<3>(0x0f, 0x09));         // its diagonal: two pieces
  EXPECT_FALSE(split_block<3>(0x0e, 0x06 | 0x08)); // corner 0 outside: 1-3 and 2-3 join
  EXPECT_TRUE(split_block<2>(all2, 0x9));
  EXPECT_FALSE(split_block<2>(all2, 0xe));
}

TEST(FoldedBlock, Configurations2D) {
  EXPECT_FALSE(folded_block<2>(all2, 0x1));
  EXPECT_FALSE(folded_block<2>(all2, 0x9)); // a diagonal pair: two groups
  EXPECT_FALSE(folded_block<2>(all2, 0x3));
  EXPECT_FALSE(folded_block<2>(all2, 0xe));
}

// Blocks folding some meshed material (or, with one_piece, splitting one where the block holds
// three or more labels).
template <int dim>
std::size_t count_folded(const std::vector<Label>& labels, const std::array<std::size_t, dim>& n,
                         const std::vector<Label>& meshed, bool one_piece) {
  std::size_t folded = 0;
  std::array<std::size_t, dim> b{};
  std::size_t total = 1;
  for (int d = 0; d < dim; ++d)
    total *= n[d] + 1;
  for (std::size_t i = 0; i < total; ++i) {
    std::size_t rest = i;
    for (int d = 0; d < dim; ++d) {
      b[d] = rest % (n[d] + 1);
      rest /= n[d] + 1;
    }
    std::array<Label, (1 << dim)> label{};
    unsigned int inside = 0;
    for (int k = 0; k < (1 << dim); ++k) {
      std::size_t p = 0, stride = 1;
      bool in = true;
      for (int d = 0; d < dim; ++d) {
        const std::ptrdiff_t c = std::ptrdiff_t(b[d]) - 1 + ((k >> d) & 1);
        in = in && c >= 0 && c < std::ptrdiff_t(n[d]);
        p += std::size_t(std::max<std::ptrdiff_t>(c, 0)) * stride;
        stride *= n[d];
      }
      if (in) {
        inside |= 1u << k;
        label[k] = labels[p];
      }
    }
    std::vector<Label> present;
    for (int k = 0; k < (1 << dim); ++k)
      if (inside & (1u << k))
        present.push_back(label[k]);
    std::sort(present.begin(), present.end());
    const bool junction = std::unique(present.begin(), present.end()) - present.begin() >= 3;
    bool bad = false;
    for (const Label m : meshed) {
      unsigned int mask = 0;
      for (int k = 0; k < (1 << dim); ++k)
        if ((inside & (1u << k)) && label[k] == m)
          mask |= 1u << k;
      bad = bad || (mask && (folded_block<dim>(inside, mask) ||
                             (one_piece && junction && split_block<dim>(inside, mask))));
    }
    folded += bad;
  }
  return folded;
}

// One block of 2^3 grid points: material 1 on a face diagonal of the lower layer (two pieces
// touching along an edge), the unmeshed label 2 elsewhere. Against 2 alone the split stays (a thin
// diagonal sheet would otherwise thicken; against a meshed label it would be a fold of that label);
// with a third label in the block (a junction) one_piece joins it.
TEST(ManifoldPointLabels, OnePieceRepairsSplitsAtJunctionsOnly) {
  const std::array<std::size_t, 3> n = {2, 2, 2};
  for (const Label third : {Label(2), Label(3)}) {
    SCOPED_TRACE(third == 3 ? "junction" : "two labels");
    // x fastest: points 0 (000) and 3 (110) are material 1, point 2 (010) is `third`.
    const std::vector<Label> start = {1, 2, third, 1, 2, 2, 2, 2};
    for (const bool one_piece : {false, true}) {
      std::vector<Label> labels = start;
      const auto s = make_point_labels_manifold<3>(labels, n, {1, 3}, one_piece);
      const bool joined = one_piece && third == 3;
      // The full block and the box-face block of the lower layer hold the split.
      EXPECT_EQ(s.folded_blocks_before, joined ? 2u : 0u) << one_piece;
      EXPECT_EQ(s.folded_blocks_after, 0u) << one_piece;
      EXPECT_EQ(labels != start, joined) << one_piece;
    }
  }
}

TEST(ManifoldPointLabels, RandomLabelsLoseEveryFold) {
  const std::array<std::size_t, 3> n = {20, 17, 15};
  std::mt19937 random(7);
  std::vector<Label> noise(n[0] * n[1] * n[2]);
  for (auto& l : noise)
    l = static_cast<Label>(random() % 2 + (random() % 4 == 0 ? 1 : 0)); // 0, 1, 2
  const std::vector<Label> meshed = {0, 1, 2};
  for (const bool one_piece : {false, true}) {
    SCOPED_TRACE(one_piece ? "one piece" : "manifold");
    std::vector<Label> labels = noise;
    const std::size_t before = count_folded<3>(labels, n, meshed, one_piece);
    ASSERT_GT(before, 100u);
    const auto s = make_point_labels_manifold<3>(labels, n, meshed, one_piece);
    EXPECT_EQ(s.folded_blocks_before, before);
    EXPECT_EQ(count_folded<3>(labels, n, meshed, one_piece), s.folded_blocks_after);
    std::size_t changed = 0;
    for (std::size_t p = 0; p < labels.size(); ++p)
      changed += labels[p] != noise[p];
    EXPECT_GT(changed, 0u);
    EXPECT_LE(changed, s.relabelled_points); // a point may be relabelled twice
    // Noise is the worst case; a few folds may stay, most go.
    EXPECT_LT(s.folded_blocks_after, before / 10);
  }
}

TEST(ManifoldPointLabels, SmoothLabelsAreLeftAlone) {
  const auto volume = phantoms::nested_spheres<3>(24);
  std::array<std::size_t, 3> n;
  for (int d = 0; d < 3; ++d)
    n[d] = volume.size[d];
  for (const bool one_piece : {false, true}) {
    std::vector<Label> labels = volume.labels;
    const auto s = make_point_labels_manifold<3>(labels, n, {1, 2}, one_piece);
    EXPECT_EQ(s.folded_blocks_before, 0u);
    EXPECT_EQ(s.relabelled_points, 0u);
    EXPECT_EQ(labels, volume.labels);
  }
}

// Two interleaved materials on a diagonal pattern: many blocks where a material's complement
// meets at a point. Before the relabelling, their cells stayed out of the shrink sets.
TEST(ManifoldPointLabels, PillowingLeavesNoDoubleBoundaryFaces) {
  const auto volume = phantoms::voronoi_polycrystal(24, 8, 7);
  MeshingParameters parameters;
  parameters.threads = 2;
  SimplexBuildStatistics statistics;
  CubeMesh<3> mesh = mesh_cubes<3>(volume, parameters, nullptr, &statistics);
  EXPECT_EQ(statistics.n_folded_blocks, 0u);
  HexImprovementParameters improvement;
  improvement.threads = 2;
  improvement.flow_iterations = 0;
  improvement.optimization = false;
  const auto report = improve_hex_mesh(mesh, improvement);
  EXPECT_EQ(report.steps.back().inverted, 0u);
  EXPECT_EQ(report.steps.back().defects.cells_with_two_boundary_faces, 0u);
}

} // namespace
} // namespace labelmesh
