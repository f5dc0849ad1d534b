// The adaptive octree of a label volume: the finest leaf lattice the parameters ask for, and the
// tree refined by the size criteria of AdaptivityParameters, then balanced.
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/octree/adaptive_octree.h"
#include "mesher/volume/label_volume.h"

namespace labelmesh {

// Where the octree's integer units sit in the image: grid point x (finest units) is at voxel
// index coordinate offset[d] + x[d] * 2^finest_level; finest_level < 0 puts leaves below a voxel.
template <int dim>
struct LeafGeometry {
  int finest_level = 0;
  std::array<double, dim> offset{};

  double unit_voxels() const { return std::ldexp(1.0, finest_level); }
  double voxel_coordinate(int d, std::int64_t x) const {
    return offset[d] + double(x) * unit_voxels();
  }
};

template <int dim>
struct LabelOctree {
  AdaptiveOctree<dim> tree;
  LeafGeometry<dim> geometry;
  // Pieces of labels (of at least min_component_voxels) the size criteria left without a grid
  // point, and of those the ones still without one at the finest level (min_size too coarse).
  std::size_t components_refined = 0;
  std::size_t components_lost = 0;
};

// Throws Error for sizes that make no tree (negative, larger than the image, a lattice too fine
// for the octree's coordinates).
template <int dim>
LabelOctree<dim> build_label_octree(const LabelVolume<dim>& volume,
                                    const MeshingParameters& parameters);

// Geometric mean of the voxel spacings: the voxel size that --size and the leaf sizes refer to.
template <int dim>
double mean_voxel_size(const LabelVolume<dim>& volume);

} // namespace labelmesh
