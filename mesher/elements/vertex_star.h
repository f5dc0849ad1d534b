// For every vertex, the items (cells, or facets) that contain it, in compressed-row form: one
// offsets array and one item array, so a 16 M tet mesh needs two allocations, not millions.
// Offsets are 32-bit: up to 2^32 incidences (a billion tets).
#pragma once

#include "mesher/core/parallel.h"
#include "mesher/core/types.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace labelmesh {

class VertexStar {
public:
  // Items i with alive[i] (all if alive is empty), listed per vertex in increasing item order.
  // On several threads each takes a contiguous range of items and writes them after the ranges
  // before it: the same lists for any number of threads.
  template <std::size_t n>
  void build(const std::size_t n_vertices, const std::vector<std::array<std::uint32_t, n>>& items,
             const std::vector<char>& alive, unsigned int threads = 1) {
    threads = std::max(1u, std::min<unsigned int>(threads, items.size() < 65536 ? 1u : threads));
    const auto counted = [&](const std::size_t i) { return alive.empty() || alive[i]; };
    if (items.size() * n >= std::numeric_limits<std::uint32_t>::max())
      throw Error("too many elements for 32-bit vertex stars");
    // start[t * n_vertices + v]: first the count of range t at v, then where range t writes.
    std::vector<std::uint32_t> start(std::size_t(threads) * n_vertices, 0);
    parallel_for_chunks(items.size(), threads,
                        [&](std::size_t begin, std::size_t end, unsigned int t) {
                          std::uint32_t* count = start.data() + std::size_t(t) * n_vertices;
                          for (std::size_t i = begin; i < end; ++i)
                            if (counted(i))
                              for (const std::uint32_t v : items[i])
                                ++count[v];
                        });
    offsets_.assign(n_vertices + 1, 0);
    for (std::size_t v = 0; v < n_vertices; ++v) {
      std::uint32_t at = offsets_[v];
      for (unsigned int t = 0; t < threads; ++t) {
        const std::uint32_t count = start[std::size_t(t) * n_vertices + v];
        start[std::size_t(t) * n_vertices + v] = at;
        at += count;
      }
      offsets_[v + 1] = at;
    }
    items_.resize(offsets_[n_vertices]);
    parallel_for_chunks(items.size(), threads,
                        [&](std::size_t begin, std::size_t end, unsigned int t) {
                          std::uint32_t* fill = start.data() + std::size_t(t) * n_vertices;
                          for (std::size_t i = begin; i < end; ++i)
                            if (counted(i))
                              for (const std::uint32_t v : items[i])
                                items_[fill[v]++] = static_cast<std::uint32_t>(i);
                        });
  }

  std::size_t n_vertices() const { return offsets_.empty() ? 0 : offsets_.size() - 1; }
  const std::uint32_t* begin(const std::size_t v) const { return items_.data() + offsets_[v]; }
  const std::uint32_t* end(const std::size_t v) const { return items_.data() + offsets_[v + 1]; }
  std::size_t size(const std::size_t v) const { return offsets_[v + 1] - offsets_[v]; }

private:
  std::vector<std::uint32_t> offsets_;
  std::vector<std::uint32_t> items_;
};

} // namespace labelmesh
