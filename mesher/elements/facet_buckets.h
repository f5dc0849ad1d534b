// Facets grouped by their smallest vertex (a counting sort), so that matching facets of a mesh
// with tens of millions of cells needs only tiny local sorts instead of one global one.
#pragma once

#include "mesher/core/types.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

namespace labelmesh {

// Sorts a small array and returns whether the sorting permutation is even.
template <std::size_t n>
bool sort_with_parity(std::array<std::uint32_t, n>& a) {
  bool even = true;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j + 1 < n - i; ++j)
      if (a[j] > a[j + 1]) {
        std::swap(a[j], a[j + 1]);
        even = !even;
      }
  return even;
}

template <int dim>
class FacetBuckets {
public:
  struct Entry {
    std::array<std::uint32_t, dim - 1> rest; // the other vertices, increasing
    std::uint32_t item;                      // caller's number (cell, listed facet, ...)
    bool even;                               // orientation parity relative to sorted order

    bool operator<(const Entry& o) const {
      return rest < o.rest || (rest == o.rest && item < o.item);
    }
  };

  // facet_of(i, facet, item) fills the i-th facet (any vertex order) and its item number.
  template <typename FacetOf>
  FacetBuckets(std::size_t n_vertices, std::size_t n_facets, const FacetOf& facet_of)
      : offsets_(n_vertices + 1, 0) {
    // 32-bit offsets: the buckets of a mesh of tens of millions of cells are often built next
    // to its stars, at the run's peak memory.
    if (n_facets >= std::numeric_limits<std::uint32_t>::max())
      throw Error("too many facets for 32-bit facet buckets");
    std::array<std::uint32_t, dim> f;
    std::uint32_t item;
    for (std::size_t i = 0; i < n_facets; ++i) {
      facet_of(i, f, item);
      ++offsets_[*std::min_element(f.begin(), f.end()) + 1];
    }
    for (std::size_t v = 0; v < n_vertices; ++v)
      offsets_[v + 1] += offsets_[v];
    entries_.resize(n_facets);
    std::vector<std::uint32_t> fill(offsets_.begin(), offsets_.end() - 1);
    for (std::size_t i = 0; i < n_facets; ++i) {
      facet_of(i, f, item);
      const bool even = sort_with_parity(f);
      Entry e;
      std::copy(f.begin() + 1, f.end(), e.rest.begin());
      e.item = item;
      e.even = even;
      entries_[fill[f[0]]++] = e;
    }
    for (std::size_t v = 0; v < n_vertices; ++v)
      std::sort(entries_.begin() + offsets_[v], entries_.begin() + offsets_[v + 1]);
  }

  std::size_t n_vertices() const { return offsets_.size() - 1; }
  const Entry* begin(std::size_t v) const { return entries_.data() + offsets_[v]; }
  const Entry* end(std::size_t v) const { return entries_.data() + offsets_[v + 1]; }

  // The entries equal to a facet (given sorted), as a range.
  std::pair<const Entry*, const Entry*> find(const std::array<std::uint32_t, dim>& sorted) const {
    if (sorted[0] >= n_vertices())
      return {nullptr, nullptr};
    Entry key;
    std::copy(sorted.begin() + 1, sorted.end(), key.rest.begin());
    const auto lo =
        std::lower_bound(begin(sorted[0]), end(sorted[0]), key,
                         [](const Entry& a, const Entry& b) { return a.rest < b.rest; });
    const auto hi = std::upper_bound(
        lo, end(sorted[0]), key, [](const Entry& a, const Entry& b) { return a.rest < b.rest; });
    return {lo, hi};
  }

private:
  std::vector<std::uint32_t> offsets_;
  std::vector<Entry> entries_;
};

// The facet opposite vertex k of a simplex (dim + 1 vertices, positively oriented), outward: in
// cell order for even k, two vertices swapped for odd k.
template <int dim, typename Cell>
std::array<std::uint32_t, dim> outward_simplex_facet(const Cell& cell, const int k) {
  std::array<std::uint32_t, dim> f;
  int j = 0;
  for (int v = 0; v <= dim; ++v)
    if (v != k)
      f[j++] = cell[v];
  if (k % 2 == 1)
    std::swap(f[0], f[1]);
  return f;
}

// The facets of all simplices, outward (outward_simplex_facet). The item of an entry is its
// cell.
template <int dim, typename Cells>
FacetBuckets<dim> outward_simplex_facets(std::size_t n_vertices, const Cells& cells) {
  return FacetBuckets<dim>(
      n_vertices, cells.size() * (dim + 1),
      [&](std::size_t i, std::array<std::uint32_t, dim>& f, std::uint32_t& item) {
        const std::size_t c = i / (dim + 1);
        f = outward_simplex_facet<dim>(cells[c], static_cast<int>(i % (dim + 1)));
        item = static_cast<std::uint32_t>(c);
      });
}

} // namespace labelmesh
