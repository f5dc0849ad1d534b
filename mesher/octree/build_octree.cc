#include "mesher/octree/build_octree.h"

#include "mesher/core/index_box.h"
#include "mesher/hermite/slice_interpolation.h"
#include "mesher/octree/size_box_index.h"
#include "mesher/volume/label_components.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <vector>

namespace labelmesh {

template <int dim>
double mean_voxel_size(const LabelVolume<dim>& volume) {
  double product = 1;
  for (int d = 0; d < dim; ++d)
    product *= volume.spacing[d];
  return std::pow(product, 1.0 / dim);
}

template <int dim>
std::array<int, dim> anisotropy_refinement(const LabelVolume<dim>& volume) {
  std::array<int, dim> r{};
  const int thick = thick_axis(volume);
  if (thick < 0)
    return r;
  double thin = volume.spacing[thick];
  for (int d = 0; d < dim; ++d)
    thin = std::min(thin, volume.spacing[d]);
  r[thick] = std::max(1, int(std::lround(std::log2(volume.spacing[thick] / thin))));
  return r;
}

template <int dim>
double leaf_unit_size(const LabelVolume<dim>& volume) {
  const auto r = anisotropy_refinement(volume);
  double product = 1;
  for (int d = 0; d < dim; ++d)
    product *= std::ldexp(volume.spacing[d], -r[d]);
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
  const int level = static_cast<int>(std::lround(std::log2(size / leaf_unit_size(volume))));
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
        voxel_(leaf_unit_size(volume)), boxes_(all_boxes(adaptivity)),
        interface_size_(adaptivity.interface_size > 0
                            ? adaptivity.interface_size
                            : (adaptivity.min_size > 0
                                   ? adaptivity.min_size
                                   : std::ldexp(voxel_, geometry.finest_level))) {}

  bool split(const Leaf& leaf) const {
    const double width = std::ldexp(voxel_, geometry_.finest_level + int(leaf.level));
    const LabelsInBox labels = labels_in_box(leaf);
    if (coarser_than(width, labels.smallest_size))
      return true;
    if (labels.n_distinct > 1 && coarser_than(width, interface_size_) &&
        !(labels.n_distinct == 2 && is_flat_interface(leaf)))
      return true;
    if (!boxes_.empty() || adaptivity_.size_function) {
      std::array<std::array<double, 3>, (1 << dim) + 1> samples;
      std::array<double, 3> lower, upper;
      lower.fill(std::numeric_limits<double>::infinity());
      upper.fill(-std::numeric_limits<double>::infinity());
      for (int c = 0; c <= (1 << dim); ++c) {
        Point<dim> index;
        for (int d = 0; d < dim; ++d) {
          const double corner = c == (1 << dim) ? 0.5 : double((c >> d) & 1);
          index[d] = geometry_.voxel_coordinate(d, leaf.anchor[d]) +
                     corner * double(leaf.width()) * geometry_.unit_voxels(d);
        }
        const Point<dim> x = volume_.to_world(index);
        samples[c].fill(0);
        for (int d = 0; d < dim; ++d) {
          samples[c][d] = x[d];
          lower[d] = std::min(lower[d], x[d]);
          upper[d] = std::max(upper[d], x[d]);
        }
      }
      if (coarser_than(width, boxes_.smallest_size(lower, upper)))
        return true;
      if (adaptivity_.size_function)
        for (const auto& x : samples)
          if (coarser_than(width, adaptivity_.size_function(x)))
            return true;
    }
    return false;
  }

private:
  static std::vector<SizeBox> all_boxes(const AdaptivityParameters& adaptivity) {
    std::vector<SizeBox> boxes = adaptivity.boxes;
    boxes.insert(boxes.end(), adaptivity.size_field.begin(), adaptivity.size_field.end());
    return boxes;
  }

  struct LabelsInBox {
    unsigned int n_distinct = 1; // 1, 2, or 3 for three or more
    Label first = 0;
    double smallest_size = std::numeric_limits<double>::infinity(); // of Size per label
  };

  // The voxel index box of a leaf's closed box (the voxels its grid points sample).
  void voxel_box(const Leaf& leaf, std::array<std::ptrdiff_t, dim>& lo,
                 std::array<std::ptrdiff_t, dim>& hi) const {
    for (int d = 0; d < dim; ++d) {
      const auto clamp = [&](double x) {
        return std::clamp<std::ptrdiff_t>(std::llround(x), 0,
                                          static_cast<std::ptrdiff_t>(volume_.size[d]) - 1);
      };
      const double x0 = geometry_.voxel_coordinate(d, leaf.anchor[d]);
      const double x1 = geometry_.voxel_coordinate(d, leaf.anchor[d] + leaf.width());
      if (geometry_.refinement[d] > 0) {
        // Between thick slices the labels are interpolated from both: the slices around.
        lo[d] = clamp(std::floor(x0));
        hi[d] = clamp(std::ceil(x1));
      } else {
        lo[d] = clamp(x0);
        hi[d] = clamp(x1);
      }
    }
  }

  LabelsInBox labels_in_box(const Leaf& leaf) const {
    std::array<std::ptrdiff_t, dim> lo, hi;
    voxel_box(leaf, lo, hi);
    const bool per_label = !adaptivity_.size_per_label.empty();
    LabelsInBox result;
    result.first = volume_(lo);
    Label second = result.first, last_seen = result.first;
    const auto consider = [&](Label l) {
      const auto it = adaptivity_.size_per_label.find(l);
      if (it != adaptivity_.size_per_label.end())
        result.smallest_size = std::min(result.smallest_size, it->second);
    };
    if (per_label)
      consider(result.first);
    for_each_index_in_box(lo, hi, [&](const std::array<std::ptrdiff_t, dim>& v) {
      const Label l = volume_(v);
      if (l != result.first) {
        if (result.n_distinct == 1) {
          result.n_distinct = 2;
          second = l;
        } else if (l != second)
          result.n_distinct = 3;
      }
      if (per_label && l != last_seen) {
        consider(l);
        last_seen = l;
      }
      return per_label || result.n_distinct < 3;
    });
    return result;
  }

  // The seed's feature-sensitive error (eq. 2) on a label map: the distance between the fine
  // interface (the voxel faces between the two labels, at their midpoints) and the coarse
  // leaf's linear one (their least-squares plane). The leaf may stay coarse if that is at most
  // the threshold (voxels) and the labels change at most once along every axis line of voxels.
  // Pieces the coarse leaf misses are kept by keep_components; the volume the coarse facets
  // cut off curved interfaces is given back by elements/match_label_volumes.
  bool is_flat_interface(const Leaf& leaf) const {
    const double threshold = adaptivity_.interface_flatness;
    // Between thick slices the interface is interpolated, not the voxel faces: no test here.
    if (!(threshold > 0) || geometry_.anisotropic())
      return false;
    std::array<std::ptrdiff_t, dim> lo, hi;
    voxel_box(leaf, lo, hi);
    const auto aligned = [&](const std::array<std::ptrdiff_t, dim>& v) {
      Point<dim> x;
      for (int d = 0; d < dim; ++d)
        x[d] = double(v[d]) * volume_.spacing[d];
      return x;
    };
    std::vector<Point<dim>> faces;
    for_each_index_in_box(lo, hi, [&](const std::array<std::ptrdiff_t, dim>& v) {
      for (int d = 0; d < dim; ++d)
        if (v[d] < hi[d]) {
          auto w = v;
          ++w[d];
          if (volume_(v) != volume_(w))
            faces.push_back(aligned(v) + 0.5 * volume_.spacing[d] * Point<dim>::Unit(d));
        }
      return true;
    });
    if (faces.size() < std::size_t(dim))
      return false;
    Point<dim> centre = Point<dim>::Zero();
    for (const auto& x : faces)
      centre += x;
    centre /= double(faces.size());
    Matrix<dim> covariance = Matrix<dim>::Zero();
    for (const auto& x : faces)
      covariance += (x - centre) * (x - centre).transpose();
    const Eigen::SelfAdjointEigenSolver<Matrix<dim>> eigen(covariance);
    Point<dim> normal = eigen.eigenvectors().col(0); // smallest eigenvalue
    const double tolerance = threshold * voxel_;
    for (const auto& x : faces)
      if (std::abs(normal.dot(x - centre)) > tolerance)
        return false;
    // Every line of voxels along an axis changes label at most once: each coarse edge then
    // crosses the interface once at most, and no sliver of either label hides between its ends.
    bool monotone = true;
    for (int d = 0; d < dim && monotone; ++d)
      for_each_index_in_box(lo, hi, [&](const std::array<std::ptrdiff_t, dim>& v) {
        if (v[d] != lo[d])
          return true;
        int changes = 0;
        for (auto w = v; w[d] < hi[d]; ++w[d]) {
          auto next = w;
          ++next[d];
          changes += volume_(next) != volume_(w);
        }
        monotone = changes <= 1;
        return monotone;
      });
    return monotone && each_label_in_one_piece(lo, hi);
  }

  // Section 4.2 of the seed: the box holds one piece of each label (face-connected inside it),
  // so one coarse interface stands for one fine one (two diagonal corners of a label would
  // otherwise pass the tests above and merge in the mesh).
  bool each_label_in_one_piece(const std::array<std::ptrdiff_t, dim>& lo,
                               const std::array<std::ptrdiff_t, dim>& hi) const {
    std::array<std::size_t, dim> n, stride;
    std::size_t total = 1;
    for (int d = 0; d < dim; ++d) {
      n[d] = std::size_t(hi[d] - lo[d] + 1);
      stride[d] = total;
      total *= n[d];
    }
    std::vector<Label> label(total);
    for_each_index_in_box(lo, hi, [&](const std::array<std::ptrdiff_t, dim>& v) {
      std::size_t i = 0;
      for (int d = 0; d < dim; ++d)
        i += stride[d] * std::size_t(v[d] - lo[d]);
      label[i] = volume_(v);
      return true;
    });
    std::vector<char> seen(total, 0);
    std::vector<std::size_t> stack;
    int pieces = 0;
    for (std::size_t start = 0; start < total; ++start) {
      if (seen[start])
        continue;
      if (++pieces > 2)
        return false;
      seen[start] = 1;
      stack.assign(1, start);
      while (!stack.empty()) {
        const std::size_t i = stack.back();
        stack.pop_back();
        for (int d = 0; d < dim; ++d) {
          const std::size_t x = i / stride[d] % n[d];
          for (const int step : {-1, 1}) {
            if ((step < 0 && x == 0) || (step > 0 && x + 1 == n[d]))
              continue;
            const std::size_t j = step < 0 ? i - stride[d] : i + stride[d];
            if (!seen[j] && label[j] == label[i]) {
              seen[j] = 1;
              stack.push_back(j);
            }
          }
        }
      }
    }
    return true;
  }

  const LabelVolume<dim>& volume_;
  const AdaptivityParameters& adaptivity_;
  const LeafGeometry<dim>& geometry_;
  double voxel_;
  SizeBoxIndex<dim> boxes_;
  double interface_size_;
};

// Section 4.2 of the seed, for pieces of labels: a piece no grid point samples (the nearest voxel
// of none of the leaf corners) gets no element and disappears. The leaf holding the first voxel
// of every such piece of at least min_voxels voxels is split and the tree balanced again, until
// every piece has a grid point or that leaf is at the finest level.
template <int dim>
void keep_components(const LabelVolume<dim>& volume, const AdaptivityParameters& adaptivity,
                     unsigned int threads, LabelOctree<dim>& octree) {
  if (adaptivity.min_component_voxels == 0)
    return;
  const VoxelComponents pieces = voxel_components(volume, threads);
  std::vector<std::uint32_t> candidates;
  for (std::size_t c = 0; c < pieces.label.size(); ++c)
    if (pieces.n_voxels[c] >= adaptivity.min_component_voxels)
      candidates.push_back(static_cast<std::uint32_t>(c));
  std::array<std::size_t, dim> stride;
  stride[0] = 1;
  for (int d = 1; d < dim; ++d)
    stride[d] = stride[d - 1] * volume.size[d - 1];
  const LeafGeometry<dim>& geometry = octree.geometry;
  AdaptiveOctree<dim>& tree = octree.tree;
  std::vector<char> sampled(pieces.label.size()), refined(pieces.label.size());
  for (;;) {
    std::fill(sampled.begin(), sampled.end(), 0);
    for (const auto& leaf : tree.leaves())
      for (unsigned int corner = 0; corner < (1u << dim); ++corner) {
        std::size_t p = 0;
        for (int d = 0; d < dim; ++d) {
          const std::int64_t x = leaf.anchor[d] + ((corner >> d) & 1 ? leaf.width() : 0);
          p += stride[d] *
               std::size_t(std::clamp<std::ptrdiff_t>(std::llround(geometry.voxel_coordinate(d, x)),
                                                      0, std::ptrdiff_t(volume.size[d]) - 1));
        }
        sampled[pieces.of_voxel[p]] = 1;
      }
    std::vector<char> marked;
    bool any = false;
    const auto mark_around = [&](std::uint32_t c, double reach) {
      std::array<double, dim> v;
      std::size_t p = pieces.first_voxel[c];
      for (int d = 0; d < dim; ++d) {
        v[d] = double(p % volume.size[d]);
        p /= volume.size[d];
      }
      bool marked_any = false;
      for (unsigned int corner = 0; corner < (1u << dim); ++corner) {
        typename AdaptiveOctree<dim>::Coordinates unit;
        for (int d = 0; d < dim; ++d) {
          const double x = v[d] + ((corner >> d) & 1 ? reach : -reach);
          unit[d] = std::clamp<std::int64_t>(
              std::int64_t(std::floor((x - geometry.offset[d]) / geometry.unit_voxels(d))), 0,
              tree.n_units()[d] - 1);
        }
        const std::size_t leaf = tree.locate(unit);
        if (tree.leaves()[leaf].level > octree.geometry_level) {
          marked[leaf] = 1;
          refined[c] = 1;
          marked_any = true;
        }
      }
      return marked_any;
    };
    // The leaf holding the first voxel of an unsampled piece is split down to the finest
    // level; pieces smaller than a block of 2^dim voxels get the finest leaves all around that
    // voxel (with coarse leaves around, their elements reach into the neighbours' voxels). One
    // balance for all of it: it is the expensive part.
    for (;;) {
      marked.assign(tree.n_leaves(), 0);
      bool marked_now = false;
      for (const std::uint32_t c : candidates)
        if (!sampled[c])
          marked_now |= mark_around(c, 0);
        else if (pieces.n_voxels[c] < (1u << dim))
          marked_now |= mark_around(c, 0.25);
      if (!marked_now)
        break;
      tree.refine_marked(marked);
      any = true;
    }
    if (!any)
      break;
    tree.balance(adaptivity.grading, threads);
  }
  octree.components_refined = std::size_t(std::count(refined.begin(), refined.end(), 1));
  octree.components_lost = std::size_t(std::count_if(candidates.begin(), candidates.end(),
                                                     [&](std::uint32_t c) { return !sampled[c]; }));
}

} // namespace

template <int dim>
LabelOctree<dim> build_label_octree(const LabelVolume<dim>& volume,
                                    const MeshingParameters& parameters) {
  const AdaptivityParameters& adaptivity = parameters.adaptivity;
  LeafGeometry<dim> geometry;
  const int geometry_finest = level_for_size(volume, adaptivity.min_size, "--min-size");
  geometry.finest_level = geometry_finest;
  if (adaptivity.lattice_size > 0) {
    geometry.finest_level = level_for_size(volume, adaptivity.lattice_size, "the lattice size");
    if (geometry.finest_level > geometry_finest)
      throw Error("the leaf lattice is coarser than --min-size");
  }
  const int coarsest =
      adaptivity.max_size > 0 ? level_for_size(volume, adaptivity.max_size, "--max-size") : 4;
  if (coarsest < geometry.finest_level)
    throw Error("--max-size is smaller than --min-size");
  typename AdaptiveOctree<dim>::Coordinates n_units;
  std::int64_t largest = 0;
  for (int d = 0; d < dim; ++d) {
    const auto n = static_cast<std::int64_t>(volume.size[d]);
    std::int64_t points;
    geometry.refinement = anisotropy_refinement(volume);
    const int level = geometry.finest_level - geometry.refinement[d]; // of the unit, in voxels
    if (level >= 0) {
      // As the uniform lattice: the points closest to the image's extent, centred in it.
      const std::int64_t stride = std::int64_t(1) << level;
      points = std::max<std::int64_t>(1, std::llround(double(n) / double(stride)));
      while (points > 1 && (points - 1) * stride > n - 1)
        --points;
      geometry.offset[d] = double((n - 1 - (points - 1) * stride) / 2);
    } else {
      points = (n - 1) * (std::int64_t(1) << -level) + 1;
      // Leaves below the voxel size: half a unit off the voxel centres, so that no grid point
      // (and no leaf face) lies on a voxel face, where the labels change. There a grid point's
      // label would be a tie, and an interface on a leaf face could not hold its minimizers.
      if (geometry.finest_level < 0)
        geometry.offset[d] = std::ldexp(0.5, level);
    }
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
  result.geometry_level = unsigned(geometry_finest - geometry.finest_level);
  const SizeCriteria<dim> criteria(volume, adaptivity, result.geometry);
  result.tree.refine_top_down(
      [&](const typename AdaptiveOctree<dim>::Leaf& leaf) {
        return leaf.level > result.geometry_level && criteria.split(leaf);
      },
      parameters.threads);
  result.tree.balance(adaptivity.grading, parameters.threads);
  keep_components(volume, adaptivity, parameters.threads, result);
  return result;
}

template <int dim>
std::array<double, dim> world_to_units(const LabelVolume<dim>& volume,
                                       const LeafGeometry<dim>& geometry, const Point<dim>& world) {
  const Point<dim> scaled = volume.direction.inverse() * (world - volume.origin);
  std::array<double, dim> units;
  for (int d = 0; d < dim; ++d)
    units[d] = (scaled[d] / volume.spacing[d] - geometry.offset[d]) / geometry.unit_voxels(d);
  return units;
}

template <int dim>
std::size_t leaf_at(const LabelOctree<dim>& octree, const LabelVolume<dim>& volume,
                    const Point<dim>& world) {
  const auto units = world_to_units(volume, octree.geometry, world);
  typename AdaptiveOctree<dim>::Coordinates unit;
  for (int d = 0; d < dim; ++d)
    unit[d] = std::clamp<std::int64_t>(std::int64_t(std::floor(units[d])), 0,
                                       octree.tree.n_units()[d] - 1);
  return octree.tree.locate(unit);
}

template <int dim>
bool may_split(const LabelOctree<dim>& octree, const typename AdaptiveOctree<dim>::Leaf& leaf) {
  if (leaf.level == 0)
    return false;
  const int child_level_in_voxels = octree.geometry.finest_level + int(leaf.level) - 1;
  if (child_level_in_voxels >= 0)
    return true;
  for (int d = 0; d < dim; ++d) {
    const double margin = 1 / octree.geometry.unit_voxels(d); // a voxel, in units
    if (double(leaf.anchor[d]) < margin ||
        double(leaf.anchor[d] + leaf.width()) > double(octree.tree.n_units()[d]) - margin)
      return false;
  }
  return true;
}

template bool may_split<2>(const LabelOctree<2>&, const AdaptiveOctree<2>::Leaf&);
template bool may_split<3>(const LabelOctree<3>&, const AdaptiveOctree<3>::Leaf&);
template std::array<double, 2> world_to_units<2>(const LabelVolume<2>&, const LeafGeometry<2>&,
                                                 const Point<2>&);
template std::array<double, 3> world_to_units<3>(const LabelVolume<3>&, const LeafGeometry<3>&,
                                                 const Point<3>&);
template std::size_t leaf_at<2>(const LabelOctree<2>&, const LabelVolume<2>&, const Point<2>&);
template std::size_t leaf_at<3>(const LabelOctree<3>&, const LabelVolume<3>&, const Point<3>&);
template std::array<int, 2> anisotropy_refinement<2>(const LabelVolume<2>&);
template std::array<int, 3> anisotropy_refinement<3>(const LabelVolume<3>&);
template double leaf_unit_size(const LabelVolume<2>&);
template double leaf_unit_size(const LabelVolume<3>&);
template double mean_voxel_size<2>(const LabelVolume<2>&);
template double mean_voxel_size<3>(const LabelVolume<3>&);
template LabelOctree<2> build_label_octree<2>(const LabelVolume<2>&, const MeshingParameters&);
template LabelOctree<3> build_label_octree<3>(const LabelVolume<3>&, const MeshingParameters&);

} // namespace labelmesh
