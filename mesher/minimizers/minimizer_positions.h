// Minimizer positions and their retreat towards the cell centres, for any set of cells.
//
// Element builders (tets, hexes) start from the QEF minimizers. Where an element gets too small or
// inverted they pull the minimizers involved halfway back to their cell centres, repeatedly: with
// every minimizer at its centre each element is a regular piece of the grid, so this terminates.
#pragma once

#include "mesher/core/parallel.h"
#include "mesher/core/types.h"

#include <cmath>
#include <cstdint>
#include <vector>

namespace labelmesh {

template <int dim>
class MinimizerPositions {
public:
  // Number of halvings after which a pulled minimizer snaps to its centre.
  static constexpr std::uint8_t max_pulls = 6;

  std::size_t n_cells() const { return centre_.size(); }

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
  // Whether the cell has Hermite data; one without lies inside one material, so its minimizer
  // may move anywhere in the cell without changing any material's shape.
  bool has_data(std::size_t s) const { return has_data_[s]; }

  // Puts a cell's minimizer at x (in its cell): for cells without Hermite data.
  void relocate(std::size_t s, const Point<dim>& x) {
    target_[s] = x;
    level_[s] = 0;
  }

  // Moves the minimizer halfway to its centre (to the centre after max_pulls halvings).
  void pull(std::size_t s) {
    level_[s] = level_[s] + 1 > max_pulls ? max_pulls + 1 : level_[s] + 1;
    pulled_[s] = 1;
  }

protected:
  // (threads: the new memory is first touched on that many threads.)
  void resize(std::size_t n, unsigned int threads = 1) {
    reserve_on_threads(target_, n, threads);
    reserve_on_threads(centre_, n, threads);
    reserve_on_threads(level_, n, threads);
    reserve_on_threads(pulled_, n, threads);
    reserve_on_threads(has_data_, n, threads);
    target_.assign(n, Point<dim>::Zero());
    centre_.assign(n, Point<dim>::Zero());
    level_.assign(n, 0);
    pulled_.assign(n, 0);
    has_data_.assign(n, 0);
  }
  // Cell s's centre and QEF minimizer; a cell without Hermite data sits at its centre.
  void set(std::size_t s, const Point<dim>& centre, const Point<dim>& target, bool has_data) {
    centre_[s] = centre;
    target_[s] = target;
    level_[s] = has_data ? 0 : max_pulls + 1;
    has_data_[s] = has_data;
  }

private:
  std::vector<Point<dim>> target_, centre_;
  std::vector<std::uint8_t> level_;
  std::vector<char> pulled_, has_data_;
};

} // namespace labelmesh
