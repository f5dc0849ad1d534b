// The minimizers of all leaf cells (ghosts included), and their retreat towards the cell centres.
//
// Element builders (tets, hexes) start from the QEF minimizers. Where an element gets too small or
// inverted they pull the minimizers involved halfway back to their cell centres, repeatedly: with
// every minimizer at its centre each element is a regular piece of the grid, so this terminates.
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/hermite/hermite_data.h"
#include "mesher/minimizers/cell_minimizer.h"
#include "mesher/octree/leaf_lattice.h"

#include <cmath>
#include <vector>

namespace labelmesh {

template <int dim>
class LeafMinimizers {
public:
  // Number of halvings after which a pulled minimizer snaps to its centre.
  static constexpr std::uint8_t max_pulls = 6;

  LeafMinimizers(const LabelVolume<dim>& volume, const Octree<dim>& octree,
                 const LeafLattice<dim>& lattice, const HermiteData<dim>& hermite,
                 const MeshingParameters& parameters);

  std::size_t n_cells() const { return centre_.size(); }
  std::size_t n_boundary_cells() const { return n_boundary_cells_; }

  // Current position (aligned world coordinates) of cell s's minimizer.
  Point<dim> position(std::size_t s) const {
    const std::uint8_t k = level_[s];
    if (k == 0)
      return target_[s];
    if (k > max_pulls)
      return centre_[s];
    return centre_[s] + std::ldexp(1.0, -int(k)) * (target_[s] - centre_[s]);
  }
  const Point<dim>& centre(std::size_t s) const { return centre_[s]; }
  const Point<dim>& target(std::size_t s) const { return target_[s]; }
  bool is_centred(std::size_t s) const { return level_[s] > max_pulls; }
  bool was_pulled(std::size_t s) const { return pulled_[s]; }

  // Moves the minimizer halfway to its centre (to the centre after max_pulls halvings).
  void pull(std::size_t s) {
    level_[s] = level_[s] + 1 > max_pulls ? max_pulls + 1 : level_[s] + 1;
    pulled_[s] = 1;
  }

  // The cell's extent and, for ghost cells, the box face its minimizer is pinned to.
  CellBox<dim> cell_box(std::size_t s) const;

private:
  const LabelVolume<dim>& volume_;
  const Octree<dim>& octree_;
  const LeafLattice<dim>& lattice_;
  std::vector<Point<dim>> target_, centre_;
  std::vector<std::uint8_t> level_;
  std::vector<char> pulled_;
  std::size_t n_boundary_cells_ = 0;
};

} // namespace labelmesh
