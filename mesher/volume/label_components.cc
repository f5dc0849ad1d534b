#include "mesher/volume/label_components.h"

#include "mesher/core/parallel.h"
#include "mesher/core/union_find.h"

#include <algorithm>
#include <limits>

namespace labelmesh {

template <int dim>
VoxelComponents voxel_components(const LabelVolume<dim>& volume, const unsigned int threads) {
  const std::size_t n = volume.n_points();
  if (n >= std::numeric_limits<std::uint32_t>::max())
    throw Error("counting connected components needs fewer than 2^32 voxels, the image has " +
                std::to_string(n));
  UnionFind forest(n);
  std::array<std::size_t, dim> stride;
  stride[0] = 1;
  for (int d = 1; d < dim; ++d)
    stride[d] = stride[d - 1] * volume.size[d - 1];

  // Runs of whole layers (along the last axis), one per thread. Within a run each voxel joins its
  // face neighbours one step back, in scan order; a run's joins touch only its own voxels (a
  // set's root is its smallest voxel), so the runs go at once. Then each run's first layer joins
  // the layer before it. The roots, the sets' smallest voxels, are those of one pass.
  const std::size_t layer = stride[dim - 1], layers = volume.size[dim - 1];
  const std::size_t runs = std::clamp<std::size_t>(threads, 1, std::max<std::size_t>(layers, 1));
  const auto run_begin = [&](const std::size_t r) { return layers * r / runs * layer; };
  parallel_for_chunks(runs, threads, [&](std::size_t first, std::size_t last, unsigned int) {
    for (std::size_t r = first; r < last; ++r) {
      const std::size_t begin = run_begin(r), end = run_begin(r + 1);
      std::array<std::size_t, dim> i{};
      i[dim - 1] = begin / layer;
      for (std::size_t p = begin; p < end; ++p) {
        const Label l = volume.labels[p];
        const auto x = static_cast<std::uint32_t>(p);
        for (int d = 0; d < dim; ++d)
          if ((d + 1 < dim ? i[d] > 0 : p >= begin + layer) && volume.labels[p - stride[d]] == l)
            forest.join(x, static_cast<std::uint32_t>(p - stride[d]));
        for (int d = 0; d < dim && ++i[d] == volume.size[d]; ++d)
          if (d + 1 < dim)
            i[d] = 0;
      }
    }
  });
  for (std::size_t r = 1; r < runs; ++r)
    for (std::size_t p = run_begin(r); p < run_begin(r) + layer; ++p)
      if (volume.labels[p - layer] == volume.labels[p])
        forest.join(static_cast<std::uint32_t>(p), static_cast<std::uint32_t>(p - layer));
  // A root is its component's first voxel (union-find keeps the smaller index): numbering the
  // roots in scan order numbers every voxel in one more pass, the parents being visited first.
  VoxelComponents result;
  result.of_voxel = std::move(forest.parent);
  for (std::size_t p = 0; p < n; ++p) {
    std::uint32_t& c = result.of_voxel[p];
    if (c == p) {
      c = static_cast<std::uint32_t>(result.label.size());
      result.label.push_back(volume.labels[p]);
      result.n_voxels.push_back(0);
      result.first_voxel.push_back(p);
    } else
      c = result.of_voxel[c]; // the parent's number: its index is smaller, so it is done
    ++result.n_voxels[c];
  }
  return result;
}

template <int dim>
std::map<Label, LabelComponents<dim>> label_components(const LabelVolume<dim>& volume) {
  const VoxelComponents pieces = voxel_components(volume);
  std::map<Label, LabelComponents<dim>> result;
  for (const Label l : pieces.label)
    ++result[l].components;
  for (auto& [l, box] : result)
    box.lower.fill(std::numeric_limits<std::size_t>::max());
  std::array<std::size_t, dim> i{};
  Label last = 0;
  LabelComponents<dim>* box = nullptr;
  for (std::size_t p = 0; p < volume.n_points(); ++p) {
    const Label l = volume.labels[p];
    if (!box || l != last) {
      box = &result[l];
      last = l;
    }
    for (int d = 0; d < dim; ++d) {
      box->lower[d] = std::min(box->lower[d], i[d]);
      box->upper[d] = std::max(box->upper[d], i[d]);
    }
    for (int d = 0; d < dim && ++i[d] == volume.size[d]; ++d)
      if (d + 1 < dim)
        i[d] = 0;
  }
  return result;
}

template VoxelComponents voxel_components(const LabelVolume<2>&, unsigned int);
template VoxelComponents voxel_components(const LabelVolume<3>&, unsigned int);
template std::map<Label, LabelComponents<2>> label_components(const LabelVolume<2>&);
template std::map<Label, LabelComponents<3>> label_components(const LabelVolume<3>&);

} // namespace labelmesh
