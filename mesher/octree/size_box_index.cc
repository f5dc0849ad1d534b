#include "mesher/octree/size_box_index.h"

#include "mesher/core/index_box.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace labelmesh {

template <int dim>
template <typename Visit>
void SizeBoxIndex<dim>::for_each_bucket(const std::array<double, 3>& lower,
                                        const std::array<double, 3>& upper,
                                        const Visit& visit) const {
  const auto from = bucket_range(lower), to = bucket_range(upper);
  for_each_index_in_box(from, to, [&](const std::array<std::int64_t, dim>& i) {
    std::size_t linear = 0;
    for (int d = dim - 1; d >= 0; --d)
      linear = linear * std::size_t(n_buckets_[d]) + std::size_t(i[d]);
    visit(linear);
    return true;
  });
}

template <int dim>
SizeBoxIndex<dim>::SizeBoxIndex(std::vector<SizeBox> boxes) : boxes_(std::move(boxes)) {
  if (boxes_.empty())
    return;
  if (boxes_.size() >= std::numeric_limits<std::uint32_t>::max())
    throw Error("more than 2^32 size boxes");
  std::array<double, dim> lo, hi;
  lo.fill(std::numeric_limits<double>::infinity());
  hi.fill(-std::numeric_limits<double>::infinity());
  for (const auto& b : boxes_)
    for (int d = 0; d < dim; ++d) {
      if (std::isfinite(b.lower[d]))
        lo[d] = std::min(lo[d], b.lower[d]);
      if (std::isfinite(b.upper[d]))
        hi[d] = std::max(hi[d], b.upper[d]);
    }
  for (int d = 0; d < dim; ++d) {
    if (!(lo[d] <= hi[d])) // every box unbounded along d
      lo[d] = hi[d] = 0;
  }
  // About one box per bucket: buckets as wide as a typical cell of an earlier mesh.
  double extent = 1;
  int n_extended = 0;
  for (int d = 0; d < dim; ++d)
    if (hi[d] > lo[d]) {
      extent *= hi[d] - lo[d];
      ++n_extended;
    }
  const double width =
      n_extended ? std::pow(extent / double(boxes_.size()), 1.0 / n_extended) : 1.0;
  std::size_t n_total = 1;
  for (int d = 0; d < dim; ++d) {
    origin_[d] = lo[d];
    n_buckets_[d] =
        std::clamp<std::int64_t>(std::int64_t(std::ceil((hi[d] - lo[d]) / width)), 1, 1024);
    bucket_width_[d] = hi[d] > lo[d] ? (hi[d] - lo[d]) / double(n_buckets_[d]) : 1.0;
    n_total *= std::size_t(n_buckets_[d]);
  }
  // Two passes over the boxes' bucket ranges: count, then fill.
  first_.assign(n_total + 1, 0);
  for (const auto& b : boxes_)
    for_each_bucket(b.lower, b.upper, [&](std::size_t bucket) { ++first_[bucket + 1]; });
  for (std::size_t b = 0; b < n_total; ++b)
    first_[b + 1] += first_[b];
  entries_.resize(first_.back());
  std::vector<std::uint32_t> next(first_.begin(), first_.end() - 1);
  for (std::size_t k = 0; k < boxes_.size(); ++k)
    for_each_bucket(boxes_[k].lower, boxes_[k].upper,
                    [&](std::size_t bucket) { entries_[next[bucket]++] = std::uint32_t(k); });
}

template <int dim>
std::array<std::int64_t, dim>
SizeBoxIndex<dim>::bucket_range(const std::array<double, 3>& x) const {
  std::array<std::int64_t, dim> i;
  for (int d = 0; d < dim; ++d) {
    // Unbounded boxes and queries beyond the grid fall into its outermost buckets.
    double t = std::clamp((x[d] - origin_[d]) / bucket_width_[d], -1.0, double(n_buckets_[d]));
    if (std::isnan(t))
      t = 0;
    i[d] = std::clamp<std::int64_t>(std::int64_t(std::floor(t)), 0, n_buckets_[d] - 1);
  }
  return i;
}

template <int dim>
double SizeBoxIndex<dim>::smallest_size(const std::array<double, 3>& lower,
                                        const std::array<double, 3>& upper) const {
  double smallest = std::numeric_limits<double>::infinity();
  if (boxes_.empty())
    return smallest;
  for_each_bucket(lower, upper, [&](std::size_t linear) {
    for (std::uint32_t e = first_[linear]; e < first_[linear + 1]; ++e) {
      const SizeBox& b = boxes_[entries_[e]];
      if (b.size >= smallest)
        continue;
      bool meets = true;
      for (int d = 0; d < dim; ++d)
        meets = meets && lower[d] <= b.upper[d] && upper[d] >= b.lower[d];
      if (meets)
        smallest = b.size;
    }
  });
  return smallest;
}

template class SizeBoxIndex<2>;
template class SizeBoxIndex<3>;

} // namespace labelmesh
