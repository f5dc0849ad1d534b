#include "mesher/octree/build_octree.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace labelmesh {

template <int dim>
double mean_voxel_size(const LabelVolume<dim>& volume) {
  double product = 1;
  for (int d = 0; d < dim; ++d)
    product *= volume.spacing[d];
  return std::pow(product, 1.0 / dim);
}

namespace {

// The level (power of two of voxels, possibly negative) closest to a size; 0 for size 0.
template <int dim>
int level_for_size(const LabelVolume<dim>& volume, double size, const char* option) {
  if (!(size >= 0) || !std::isfinite(size))
    throw Error(std::string(option) + " must be a positive number of world units");
  if (size == 0)
    return 0;
  const int level = static_cast<int>(std::lround(std::log2(size / mean_voxel_size(volume))));
  if (level < -8) {
    std::ostringstream message;
    message << option << " " << size << " is more than 256 times smaller than a voxel";
    throw Error(message.str());
  }
  return level;
}

// The leaf width's closest power of two is coarser than the target: split (a leaf of width w
// stays for targets down to w / sqrt 2, as leaf_level_for_size rounds uniform sizes).
bool coarser_than(double width, double target) {
  return width > std::sqrt(2.0) * target;
}

template <int dim>
class SizeCriteria {
public:
  using Leaf = typename AdaptiveOctree<dim>::Leaf;

  SizeCriteria(const LabelVolume<dim>& volume, const AdaptivityParameters& adaptivity,
               const LeafGeometry<dim>& geometry)
      : volume_(volume), adaptivity_(adaptivity), geometry_(geometry),
        voxel_(mean_voxel_size(volume)),
        interface_size_(adaptivity.interface_size > 0 ? adaptivity.interface_size
                                                      : std::ldexp(voxel_, geometry.finest_level)) {
  }

  bool split(const Leaf& leaf) const {
    const double width = std::ldexp(voxel_, geometry_.finest_level + int(leaf.level));
    if (coarser_than(width, smallest_label_size(leaf)))
      return true;
    if (!adaptivity_.boxes.empty() || adaptivity_.size_function) {
      std::array<std::array<double, 3>, (1 << dim) + 1> samples;
      std::array<double, 3> lower, upper;
      lower.fill(std::numeric_limits<double>::infinity());
      upper.fill(-std::numeric_limits<double>::infinity());
      for (int c = 0; c <= (1 << dim); ++c) {
        Point<dim> index;
        for (int d = 0; d < dim; ++d) {
          const double corner = c == (1 << dim) ? 0.5 : double((c >> d) & 1);
          index[d] = geometry_.voxel_coordinate(d, leaf.anchor[d]) +
                     corner * double(leaf.width()) * geometry_.unit_voxels();
        }
        const Point<dim> x = volume_.to_world(index);
        samples[c].fill(0);
        for (int d = 0; d < dim; ++d) {
          samples[c][d] = x[d];
          lower[d] = std::min(lower[d], x[d]);
          upper[d] = std::max(upper[d], x[d]);
        }
      }
      for (const SizeBox& box : adaptivity_.boxes) {
        bool overlaps = true;
        for (int d = 0; d < dim; ++d)
          overlaps = overlaps && lower[d] <= box.upper[d] && upper[d] >= box.lower[d];
        if (overlaps && coarser_than(width, box.size))
          return true;
      }
      if (adaptivity_.size_function)
        for (const auto& x : samples)
          if (coarser_than(width, adaptivity_.size_function(x)))
            return true;
    }
    return false;
  }

private:
  // The smallest size the labels in the leaf's closed box ask for: the interface size if it
  // holds two of them, and each label's own size.
  double smallest_label_size(const Leaf& leaf) const {
    std::array<std::ptrdiff_t, dim> lo, hi;
    for (int d = 0; d < dim; ++d) {
      const auto clamp = [&](double x) {
        return std::clamp<std::ptrdiff_t>(std::llround(x), 0,
                                          static_cast<std::ptrdiff_t>(volume_.size[d]) - 1);
      };
      lo[d] = clamp(geometry_.voxel_coordinate(d, leaf.anchor[d]));
      hi[d] = clamp(geometry_.voxel_coordinate(d, leaf.anchor[d] + leaf.width()));
    }
    const bool per_label = !adaptivity_.size_per_label.empty();
    double smallest = std::numeric_limits<double>::infinity();
    const Label first = volume_(lo);
    Label last_seen = first;
    const auto consider = [&](Label l) {
      const auto it = adaptivity_.size_per_label.find(l);
      if (it != adaptivity_.size_per_label.end())
        smallest = std::min(smallest, it->second);
    };
    if (per_label)
      consider(first);
    bool mixed = false;
    std::array<std::ptrdiff_t, dim> v = lo;
    for (;;) {
      const Label l = volume_(v);
      if (l != first)
        mixed = true;
      if (per_label && l != last_seen) {
        consider(l);
        last_seen = l;
      }
      if (mixed && !per_label)
        break;
      int d = 0;
      for (; d < dim; ++d) {
        if (v[d] < hi[d]) {
          ++v[d];
          break;
        }
        v[d] = lo[d];
      }
      if (d == dim)
        break;
    }
    if (mixed)
      smallest = std::min(smallest, interface_size_);
    return smallest;
  }

  const LabelVolume<dim>& volume_;
  const AdaptivityParameters& adaptivity_;
  const LeafGeometry<dim>& geometry_;
  double voxel_, interface_size_;
};

} // namespace

template <int dim>
LabelOctree<dim> build_label_octree(const LabelVolume<dim>& volume,
                                    const MeshingParameters& parameters) {
  const AdaptivityParameters& adaptivity = parameters.adaptivity;
  LeafGeometry<dim> geometry;
  geometry.finest_level = level_for_size(volume, adaptivity.min_size, "--min-size");
  const int coarsest =
      adaptivity.max_size > 0 ? level_for_size(volume, adaptivity.max_size, "--max-size") : 4;
  if (coarsest < geometry.finest_level)
    throw Error("--max-size is smaller than --min-size");
  typename AdaptiveOctree<dim>::Coordinates n_units;
  std::int64_t largest = 0;
  for (int d = 0; d < dim; ++d) {
    const auto n = static_cast<std::int64_t>(volume.size[d]);
    std::int64_t points;
    if (geometry.finest_level >= 0) {
      // As the uniform lattice: the points closest to the image's extent, centred in it.
      const std::int64_t stride = std::int64_t(1) << geometry.finest_level;
      points = std::max<std::int64_t>(1, std::llround(double(n) / double(stride)));
      while (points > 1 && (points - 1) * stride > n - 1)
        --points;
      geometry.offset[d] = double((n - 1 - (points - 1) * stride) / 2);
    } else
      points = (n - 1) * (std::int64_t(1) << -geometry.finest_level) + 1;
    if (points < 2)
      throw Error("the image is too small to hold one leaf at --min-size; use a smaller one");
    n_units[d] = points - 1;
    largest = std::max(largest, n_units[d]);
  }
  // The coarsest leaves fit the image.
  unsigned int max_level = static_cast<unsigned int>(coarsest - geometry.finest_level);
  while (max_level > 0 && (std::int64_t(1) << max_level) > largest)
    --max_level;

  LabelOctree<dim> result{AdaptiveOctree<dim>(n_units, max_level), geometry};
  const SizeCriteria<dim> criteria(volume, adaptivity, result.geometry);
  result.tree.refine_top_down(
      [&](const typename AdaptiveOctree<dim>::Leaf& leaf) { return criteria.split(leaf); },
      parameters.threads);
  result.tree.balance(adaptivity.grading, parameters.threads);
  return result;
}

template double mean_voxel_size<2>(const LabelVolume<2>&);
template double mean_voxel_size<3>(const LabelVolume<3>&);
template LabelOctree<2> build_label_octree<2>(const LabelVolume<2>&, const MeshingParameters&);
template LabelOctree<3> build_label_octree<3>(const LabelVolume<3>&, const MeshingParameters&);

} // namespace labelmesh
