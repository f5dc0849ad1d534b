// Shape-based interpolation of a label map across thick slices (Raya and Udupa 1990; Herman,
// Zheng and Bucholtz 1992), for images whose voxels are much longer along one axis (clinical CT
// and MRI: 0.78 x 0.78 x 5 mm). Per slice and label: the signed distance to the label's region
// within the slice (world units, positive inside, zero on the pixel faces, clamped to the slice
// spacing); between two slices it is interpolated linearly. A point's label is the one of the
// largest interpolated distance, and two labels meet where their distances are equal, so
// surfaces run smoothly between slices instead of in steps of a slice.
#pragma once

#include "mesher/volume/label_volume.h"

#include <vector>

namespace labelmesh {

template <int dim>
class SliceInterpolation {
public:
  // The slices are perpendicular to thick_axis; threads compute their distances in parallel.
  SliceInterpolation(const LabelVolume<dim>& volume, int thick_axis, unsigned int threads);

  int thick_axis() const { return thick_axis_; }

  // At a point given by voxel indices along the slice axes (pixel; its thick_axis entry ignored)
  // and a fractional index `along` the thick axis, in [0, size - 1].
  Label label(const std::array<std::ptrdiff_t, dim>& pixel, double along) const;
  // Signed distance of label a minus that of label b.
  double difference(const std::array<std::ptrdiff_t, dim>& pixel, double along, Label a,
                    Label b) const;
  // Its gradient in aligned world coordinates (central differences in the slice, the slope
  // between the slices around `along`).
  Point<dim> gradient(const std::array<std::ptrdiff_t, dim>& pixel, double along, Label a,
                      Label b) const;

private:
  double distance(std::size_t slice, std::size_t pixel, Label l) const;
  double interpolated(const std::array<std::ptrdiff_t, dim>& pixel, double along, Label l) const;
  std::size_t pixel_index(const std::array<std::ptrdiff_t, dim>& pixel) const;

  const LabelVolume<dim>& volume_;
  int thick_axis_;
  double cap_; // distances are clamped to +-cap_ (the slice spacing)
  std::size_t n_slices_ = 0, n_pixels_ = 0;
  // Per slice: the labels of it and its two neighbours, sorted, and their distances, one image
  // of n_pixels_ floats per label.
  std::vector<std::vector<Label>> labels_;
  std::vector<std::vector<float>> distances_;
};

// The axis along which the voxels are at least 1.75 times longer than along the others (the
// slice axis), or -1 for images without one such axis.
template <int dim>
int thick_axis(const LabelVolume<dim>& volume);

} // namespace labelmesh
