// The smallest size of the SizeBoxes a query box meets: a bucket grid over the boxes, so that the
// size field of an earlier mesh (a box and a target size per cell, millions of them) costs the
// octree's split test a few buckets rather than a pass over every cell.
#pragma once

#include "mesher/core/meshing_parameters.h"

#include <array>
#include <cstdint>
#include <vector>

namespace labelmesh {

template <int dim>
class SizeBoxIndex {
public:
  // Boxes may be unbounded (infinite corners); NaN corners are the caller's to refuse.
  explicit SizeBoxIndex(std::vector<SizeBox> boxes);

  bool empty() const { return boxes_.empty(); }

  // The smallest size of the boxes that meet the closed box [lower, upper] (first dim
  // coordinates), +infinity if none does.
  double smallest_size(const std::array<double, 3>& lower,
                       const std::array<double, 3>& upper) const;

private:
  std::array<std::int64_t, dim> bucket_range(const std::array<double, 3>& x) const;
  // Calls visit(linear bucket index) for every bucket the box [lower, upper] meets.
  template <typename Visit>
  void for_each_bucket(const std::array<double, 3>& lower, const std::array<double, 3>& upper,
                       const Visit& visit) const;

  std::vector<SizeBox> boxes_;
  std::array<double, dim> origin_{}, bucket_width_{};
  std::array<std::int64_t, dim> n_buckets_{};
  std::vector<std::uint32_t> first_; // CSR: boxes of bucket b are entries_[first_[b], first_[b+1])
  std::vector<std::uint32_t> entries_;
};

} // namespace labelmesh
