// Sub-voxel interface information between two materials.
//
// For a pair of materials (A, B) the field f_AB = c_A - c_B is positive inside A and negative
// inside B; its zero set is the A|B interface and -grad f_AB its normal (from A towards B).
// For a label map, c_L is the indicator of label L smoothed by a binomial kernel, so interfaces
// come out smooth instead of as staircases; for a soft segmentation, c_L is the given fraction,
// which fixes the interface to second order.
#pragma once

#include "mesher/volume/label_volume.h"

#include <algorithm>
#include <unordered_map>

namespace labelmesh {

template <int dim>
class MaterialField {
public:
  using GridIndex = std::array<std::ptrdiff_t, dim>;

  MaterialField(const LabelVolume<dim>& volume, unsigned int smoothing_passes)
      : volume_(volume), passes_(smoothing_passes) {
    for (std::size_t m = 0; m < volume.fraction_labels.size(); ++m)
      channel_of_[volume.fraction_labels[m]] = m;
  }

  const LabelVolume<dim>& volume() const { return volume_; }
  Label label(const GridIndex& voxel) const { return volume_(voxel); }

  // f_AB at a voxel centre and its gradient in aligned world units (index * spacing).
  void value_and_gradient(const GridIndex& voxel, Label a, Label b, double& value,
                          Point<dim>& gradient) const {
    // Gather raw c_A - c_B on a window of radius passes+1 (clamped at the image's faces), smooth
    // it `passes` times with [1 2 1]/4 per axis (each axis of each pass shrinks the window by
    // one layer on either side), then take central differences on the remaining 3^dim block.
    const int radius = static_cast<int>(passes_) + 1;
    const int width = 2 * radius + 1;
    std::array<int, dim> extent;
    std::size_t n = 1;
    for (int d = 0; d < dim; ++d) {
      extent[d] = width;
      n *= static_cast<std::size_t>(width);
    }
    // Two buffers of the window's size: each axis of each pass reads one and writes the other.
    scratch_.resize(2 * n);
    double* from = scratch_.data();
    double* to = from + n;

    // The window's voxels: the linear index is a sum of one clamped offset per axis.
    offsets_.resize(static_cast<std::size_t>(dim * width));
    std::size_t* offsets = offsets_.data();
    {
      std::size_t stride = 1;
      for (int d = 0; d < dim; ++d) {
        const auto top = static_cast<std::ptrdiff_t>(volume_.size[d]) - 1;
        for (int k = 0; k < width; ++k)
          offsets[d * width + k] =
              static_cast<std::size_t>(std::clamp<std::ptrdiff_t>(voxel[d] + k - radius, 0, top)) *
              stride;
        stride *= volume_.size[d];
      }
    }
    std::array<int, dim> k{};
    for (std::size_t i = 0; i < n; ++i) { // axis 0 fastest in the window
      std::size_t p = 0;
      for (int d = 0; d < dim; ++d)
        p += offsets[d * width + k[d]];
      from[i] = raw_difference(p, a, b);
      for (int d = 0; d < dim && ++k[d] == width; ++d)
        k[d] = 0;
    }

    for (unsigned int pass = 0; pass < passes_; ++pass)
      for (int axis = 0; axis < dim; ++axis) {
        // Smooth along axis, keeping only the positions with both neighbours.
        std::size_t stride = 1, outer = 1;
        for (int d = 0; d < axis; ++d)
          stride *= static_cast<std::size_t>(extent[d]);
        for (int d = axis + 1; d < dim; ++d)
          outer *= static_cast<std::size_t>(extent[d]);
        const int along = extent[axis];
        std::size_t out = 0;
        for (std::size_t o = 0; o < outer; ++o)
          for (int c = 1; c + 1 < along; ++c)
            for (std::size_t s = 0; s < stride; ++s) {
              const std::size_t i = (o * static_cast<std::size_t>(along) + c) * stride + s;
              to[out++] = 0.25 * from[i - stride] + 0.5 * from[i] + 0.25 * from[i + stride];
            }
        extent[axis] = along - 2;
        std::swap(from, to);
      }

    // Now every extent is 3.
    std::size_t centre = 0, stride = 1;
    for (int d = 0; d < dim; ++d) {
      centre += stride;
      stride *= 3;
    }
    value = from[centre];
    stride = 1;
    for (int d = 0; d < dim; ++d) {
      gradient[d] = (from[centre + stride] - from[centre - stride]) / (2.0 * volume_.spacing[d]);
      stride *= 3;
    }
  }

  // Unsmoothed f_AB at a voxel centre.
  double raw_value(const GridIndex& voxel, Label a, Label b) const {
    return raw_difference(volume_.linear_index(voxel), a, b);
  }

  // Share of material A in the voxel's A and B fractions (soft segmentations only): the
  // two-material volume fraction that fixes the A|B interface plane in the voxel.
  double pair_fraction(const GridIndex& voxel, Label a, Label b) const {
    const std::size_t p = volume_.linear_index(voxel);
    const double ca = channel(p, a), cb = channel(p, b);
    return ca + cb > 0 ? ca / (ca + cb) : 0.5;
  }

private:
  double raw_difference(std::size_t p, Label a, Label b) const {
    if (!volume_.has_fractions()) {
      const Label l = volume_.labels[p];
      return (l == a ? 1.0 : 0.0) - (l == b ? 1.0 : 0.0);
    }
    return channel(p, a) - channel(p, b);
  }
  double channel(std::size_t p, Label l) const {
    const auto it = channel_of_.find(l);
    return it == channel_of_.end() ? 0.0 : volume_.fractions[it->second][p];
  }

  const LabelVolume<dim>& volume_;
  unsigned int passes_;
  std::unordered_map<Label, std::size_t> channel_of_;
  mutable std::vector<double> scratch_;      // one MaterialField per thread
  mutable std::vector<std::size_t> offsets_; // likewise
};

} // namespace labelmesh
