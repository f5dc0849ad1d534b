// The adaptive octree and the simplex meshes on it: 2:1 balance, conformity across level
// changes, volumes against voxel counts and analytic values, determinism, and the size criteria.
#include "mesher/elements/adaptive_simplex_builder.h"
#include "mesher/elements/conformity.h"
#include "mesher/elements/label_pieces.h"
#include "mesher/elements/mesh_statistics.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/octree/adaptive_octree.h"
#include "mesher/octree/build_octree.h"
#include "mesher/octree/octree_dual.h"
#include "mesher/octree/size_box_index.h"
#include "mesher/pipeline/make_tet_mesh.h"
#include "mesher/volume/label_components.h"
#include "mesher/volume/phantoms.h"
#include "tests/quality_floors.h"

#include <gtest/gtest.h>

#include <functional>
#include <limits>
#include <map>
#include <random>
#include <set>

namespace labelmesh {
namespace {

template <int dim>
std::map<Label, std::size_t> voxel_counts(const LabelVolume<dim>& v) {
  std::map<Label, std::size_t> counts;
  for (const Label l : v.labels)
    ++counts[l];
  return counts;
}

MeshingParameters adaptive(unsigned int threads = 1) {
  MeshingParameters p;
  p.adaptivity.enabled = true;
  p.threads = threads;
  return p;
}

// Valid and conforming; every region of more than 1000 voxels within `tolerance` of its voxel
// volume; and every label of the image in the mesh.
template <int dim>
SimplexMesh<dim>
expect_valid_adaptive_mesh(const LabelVolume<dim>& volume, const MeshingParameters& parameters,
                           double tolerance = 0.01, SimplexBuildStatistics* statistics = nullptr) {
  SimplexBuildStatistics local;
  SimplexBuildStatistics& s = statistics ? *statistics : local;
  const auto mesh = mesh_simplices<dim>(volume, parameters, nullptr, &s);
  EXPECT_GT(mesh.n_cells(), 0u);
  const auto conformity = check_conformity(mesh);
  EXPECT_TRUE(conformity.ok()) << conformity.summary();
  const auto stats = compute_statistics(mesh);
  double voxel = 1;
  for (int d = 0; d < dim; ++d)
    voxel *= volume.spacing[d];
  for (const auto& [label, count] : voxel_counts(volume)) {
    if (!parameters.mesh_background && label == parameters.background_label)
      continue;
    EXPECT_TRUE(stats.materials.count(label)) << "label " << label << " vanished";
    if (count > 1000 && stats.materials.count(label))
      EXPECT_NEAR(stats.materials.at(label).volume / (double(count) * voxel), 1.0, tolerance)
          << "label " << label;
  }
  return mesh;
}

template <int dim>
std::size_t n_leaves_above_level_zero(const SimplexBuildStatistics& s) {
  std::size_t n = 0;
  for (std::size_t l = 1; l < s.leaves_per_level.size(); ++l)
    n += s.leaves_per_level[l];
  return n;
}

TEST(AdaptiveOctree, BalanceHoldsAfterRandomRefinement) {
  AdaptiveOctree<3> tree({37, 29, 45}, 4);
  std::mt19937 random(7);
  for (int round = 0; round < 4; ++round) {
    std::vector<char> marked(tree.n_leaves());
    for (auto& m : marked)
      m = random() % 7 == 0;
    tree.refine_marked(marked);
  }
  EXPECT_FALSE(tree.is_balanced()); // random marks break 2:1
  tree.balance(1, 2);
  EXPECT_TRUE(tree.is_balanced());
  // The leaves tile the domain: their volumes add up and every unit is found in its leaf.
  std::int64_t covered = 0;
  for (const auto& leaf : tree.leaves())
    covered += leaf.width() * leaf.width() * leaf.width();
  EXPECT_EQ(covered, 37 * 29 * 45);
  for (std::size_t i = 0; i < tree.n_leaves(); i += 13)
    EXPECT_EQ(tree.locate(tree.leaves()[i].anchor), i);
  EXPECT_EQ(tree.locate({37, 0, 0}), AdaptiveOctree<3>::none);
  // Every minimal edge has 3 or 4 leaves around it (checked by the dual as it builds).
  EXPECT_NO_THROW(OctreeDual<3>(tree, 2));
}

TEST(AdaptiveOctree, GradingWidensTheTransitions) {
  const auto refine_corner = [](AdaptiveOctree<3>& tree) {
    for (int k = 0; k < 4; ++k) {
      std::vector<char> marked(tree.n_leaves(), 0);
      marked[tree.locate({0, 0, 0})] = 1;
      tree.refine_marked(marked);
    }
  };
  AdaptiveOctree<3> plain({64, 64, 64}, 4), graded({64, 64, 64}, 4);
  refine_corner(plain);
  refine_corner(graded);
  plain.balance(1, 1);
  graded.balance(3, 1);
  EXPECT_TRUE(graded.is_balanced());
  EXPECT_GT(graded.n_leaves(), plain.n_leaves());
}

TEST(AdaptiveOctree, CoarseningMergesCompleteMarkedFamiliesOnly) {
  // 12 units: the root of level 3 is cut by the far faces, its level-2 children at 8 are cut too.
  AdaptiveOctree<3> tree({12, 12, 12}, 3);
  const std::size_t before = tree.n_leaves();
  std::vector<char> all(tree.n_leaves(), 1);
  tree.refine_marked(all);
  ASSERT_GT(tree.n_leaves(), before);
  // Everything marked, merges allowed: each complete family merges back, once.
  std::vector<char> marked(tree.n_leaves(), 1);
  const std::size_t merges = tree.coarsen_marked(marked, [](const auto&) { return true; });
  EXPECT_EQ(tree.n_leaves(), before);
  EXPECT_EQ(merges, before);
  // A family with one leaf unmarked, or refused by may_merge, stays.
  tree.refine_marked(std::vector<char>(tree.n_leaves(), 1));
  marked.assign(tree.n_leaves(), 1);
  marked[0] = 0;
  tree.coarsen_marked(marked, [](const auto& parent) { return parent.anchor[2] < 8; });
  std::size_t fine = 0;
  for (const auto& leaf : tree.leaves())
    fine += leaf.level == 1;
  EXPECT_GT(fine, 0u);
  for (const auto& leaf : tree.leaves()) // refused: every leaf at z >= 8 stays fine
    if (leaf.anchor[2] >= 8)
      EXPECT_LT(leaf.level, 2u);
}

TEST(AdaptiveOctree, SizeBoxIndexFindsWhatAPassOverTheBoxesFinds) {
  std::mt19937 random(3);
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<SizeBox> boxes;
  for (int b = 0; b < 2000; ++b) {
    SizeBox box;
    for (int d = 0; d < 3; ++d) {
      box.lower[d] = unit(random);
      box.upper[d] = box.lower[d] + 0.05 * unit(random);
    }
    box.size = unit(random);
    boxes.push_back(box);
  }
  boxes[7].upper[0] = std::numeric_limits<double>::infinity(); // unbounded along x
  const SizeBoxIndex<3> index(boxes);
  for (int q = 0; q < 500; ++q) {
    std::array<double, 3> lower, upper;
    for (int d = 0; d < 3; ++d) {
      lower[d] = 1.4 * unit(random) - 0.2; // also beyond the boxes
      upper[d] = lower[d] + 0.2 * unit(random);
    }
    double expected = std::numeric_limits<double>::infinity();
    for (const auto& b : boxes) {
      bool meets = true;
      for (int d = 0; d < 3; ++d)
        meets = meets && lower[d] <= b.upper[d] && upper[d] >= b.lower[d];
      if (meets)
        expected = std::min(expected, b.size);
    }
    ASSERT_EQ(index.smallest_size(lower, upper), expected) << "query " << q;
  }
}

TEST(AdaptiveMesher, NestedSpheresConformAndKeepVolumes) {
  const auto volume = phantoms::nested_spheres<3>(64);
  SimplexBuildStatistics s;
  const auto mesh = expect_valid_adaptive_mesh(volume, adaptive(), 0.01, &s);
  const auto stats = compute_statistics(mesh);
  const double core = phantoms::ball_measure<3>(0.25);
  const double shell = phantoms::ball_measure<3>(0.40) - core;
  EXPECT_NEAR(stats.materials.at(1).volume / core, 1.0, 0.01);
  EXPECT_NEAR(stats.materials.at(2).volume / shell, 1.0, 0.01);
  EXPECT_GT(n_leaves_above_level_zero<3>(s), 0u);
  // Coarse leaves inside: far fewer tets than the uniform mesh at the voxel size.
  const auto uniform = mesh_simplices<3>(volume, MeshingParameters{});
  EXPECT_LT(mesh.n_cells(), uniform.n_cells() / 2);
}

// Coarse leaves on curved interfaces cut chords through them; the volume matching gives the
// volume back by moving only vertices between two sides, by less than a quarter of an edge.
template <int dim>
void expect_volumes_matched(const LabelVolume<dim>& volume, MeshingParameters p) {
  p.adaptivity.interface_flatness = 1;
  p.adaptivity.match_volumes = false;
  const auto unmatched = mesh_simplices<dim>(volume, p);
  p.adaptivity.match_volumes = true;
  SimplexBuildStatistics s;
  const auto matched = expect_valid_adaptive_mesh(volume, p, 1e-6, &s);
  ASSERT_TRUE(s.volume_matching);
  ASSERT_EQ(matched.cells, unmatched.cells);
  // The unmatched mesh was off by what the matching reports, and by more than 1e-4.
  double voxel = 1;
  for (int d = 0; d < dim; ++d)
    voxel *= volume.spacing[d];
  const auto before = compute_statistics(unmatched);
  double largest = 0;
  for (const auto& [label, count] : voxel_counts(volume))
    if (before.materials.count(label))
      largest = std::max(largest,
                         std::abs(before.materials.at(label).volume / (double(count) * voxel) - 1));
  EXPECT_NEAR(s.volume_matching->largest_error_before, largest, 1e-12);
  EXPECT_GT(largest, 1e-4);
  EXPECT_LT(s.volume_matching->largest_error_after, 1e-6);
  EXPECT_LE(s.volume_matching->largest_relative_move, 0.25);
  // Only vertices between exactly two sides (two materials, or one and the outside) moved.
  std::vector<std::set<Label>> sides(matched.n_vertices());
  for (std::size_t c = 0; c < matched.n_cells(); ++c)
    for (const auto v : matched.cells[c])
      sides[v].insert(matched.materials[c]);
  std::vector<char> on_surface(matched.n_vertices(), 0), on_box(matched.n_vertices(), 0);
  for (std::size_t f = 0; f < matched.boundary_facets.size(); ++f)
    for (const auto v : matched.boundary_facets[f])
      (matched.boundary_ids[f] == label_surface_boundary_id ? on_surface : on_box)[v] = 1;
  std::size_t moved = 0;
  for (std::size_t v = 0; v < matched.n_vertices(); ++v)
    if (matched.vertices[v] != unmatched.vertices[v]) {
      ++moved;
      EXPECT_FALSE(on_box[v]);
      EXPECT_EQ(sides[v].size() + on_surface[v], 2u) << "vertex " << v;
    }
  EXPECT_GT(moved, 0u);
}

TEST(AdaptiveMesher, VolumeMatchingRestoresVoxelVolumesOnCoarseInterfaces) {
  expect_volumes_matched(phantoms::nested_spheres<3>(48), adaptive(2));
  expect_volumes_matched(phantoms::voronoi_polycrystal(40, 10, 5), adaptive(2));
  expect_volumes_matched(phantoms::nested_spheres<2>(96), adaptive(2));
}

TEST(AdaptiveMesher, SoftSegmentationsKeepTheirFractionVolumesOnCoarseLeaves) {
  // A soft segmentation's volumes are the sums of its fractions (here the exact ball fractions
  // of each voxel): on coarse interface leaves (flat enough for the label test) and on leaves of
  // 4 voxels everywhere, the matching brings each material to them, as voxel counts for a label
  // map. Before it did so, the core of the 24^3 spheres came out 12% small on coarse leaves.
  const std::size_t n = 24;
  const auto volume = phantoms::nested_spheres<3>(n, 0.25, 0.4, true);
  const double exact[3] = {0, phantoms::ball_measure<3>(0.25),
                           phantoms::ball_measure<3>(0.4) - phantoms::ball_measure<3>(0.25)};
  for (const double leaves : {0.0, 4.0}) {
    auto p = adaptive();
    p.adaptivity.max_size = 4.0 / n;
    if (leaves > 0)
      p.adaptivity.min_size = p.adaptivity.interface_size = leaves / n;
    SimplexBuildStatistics s;
    const auto mesh = mesh_simplices<3>(volume, p, nullptr, &s);
    EXPECT_TRUE(check_conformity(mesh).ok());
    ASSERT_TRUE(s.volume_matching);
    const auto stats = compute_statistics(mesh);
    for (const Label l : {1, 2})
      EXPECT_NEAR(stats.materials.at(l).volume / exact[l], 1.0, 1e-3)
          << "label " << int(l) << ", leaves " << leaves;
  }
}

TEST(AdaptiveMesher, UniformTreeGivesTheUniformMesh) {
  // With the coarsest size at the finest, the adaptive tree is the uniform lattice: the same
  // number of tets and the same volumes as the uniform builder.
  const auto volume = phantoms::nested_spheres<3>(32);
  auto p = adaptive();
  p.adaptivity.max_size = 1.0 / 32;
  p.adaptivity.match_volumes = false; // the uniform builder keeps its minimizers where they are
  const auto adaptive_mesh = mesh_simplices<3>(volume, p);
  const auto uniform_mesh = mesh_simplices<3>(volume, MeshingParameters{});
  EXPECT_EQ(adaptive_mesh.n_cells(), uniform_mesh.n_cells());
  const auto a = compute_statistics(adaptive_mesh);
  const auto u = compute_statistics(uniform_mesh);
  for (const auto& [label, material] : u.materials)
    EXPECT_NEAR(a.materials.at(label).volume, material.volume, 1e-9 * material.volume);
}

TEST(AdaptiveMesher, PhantomsConformAcrossLevels) {
  expect_valid_adaptive_mesh(phantoms::four_materials_along_line(40), adaptive());
  expect_valid_adaptive_mesh(phantoms::voronoi_polycrystal(40, 12, 3), adaptive(), 0.02);
  expect_valid_adaptive_mesh(phantoms::thin_sheets(40), adaptive(), 0.02);
  expect_valid_adaptive_mesh(phantoms::islands(40, 5), adaptive());
  expect_valid_adaptive_mesh(phantoms::touching_box(40), adaptive());
  auto background = adaptive();
  background.mesh_background = true;
  expect_valid_adaptive_mesh(phantoms::random_noise<3>(24, 4, 9), background, 0.05);
}

// Interface leaves coarser than the finest ones: where a coarse leaf's edge is split by a finer
// leaf's corner whose label is not meshed, the two halves of the edge share three coarse cells,
// and their diagonals must not both give the triangle of those three (it would be a base facet
// twice: an interior facet listed as boundary).
TEST(AdaptiveMesher, CoarseInterfaceLeavesBesideFinerOnesConform) {
  for (const std::uint32_t seed : {1u, 2u, 3u}) {
    const auto volume = phantoms::random_noise<3>(20, 3, seed);
    auto p = adaptive();
    p.adaptivity.interface_size = 2.0 / 20;
    p.adaptivity.max_size = 8.0 / 20;
    expect_valid_adaptive_mesh(volume, p, 0.05);
  }
}

// The pipeline as the CLI runs it (volume matching, improvement, meshing again around elements
// left below the floors) on every phantom: the floors across level changes, volumes within 1%
// of the voxels, every piece kept, and the same mesh on 1 and 3 threads.
TEST(AdaptiveMesher, PhantomsAfterTheImprovementMeetTheFloorsOnAnyThreadCount) {
  auto background = adaptive();
  background.mesh_background = true;
  const std::vector<std::pair<LabelVolume<3>, MeshingParameters>> cases = {
      {phantoms::nested_spheres<3>(48), adaptive()},
      {phantoms::four_materials_along_line(40), adaptive()},
      {phantoms::voronoi_polycrystal(40, 12, 3), adaptive()},
      {phantoms::thin_sheets(40), adaptive()},
      {phantoms::islands(40, 5), adaptive()},
      {phantoms::touching_box(40), adaptive()},
      {phantoms::random_noise<3>(24, 4, 9), background}};
  for (const auto& [volume, meshing] : cases) {
    TetMeshParameters p;
    p.meshing = meshing;
    p.meshing.threads = 1;
    const auto one = make_tet_mesh(volume, p);
    p.meshing.threads = 3;
    const auto three = make_tet_mesh(volume, p);
    ASSERT_EQ(one.mesh.cells, three.mesh.cells);
    for (std::size_t v = 0; v < one.mesh.vertices.size(); ++v)
      ASSERT_EQ(one.mesh.vertices[v], three.mesh.vertices[v]);
    expect_quality_floors(one.mesh);
    const auto stats = compute_statistics(one.mesh);
    double voxel = 1;
    for (int d = 0; d < 3; ++d)
      voxel *= volume.spacing[d];
    for (const auto& [label, count] : voxel_counts(volume))
      if (count > 1000 && stats.materials.count(label))
        EXPECT_NEAR(stats.materials.at(label).volume / (double(count) * voxel), 1.0, 0.01)
            << "label " << label;
    for (const auto& [label, pieces] : one.report.pieces)
      EXPECT_EQ(pieces.in_mesh, pieces.in_image) << "label " << label;
  }
}

TEST(AdaptiveMesher, DeterministicForAnyThreadCount) {
  const auto volume = phantoms::voronoi_polycrystal(40, 10, 5);
  const auto one = mesh_simplices<3>(volume, adaptive(1));
  const auto three = mesh_simplices<3>(volume, adaptive(3));
  ASSERT_EQ(one.cells, three.cells);
  ASSERT_EQ(one.vertices.size(), three.vertices.size());
  for (std::size_t v = 0; v < one.vertices.size(); ++v)
    ASSERT_EQ(one.vertices[v], three.vertices[v]);
}

TEST(AdaptiveMesher, TrianglesConformAcrossLevels) {
  expect_valid_adaptive_mesh(phantoms::nested_spheres<2>(96), adaptive());
  expect_valid_adaptive_mesh(phantoms::four_materials_at_point(64), adaptive());
}

TEST(AdaptiveMesher, SizeCriteriaRefineWhereAsked) {
  const auto volume = phantoms::nested_spheres<3>(48);
  SimplexBuildStatistics plain, label, function, box;
  expect_valid_adaptive_mesh(volume, adaptive(), 0.01, &plain);
  auto p = adaptive();
  p.adaptivity.size_per_label[1] = 2.0 / 48; // the core at two voxels
  expect_valid_adaptive_mesh(volume, p, 0.01, &label);
  EXPECT_GT(label.leaves_per_level.at(1), plain.leaves_per_level.at(1));
  auto f = adaptive();
  f.adaptivity.size_function = [](const std::array<double, 3>& x) {
    return x[0] < 0.3 ? 1.0 / 48 : 1.0;
  };
  expect_valid_adaptive_mesh(volume, f, 0.01, &function);
  EXPECT_GT(function.leaves_per_level.at(0), 2 * plain.leaves_per_level.at(0));
  auto b = adaptive();
  b.adaptivity.boxes.push_back({{0.1, 0.1, 0.1}, {0.5, 0.5, 0.5}, 2.0 / 48});
  expect_valid_adaptive_mesh(volume, b, 0.01, &box);
  EXPECT_GT(box.leaves_per_level.at(1), plain.leaves_per_level.at(1));
  // A field of target sizes per cell of an earlier mesh: the cells of the plain mesh with x < 0.3
  // ask for one voxel, the others for 16 (the background meshed too, so the field covers the
  // box): refined as by the function asking the same.
  auto with_background = adaptive();
  with_background.mesh_background = true;
  const auto earlier = mesh_simplices<3>(volume, with_background);
  SimplexBuildStatistics field;
  auto e = adaptive();
  for (const auto& cell : earlier.cells) {
    SizeBox box;
    box.lower.fill(std::numeric_limits<double>::infinity());
    box.upper.fill(-std::numeric_limits<double>::infinity());
    for (const auto v : cell)
      for (int d = 0; d < 3; ++d) {
        box.lower[d] = std::min(box.lower[d], earlier.vertices[v][d]);
        box.upper[d] = std::max(box.upper[d], earlier.vertices[v][d]);
      }
    box.size = box.upper[0] < 0.3 ? 1.0 / 48 : 1.0;
    e.adaptivity.size_field.push_back(box);
  }
  expect_valid_adaptive_mesh(volume, e, 0.01, &field);
  EXPECT_GT(field.leaves_per_level.at(0), 2 * plain.leaves_per_level.at(0));
}

TEST(AdaptiveMesher, MarkedLeavesOfAGivenTreeAreRefinedAndMeshed) {
  // A solution-adaptive loop's step: the tree of the geometry, the leaves meeting a small box at
  // the centre of the core marked twice, balanced, and the same image meshed on it.
  const auto volume = phantoms::nested_spheres<3>(32);
  auto p = adaptive(2);
  p.adaptivity.min_size = 0.25 / 32; // leaves down to a quarter voxel may exist
  p.adaptivity.max_size = 8.0 / 32;
  auto octree = build_label_octree(volume, p);
  PhaseLog log;
  SimplexBuildStatistics before, after;
  const auto first = mesh_simplices_on_octree(volume, p, octree, log, before);
  const auto level_at_centre = [&] {
    return octree.tree.leaves()[octree.tree.locate({64, 64, 64})].level;
  };
  const unsigned int centre_before = level_at_centre();
  ASSERT_GE(centre_before, 2u);
  for (int round = 0; round < 2; ++round) {
    std::vector<char> marked(octree.tree.n_leaves(), 0);
    for (std::size_t l = 0; l < octree.tree.n_leaves(); ++l) {
      const auto& leaf = octree.tree.leaves()[l];
      bool meets = leaf.level > 0;
      for (int d = 0; d < 3; ++d) // units of a quarter voxel: the box [56, 72]^3 at the centre
        meets = meets && leaf.anchor[d] <= 72 && leaf.anchor[d] + leaf.width() >= 56;
      marked[l] = meets;
    }
    octree.tree.refine_marked(marked);
  }
  octree.tree.balance(1, 2);
  const auto second = mesh_simplices_on_octree(volume, p, octree, log, after);
  EXPECT_GT(second.n_cells(), first.n_cells());
  EXPECT_EQ(level_at_centre(), centre_before - 2);
  const auto conformity = check_conformity(second);
  EXPECT_TRUE(conformity.ok()) << conformity.summary();
  // The geometry stays the image's: the same materials and volumes (to the finer interface).
  const auto a = compute_statistics(first), b = compute_statistics(second);
  for (const auto& [label, material] : a.materials)
    EXPECT_NEAR(b.materials.at(label).volume / material.volume, 1.0, 0.01) << "label " << label;

  // A tree left unbalanced (one leaf three levels finer than its neighbours) is refused.
  auto unbalanced = build_label_octree(volume, p);
  for (int round = 0; round < 3; ++round) {
    std::vector<char> marked(unbalanced.tree.n_leaves(), 0);
    marked[unbalanced.tree.locate({64, 64, 64})] = 1;
    unbalanced.tree.refine_marked(marked);
  }
  ASSERT_FALSE(unbalanced.tree.is_balanced());
  EXPECT_THROW(mesh_simplices_on_octree(volume, p, unbalanced, log, after), Error);
}

TEST(AdaptiveMesher, LeavesBelowTheVoxelSize) {
  // A lattice twice finer than the voxels: interfaces stay where the voxels put them.
  const auto volume = phantoms::nested_spheres<3>(24);
  auto p = adaptive();
  p.adaptivity.min_size = 0.5 / 24;
  SimplexBuildStatistics s;
  expect_valid_adaptive_mesh(volume, p, 0.01, &s);
  EXPECT_EQ(s.finest_level, -1);
}

// The pieces of at least min_voxels voxels of labels 1 and 2 the mesh does not keep.
std::size_t missing_pieces(const LabelVolume<3>& volume, const TetMesh& mesh,
                           std::size_t min_voxels) {
  std::size_t missing = 0;
  for (const auto& [label, pieces] : count_label_pieces(volume, mesh, {1, 2}, min_voxels))
    missing += pieces.in_image - pieces.in_mesh;
  return missing;
}

// Islands of 1, 2 (a pair) and 8 (a 2x2x2 cube) voxels of label 1 in a block of label 2, far
// from each other and from the block's faces, in background 0.
LabelVolume<3> islands_of_three_sizes(std::size_t n) {
  auto volume = phantoms::nested_spheres<3>(n, 0.0, 0.0); // all background
  std::fill(volume.labels.begin(), volume.labels.end(), 0);
  const auto set = [&](std::ptrdiff_t i, std::ptrdiff_t j, std::ptrdiff_t k, Label l) {
    volume.labels[volume.linear_index({i, j, k})] = l;
  };
  const auto b = std::ptrdiff_t(n / 8), e = std::ptrdiff_t(n - n / 8);
  for (std::ptrdiff_t k = b; k < e; ++k)
    for (std::ptrdiff_t j = b; j < e; ++j)
      for (std::ptrdiff_t i = b; i < e; ++i)
        set(i, j, k, 2);
  std::mt19937 random(11);
  std::uniform_int_distribution<std::ptrdiff_t> position(b + 3, e - 5);
  for (int island = 0; island < 24; ++island) {
    const std::ptrdiff_t i = position(random), j = position(random), k = position(random);
    const int size = island % 3; // 1, 2 or 8 voxels
    set(i, j, k, 1);
    if (size >= 1)
      set(i + 1, j, k, 1);
    if (size == 2)
      for (int c = 0; c < 8; ++c)
        set(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1), 1);
  }
  return volume;
}

TEST(AdaptiveMesher, EveryPieceOfEveryLabelSurvivesCoarseInterfaces) {
  const auto volume = islands_of_three_sizes(64);
  const auto count_pieces = [&](Label l) { return label_components(volume).at(l).components; };
  ASSERT_GE(count_pieces(1), 18u); // a few islands may touch or overlap
  // At the voxel size every piece is kept anyway; with interfaces at 8 voxels the octree must
  // refine around the islands it would otherwise not sample.
  for (const double interface_voxels : {1.0, 8.0}) {
    auto p = adaptive(2);
    p.adaptivity.interface_size = interface_voxels / 64;
    SimplexBuildStatistics s;
    // Coarse interfaces trade volume for size: the block within 5% at 8 voxels.
    const auto mesh = expect_valid_adaptive_mesh(volume, p, interface_voxels > 1 ? 0.05 : 0.01, &s);
    EXPECT_EQ(missing_pieces(volume, mesh, 1), 0u) << "interfaces at " << interface_voxels;
    EXPECT_EQ(s.n_components_lost, 0u);
    if (interface_voxels > 1)
      EXPECT_GT(s.n_components_refined, 0u);
    // Without the guarantee, coarse interfaces lose islands: the criterion is what keeps them.
    p.adaptivity.min_component_voxels = 0;
    const auto unguarded = mesh_simplices<3>(volume, p);
    if (interface_voxels > 1)
      EXPECT_GT(missing_pieces(volume, unguarded, 1), 0u);
    // Pieces of fewer voxels than asked for may go; the 8-voxel islands stay.
    p.adaptivity.min_component_voxels = 8;
    EXPECT_EQ(missing_pieces(volume, mesh_simplices<3>(volume, p), 8), 0u);
  }
}

} // namespace
} // namespace labelmesh

namespace labelmesh {
namespace {

// A label map of the unit box sampled on voxels `ratio` times longer along z than across: the
// slices of a clinical CT or MRI.
LabelVolume<3> anisotropic_phantom(std::size_t n, std::size_t ratio,
                                   const std::function<Label(const Point<3>&)>& label) {
  LabelVolume<3> v;
  v.size = {n, n, n / ratio};
  v.spacing = {1.0 / double(n), 1.0 / double(n), double(ratio) / double(n)};
  for (int d = 0; d < 3; ++d)
    v.origin[d] = -0.5 + 0.5 * v.spacing[d];
  v.labels.resize(v.n_points());
  for (std::size_t p = 0; p < v.n_points(); ++p) {
    const std::array<std::size_t, 3> i{p % n, (p / n) % n, p / (n * n)};
    Point<3> x;
    for (int d = 0; d < 3; ++d)
      x[d] = v.origin[d] + double(i[d]) * v.spacing[d];
    v.labels[p] = label(x);
  }
  return v;
}

// Nested spheres, radii 0.25 and 0.4.
LabelVolume<3> anisotropic_spheres(std::size_t n, std::size_t ratio) {
  return anisotropic_phantom(n, ratio, [](const Point<3>& x) -> Label {
    const double r = x.norm();
    return r < 0.25 ? 1 : r < 0.4 ? 2 : 0;
  });
}

TEST(AdaptiveMesher, AnisotropicVoxelsGiveNearCubicLeavesAndSmoothSurfaces) {
  const auto volume = anisotropic_spheres(128, 8);
  const auto refinement = anisotropy_refinement(volume);
  EXPECT_EQ(refinement[2], 3);
  EXPECT_EQ(refinement[0], 0);
  auto p = adaptive(2);
  SimplexBuildStatistics s;
  const auto mesh = expect_valid_adaptive_mesh(volume, p, 0.02, &s);
  // The surfaces follow the spheres, not the 8-pixel steps between slices (measured: the inner
  // sphere's vertices 0.61 pixels from it (rms), at most 2.2; nearest-voxel labels 1.26 and 3.9).
  double worst_core = 0, worst_shell = 0, rms = 0;
  std::size_t n = 0;
  for (const auto& f : mesh.interface_facets)
    for (const auto v : f) {
      const double e = std::abs(mesh.vertices[v].norm() - 0.25) * 128;
      worst_core = std::max(worst_core, e);
      rms += e * e;
      ++n;
    }
  for (const auto& f : mesh.boundary_facets)
    for (const auto v : f)
      worst_shell = std::max(worst_shell, std::abs(mesh.vertices[v].norm() - 0.4) * 128);
  // Facet normals against the sphere's: steps between slices tilt them by up to 90 degrees.
  std::vector<double> angles;
  for (const auto& f : mesh.interface_facets) {
    const Point<3> a = mesh.vertices[f[0]], b = mesh.vertices[f[1]], c = mesh.vertices[f[2]];
    const Point<3> normal = (b - a).cross(c - a).normalized();
    const Point<3> radial = ((a + b + c) / 3).normalized();
    angles.push_back(std::acos(std::min(1.0, std::abs(normal.dot(radial)))) * 180 / M_PI);
  }
  std::sort(angles.begin(), angles.end());
  EXPECT_LT(angles[angles.size() / 2], 20.0); // nearest-voxel labels: 35 degrees
  EXPECT_LT(std::sqrt(rms / double(n)), 0.8); // pixels; nearest-voxel labels: 1.26
  EXPECT_LT(worst_core, 3.0);                 // half a slice is 4 pixels
  EXPECT_LT(worst_shell, 4.0);
  const auto stats = compute_statistics(mesh);
  EXPECT_NEAR(stats.materials.at(1).volume / phantoms::ball_measure<3>(0.25), 1.0, 0.02);
}

TEST(AdaptiveMesher, AnisotropicVoxelsMeetTheQualityFloorsAfterImprovement) {
  // Nested spheres, and an oblique sheet across the slices: three layers, the middle one 6
  // pixels thick, tilted 60 degrees to the slices (so that its sections in two slices overlap:
  // thinner sheets are not resolved by the image), and a block of a fourth label cut by them.
  const auto sheets = anisotropic_phantom(64, 8, [](const Point<3>& x) -> Label {
    const double s = x[2] * std::cos(M_PI / 3) + x[0] * std::sin(M_PI / 3);
    if (x.cwiseAbs().maxCoeff() < 0.2 && x[1] > 0)
      return 4;
    return s < -0.05 ? 1 : s < -0.05 + 6.0 / 64 ? 2 : 3;
  });
  SimplexBuildStatistics sheet_statistics;
  const auto sheet_mesh = expect_valid_adaptive_mesh(sheets, adaptive(2), 0.01, &sheet_statistics);
  // Every region within 1% of its voxels (above). Shape-based interpolation rounds the block's
  // edges where its faces end between two slices (-5% measured without it); the volume matching
  // gives that back over the block's faces. Without the matching the layers stay within 2%.
  auto unmatched = adaptive(2);
  unmatched.adaptivity.match_volumes = false;
  const auto sheet_volumes = compute_statistics(mesh_simplices<3>(sheets, unmatched));
  const auto sheet_voxels = voxel_counts(sheets);
  const double voxel = sheets.spacing[0] * sheets.spacing[1] * sheets.spacing[2];
  for (const Label l : {1, 2, 3})
    EXPECT_NEAR(sheet_volumes.materials.at(l).volume / (double(sheet_voxels.at(l)) * voxel), 1.0,
                0.02)
        << "label " << l;
  // The same mesh on any number of threads.
  const auto one = mesh_simplices<3>(sheets, adaptive(1));
  const auto three = mesh_simplices<3>(sheets, adaptive(3));
  ASSERT_EQ(one.cells, three.cells);
  for (std::size_t v = 0; v < one.vertices.size(); ++v)
    ASSERT_EQ(one.vertices[v], three.vertices[v]);

  for (const auto& volume : {anisotropic_spheres(64, 8), sheets}) {
    SimplexBuildStatistics s;
    auto mesh = mesh_simplices<3>(volume, adaptive(2), nullptr, &s);
    improve_as_the_cli_does(mesh, s);
    expect_quality_floors(mesh);
  }
}

} // namespace
} // namespace labelmesh
