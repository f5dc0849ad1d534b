// The k-th smallest of many floats without copying or reordering them: radix selection on the
// floats' order-preserving bit patterns, two passes over the data (the upper 16 bits, then the
// lower 16 bits of the values in the upper bin that holds the k-th). For the quality snapshots
// of meshes of tens of millions of cells, whose figures already sit in per-cell arrays.
#pragma once

#include "mesher/core/parallel.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <limits>
#include <utility>
#include <vector>

namespace labelmesh {

namespace internal {
// Larger floats get larger keys (NaN excepted).
inline std::uint32_t order_key(const float x) {
  std::uint32_t u;
  std::memcpy(&u, &x, sizeof u);
  return (u & 0x80000000u) ? ~u : (u | 0x80000000u);
}
inline float from_order_key(const std::uint32_t key) {
  const std::uint32_t u = (key & 0x80000000u) ? (key & 0x7fffffffu) : ~key;
  float x;
  std::memcpy(&x, &u, sizeof x);
  return x;
}
} // namespace internal

// The k-th and (k+1)-th smallest (0-based; the second is the first if there is no (k+1)-th) of
// value(i) over the i in [0, n) with use(i); k must be below their number. Exact, and the same
// on any number of threads.
template <typename Use, typename Value>
std::pair<float, float> order_statistics(const std::size_t n, const std::size_t k, const Use& use,
                                         const Value& value, unsigned int threads = 1) {
  using internal::order_key;
  constexpr std::size_t bins = 1 << 16;
  threads = std::max(1u, threads);
  std::vector<std::vector<std::size_t>> counts(threads);
  // Pass 1: the upper halves.
  parallel_for_chunks(n, threads, [&](std::size_t begin, std::size_t end, unsigned int t) {
    counts[t].assign(bins, 0);
    for (std::size_t i = begin; i < end; ++i)
      if (use(i))
        ++counts[t][order_key(value(i)) >> 16];
  });
  std::vector<std::size_t> high(bins, 0);
  for (const auto& c : counts)
    for (std::size_t b = 0; b < c.size(); ++b)
      high[b] += c[b];
  std::size_t bin = 0, before = 0;
  while (before + high[bin] <= k)
    before += high[bin++];
  // Pass 2: the lower halves in that bin, and the smallest key above it.
  std::vector<std::uint32_t> above(threads, std::numeric_limits<std::uint32_t>::max());
  parallel_for_chunks(n, threads, [&](std::size_t begin, std::size_t end, unsigned int t) {
    counts[t].assign(bins, 0);
    std::uint32_t smallest_above =
        std::numeric_limits<std::uint32_t>::max(); // not above[t]: no false sharing
    for (std::size_t i = begin; i < end; ++i)
      if (use(i)) {
        const std::uint32_t key = order_key(value(i));
        if ((key >> 16) == bin)
          ++counts[t][key & 0xffffu];
        else if ((key >> 16) > bin)
          smallest_above = std::min(smallest_above, key);
      }
    above[t] = smallest_above;
  });
  std::vector<std::size_t> low(bins, 0);
  for (const auto& c : counts)
    for (std::size_t b = 0; b < c.size(); ++b)
      low[b] += c[b];
  std::size_t rank = k - before, lower = 0;
  while (low[lower] <= rank)
    rank -= low[lower++];
  const std::uint32_t kth = std::uint32_t(bin << 16 | lower);
  std::uint32_t next = kth;
  if (rank + 1 >= low[lower]) { // the (k+1)-th is the next key present
    next = *std::min_element(above.begin(), above.end());
    for (std::size_t b = lower + 1; b < bins; ++b)
      if (low[b]) {
        next = std::uint32_t(bin << 16 | b);
        break;
      }
    if (next == std::numeric_limits<std::uint32_t>::max())
      next = kth;
  }
  return {internal::from_order_key(kth), internal::from_order_key(next)};
}

} // namespace labelmesh
