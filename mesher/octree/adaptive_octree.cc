#include "mesher/octree/adaptive_octree.h"

#include "mesher/core/parallel.h"
#include "mesher/core/types.h"

#include <algorithm>
#include <numeric>
#include <sstream>

namespace labelmesh {

namespace {

// Bits per axis of a 64-bit Morton key.
template <int dim>
constexpr int morton_bits = dim == 3 ? 21 : 31;

} // namespace

template <int dim>
std::uint64_t AdaptiveOctree<dim>::morton(const Coordinates& c) {
  std::uint64_t key = 0;
  for (int bit = 0; bit < morton_bits<dim>; ++bit)
    for (int d = 0; d < dim; ++d)
      key |= ((static_cast<std::uint64_t>(c[d]) >> bit) & 1u) << (bit * dim + d);
  return key;
}

template <int dim>
AdaptiveOctree<dim>::AdaptiveOctree(const Coordinates& n_units, unsigned int max_level)
    : n_units_(n_units), max_level_(max_level) {
  for (int d = 0; d < dim; ++d)
    if (n_units[d] < 1 || n_units[d] >= (std::int64_t(1) << (morton_bits<dim> - 1))) {
      std::ostringstream message;
      message << "the finest leaf lattice (" << n_units[d]
              << " leaves along one axis) is out of the octree's range; use a larger --min-size";
      throw Error(message.str());
    }
  const std::int64_t width = std::int64_t(1) << max_level;
  Coordinates roots;
  std::int64_t n_roots = 1;
  for (int d = 0; d < dim; ++d) {
    roots[d] = (n_units[d] + width - 1) / width;
    n_roots *= roots[d];
  }
  std::vector<Leaf> pending;
  for (std::int64_t r = 0; r < n_roots; ++r) {
    Leaf root;
    root.level = max_level;
    std::int64_t rest = r;
    for (int d = 0; d < dim; ++d) {
      root.anchor[d] = (rest % roots[d]) * width;
      rest /= roots[d];
    }
    pending.push_back(root);
  }
  // Leaves crossing the far faces are split; their children outside the domain are dropped.
  while (!pending.empty()) {
    const Leaf leaf = pending.back();
    pending.pop_back();
    if (fits(leaf))
      leaves_.push_back(leaf);
    else
      for (const Leaf& child : children(leaf))
        pending.push_back(child);
  }
  sort();
}

template <int dim>
bool AdaptiveOctree<dim>::fits(const Leaf& leaf) const {
  for (int d = 0; d < dim; ++d)
    if (leaf.anchor[d] + leaf.width() > n_units_[d])
      return false;
  return true;
}

template <int dim>
std::vector<typename AdaptiveOctree<dim>::Leaf>
AdaptiveOctree<dim>::children(const Leaf& leaf) const {
  std::vector<Leaf> result;
  if (leaf.level == 0)
    return result;
  const std::int64_t half = leaf.width() / 2;
  for (int c = 0; c < (1 << dim); ++c) {
    Leaf child;
    child.level = leaf.level - 1;
    bool inside = true;
    for (int d = 0; d < dim; ++d) {
      child.anchor[d] = leaf.anchor[d] + ((c >> d) & 1) * half;
      inside = inside && child.anchor[d] < n_units_[d];
    }
    if (inside)
      result.push_back(child);
  }
  return result;
}

template <int dim>
void AdaptiveOctree<dim>::sort() {
  std::vector<std::uint64_t> keys(leaves_.size());
  for (std::size_t i = 0; i < leaves_.size(); ++i)
    keys[i] = morton(leaves_[i].anchor);
  std::vector<std::size_t> order(leaves_.size());
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return keys[a] < keys[b]; });
  std::vector<Leaf> sorted(leaves_.size());
  keys_.resize(leaves_.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    sorted[i] = leaves_[order[i]];
    keys_[i] = keys[order[i]];
  }
  leaves_ = std::move(sorted);
}

template <int dim>
std::size_t AdaptiveOctree<dim>::locate(const Coordinates& unit) const {
  for (int d = 0; d < dim; ++d)
    if (unit[d] < 0 || unit[d] >= n_units_[d])
      return none;
  const auto it = std::upper_bound(keys_.begin(), keys_.end(), morton(unit));
  if (it == keys_.begin())
    return none;
  const std::size_t i = static_cast<std::size_t>(it - keys_.begin()) - 1;
  const Leaf& leaf = leaves_[i];
  for (int d = 0; d < dim; ++d)
    if (unit[d] < leaf.anchor[d] || unit[d] >= leaf.anchor[d] + leaf.width())
      return none;
  return i;
}

template <int dim>
void AdaptiveOctree<dim>::refine_top_down(const std::function<bool(const Leaf&)>& split,
                                          unsigned int threads) {
  std::vector<Leaf> open = std::move(leaves_), done;
  while (!open.empty()) {
    std::vector<char> decision(open.size(), 0);
    parallel_for_chunks(open.size(), threads, [&](std::size_t begin, std::size_t end, unsigned) {
      for (std::size_t i = begin; i < end; ++i)
        decision[i] = open[i].level > 0 && split(open[i]);
    });
    std::vector<Leaf> next;
    for (std::size_t i = 0; i < open.size(); ++i)
      if (decision[i])
        for (const Leaf& child : children(open[i]))
          next.push_back(child);
      else
        done.push_back(open[i]);
    open = std::move(next);
  }
  leaves_ = std::move(done);
  sort();
}

template <int dim>
void AdaptiveOctree<dim>::refine_marked(const std::vector<char>& marked) {
  std::vector<Leaf> next;
  next.reserve(leaves_.size());
  for (std::size_t i = 0; i < leaves_.size(); ++i)
    if (i < marked.size() && marked[i] && leaves_[i].level > 0)
      for (const Leaf& child : children(leaves_[i]))
        next.push_back(child);
    else
      next.push_back(leaves_[i]);
  leaves_ = std::move(next);
  sort();
}

template <int dim>
std::size_t AdaptiveOctree<dim>::coarsen_marked(const std::vector<char>& marked,
                                                const std::function<bool(const Leaf&)>& may_merge) {
  // In Morton order the 2^dim children of a parent are consecutive, the first at its anchor.
  constexpr std::size_t family = std::size_t(1) << dim;
  std::vector<Leaf> next;
  next.reserve(leaves_.size());
  std::size_t merges = 0;
  for (std::size_t i = 0; i < leaves_.size();) {
    const Leaf& first = leaves_[i];
    Leaf parent;
    parent.level = first.level + 1;
    bool merge = parent.level <= max_level_ && i + family <= leaves_.size();
    for (int d = 0; d < dim && merge; ++d) {
      parent.anchor[d] = first.anchor[d];
      merge = first.anchor[d] % parent.width() == 0;
    }
    merge = merge && fits(parent);
    for (std::size_t k = 0; k < family && merge; ++k) {
      const Leaf& sibling = leaves_[i + k];
      merge = k < marked.size() && marked[i + k] && sibling.level == first.level;
      for (int d = 0; d < dim && merge; ++d)
        merge = sibling.anchor[d] >= parent.anchor[d] &&
                sibling.anchor[d] < parent.anchor[d] + parent.width();
    }
    if (merge && may_merge(parent)) {
      next.push_back(parent);
      ++merges;
      i += family;
    } else
      next.push_back(leaves_[i++]);
  }
  leaves_ = std::move(next);
  sort();
  return merges;
}

namespace {

// Calls visit(neighbour index) for the leaves holding the blocks of the leaf's own width at
// offsets in [-reach, reach]^dim around it (the leaf itself excluded). A coarser leaf touching
// a block holds all of it, so probing the block's lowest unit finds it.
template <int dim, typename Visit>
void for_each_neighbour_block(const AdaptiveOctree<dim>& tree,
                              const typename AdaptiveOctree<dim>::Leaf& leaf, int reach,
                              const Visit& visit) {
  const int side = 2 * reach + 1;
  int n = 1;
  for (int d = 0; d < dim; ++d)
    n *= side;
  for (int o = 0; o < n; ++o) {
    typename AdaptiveOctree<dim>::Coordinates probe;
    int rest = o;
    bool centre = true;
    for (int d = 0; d < dim; ++d) {
      const int offset = rest % side - reach;
      rest /= side;
      centre = centre && offset == 0;
      probe[d] = leaf.anchor[d] + offset * leaf.width();
    }
    if (centre)
      continue;
    const std::size_t j = tree.locate(probe);
    if (j != AdaptiveOctree<dim>::none)
      visit(j);
  }
}

} // namespace

template <int dim>
void AdaptiveOctree<dim>::balance(unsigned int grading, unsigned int threads) {
  const int reach = static_cast<int>(std::max(1u, grading));
  const unsigned int chunks = std::max(1u, threads);
  // A round checks the leaves that may be too fine for a neighbour: all at first, then the
  // children just made and the leaves that found a neighbour too coarse (it may still be).
  std::vector<std::size_t> check(leaves_.size());
  std::iota(check.begin(), check.end(), std::size_t(0));
  for (;;) {
    std::vector<std::vector<std::size_t>> found(chunks), finer(chunks);
    parallel_for_chunks(check.size(), chunks,
                        [&](std::size_t begin, std::size_t end, unsigned int thread) {
                          for (std::size_t k = begin; k < end; ++k) {
                            const std::size_t i = check[k];
                            bool coarse_neighbour = false;
                            for_each_neighbour_block(*this, leaves_[i], reach, [&](std::size_t j) {
                              if (leaves_[j].level > leaves_[i].level + 1) {
                                found[thread].push_back(j);
                                coarse_neighbour = true;
                              }
                            });
                            if (coarse_neighbour)
                              finer[thread].push_back(i);
                          }
                        });
    std::vector<char> marked(leaves_.size(), 0);
    bool any = false;
    for (const auto& list : found)
      for (const std::size_t j : list)
        any = (marked[j] = 1);
    if (!any)
      return;
    std::vector<Leaf> recheck;
    for (const auto& list : finer)
      for (const std::size_t i : list)
        recheck.push_back(leaves_[i]);
    for (std::size_t j = 0; j < leaves_.size(); ++j)
      if (marked[j])
        for (const Leaf& child : children(leaves_[j]))
          recheck.push_back(child);
    refine_marked(marked);
    check.clear();
    for (const Leaf& leaf : recheck)
      check.push_back(locate(leaf.anchor));
    std::sort(check.begin(), check.end());
    check.erase(std::unique(check.begin(), check.end()), check.end());
  }
}

template <int dim>
bool AdaptiveOctree<dim>::is_balanced() const {
  for (const Leaf& leaf : leaves_) {
    bool ok = true;
    for_each_neighbour_block(*this, leaf, 1,
                             [&](std::size_t j) { ok = ok && leaves_[j].level <= leaf.level + 1; });
    if (!ok)
      return false;
  }
  return true;
}

template <int dim>
std::vector<std::size_t> AdaptiveOctree<dim>::leaves_per_level() const {
  std::vector<std::size_t> count(max_level_ + 1, 0);
  for (const Leaf& leaf : leaves_)
    ++count[leaf.level];
  return count;
}

template class AdaptiveOctree<2>;
template class AdaptiveOctree<3>;

} // namespace labelmesh
