// The uniform octree (quadtree in 2D) over the grid of voxel centres: all leaves at one level.
//
// A cell of level l spans 2^l voxel spacings. The leaves are implicit, the cells between the
// leaf-level grid points (a list of them would take 32 bytes a voxel at the voxel size); trees of
// several levels are adaptive_octree.h's. The mesh's grid points are the corners of the leaves.
//
// Around the image the octree has one layer of ghost cells: a ghost cell reaches from the outermost
// grid points to the image box face, and its minimizer is pinned to that face. That is how the box
// is closed: the boundary facets of the mesh lie exactly on the box faces.
#pragma once

#include "mesher/core/types.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace labelmesh {

template <int dim>
class Octree {
public:
  using GridIndex = std::array<std::ptrdiff_t, dim>;

  // A uniform octree whose leaves all have the given level, over a voxel grid of the given size.
  // Grid points of the leaf level are voxel centres offset[d] + i * 2^level. The offset centres
  // the leaf lattice in the image, so that the ghost cells at both ends are about half a leaf
  // thick.
  Octree(const std::array<std::size_t, dim>& voxels, unsigned int leaf_level) : level_(leaf_level) {
    const std::ptrdiff_t stride = std::ptrdiff_t(1) << leaf_level;
    for (int d = 0; d < dim; ++d) {
      const auto n = static_cast<std::ptrdiff_t>(voxels[d]);
      std::ptrdiff_t points = std::max<std::ptrdiff_t>(1, std::llround(double(n) / stride));
      while (points > 1 && (points - 1) * stride > n - 1)
        --points;
      n_points_[d] = static_cast<std::size_t>(points);
      offset_[d] = (n - 1 - (points - 1) * stride) / 2;
      voxels_[d] = voxels[d];
    }
  }

  unsigned int leaf_level() const { return level_; }
  std::ptrdiff_t stride() const { return std::ptrdiff_t(1) << level_; }
  // Leaf-level grid points per axis, and the voxel index of grid point 0.
  const std::array<std::size_t, dim>& n_points() const { return n_points_; }
  const GridIndex& offset() const { return offset_; }
  const std::array<std::size_t, dim>& n_voxels() const { return voxels_; }

  // Voxel index of a leaf grid point.
  std::ptrdiff_t voxel_of(int d, std::ptrdiff_t i) const { return offset_[d] + i * stride(); }

  // The grid points first .. first + count - 1 along the last axis, a slab of this tree (per-rank
  // meshing, lattice_slab.h): the same voxels, so everything computed on them is bit for bit
  // the whole tree's. Its ghost cells at the slab's ends are not the tree's.
  Octree slab(std::size_t first, std::size_t count) const {
    Octree part = *this;
    part.n_points_[dim - 1] = count;
    part.offset_[dim - 1] = offset_[dim - 1] + std::ptrdiff_t(first) * stride();
    return part;
  }

  // Number of leaf cells per axis, ghosts included: cell c (from -1 to n-1) spans grid points c
  // and c+1, where points -1 and n are the box faces.
  std::array<std::size_t, dim> n_cells_with_ghosts() const {
    std::array<std::size_t, dim> n;
    for (int d = 0; d < dim; ++d)
      n[d] = n_points_[d] + 1;
    return n;
  }

private:
  unsigned int level_;
  std::array<std::size_t, dim> n_points_{};
  std::array<std::size_t, dim> voxels_{};
  GridIndex offset_{};
};

} // namespace labelmesh
