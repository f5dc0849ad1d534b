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

// For each k of ks: the k-th and (k+1)-th smallest (0-based; the second is the first if there is
// no (k+1)-th) of value(i) over the i in [0, n) with use(i); every k must be below their number.
// Exact, and the same on any number of threads. The ks share both passes (a figure's 1st and
// 99th percentiles: two passes instead of four).
template <typename Use, typename Value>
std::vector<std::pair<float, float>>
order_statistics(const std::size_t n, const std::vector<std::size_t>& ks, const Use& use,
                 const Value& value, unsigned int threads = 1) {
  using internal::order_key;
  constexpr std::size_t bins = 1 << 16;
  constexpr std::uint32_t none = std::numeric_limits<std::uint32_t>::max();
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
  // The upper bin of each k, and how many keys lie below it; the distinct bins, sorted.
  std::vector<std::size_t> bin_of(ks.size()), before_of(ks.size());
  std::vector<std::size_t> upper;
  for (std::size_t j = 0; j < ks.size(); ++j) {
    std::size_t bin = 0, before = 0;
    while (before + high[bin] <= ks[j])
      before += high[bin++];
    bin_of[j] = bin;
    before_of[j] = before;
    upper.push_back(bin);
  }
  std::sort(upper.begin(), upper.end());
  upper.erase(std::unique(upper.begin(), upper.end()), upper.end());
  const std::size_t m = upper.size();
  // Pass 2: the lower halves in those bins, and the smallest key above each.
  std::vector<std::vector<std::size_t>> low_counts(threads);
  std::vector<std::uint32_t> above(threads * m, none);
  parallel_for_chunks(n, threads, [&](std::size_t begin, std::size_t end, unsigned int t) {
    low_counts[t].assign(bins * m, 0);
    std::vector<std::uint32_t> smallest_above(m, none); // not above[]: no false sharing
    for (std::size_t i = begin; i < end; ++i)
      if (use(i)) {
        const std::uint32_t key = order_key(value(i));
        const std::size_t h = key >> 16;
        for (std::size_t b = 0; b < m; ++b)
          if (h == upper[b])
            ++low_counts[t][b * bins + (key & 0xffffu)];
          else if (h > upper[b])
            smallest_above[b] = std::min(smallest_above[b], key);
      }
    std::copy(smallest_above.begin(), smallest_above.end(), above.begin() + t * m);
  });
  std::vector<std::pair<float, float>> result;
  for (std::size_t j = 0; j < ks.size(); ++j) {
    const std::size_t b =
        std::size_t(std::lower_bound(upper.begin(), upper.end(), bin_of[j]) - upper.begin());
    std::vector<std::size_t> low(bins, 0);
    for (const auto& c : low_counts)
      for (std::size_t l = 0; l < bins; ++l)
        low[l] += c[b * bins + l];
    std::size_t rank = ks[j] - before_of[j], lower = 0;
    while (low[lower] <= rank)
      rank -= low[lower++];
    const std::uint32_t kth = std::uint32_t(bin_of[j] << 16 | lower);
    std::uint32_t next = kth;
    if (rank + 1 >= low[lower]) { // the (k+1)-th is the next key present
      next = none;
      for (unsigned int t = 0; t < threads; ++t)
        next = std::min(next, above[t * m + b]);
      for (std::size_t l = lower + 1; l < bins; ++l)
        if (low[l]) {
          next = std::uint32_t(bin_of[j] << 16 | l);
          break;
        }
      if (next == none)
        next = kth;
    }
    result.emplace_back(internal::from_order_key(kth), internal::from_order_key(next));
  }
  return result;
}

// The same for one k.
template <typename Use, typename Value>
std::pair<float, float> order_statistics(const std::size_t n, const std::size_t k, const Use& use,
                                         const Value& value, unsigned int threads = 1) {
  return order_statistics(n, std::vector<std::size_t>{k}, use, value, threads).front();
}

} // namespace labelmesh
