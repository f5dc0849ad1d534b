// The octree (quadtree in 2D) over the grid of voxel centres.
//
// A cell of level l spans 2^l voxel spacings. Leaves are kept as a linear octree: (level, anchor)
// keys, sorted in Morton order, so leaves of different levels can coexist (adaptivity refines and
// coarsens them). The mesh's grid points are the corners of the leaves.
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

  struct CellKey {
    unsigned int level;
    GridIndex anchor; // in units of level-0 cells (voxel spacings) relative to grid point 0

    bool operator==(const CellKey& o) const { return level == o.level && anchor == o.anchor; }
  };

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
    // Real (non-ghost) leaves: cell c spans grid points c and c+1.
    std::size_t n_leaves = 1;
    for (int d = 0; d < dim; ++d)
      n_leaves *= n_points_[d] - 1;
    leaves_.reserve(n_leaves);
    for (std::size_t l = 0; l < n_leaves; ++l) {
      CellKey key{level_, {}};
      std::size_t rest = l;
      for (int d = 0; d < dim; ++d) {
        key.anchor[d] = static_cast<std::ptrdiff_t>(rest % (n_points_[d] - 1)) * stride;
        rest /= n_points_[d] - 1;
      }
      leaves_.push_back(key);
    }
    sort_leaves();
  }

  unsigned int leaf_level() const { return level_; }
  std::ptrdiff_t stride() const { return std::ptrdiff_t(1) << level_; }
  bool is_uniform() const {
    return std::all_of(leaves_.begin(), leaves_.end(),
                       [&](const CellKey& k) { return k.level == level_; });
  }
  const std::vector<CellKey>& leaves() const { return leaves_; }

  // Leaf-level grid points per axis, and the voxel index of grid point 0.
  const std::array<std::size_t, dim>& n_points() const { return n_points_; }
  const GridIndex& offset() const { return offset_; }
  const std::array<std::size_t, dim>& n_voxels() const { return voxels_; }

  // Voxel index of a leaf grid point.
  std::ptrdiff_t voxel_of(int d, std::ptrdiff_t i) const { return offset_[d] + i * stride(); }

  // Number of leaf cells per axis, ghosts included: cell c (from -1 to n-1) spans grid points c
  // and c+1, where points -1 and n are the box faces.
  std::array<std::size_t, dim> n_cells_with_ghosts() const {
    std::array<std::size_t, dim> n;
    for (int d = 0; d < dim; ++d)
      n[d] = n_points_[d] + 1;
    return n;
  }

private:
  // Morton order without interleaving bits: the axis whose coordinates differ in the highest
  // bit decides.
  static bool morton_less(const CellKey& a, const CellKey& b) {
    const auto less_msb = [](std::uint64_t x, std::uint64_t y) { return x < y && x < (x ^ y); };
    int decisive = dim - 1;
    std::uint64_t highest = 0;
    for (int d = dim - 1; d >= 0; --d) {
      const std::uint64_t x =
          static_cast<std::uint64_t>(a.anchor[d]) ^ static_cast<std::uint64_t>(b.anchor[d]);
      if (less_msb(highest, x)) {
        highest = x;
        decisive = d;
      }
    }
    if (highest == 0)
      return a.level > b.level;
    return a.anchor[decisive] < b.anchor[decisive];
  }
  void sort_leaves() { std::sort(leaves_.begin(), leaves_.end(), morton_less); }

  unsigned int level_;
  std::array<std::size_t, dim> n_points_{};
  std::array<std::size_t, dim> voxels_{};
  GridIndex offset_{};
  std::vector<CellKey> leaves_;
};

} // namespace labelmesh
