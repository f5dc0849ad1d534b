// Meshing on MPI ranks: every rank meshes its own slab of the image's leaf lattice
// (elements/lattice_slab.h) and fills its part of a deal.II TriangulationDescription, its cells
// and one layer of ghost cells, for a parallel::fullydistributed::Triangulation. No rank holds
// the whole mesh at any time, and the cells are those of mesh_simplices on the whole image:
// the same vertices, cells, material and boundary ids, and coarse cell c is the whole mesh's
// cell c, on any number of ranks.
//
// Communication is small: a maximum of the repair rounds (a slab whose margin was too narrow
// meshes again with a wider one, on all ranks), the ranks' cell counts (coarse cell ids), and
// errors, so that bad input stops every rank with the same message.
//
// Not yet per rank: the tet improvement and the adaptive octree (both need all of the mesh
// today), so the elements are the raw ones; throws Error for adaptive parameters.
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/report/phase_log.h"
#include "mesher/volume/label_volume.h"

#include <deal.II/distributed/fully_distributed_tria.h>

namespace labelmesh {

struct PerRankMeshReport {
  LatticeSlab slab;               // this rank's layers, with the margin finally used
  std::size_t owned_cells = 0;    // this rank's
  std::size_t ghost_cells = 0;    // this rank's
  std::size_t global_cells = 0;   // all ranks'
  unsigned int repair_rounds = 0; // the most of any rank
  unsigned int attempts = 0;      // meshings, with wider margins after the first
  SimplexBuildStatistics build;   // this rank's slab
};

// tria must be empty; its communicator's ranks all call this with the same volume and
// parameters.
template <int dim>
PerRankMeshReport mesh_per_rank(const LabelVolume<dim>& volume, const MeshingParameters& parameters,
                                dealii::parallel::fullydistributed::Triangulation<dim>& tria,
                                PhaseLog* log = nullptr);

} // namespace labelmesh
