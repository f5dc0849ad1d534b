// The adaptive octree and the simplex meshes on it: 2:1 balance, conformity across level
// changes, volumes against voxel counts and analytic values, determinism, and the size criteria.
#include "mesher/elements/conformity.h"
#include "mesher/elements/mesh_statistics.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/octree/adaptive_octree.h"
#include "mesher/octree/build_octree.h"
#include "mesher/octree/octree_dual.h"
#include "mesher/volume/phantoms.h"

#include <gtest/gtest.h>

#include <map>
#include <random>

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

TEST(AdaptiveMesher, UniformTreeGivesTheUniformMesh) {
  // With the coarsest size at the finest, the adaptive tree is the uniform lattice: the same
  // number of tets and the same volumes as the uniform builder.
  const auto volume = phantoms::nested_spheres<3>(32);
  auto p = adaptive();
  p.adaptivity.max_size = 1.0 / 32;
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

} // namespace
} // namespace labelmesh
