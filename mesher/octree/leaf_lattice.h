// Index arithmetic of the uniform leaf level: grid points (the leaves' corners) and leaf cells,
// ghosts included. Cell storage indices are offset by one, so the ghost cell before grid point 0
// has index 0 and the one after the last grid point has index n_points.
#pragma once

#include "mesher/octree/octree.h"

namespace labelmesh {

template <int dim>
struct LeafLattice {
  using Index = std::ptrdiff_t;

  std::array<std::size_t, dim> n_points, n_cells;
  std::array<std::size_t, dim> point_stride, cell_stride;
  std::size_t total_points = 1, total_cells = 1;

  explicit LeafLattice(const Octree<dim>& octree) {
    n_points = octree.n_points();
    n_cells = octree.n_cells_with_ghosts();
    for (int d = 0; d < dim; ++d) {
      point_stride[d] = total_points;
      cell_stride[d] = total_cells;
      total_points *= n_points[d];
      total_cells *= n_cells[d];
    }
  }
  std::array<Index, dim> point_index(std::size_t p) const {
    std::array<Index, dim> i;
    for (int d = 0; d < dim; ++d)
      i[d] = static_cast<Index>((p / point_stride[d]) % n_points[d]);
    return i;
  }
  std::array<Index, dim> cell_index(std::size_t s) const {
    std::array<Index, dim> i;
    for (int d = 0; d < dim; ++d)
      i[d] = static_cast<Index>((s / cell_stride[d]) % n_cells[d]);
    return i;
  }
  std::size_t point(const std::array<Index, dim>& i) const {
    std::size_t p = 0;
    for (int d = 0; d < dim; ++d)
      p += static_cast<std::size_t>(i[d]) * point_stride[d];
    return p;
  }
  // Storage index of the cell whose (ghost-offset) index is s.
  std::size_t cell(const std::array<Index, dim>& s) const {
    std::size_t c = 0;
    for (int d = 0; d < dim; ++d)
      c += static_cast<std::size_t>(s[d]) * cell_stride[d];
    return c;
  }
};

} // namespace labelmesh
