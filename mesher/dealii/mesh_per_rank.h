// Meshing on MPI ranks: every rank meshes its own slab of the image's leaf lattice
// (elements/lattice_slab.h) and fills its part of a deal.II TriangulationDescription, its cells
// and one layer of ghost cells, for a parallel::fullydistributed::Triangulation. No rank holds
// the whole mesh at any time, and the cells are those of mesh_simplices on the whole image:
// the same vertices, cells, material and boundary ids, and coarse cell c is the whole mesh's
// cell c, on any number of ranks.
//
// Communication is small: a maximum of the repair rounds (for the report: a slab whose margin was
// too narrow for its repair meshes again with a wider one, on its own rank), the ranks' cell
// counts (coarse cell ids), and errors, so that bad input stops every rank with the same message.
//
// With improvement (tetrahedra), the image is cut into `slabs` slabs, each rank taking a
// contiguous group of them, and improve_in_slabs' two steps run per rank: its slabs, then the
// bands around its cuts; the band of a cut between two ranks is improved by the lower rank,
// which receives the upper rank's side of it and keeps the band. The mesh depends on the
// number of slabs, not on the number of ranks: any number of ranks up to `slabs` gives the same
// cells (same vertices, materials and boundary ids; numbered differently), and one rank gives
// improve_in_slabs on the whole mesh.
//
// Not per rank yet: the adaptive octree (throws Error for adaptive parameters).
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/improvement/tet/improve_in_slabs.h"
#include "mesher/improvement/tet/tet_improvement_parameters.h"
#include "mesher/report/phase_log.h"
#include "mesher/volume/label_volume.h"

#include <deal.II/distributed/fully_distributed_tria.h>

namespace labelmesh {

struct PerRankImprovement {
  bool improve = false; // raw elements without
  // length_scale 0: the leaf size. parameters.slabs: the slabs the image is cut into for the
  // improvement, at least the number of ranks; 0: one per rank (then the mesh depends on the
  // number of ranks).
  TetImprovementParameters parameters;
  unsigned int band_rings = default_band_rings; // improve_in_slabs.h
};

struct PerRankMeshReport {
  LatticeSlab slab;               // this rank's layers, with the margin finally used
  std::size_t owned_cells = 0;    // this rank's
  std::size_t ghost_cells = 0;    // this rank's
  std::size_t global_cells = 0;   // all ranks'
  unsigned int repair_rounds = 0; // the most of any rank
  unsigned int attempts = 0;      // this rank's meshings of its slabs, with wider margins
  SimplexBuildStatistics build;   // this rank's (first) slab
  // With improvement: the slabs of the image, this rank's, and the reports of its slabs and
  // bands.
  std::size_t n_slabs = 0, first_slab = 0, end_slab = 0;
  std::vector<TetImprovementReport> improvements;
  // This rank's cells in the end (sums and extremes over ranks are the whole mesh's): the
  // smallest dihedral angle (degrees) and Liu-Joe ratio, and the cells with a dihedral angle
  // below 10 and 25 degrees (the floors: none below 10, at most 1% below 25).
  double min_dihedral = 180, min_liu_joe = 1;
  std::size_t cells_below_10 = 0, cells_below_25 = 0;
  // Meshing and improvement, up to the description of this rank's part for deal.II (not
  // counted, nor create_triangulation): seconds and the process's peak memory.
  double seconds_meshing = 0, peak_mib_meshing = 0;
};

// tria must be empty; its communicator's ranks all call this with the same volume and
// parameters.
template <int dim>
PerRankMeshReport mesh_per_rank(const LabelVolume<dim>& volume, const MeshingParameters& parameters,
                                dealii::parallel::fullydistributed::Triangulation<dim>& tria,
                                PhaseLog* log = nullptr,
                                const PerRankImprovement& improvement = {});

// The same, and the volume's voxels (labels and fractions; not its geometry) are freed as soon
// as they are not needed: raw, once the validity repair of the rank's slab has ended within its
// margin, so that the elements are emitted without them; improved, once the elements of the
// rank's slabs exist. The peaks (the elements, or the improvement, and deal.II's description)
// are then reached without the image.
template <int dim>
PerRankMeshReport mesh_per_rank(LabelVolume<dim>&& volume, const MeshingParameters& parameters,
                                dealii::parallel::fullydistributed::Triangulation<dim>& tria,
                                PhaseLog* log = nullptr,
                                const PerRankImprovement& improvement = {});

} // namespace labelmesh
