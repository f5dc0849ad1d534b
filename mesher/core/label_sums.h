// Sums per label over one block of cells, for totals that are the same on any number of threads
// (each block on one thread, the blocks merged in order).
#pragma once

#include "mesher/core/types.h"

#include <utility>
#include <vector>

namespace labelmesh {

// The block's entry of label, made if it has none. The cells of one label come in runs, so the
// entry is looked for from the back of the block's short list.
template <typename T>
T& label_sum(std::vector<std::pair<Label, T>>& sums, const Label label) {
  for (auto s = sums.rbegin(); s != sums.rend(); ++s)
    if (s->first == label)
      return s->second;
  return sums.emplace_back(label, T{}).second;
}

} // namespace labelmesh
