#include "mesher/hermite/hermite_data.h"

#include "mesher/core/parallel.h"
#include "mesher/hermite/interface_crossing.h"

#include <algorithm>
#include <optional>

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

  // Material change edges gather where the labels are (a brain's lower slices hold few): many
  // chunks of points, taken by the threads as they become free, keep both busy. Merged in chunk
  // order, the edges are the same on any number of threads.
  std::vector<std::vector<MaterialChangeEdge<dim>>> found(
      std::min<std::size_t>(std::max<std::size_t>(n_points / 4096, 1), 256));
  const std::size_t chunks = found.size();
  std::vector<std::optional<MaterialField<dim>>> fields(std::max(1u, threads));
  parallel_for_tasks(chunks, threads, [&](const std::size_t c, const unsigned int thread) {
    if (!fields[thread])
      fields[thread].emplace(volume, smoothing_passes);
    const MaterialField<dim>& field = *fields[thread];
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
