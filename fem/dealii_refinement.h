// deal.II's own adaptive refinement, the reference the remeshing loop is compared with: the
// cells of a first (hex) mesh are split in place, with hanging nodes, where the indicators ask,
// as in deal.II's step-6 and step-40. A child of a cell on a curved interface keeps its
// parent's flat facet, so the interfaces stay where the first mesh put them; the remeshing
// loop contours them from the image at every cycle.
#pragma once

#include "fem/remeshing_loop.h"

#include <deal.II/distributed/tria.h>

#include <vector>

namespace labelmesh::fem {

// Solves on tria, marks the cells holding settings.refine_fraction of the squared indicators
// (parallel::distributed::GridRefinement, fixed fraction; or that fraction of the cells with
// fixed number), refines, and again, for settings.cycles cycles or until settings.max_dofs.
// The records have the cycle, cells, DoFs, estimate and errors (the mesh fields are zero).
std::vector<CycleRecord> refine_with_dealii(dealii::parallel::distributed::Triangulation<3>& tria,
                                            const CycleSolver<3>& solve,
                                            const RemeshingLoopSettings& settings);

// The error of kind at n_dofs, interpolated log-log between the records that bracket it;
// negative if n_dofs is outside their range.
double error_at_dofs(const std::vector<CycleRecord>& records, double n_dofs, ErrorKind kind);

} // namespace labelmesh::fem
