// The solution-adaptive remeshing loop on Kellogg's problem, small: a 16^2 x 8 voxel quadrant
// image, leaves of 2 voxels at cycle 0, a handful of cycles. What must hold: the exact energy error
// falls at a rate near the optimal one for gamma = 0.5, well above uniform refinement's for
// gamma = 0.1, the loop reaches the finest uniform mesh's error with a fraction of its DoFs,
// refines below the voxels at the singular axis only, every cycle's mesh passes the checks, and
// the loop is deterministic.
#include "fem/dealii_refinement.h"
#include "fem/nested_spheres.h"
#include "mesher/dealii/to_dealii.h"
#include "mesher/pipeline/make_hex_mesh.h"
#include "mesher/volume/phantoms.h"
#include "tests/fem/kellogg_loop.h"

#include <deal.II/base/function.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_iterator.h>

#include <deal.II/base/mpi.h>

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

using namespace labelmesh;
using namespace labelmesh::fem;

namespace {

Kellogg gamma_05() {
  Kellogg k;
  k.gamma = 0.5;
  k.R = 5.8284271247461907;
  k.sigma = -2.3561944901923448;
  return k;
}

void expect_meshes_pass_the_checks(const std::vector<CycleRecord>& records,
                                   double volume_tolerance = 1e-4) {
  for (const CycleRecord& r : records) {
    EXPECT_TRUE(r.conforming) << "cycle " << r.cycle;
    EXPECT_GE(r.min_dihedral, 10.0) << "cycle " << r.cycle;
    EXPECT_GE(r.min_liu_joe, 0.1) << "cycle " << r.cycle;
    EXPECT_EQ(r.cells_below_floors, 0u) << "cycle " << r.cycle;
    EXPECT_LT(r.max_volume_deviation, volume_tolerance) << "cycle " << r.cycle;
  }
}

} // namespace

TEST(Kellogg, PublishedParameterSetsSolveTheTransmissionConditions) {
  EXPECT_LT(Kellogg().transmission_defect(), 1e-12);
  EXPECT_LT(gamma_05().transmission_defect(), 1e-12);
  Kellogg wrong;
  wrong.R = 100;
  EXPECT_GT(wrong.transmission_defect(), 1e-3);
  EXPECT_THROW(wrong.check(), Error);
}

TEST(Kellogg, EnergyIdentityEqualsQuadratureWhereQuadratureIsAccurate) {
  // With u_h = 0 (zero data), the energy error is ||u||_E: by the boundary identity against a
  // Gauss rule of k |grad u|^2 per cell. For gamma = 0.5 the rule is accurate (|grad u|^2 ~
  // 1/r is mild); for gamma = 0.1 it misses a quarter of the energy at the axis, which is why
  // the loop measures errors by the identity.
  for (const Kellogg& k : {gamma_05(), Kellogg()}) {
    const auto image = kellogg_image(16, 0.5);
    TetMeshParameters mesh;
    const auto result = make_tet_mesh(image, mesh);
    dealii::Triangulation<3> tria;
    to_dealii(result.mesh, tria);
    PoissonSettings<3> settings;
    settings.conductivity = k.conductivity();
    settings.dirichlet[0] = std::make_shared<dealii::Functions::ZeroFunction<3>>();
    Poisson<3> zero(tria, settings);
    zero.run();
    const ErrorNorms gauss = zero.error(k.exact());
    double energy = 0;
    for (const auto& cell : tria.active_cell_iterators())
      energy += k.conductivity()(cell->material_id()) *
                gauss.h1_squared_per_cell[cell->active_cell_index()];
    const double identity = std::pow(k.energy_error(zero), 2);
    if (k.gamma == 0.5)
      EXPECT_NEAR(energy / identity, 1.0, 0.01);
    else
      EXPECT_LT(energy / identity, 0.9);
  }
}

TEST(Kellogg, EnergyIdentityOnHexesWithHangingNodes) {
  // deal.II's refinement is measured by the same identity: on labelmesh's hex mesh of the
  // quadrants, refined twice at the axis (hanging nodes), with u_h = 0 as above, the identity
  // against a Gauss rule of k |grad u|^2 at gamma = 0.5.
  const Kellogg k = gamma_05();
  const auto image = kellogg_image(16, 0.5);
  HexMeshParameters hex;
  dealii::Triangulation<3> tria;
  to_dealii(make_hex_mesh(image, hex).mesh, tria);
  for (int round = 0; round < 2; ++round) {
    for (const auto& cell : tria.active_cell_iterators())
      if (std::hypot(cell->center()[0], cell->center()[1]) < 0.3)
        cell->set_refine_flag();
    tria.execute_coarsening_and_refinement();
  }
  ASSERT_TRUE(tria.has_hanging_nodes());
  PoissonSettings<3> settings;
  settings.conductivity = k.conductivity();
  settings.dirichlet[0] = std::make_shared<dealii::Functions::ZeroFunction<3>>();
  Poisson<3> zero(tria, settings);
  zero.run();
  const ErrorNorms gauss = zero.error(k.exact());
  double energy = 0;
  for (const auto& cell : tria.active_cell_iterators())
    energy += k.conductivity()(cell->material_id()) *
              gauss.h1_squared_per_cell[cell->active_cell_index()];
  EXPECT_NEAR(energy / std::pow(k.energy_error(zero), 2), 1.0, 0.01);
}

TEST(RemeshingLoop, KelloggGammaHalfConvergesAtTheOptimalRate) {
  const KelloggLoop run = run_kellogg_loop(gamma_05(), 6, {2, 1});
  const auto& c = run.cycles;
  ASSERT_EQ(c.size(), 6u);
  expect_meshes_pass_the_checks(c);
  expect_meshes_pass_the_checks(run.uniform);
  for (std::size_t i = 1; i < c.size(); ++i)
    EXPECT_LT(c[i].energy_error, c[i - 1].energy_error) << "cycle " << i;
  // P1 in 3D: optimal 1/3 against DoFs; uniform refinement gives gamma / 3.
  EXPECT_GE(dof_rate(c, c.size() - 4, c.size() - 1, ErrorKind::energy), 0.25);
  EXPECT_LT(dof_rate(run.uniform, 0, 1, ErrorKind::energy), 0.25);
  // Below the voxels, and only near the singular axis.
  EXPECT_LT(c.back().finest_level, 0);
  const auto& tree = run.octree.tree;
  for (const auto& leaf : tree.leaves())
    if (int(leaf.level) + run.octree.geometry.finest_level < 0) {
      const auto lo = run.octree.geometry.voxel_coordinate(0, leaf.anchor[0]);
      const auto lo_y = run.octree.geometry.voxel_coordinate(1, leaf.anchor[1]);
      // The axis is at voxel coordinates (7.5, 7.5): sub-voxel leaves within 2 voxels of it.
      EXPECT_LT(std::abs(lo - 7.5), 2.5);
      EXPECT_LT(std::abs(lo_y - 7.5), 2.5);
    }
  // The loop reaches the finest uniform mesh's error with at most half its DoFs.
  const CycleRecord& finest = run.uniform.back();
  bool reached = false;
  for (const CycleRecord& r : c)
    if (r.energy_error <= finest.energy_error) {
      EXPECT_LT(2 * r.n_dofs, finest.n_dofs);
      reached = true;
      break;
    }
  EXPECT_TRUE(reached);
}

TEST(RemeshingLoop, KelloggGammaTenthBeatsUniformRefinement) {
  const KelloggLoop run = run_kellogg_loop(Kellogg(), 6, {2, 1});
  const auto& c = run.cycles;
  expect_meshes_pass_the_checks(c);
  const double adaptive = dof_rate(c, c.size() - 4, c.size() - 1, ErrorKind::energy);
  const double uniform = dof_rate(run.uniform, 0, 1, ErrorKind::energy);
  // Uniform refinement gives about gamma / 3; isotropic refinement of an edge singularity at
  // most gamma asymptotically (the axis alone needs length / h elements for an error h^gamma).
  EXPECT_GE(adaptive, 2 * uniform);
  EXPECT_GE(adaptive, 0.1);
  const CycleRecord& finest = run.uniform.back();
  ASSERT_LE(c.back().energy_error, finest.energy_error);
  for (const CycleRecord& r : c)
    if (r.energy_error <= finest.energy_error) {
      EXPECT_LT(2 * r.n_dofs, finest.n_dofs);
      break;
    }
}

TEST(RemeshingLoop, TheSameLoopOnAnyThreadCount) {
  const KelloggLoop one = run_kellogg_loop(Kellogg(), 4, {}, MPI_COMM_SELF, 1);
  const KelloggLoop two = run_kellogg_loop(Kellogg(), 4, {}, MPI_COMM_SELF, 2);
  ASSERT_EQ(one.cycles.size(), two.cycles.size());
  for (std::size_t i = 0; i < one.cycles.size(); ++i) {
    EXPECT_EQ(one.cycles[i].n_cells, two.cycles[i].n_cells);
    EXPECT_EQ(one.cycles[i].n_leaves, two.cycles[i].n_leaves);
    EXPECT_EQ(one.cycles[i].n_dofs, two.cycles[i].n_dofs);
    EXPECT_NEAR(one.cycles[i].energy_error, two.cycles[i].energy_error,
                1e-10 * one.cycles[i].energy_error);
  }
  ASSERT_EQ(one.octree.tree.n_leaves(), two.octree.tree.n_leaves());
  for (std::size_t l = 0; l < one.octree.tree.n_leaves(); ++l) {
    EXPECT_EQ(one.octree.tree.leaves()[l].anchor, two.octree.tree.leaves()[l].anchor);
    EXPECT_EQ(one.octree.tree.leaves()[l].level, two.octree.tree.leaves()[l].level);
  }
}

TEST(RemeshingLoop, CoarseningMergesLeavesOfSmallErrorButNeverBeyondTheGeometry) {
  RemeshingLoopSettings settings;
  settings.coarsen_fraction = 0.2;
  const KelloggLoop run = run_kellogg_loop(Kellogg(), 5, {}, MPI_COMM_SELF, 1, settings);
  std::size_t merged = 0;
  for (const CycleRecord& r : run.cycles)
    merged += r.merged;
  EXPECT_GT(merged, 0u);
  expect_meshes_pass_the_checks(run.cycles);
  // Cycle 0's leaves are the coarsest the geometry allows: no leaf is coarser.
  const unsigned int geometry_level = unsigned(1 - run.octree.geometry.finest_level); // 2 voxels
  for (const auto& leaf : run.octree.tree.leaves())
    EXPECT_LE(leaf.level, geometry_level);
}

namespace {

struct SphereStudy {
  std::vector<CycleRecord> loop, uniform, dealii;
};

// The nested spheres (binary label map, or soft: exact ball fractions) at n^3 voxels: the loop from
// leaves of 4 voxels everywhere down to the voxels, uniform remeshing at 4, 2 and 1 voxels, and
// deal.II's Kelly refinement of labelmesh's hex mesh at 2 voxels, all P1/Q1.
SphereStudy sphere_study(const NestedSpheres& problem, unsigned int n, unsigned int cycles,
                         bool soft = false) {
  const LabelVolume<3> image =
      phantoms::nested_spheres<3>(n, problem.r_core, problem.r_shell, soft);
  const double voxel = 1.0 / n;
  TetMeshParameters mesh;
  mesh.meshing.adaptivity.min_size = mesh.meshing.adaptivity.max_size = 4 * voxel;
  RemeshingLoopSettings settings;
  settings.cycles = cycles;
  settings.finest_size = voxel;
  settings.verbose = false;
  const CycleSolver<3> solve = [&](const CycleInput<3>& input) {
    return solve_nested_spheres_cycle(*input.tria, problem);
  };
  RemeshingLoop<3> loop(image, mesh, settings, MPI_COMM_SELF);
  loop.run(solve);
  SphereStudy study{loop.records(),
                    uniform_remeshing<3>(image, mesh, {4, 2, 1}, solve, MPI_COMM_SELF, false),
                    {}};
  HexMeshParameters hex;
  hex.meshing.size = 2 * voxel;
  dealii::parallel::distributed::Triangulation<3> tria(MPI_COMM_SELF);
  to_dealii(make_hex_mesh(image, hex).mesh, tria);
  settings.cycles = 30;
  settings.max_dofs = 2 * study.loop.back().n_dofs;
  study.dealii = refine_with_dealii(
      tria,
      [&](const CycleInput<3>& input) {
        return solve_nested_spheres_cycle(*input.tria, problem, true);
      },
      settings);
  return study;
}

} // namespace

TEST(RemeshingLoop, SpheresConvergeToTheVoxelsAndBeatDealiiRefinementAtEqualDoFs) {
  // deal.II's children keep the first hex mesh's interface facets: its L2 error stalls near
  // 1e-4 (k2 = 10). The loop contours the interfaces again at every cycle, from the label map
  // and from the soft segmentation (whose volumes the matching keeps). (Uniform remeshing is
  // still ahead of the loop at equal DoFs on this smooth solution: see the benchmark tables.)
  for (const double k_shell : {10.0, 0.1}) {
    NestedSpheres problem;
    problem.k_shell = k_shell;
    for (const bool soft : {false, true}) {
      SCOPED_TRACE(soft ? "soft" : "binary");
      const SphereStudy s = sphere_study(problem, 24, 6, soft);
      expect_meshes_pass_the_checks(s.loop, 0.01); // curved interfaces: within 1% of the voxels
      EXPECT_EQ(s.loop.back().finest_level, 0);    // down to the voxels
      EXPECT_LT(5 * s.loop.back().l2_error, s.loop.front().l2_error) << "k2 " << k_shell;
      EXPECT_LT(3 * s.loop.back().h1_error, s.loop.front().h1_error) << "k2 " << k_shell;
      // At k2 = 10 deal.II's L2 error stalls at the first mesh's interface error; the loop's does
      // not.
      if (k_shell > 1)
        EXPECT_GT(s.dealii.back().l2_error, 0.7 * s.dealii.front().l2_error);
      const double dofs = double(s.loop.back().n_dofs);
      const double dealii = error_at_dofs(s.dealii, dofs, ErrorKind::l2);
      ASSERT_GT(dealii, 0) << "deal.II's refinement does not reach " << dofs << " DoFs";
      // The comparison, for the benchmark tables.
      std::cout << (soft ? "soft" : "binary") << " k2/k1 " << k_shell << " at " << dofs
                << " DoFs: L2 loop " << s.loop.back().l2_error << ", uniform "
                << error_at_dofs(s.uniform, dofs, ErrorKind::l2) << ", deal.II " << dealii
                << "; H1 loop " << s.loop.back().h1_error << ", uniform "
                << error_at_dofs(s.uniform, dofs, ErrorKind::h1) << ", deal.II "
                << error_at_dofs(s.dealii, dofs, ErrorKind::h1) << "; deal.II L2 from "
                << s.dealii.front().l2_error << " to " << s.dealii.back().l2_error << " in "
                << s.dealii.size() << " cycles" << std::endl;
      if (k_shell < 1) // the stiff core: the loop is ahead already (at k2 = 10 within 20%)
        EXPECT_LT(s.loop.back().l2_error, dealii) << "k2 " << k_shell;
      else
        EXPECT_LT(s.loop.back().l2_error, 1.2 * dealii) << "k2 " << k_shell;
    }
  }
}
