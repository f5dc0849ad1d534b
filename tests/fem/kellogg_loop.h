// Kellogg's problem through the remeshing loop at test size (a 16^2 x 8 voxel quadrant image,
// leaves of 2 voxels at cycle 0, P1, CG + AMG), shared by the serial and the MPI tests.
#pragma once

#include "fem/kellogg.h"
#include "fem/poisson.h"
#include "fem/remeshing_loop.h"

#include <deal.II/base/mpi.h>

#include <vector>

namespace labelmesh::fem {

struct KelloggLoop {
  std::vector<CycleRecord> cycles, uniform;
  LabelOctree<3> octree;
};

inline KelloggLoop run_kellogg_loop(const Kellogg& kellogg, unsigned int cycles,
                                    const std::vector<double>& uniform_sizes,
                                    MPI_Comm comm = MPI_COMM_SELF, unsigned int threads = 1,
                                    RemeshingLoopSettings settings = {}) {
  const LabelVolume<3> image = kellogg_image(16, 1.0);
  TetMeshParameters mesh;
  mesh.meshing.threads = threads;
  mesh.meshing.adaptivity.min_size = mesh.meshing.adaptivity.max_size = 0.25;
  settings.cycles = cycles;
  settings.verbose = false;
  PoissonSettings<3> poisson;
  poisson.conductivity = kellogg.conductivity();
  for (dealii::types::boundary_id id = 0; id < 4; ++id)
    poisson.dirichlet[id] = kellogg.boundary_values();
  const CycleSolver<3> solve = [&](const CycleInput<3>& input) {
    Poisson<3> problem(*input.tria, poisson);
    problem.run();
    CycleOutput out;
    out.n_dofs = problem.n_dofs();
    out.indicators = problem.flux_jump_indicators();
    out.estimate = std::sqrt(
        dealii::Utilities::MPI::sum(double(out.indicators.norm_sqr()), problem.communicator()));
    out.energy_error = kellogg.energy_error(problem);
    return out;
  };
  RemeshingLoop<3> loop(image, mesh, settings, comm);
  loop.run(solve);
  KelloggLoop result{loop.records(), {}, loop.octree()};
  if (!uniform_sizes.empty())
    result.uniform = uniform_remeshing<3>(image, mesh, uniform_sizes, solve, comm, false);
  return result;
}

} // namespace labelmesh::fem
