// A voxel box of a label volume as a volume of its own, at the same place in the world (the FE
// problems' "Crop" entry, and tests that need a piece of a real map).
#pragma once

#include "mesher/volume/label_volume.h"

#include <array>
#include <cstddef>

namespace labelmesh {

// The voxel box [lo, hi) of volume (same spacing and direction, fractions kept); throws Error if
// the box is empty or leaves the image.
template <int dim>
LabelVolume<dim> crop_volume(const LabelVolume<dim>& volume, const std::array<std::size_t, dim>& lo,
                             const std::array<std::size_t, dim>& hi);

} // namespace labelmesh
