#include "mesher/hermite/slice_interpolation.h"

#include "mesher/core/parallel.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace labelmesh {

namespace {

// Squared Euclidean distance transform along one line (Felzenszwalb and Huttenlocher 2012):
// f holds squared distances at unit spacing h (0 on the feature, infinity elsewhere).
void distance_transform_1d(std::vector<double>& f, double h, std::vector<double>& d,
                           std::vector<int>& v, std::vector<double>& z) {
  const int n = int(f.size());
  d.resize(n);
  v.resize(n);
  z.resize(n + 1);
  const double inf = std::numeric_limits<double>::infinity();
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (f[q] == inf)
      continue;
    double s = -inf;
    while (k >= 0) {
      const int p = v[k];
      s = ((f[q] + (q * h) * (q * h)) - (f[p] + (p * h) * (p * h))) / (2 * h * (q - p));
      if (s > z[k])
        break;
      --k;
    }
    ++k;
    v[k] = q;
    z[k] = k == 0 ? -inf : s;
    z[k + 1] = inf;
  }
  if (k < 0) {
    std::fill(d.begin(), d.end(), inf);
  } else {
    int j = 0;
    for (int q = 0; q < n; ++q) {
      while (z[j + 1] < q * h)
        ++j;
      const double dq = (q - v[j]) * h;
      d[q] = dq * dq + f[v[j]];
    }
  }
  f.swap(d);
}

} // namespace

template <int dim>
int thick_axis(const LabelVolume<dim>& volume) {
  int axis = 0;
  for (int d = 1; d < dim; ++d)
    if (volume.spacing[d] > volume.spacing[axis])
      axis = d;
  for (int d = 0; d < dim; ++d)
    if (d != axis && !(volume.spacing[axis] >= 1.75 * volume.spacing[d]))
      return -1;
  return axis;
}

template <int dim>
SliceInterpolation<dim>::SliceInterpolation(const LabelVolume<dim>& volume, int thick_axis,
                                            unsigned int threads)
    : volume_(volume), thick_axis_(thick_axis), cap_(0.5 * volume.spacing[thick_axis]) {
  n_slices_ = volume.size[thick_axis];
  n_pixels_ = volume.n_points() / n_slices_;
  // The slice axes, and the strides of voxels and of pixels within a slice.
  std::array<int, dim - 1> axes;
  for (int d = 0, k = 0; d < dim; ++d)
    if (d != thick_axis)
      axes[k++] = d;
  std::array<std::size_t, dim> stride;
  stride[0] = 1;
  for (int d = 1; d < dim; ++d)
    stride[d] = stride[d - 1] * volume.size[d - 1];
  const auto voxel_of = [&](std::size_t slice, std::size_t pixel) {
    std::size_t p = slice * stride[thick_axis];
    for (int k = 0; k < dim - 1; ++k) {
      p += (pixel % volume.size[axes[k]]) * stride[axes[k]];
      pixel /= volume.size[axes[k]];
    }
    return p;
  };

  std::vector<std::vector<Label>> present(n_slices_);
  for (std::size_t s = 0; s < n_slices_; ++s) {
    for (std::size_t q = 0; q < n_pixels_; ++q)
      present[s].push_back(volume.labels[voxel_of(s, q)]);
    std::sort(present[s].begin(), present[s].end());
    present[s].erase(std::unique(present[s].begin(), present[s].end()), present[s].end());
  }
  labels_.resize(n_slices_);
  distances_.resize(n_slices_);
  for (std::size_t s = 0; s < n_slices_; ++s) {
    std::vector<Label>& l = labels_[s];
    for (std::size_t t = s > 0 ? s - 1 : 0; t <= std::min(s + 1, n_slices_ - 1); ++t)
      l.insert(l.end(), present[t].begin(), present[t].end());
    std::sort(l.begin(), l.end());
    l.erase(std::unique(l.begin(), l.end()), l.end());
    distances_[s].resize(l.size() * n_pixels_);
  }

  // Per (slice, label): squared distances to the region and to its complement, line by line.
  std::vector<std::pair<std::size_t, std::size_t>> jobs;
  for (std::size_t s = 0; s < n_slices_; ++s)
    for (std::size_t i = 0; i < labels_[s].size(); ++i)
      jobs.emplace_back(s, i);
  parallel_for_chunks(jobs.size(), threads, [&](std::size_t begin, std::size_t end, unsigned) {
    std::vector<double> inside(n_pixels_), outside(n_pixels_), line, d, z;
    std::vector<int> v;
    const double inf = std::numeric_limits<double>::infinity();
    for (std::size_t j = begin; j < end; ++j) {
      const auto [s, i] = jobs[j];
      const Label l = labels_[s][i];
      for (std::size_t q = 0; q < n_pixels_; ++q) {
        const bool in = volume.labels[voxel_of(s, q)] == l;
        inside[q] = in ? 0 : inf;  // distance to the region
        outside[q] = in ? inf : 0; // distance to the rest
      }
      for (std::vector<double>* f : {&inside, &outside}) {
        std::size_t pitch = 1;
        for (int k = 0; k < dim - 1; ++k) {
          const std::size_t n = volume.size[axes[k]];
          const double h = volume.spacing[axes[k]];
          for (std::size_t start = 0; start < n_pixels_; ++start) {
            if ((start / pitch) % n != 0)
              continue; // not the first pixel of a line along this axis
            line.resize(n);
            for (std::size_t m = 0; m < n; ++m)
              line[m] = (*f)[start + m * pitch];
            distance_transform_1d(line, h, d, v, z);
            for (std::size_t m = 0; m < n; ++m)
              (*f)[start + m * pitch] = line[m];
          }
          pitch *= n;
        }
      }
      // Zero on the pixel faces: half a pixel (the finest slice spacing) from the centres.
      double half = inf;
      for (const int a : axes)
        half = std::min(half, 0.5 * volume.spacing[a]);
      float* out = distances_[s].data() + i * n_pixels_;
      for (std::size_t q = 0; q < n_pixels_; ++q) {
        const double sd =
            inside[q] == 0 ? std::sqrt(outside[q]) - half : half - std::sqrt(inside[q]);
        out[q] = float(std::clamp(sd, -cap_, cap_));
      }
    }
  });
}

template <int dim>
std::size_t
SliceInterpolation<dim>::pixel_index(const std::array<std::ptrdiff_t, dim>& pixel) const {
  std::size_t q = 0;
  for (int d = dim - 1; d >= 0; --d)
    if (d != thick_axis_)
      q = q * volume_.size[d] +
          std::size_t(std::clamp<std::ptrdiff_t>(pixel[d], 0, std::ptrdiff_t(volume_.size[d]) - 1));
  return q;
}

template <int dim>
double SliceInterpolation<dim>::distance(std::size_t slice, std::size_t pixel, Label l) const {
  const auto& labels = labels_[slice];
  const auto it = std::lower_bound(labels.begin(), labels.end(), l);
  if (it == labels.end() || *it != l)
    return -cap_;
  return distances_[slice][std::size_t(it - labels.begin()) * n_pixels_ + pixel];
}

template <int dim>
double SliceInterpolation<dim>::interpolated(const std::array<std::ptrdiff_t, dim>& pixel,
                                             double along, Label l) const {
  const double z = std::clamp(along, 0.0, double(n_slices_ - 1));
  const auto k = std::min<std::size_t>(std::size_t(z), n_slices_ - 1);
  const double t = z - double(k);
  const std::size_t q = pixel_index(pixel);
  const double d0 = distance(k, q, l);
  return t > 0 ? (1 - t) * d0 + t * distance(k + 1, q, l) : d0;
}

template <int dim>
Label SliceInterpolation<dim>::label(const std::array<std::ptrdiff_t, dim>& pixel,
                                     double along) const {
  const double z = std::clamp(along, 0.0, double(n_slices_ - 1));
  const auto k = std::min<std::size_t>(std::size_t(z), n_slices_ - 1);
  auto voxel = pixel;
  for (int d = 0; d < dim; ++d)
    voxel[d] = std::clamp<std::ptrdiff_t>(voxel[d], 0, std::ptrdiff_t(volume_.size[d]) - 1);
  voxel[thick_axis_] = std::ptrdiff_t(k);
  const Label below = volume_(voxel);
  if (z == double(k))
    return below;
  voxel[thick_axis_] = std::ptrdiff_t(k + 1);
  if (volume_(voxel) == below) // inside in both slices: no other label comes closer
    return below;
  // The largest interpolated distance among the labels of the two slices (ties: the smaller).
  Label best = below;
  double best_distance = -std::numeric_limits<double>::infinity();
  for (const Label l : labels_[k]) {
    const double d = interpolated(pixel, z, l);
    if (d > best_distance) {
      best_distance = d;
      best = l;
    }
  }
  return best;
}

template <int dim>
double SliceInterpolation<dim>::difference(const std::array<std::ptrdiff_t, dim>& pixel,
                                           double along, Label a, Label b) const {
  return interpolated(pixel, along, a) - interpolated(pixel, along, b);
}

template <int dim>
Point<dim> SliceInterpolation<dim>::gradient(const std::array<std::ptrdiff_t, dim>& pixel,
                                             double along, Label a, Label b) const {
  Point<dim> g;
  for (int d = 0; d < dim; ++d) {
    if (d == thick_axis_) {
      const double z = std::clamp(along, 0.0, double(n_slices_ - 1));
      double k = std::floor(z);
      if (k >= double(n_slices_ - 1))
        k = double(n_slices_) - 2;
      if (k < 0) {
        g[d] = 0;
        continue;
      }
      g[d] = (difference(pixel, k + 1, a, b) - difference(pixel, k, a, b)) / volume_.spacing[d];
    } else {
      auto lo = pixel, hi = pixel;
      lo[d] = std::max<std::ptrdiff_t>(pixel[d] - 1, 0);
      hi[d] = std::min<std::ptrdiff_t>(pixel[d] + 1, std::ptrdiff_t(volume_.size[d]) - 1);
      g[d] = hi[d] > lo[d] ? (difference(hi, along, a, b) - difference(lo, along, a, b)) /
                                 (double(hi[d] - lo[d]) * volume_.spacing[d])
                           : 0;
    }
  }
  return g;
}

template int thick_axis(const LabelVolume<2>&);
template int thick_axis(const LabelVolume<3>&);
template class SliceInterpolation<2>;
template class SliceInterpolation<3>;

} // namespace labelmesh
