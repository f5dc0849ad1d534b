// Visiting every integer index of a box, the first axis fastest: the voxels of a leaf, the
// buckets of a size-box index.
#pragma once

#include <array>
#include <cstddef>

namespace labelmesh {

// Calls visit(i) for every i with lo <= i <= hi (per axis, inclusive) until visit returns false.
template <typename Index, std::size_t dim, typename Visit>
void for_each_index_in_box(const std::array<Index, dim>& lo, const std::array<Index, dim>& hi,
                           const Visit& visit) {
  std::array<Index, dim> i = lo;
  for (;;) {
    if (!visit(i))
      return;
    std::size_t d = 0;
    for (; d < dim; ++d) {
      if (i[d] < hi[d]) {
        ++i[d];
        break;
      }
      i[d] = lo[d];
    }
    if (d == dim)
      return;
  }
}

} // namespace labelmesh
