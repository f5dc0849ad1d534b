// Union-find over cell or vertex numbers, the smaller number as a set's root: pillowing groups
// cells into regions and copies with it, the Jacobian optimization vertices into patches, the
// pinch repair cells around a vertex.
#pragma once

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <vector>

namespace labelmesh {

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t x) {
    while (parent[x] != x)
      x = parent[x] = parent[parent[x]];
    return x;
  }
  void join(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b)
      parent[std::max(a, b)] = std::min(a, b);
  }
};

} // namespace labelmesh
