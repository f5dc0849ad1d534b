// A leaf edge whose two end points carry different labels, with the Hermite data of the
// interface that crosses it.
#pragma once

#include "mesher/core/types.h"

namespace labelmesh {

template <int dim>
struct MaterialChangeEdge {
  std::size_t point;   // linear index of the lower end point in the leaf lattice
  int axis;            // the edge runs from `point` one leaf step along `axis`
  Label lower, upper;  // labels at the lower and the upper end point
  Point<dim> position; // interface point, aligned world coordinates (index * spacing)
  Point<dim> normal;   // unit normal, from `lower`'s material towards `upper`'s

  std::size_t key() const { return point * dim + static_cast<std::size_t>(axis); }
};

} // namespace labelmesh
