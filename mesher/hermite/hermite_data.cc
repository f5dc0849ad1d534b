#include "mesher/hermite/hermite_data.h"

#include "mesher/core/parallel.h"
#include "mesher/hermite/fraction_plane.h"

#include <algorithm>

namespace labelmesh {

namespace {

template <int dim>
std::array<std::ptrdiff_t, dim> unravel(std::size_t linear, const std::array<std::size_t, dim>& n) {
  std::array<std::ptrdiff_t, dim> index;
  for (int d = 0; d < dim; ++d) {
    index[d] = static_cast<std::ptrdiff_t>(linear % n[d]);
    linear /= n[d];
  }
  return index;
}

// Where the A|B interface crosses the segment between the neighbouring voxel centres v (in A)
// and w = v + e_axis (in B), as a fraction of the segment: each voxel with a partial pair
// fraction contributes the crossing of its PLIC plane (normal from the field gradient g),
// weighted by how squarely that plane cuts the segment. Without one, the linear interpolation
// `fallback` stands.
template <int dim>
double crossing_from_fraction_planes(const MaterialField<dim>& field,
                                     const std::array<std::ptrdiff_t, dim>& v,
                                     const std::array<std::ptrdiff_t, dim>& w, int axis, Label a,
                                     Label b, const Point<dim>& gv, const Point<dim>& gw,
                                     double fallback) {
  const auto& spacing = field.volume().spacing;
  const double h = spacing[axis];
  double weighted = 0, weights = 0;
  const auto add = [&](const std::array<std::ptrdiff_t, dim>& voxel, const Point<dim>& g,
                       bool from_start) {
    const double f = field.pair_fraction(voxel, a, b);
    const double length = g.norm();
    if (!(f > 1e-6 && f < 1 - 1e-6) || length <= 0)
      return;
    const Point<dim> n = -g / length; // from A towards B
    const double cosine = n[axis];
    if (cosine < 0.2)
      return; // the plane runs almost along the segment: its crossing is ill-conditioned
    const double d = plane_offset_from_fraction<dim>(f, n, spacing);
    // Crossing of n.(x - c) = d with the segment, measured from v.
    const double t = from_start ? d / (cosine * h) : 1 + d / (cosine * h);
    weighted += cosine * std::clamp(t, 0.0, 1.0);
    weights += cosine;
  };
  add(v, gv, true);
  add(w, gw, false);
  return weights > 0 ? weighted / weights : fallback;
}

// Interface crossing on the leaf edge from voxel `from` to `from + steps * e_axis`: the first
// sign change of f_AB along the voxels of the edge, linearly interpolated, and the normal there.
template <int dim>
void locate_interface(const MaterialField<dim>& field, std::array<std::ptrdiff_t, dim> from,
                      int axis, std::ptrdiff_t steps, Label a, Label b, bool midpoint,
                      Point<dim>& position, Point<dim>& normal) {
  const auto& volume = field.volume();
  double f0, f1;
  Point<dim> g0, g1;
  // Soft segmentations: the sign change is searched on the given fractions (where the labels,
  // their argmax, change), smoothing only steadies the normals.
  const bool fractions = volume.has_fractions();
  field.value_and_gradient(from, a, b, f0, g0);
  if (fractions)
    f0 = field.raw_value(from, a, b);
  double t = -1;
  std::array<std::ptrdiff_t, dim> v = from;
  for (std::ptrdiff_t s = 0; s < steps; ++s) {
    std::array<std::ptrdiff_t, dim> w = v;
    ++w[axis];
    field.value_and_gradient(w, a, b, f1, g1);
    if (fractions)
      f1 = field.raw_value(w, a, b);
    // (Fractions: argmax ties, such as a voxel split in halves, carry f_AB = 0 on the A side.)
    if ((f0 > 0 || (fractions && f0 >= 0 && f0 > f1)) && f1 <= 0) {
      double local = f0 / (f0 - f1);
      if (fractions)
        local = crossing_from_fraction_planes<dim>(field, v, w, axis, a, b, g0, g1, local);
      t = (double(s) + std::clamp(local, 0.0, 1.0)) / double(steps);
      normal = -((1 - local) * g0 + local * g1);
      break;
    }
    v = w;
    f0 = f1;
    g0 = g1;
  }
  if (t < 0) {
    // No sign change of the smoothed field (thin sheets, noise): the middle of the edge, with
    // the normal along the edge.
    t = 0.5;
    normal = Point<dim>::Zero();
  }
  if (midpoint)
    t = 0.5;
  // Keep crossings off the end points: a crossing at a grid point would give flat elements.
  t = std::clamp(t, 0.02, 0.98);
  for (int d = 0; d < dim; ++d)
    position[d] = double(from[d]) * volume.spacing[d];
  position[axis] += t * double(steps) * volume.spacing[axis];
  const double length = normal.norm();
  if (length > 1e-12)
    normal /= length;
  else {
    normal = Point<dim>::Zero();
    normal[axis] = 1;
  }
}

} // namespace

template <int dim>
HermiteData<dim>::HermiteData(const LabelVolume<dim>& volume, const Octree<dim>& octree,
                              unsigned int smoothing_passes, bool midpoints, unsigned int threads,
                              const PointLabelAdjustment& adjust_point_labels)
    : volume_(volume), octree_(octree) {
  const auto& n = octree.n_points();
  std::size_t n_points = 1;
  for (int d = 0; d < dim; ++d)
    n_points *= n[d];

  const auto voxel_index = [&](const std::array<std::ptrdiff_t, dim>& i) {
    std::array<std::ptrdiff_t, dim> v;
    for (int d = 0; d < dim; ++d)
      v[d] = octree.voxel_of(d, i[d]);
    return v;
  };

  point_labels_.resize(n_points);
  parallel_for_chunks(n_points, threads, [&](std::size_t begin, std::size_t end, unsigned int) {
    for (std::size_t p = begin; p < end; ++p)
      point_labels_[p] = volume(voxel_index(unravel<dim>(p, n)));
  });
  if (adjust_point_labels)
    adjust_point_labels(point_labels_, n);

  std::vector<std::vector<MaterialChangeEdge<dim>>> found(std::max(1u, threads) * 8);
  const std::size_t chunks = found.size();
  parallel_for_chunks(chunks, threads, [&](std::size_t cbegin, std::size_t cend, unsigned int) {
    MaterialField<dim> field(volume, smoothing_passes);
    for (std::size_t c = cbegin; c < cend; ++c) {
      const std::size_t begin = n_points * c / chunks, end = n_points * (c + 1) / chunks;
      for (std::size_t p = begin; p < end; ++p) {
        const auto index = unravel<dim>(p, n);
        for (int axis = 0; axis < dim; ++axis) {
          if (index[axis] + 1 >= static_cast<std::ptrdiff_t>(n[axis]))
            continue;
          std::size_t q = p, stride = 1;
          for (int d = 0; d < axis; ++d)
            stride *= n[d];
          q += stride;
          const Label a = point_labels_[p], b = point_labels_[q];
          if (a == b)
            continue;
          MaterialChangeEdge<dim> edge;
          edge.point = p;
          edge.axis = axis;
          edge.lower = a;
          edge.upper = b;
          locate_interface<dim>(field, voxel_index(index), axis, octree.stride(), a, b,
                                midpoints && !volume.has_fractions(), edge.position, edge.normal);
          found[c].push_back(edge);
        }
      }
    }
  });
  std::size_t total = 0;
  for (const auto& f : found)
    total += f.size();
  edges_.reserve(total);
  for (const auto& f : found)
    edges_.insert(edges_.end(), f.begin(), f.end());
}

template <int dim>
const MaterialChangeEdge<dim>* HermiteData<dim>::find(std::size_t point, int axis) const {
  const std::size_t key = point * dim + static_cast<std::size_t>(axis);
  const auto it =
      std::lower_bound(edges_.begin(), edges_.end(), key,
                       [](const MaterialChangeEdge<dim>& e, std::size_t k) { return e.key() < k; });
  return it != edges_.end() && it->key() == key ? &*it : nullptr;
}

template <int dim>
Point<dim> HermiteData<dim>::point_position(const std::array<std::ptrdiff_t, dim>& index) const {
  Point<dim> x;
  for (int d = 0; d < dim; ++d)
    x[d] = double(octree_.voxel_of(d, index[d])) * volume_.spacing[d];
  return x;
}

template class HermiteData<2>;
template class HermiteData<3>;

} // namespace labelmesh
