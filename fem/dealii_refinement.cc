#include "fem/dealii_refinement.h"

#include "fem/mesh.h"

#include <deal.II/base/mpi.h>
#include <deal.II/distributed/grid_refinement.h>
#include <deal.II/numerics/vector_tools.h>

#include <cmath>
#include <iostream>

namespace labelmesh::fem {

std::vector<CycleRecord> refine_with_dealii(dealii::parallel::distributed::Triangulation<3>& tria,
                                            const CycleSolver<3>& solve,
                                            const RemeshingLoopSettings& settings) {
  std::vector<CycleRecord> records;
  for (unsigned int cycle = 0; cycle < settings.cycles; ++cycle) {
    CycleInput<3> input;
    input.cycle = cycle;
    input.tria = &tria;
    input.leaf_level.reinit(tria.n_active_cells());
    const CycleOutput out = solve(input);
    CycleRecord r;
    r.cycle = cycle;
    r.n_cells = n_global_cells(tria);
    record_solution(out, r);
    records.push_back(r);
    if (settings.verbose && dealii::Utilities::MPI::this_mpi_process(tria.get_communicator()) == 0)
      std::cout << "deal.II refinement " << cycle << ": " << r.n_cells << " cells, " << r.n_dofs
                << " DoFs, estimate " << r.estimate << std::endl;
    if (cycle + 1 == settings.cycles || r.n_dofs >= settings.max_dofs)
      break;
    if (settings.marking == LeafMarking::fixed_fraction)
      dealii::parallel::distributed::GridRefinement::refine_and_coarsen_fixed_fraction(
          tria, out.indicators, settings.refine_fraction, 0.0, dealii::VectorTools::L2_norm);
    else
      dealii::parallel::distributed::GridRefinement::refine_and_coarsen_fixed_number(
          tria, out.indicators, settings.refine_fraction, 0.0);
    tria.execute_coarsening_and_refinement();
  }
  return records;
}

double error_at_dofs(const std::vector<CycleRecord>& records, double n_dofs, ErrorKind kind) {
  const auto error = [kind](const CycleRecord& r) {
    return kind == ErrorKind::l2       ? r.l2_error
           : kind == ErrorKind::h1     ? r.h1_error
           : kind == ErrorKind::energy ? r.energy_error
                                       : r.estimate;
  };
  for (std::size_t i = 0; i + 1 < records.size(); ++i) {
    const double n0 = double(records[i].n_dofs), n1 = double(records[i + 1].n_dofs);
    if (n_dofs >= std::min(n0, n1) && n_dofs <= std::max(n0, n1) && n0 != n1) {
      const double t = std::log(n_dofs / n0) / std::log(n1 / n0);
      return std::exp((1 - t) * std::log(error(records[i])) + t * std::log(error(records[i + 1])));
    }
  }
  return -1;
}

} // namespace labelmesh::fem
