// The minimizers of all cells of the uniform leaf lattice (ghosts included).
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/hermite/hermite_data.h"
#include "mesher/minimizers/cell_minimizer.h"
#include "mesher/minimizers/minimizer_positions.h"
#include "mesher/octree/leaf_lattice.h"

#include <cmath>
#include <vector>

namespace labelmesh {

template <int dim>
class LeafMinimizers : public MinimizerPositions<dim> {
public:
  LeafMinimizers(const LabelVolume<dim>& volume, const Octree<dim>& octree,
                 const LeafLattice<dim>& lattice, const HermiteData<dim>& hermite,
                 const MeshingParameters& parameters);

  std::size_t n_boundary_cells() const { return n_boundary_cells_; }

  // The cell's extent and, for ghost cells, the box face its minimizer is pinned to.
  CellBox<dim> cell_box(std::size_t s) const;

private:
  const LabelVolume<dim>& volume_;
  const Octree<dim>& octree_;
  const LeafLattice<dim>& lattice_;
  std::size_t n_boundary_cells_ = 0;
};

} // namespace labelmesh
