#include "mesher/volume/label_components.h"

#include "mesher/core/union_find.h"

#include <cstdint>
#include <limits>
#include <vector>

namespace labelmesh {

template <int dim>
std::map<Label, LabelComponents<dim>> label_components(const LabelVolume<dim>& volume) {
  const std::size_t n = volume.n_points();
  if (n >= std::numeric_limits<std::uint32_t>::max())
    throw Error("counting connected components needs fewer than 2^32 voxels, the image has " +
                std::to_string(n));
  std::map<Label, LabelComponents<dim>> result;
  UnionFind forest(n); // one uint32 per voxel
  std::array<std::size_t, dim> stride;
  stride[0] = 1;
  for (int d = 1; d < dim; ++d)
    stride[d] = stride[d - 1] * volume.size[d - 1];

  // Scan order: each voxel joins its already visited face neighbours (one step back per axis).
  std::array<std::size_t, dim> i{};
  Label last = 0;
  LabelComponents<dim>* box = nullptr;
  for (std::size_t p = 0; p < n; ++p) {
    const Label l = volume.labels[p];
    if (!box || l != last) {
      const auto [it, inserted] = result.try_emplace(l);
      box = &it->second;
      last = l;
      if (inserted) {
        box->lower = i;
        box->upper = i;
      }
    }
    for (int d = 0; d < dim; ++d) {
      box->lower[d] = std::min(box->lower[d], i[d]);
      box->upper[d] = std::max(box->upper[d], i[d]);
    }
    const auto x = static_cast<std::uint32_t>(p);
    for (int d = 0; d < dim; ++d)
      if (i[d] > 0 && volume.labels[p - stride[d]] == l)
        forest.join(x, static_cast<std::uint32_t>(p - stride[d]));
    for (int d = 0; d < dim && ++i[d] == volume.size[d]; ++d)
      if (d + 1 < dim)
        i[d] = 0;
  }
  for (std::size_t p = 0; p < n; ++p)
    if (forest.parent[p] == p) {
      if (!box || volume.labels[p] != last) {
        box = &result[volume.labels[p]];
        last = volume.labels[p];
      }
      ++box->components;
    }
  return result;
}

template std::map<Label, LabelComponents<2>> label_components(const LabelVolume<2>&);
template std::map<Label, LabelComponents<3>> label_components(const LabelVolume<3>&);

} // namespace labelmesh
