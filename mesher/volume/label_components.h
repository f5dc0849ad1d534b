// Per-label connected components and bounding boxes of a label map: what `labelmesh info` reports
// before meshing (a label in many pieces, or one stray voxel far away, shows up here first).
#pragma once

#include "mesher/volume/label_volume.h"

#include <array>
#include <cstddef>
#include <map>

namespace labelmesh {

template <int dim>
struct LabelComponents {
  std::size_t components = 0;           // face-connected pieces (6-connected in 3D, 4 in 2D)
  std::array<std::size_t, dim> lower{}; // bounding box in voxel indices, inclusive
  std::array<std::size_t, dim> upper{};
};

// Every label value of the volume with its pieces and box: one union-find pass over the voxels
// (linear time, one uint32 per voxel). Throws Error for volumes of 2^32 voxels or more.
template <int dim>
std::map<Label, LabelComponents<dim>> label_components(const LabelVolume<dim>& volume);

} // namespace labelmesh
