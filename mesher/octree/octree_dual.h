// What the seed's edge-based elements are built from on an adaptive octree: the grid points
// (leaf corners), the dual cells (leaves, and ghost cells outside the domain), and the edge units.
//
// An edge unit is a minimal edge (between two grid points with none in between) or a half edge
// from a grid point on the domain boundary to the image box face. Its ring is the dual cells
// around it, counter-clockwise seen from +axis: 4 (or 3, where the edge lies inside a coarser
// leaf's face) in 3D, 2 in 2D. The ring's minimizers and each meshed end point form a pyramid
// (split into two tets) or a tet (seed paper, 4.3.1); with a 2:1-balanced tree every element
// face is shared by exactly two elements, so the mesh has no hanging vertex.
//
// A ghost cell belongs to a leaf touching the domain boundary and one pattern of sides it lies
// beyond (outside[d] = -1 or +1); it spans the leaf's extent along the other axes, and its
// minimizer is pinned to the image box face, which closes the mesh there.
#pragma once

#include "mesher/octree/adaptive_octree.h"

#include <vector>

namespace labelmesh {

template <int dim>
class OctreeDual {
public:
  using Coordinates = typename AdaptiveOctree<dim>::Coordinates;
  static constexpr std::uint32_t box_face = std::numeric_limits<std::uint32_t>::max();
  static constexpr int ring_size = 2 * (dim - 1);

  struct Cell {
    std::size_t leaf;
    std::array<std::int8_t, dim> outside{}; // per axis: -1 below, +1 above the domain, 0 inside

    bool is_ghost() const {
      for (const auto o : outside)
        if (o != 0)
          return true;
      return false;
    }
  };

  struct EdgeUnit {
    std::uint32_t low = box_face, high = box_face; // grid points; box_face for a half edge
    std::uint8_t axis = 0;
    std::uint8_t n_ring = 0;                     // distinct dual cells around the edge
    std::array<std::uint32_t, ring_size> ring{}; // counter-clockwise seen from +axis
    bool backward() const { return low == box_face; }
    bool is_half_edge() const { return low == box_face || high == box_face; }
  };

  OctreeDual(const AdaptiveOctree<dim>& tree, unsigned int threads);

  const std::vector<Coordinates>& points() const { return points_; }
  const std::vector<Cell>& cells() const { return cells_; }
  const std::vector<EdgeUnit>& units() const { return units_; }

  // Units whose ring holds dual cell c: units_of_cell(c) = [begin, end) into cell_units().
  std::pair<std::size_t, std::size_t> units_of_cell(std::size_t c) const {
    return {cell_unit_offsets_[c], cell_unit_offsets_[c + 1]};
  }
  const std::vector<std::uint32_t>& cell_units() const { return cell_units_; }

  std::size_t n_ghost_cells() const { return n_ghost_cells_; }

private:
  std::vector<Coordinates> points_; // sorted by z, then y, then x
  std::vector<Cell> cells_;
  std::vector<EdgeUnit> units_;
  std::vector<std::size_t> cell_unit_offsets_;
  std::vector<std::uint32_t> cell_units_;
  std::size_t n_ghost_cells_ = 0;
};

} // namespace labelmesh
