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
    // Gather raw c_A - c_B on a window of radius passes+1, smooth it `passes` times with
    // [1 2 1]/4 per axis (each pass shrinks the window by one), then take central differences
    // on the remaining 3^dim block.
    const int radius = static_cast<int>(passes_) + 1;
    int width = 2 * radius + 1;
    std::size_t n = 1;
    for (int d = 0; d < dim; ++d)
      n *= static_cast<std::size_t>(width);
    std::vector<double>& w = scratch_;
    w.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      GridIndex v;
      std::size_t rest = i;
      for (int d = 0; d < dim; ++d) {
        const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(rest % width) - radius;
        rest /= width;
        v[d] = std::clamp<std::ptrdiff_t>(voxel[d] + o, 0,
                                          static_cast<std::ptrdiff_t>(volume_.size[d]) - 1);
      }
      w[i] = raw_difference(volume_.linear_index(v), a, b);
    }
    for (unsigned int pass = 0; pass < passes_; ++pass) {
      const int out = width - 2;
      std::vector<double> next(n);
      // Smooth along each axis in turn, keeping the (shrinking) layout width^dim.
      for (int axis = 0; axis < dim; ++axis) {
        std::vector<double> tmp(w.size(), 0.0);
        std::size_t stride = 1;
        for (int d = 0; d < axis; ++d)
          stride *= static_cast<std::size_t>(width);
        for (std::size_t i = 0; i < w.size(); ++i) {
          const int c = static_cast<int>((i / stride) % width);
          if (c == 0 || c == width - 1)
            continue;
          tmp[i] = 0.25 * w[i - stride] + 0.5 * w[i] + 0.25 * w[i + stride];
        }
        w.swap(tmp);
      }
      // Drop the outer layer.
      std::size_t m = 1;
      for (int d = 0; d < dim; ++d)
        m *= static_cast<std::size_t>(out);
      next.assign(m, 0.0);
      for (std::size_t i = 0; i < m; ++i) {
        std::size_t rest = i, src = 0, stride = 1;
        for (int d = 0; d < dim; ++d) {
          src += (rest % out + 1) * stride;
          rest /= out;
          stride *= static_cast<std::size_t>(width);
        }
        next[i] = w[src];
      }
      w.swap(next);
      width = out;
    }
    // Now width == 3.
    std::size_t centre = 0, stride = 1;
    for (int d = 0; d < dim; ++d) {
      centre += stride;
      stride *= 3;
    }
    value = w[centre];
    stride = 1;
    for (int d = 0; d < dim; ++d) {
      gradient[d] = (w[centre + stride] - w[centre - stride]) / (2.0 * volume_.spacing[d]);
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
  mutable std::vector<double> scratch_; // one MaterialField per thread
};

} // namespace labelmesh
