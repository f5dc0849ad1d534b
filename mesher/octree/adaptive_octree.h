// The adaptive octree (quadtree in 2D): a 2:1-balanced linear octree over the leaf lattice of the
// finest level (seed paper, sections 3 and 4.5).
//
// Coordinates are integers in units of the finest leaf width. The domain is the box of real
// leaves, [0, n_units) per axis, whose corners are the outermost grid points (the ghost cells
// beyond them are the business of OctreeDual). A leaf of level l spans 2^l units and is aligned
// to multiples of 2^l; leaves are stored in Morton order of their anchors, so the leaf holding a
// point is found by one binary search and the order does not depend on how the tree was built.
//
// The tree starts from the coarsest leaves that fit the domain, is refined top-down by a
// criterion (refine_top_down) or by marks (refine_marked, the entry point of solution-adaptive
// loops), and balance() restores the 2:1 condition across faces, edges and corners, which makes
// every minimal edge shared by 3 or 4 leaves (2 in 2D), as the seed's elements assume.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

namespace labelmesh {

template <int dim>
class AdaptiveOctree {
public:
  using Coordinates = std::array<std::int64_t, dim>;

  struct Leaf {
    Coordinates anchor{}; // lowest corner, in finest units
    unsigned int level = 0;

    std::int64_t width() const { return std::int64_t(1) << level; }
  };

  static constexpr std::size_t none = std::numeric_limits<std::size_t>::max();

  // The coarsest leaves (at most 2^max_level units wide) that tile [0, n_units). Leaves that
  // would cross the domain's far faces are split until they fit.
  AdaptiveOctree(const Coordinates& n_units, unsigned int max_level);

  // Splits, coarsest first, every leaf of level > 0 for which split(leaf) is true, and its
  // children again, until no leaf asks for it. split is called concurrently on `threads`
  // threads and must only read shared data.
  void refine_top_down(const std::function<bool(const Leaf&)>& split, unsigned int threads);

  // Splits each leaf i (of level > 0) with marked[i] != 0 once; marked is indexed as leaves().
  void refine_marked(const std::vector<char>& marked);

  // Merges every complete family of 2^dim sibling leaves that are all marked (marked indexed as
  // leaves()) and whose parent may_merge(parent) accepts, once; families cut by the domain's far
  // faces stay. Returns the number of merges. Call balance() afterwards: a merge can break 2:1.
  std::size_t coarsen_marked(const std::vector<char>& marked,
                             const std::function<bool(const Leaf&)>& may_merge);

  // Splits leaves until every two leaves that touch (across a face, an edge or a corner) differ
  // by at most one level, and every leaf within `grading` of its own widths of a leaf l levels
  // finer has at least that level minus one (grading 1 is the plain 2:1 balance).
  void balance(unsigned int grading, unsigned int threads);

  const std::vector<Leaf>& leaves() const { return leaves_; }
  std::size_t n_leaves() const { return leaves_.size(); }
  const Coordinates& n_units() const { return n_units_; }
  unsigned int max_level() const { return max_level_; }

  // Index of the leaf holding the finest cell at `unit` (its lowest corner), or none outside.
  std::size_t locate(const Coordinates& unit) const;

  // Leaves per level, index = level.
  std::vector<std::size_t> leaves_per_level() const;

  // Is every pair of touching leaves within one level of each other? (What tests assert.)
  bool is_balanced() const;

private:
  static std::uint64_t morton(const Coordinates& c);
  void sort();
  std::vector<Leaf> children(const Leaf& leaf) const;
  bool fits(const Leaf& leaf) const;

  Coordinates n_units_;
  unsigned int max_level_;
  std::vector<Leaf> leaves_;        // Morton order of anchors
  std::vector<std::uint64_t> keys_; // morton(anchor) of each leaf
};

} // namespace labelmesh
