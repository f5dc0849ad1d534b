// The signed measure of a simplex (area of a triangle, volume of a tetrahedron): positive for
// the orientation of SimplexMesh's cells.
#pragma once

#include "mesher/core/types.h"

#include <array>

namespace labelmesh {

template <int dim>
double simplex_measure(const std::array<Point<dim>, dim + 1>& x) {
  Matrix<dim> m;
  for (int d = 0; d < dim; ++d)
    m.col(d) = x[d + 1] - x[0];
  return m.determinant() / (dim == 3 ? 6.0 : 2.0);
}

} // namespace labelmesh
