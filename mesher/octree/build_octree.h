// The adaptive octree of a label volume: the finest leaf lattice the parameters ask for, and the
// tree refined by the size criteria of AdaptivityParameters, then balanced.
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/octree/adaptive_octree.h"
#include "mesher/volume/label_volume.h"

namespace labelmesh {

// Where the octree's integer units sit in the image: grid point x (finest units) is at voxel
// index coordinate offset[d] + x[d] * 2^(finest_level - refinement[d]); finest_level < 0 puts
// leaves below a voxel. refinement[d] > 0 along the thick axis of anisotropic voxels keeps the
// leaves near-cubic in world space (a 0.78 x 0.78 x 5 mm voxel: refinement 3 along z).
template <int dim>
struct LeafGeometry {
  int finest_level = 0;
  std::array<int, dim> refinement{};
  std::array<double, dim> offset{};

  double unit_voxels(int d) const { return std::ldexp(1.0, finest_level - refinement[d]); }
  double voxel_coordinate(int d, std::int64_t x) const {
    return offset[d] + double(x) * unit_voxels(d);
  }
  bool anisotropic() const {
    for (const int r : refinement)
      if (r != 0)
        return true;
    return false;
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
  // The tree level of min_size: the size criteria and the refinement for pieces stop there, the
  // lattice (lattice_size) may go finer (0 unless lattice_size is finer than min_size).
  unsigned int geometry_level = 0;
};

// The octree units (fractional, finest leaf widths) of a world point: the inverse of where the
// builders put grid points, for finding the leaf that holds a mesh cell.
template <int dim>
std::array<double, dim> world_to_units(const LabelVolume<dim>& volume,
                                       const LeafGeometry<dim>& geometry, const Point<dim>& world);

// Index of the leaf of octree.tree holding a world point; points beyond the leaf lattice (the
// half voxel of ghost cells up to the image box) belong to the nearest leaf.
template <int dim>
std::size_t leaf_at(const LabelOctree<dim>& octree, const LabelVolume<dim>& volume,
                    const Point<dim>& world);

// May the leaf be split? Not at level 0, and not below the voxel size within a voxel of the
// lattice's faces: between the outermost grid points and the image box lies half a voxel of
// ghost cells, and elements between it and leaves much smaller than a voxel are needles that
// no improvement can fix. (Leaves a voxel inside may be split to any level: the 2:1 grading
// towards the faces then keeps the leaves there about half a voxel wide.)
template <int dim>
bool may_split(const LabelOctree<dim>& octree, const typename AdaptiveOctree<dim>::Leaf& leaf);

// Throws Error for sizes that make no tree (negative, larger than the image, a lattice too fine
// for the octree's coordinates).
template <int dim>
LabelOctree<dim> build_label_octree(const LabelVolume<dim>& volume,
                                    const MeshingParameters& parameters);

// Geometric mean of the voxel spacings: the voxel size that --size and the leaf sizes refer to.
template <int dim>
double mean_voxel_size(const LabelVolume<dim>& volume);

// Per axis, the levels by which leaves are finer than a voxel along the thick axis of
// anisotropic voxels (spacing ratios of 1.75 and more, rounded to powers of two; 0 elsewhere).
template <int dim>
std::array<int, dim> anisotropy_refinement(const LabelVolume<dim>& volume);

// The world width of a leaf of the finest level 0: the mean voxel size, or for anisotropic
// voxels the geometric mean of the refined voxel's sides.
template <int dim>
double leaf_unit_size(const LabelVolume<dim>& volume);

} // namespace labelmesh
