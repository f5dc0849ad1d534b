// For every vertex, the items (cells, or facets) that contain it, in compressed-row form: one
// offsets array and one item array, so a 16 M tet mesh needs two allocations, not millions.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace labelmesh {

class VertexStar {
public:
  // Items i with alive[i] (all if alive is empty), listed per vertex in increasing item order.
  template <std::size_t n>
  void build(const std::size_t n_vertices, const std::vector<std::array<std::uint32_t, n>>& items,
             const std::vector<char>& alive) {
    offsets_.assign(n_vertices + 1, 0);
    for (std::size_t i = 0; i < items.size(); ++i)
      if (alive.empty() || alive[i])
        for (const std::uint32_t v : items[i])
          ++offsets_[v + 1];
    for (std::size_t v = 0; v < n_vertices; ++v)
      offsets_[v + 1] += offsets_[v];
    items_.resize(offsets_[n_vertices]);
    std::vector<std::size_t> fill(offsets_.begin(), offsets_.end() - 1);
    for (std::size_t i = 0; i < items.size(); ++i)
      if (alive.empty() || alive[i])
        for (const std::uint32_t v : items[i])
          items_[fill[v]++] = static_cast<std::uint32_t>(i);
  }

  std::size_t n_vertices() const { return offsets_.empty() ? 0 : offsets_.size() - 1; }
  const std::uint32_t* begin(const std::size_t v) const { return items_.data() + offsets_[v]; }
  const std::uint32_t* end(const std::size_t v) const { return items_.data() + offsets_[v + 1]; }
  std::size_t size(const std::size_t v) const { return offsets_[v + 1] - offsets_[v]; }

private:
  std::vector<std::size_t> offsets_;
  std::vector<std::uint32_t> items_;
};

} // namespace labelmesh
