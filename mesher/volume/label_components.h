// Per-label connected components and bounding boxes of a label map: what `labelmesh info` reports
// before meshing (a label in many pieces, or one stray voxel far away, shows up here first), and
// what the adaptive octree refines around so that no piece is lost.
#pragma once

#include "mesher/volume/label_volume.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <vector>

namespace labelmesh {

// The face-connected pieces (6-connected in 3D, 4 in 2D) of every label, voxel by voxel.
struct VoxelComponents {
  std::vector<std::uint32_t> of_voxel;  // component of each voxel, numbered in scan order
  std::vector<Label> label;             // of each component
  std::vector<std::size_t> n_voxels;    // of each component
  std::vector<std::size_t> first_voxel; // linear index of its first voxel in scan order
};

// One union-find pass over the voxels (linear time, one uint32 per voxel), the same components in
// the same order on any number of threads. Throws Error for volumes of 2^32 voxels or more.
template <int dim>
VoxelComponents voxel_components(const LabelVolume<dim>& volume, unsigned int threads = 1);

template <int dim>
struct LabelComponents {
  std::size_t components = 0;           // face-connected pieces
  std::array<std::size_t, dim> lower{}; // bounding box in voxel indices, inclusive
  std::array<std::size_t, dim> upper{};
};

// Every label value of the volume with its number of pieces and its box.
template <int dim>
std::map<Label, LabelComponents<dim>> label_components(const LabelVolume<dim>& volume);

} // namespace labelmesh
