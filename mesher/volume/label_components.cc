#include "mesher/volume/label_components.h"

#include <cstdint>
#include <limits>
#include <vector>

namespace labelmesh {

namespace {

// Union-find over voxel indices with path halving; a root is its own parent. Unions always keep
// the smaller index as the root, so a root is the first voxel of its piece in scan order.
class VoxelForest {
public:
  explicit VoxelForest(std::size_t n) : parent_(n) {}

  void make_root(std::uint32_t x) { parent_[x] = x; }
  bool is_root(std::uint32_t x) const { return parent_[x] == x; }

  std::uint32_t root(std::uint32_t x) {
    while (parent_[x] != x)
      x = parent_[x] = parent_[parent_[x]];
    return x;
  }

  void join(std::uint32_t a, std::uint32_t b) {
    a = root(a);
    b = root(b);
    if (a < b)
      parent_[b] = a;
    else if (b < a)
      parent_[a] = b;
  }

private:
  std::vector<std::uint32_t> parent_;
};

} // namespace

template <int dim>
std::map<Label, LabelComponents<dim>> label_components(const LabelVolume<dim>& volume) {
  const std::size_t n = volume.n_points();
  if (n >= std::numeric_limits<std::uint32_t>::max())
    throw Error("counting connected components needs fewer than 2^32 voxels, the image has " +
                std::to_string(n));
  std::map<Label, LabelComponents<dim>> result;
  VoxelForest forest(n);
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
    forest.make_root(x);
    for (int d = 0; d < dim; ++d)
      if (i[d] > 0 && volume.labels[p - stride[d]] == l)
        forest.join(x, static_cast<std::uint32_t>(p - stride[d]));
    for (int d = 0; d < dim && ++i[d] == volume.size[d]; ++d)
      if (d + 1 < dim)
        i[d] = 0;
  }
  for (std::size_t p = 0; p < n; ++p)
    if (forest.is_root(static_cast<std::uint32_t>(p))) {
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
