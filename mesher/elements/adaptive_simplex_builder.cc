// Edge-based triangles and tetrahedra on the adaptive octree (seed paper, 4.3.1, 4.5).
//
// The same construction as the uniform lattice (simplex_builder.cc), on the units of OctreeDual:
// each minimal edge's ring of 3 or 4 minimizers (2 in 2D) and each meshed end point form a
// pyramid, split along the better diagonal, or a tetrahedron. Hermite data come from every
// minimal edge whose end points differ, at whatever level; each dual cell solves one QEF over
// the edges around it; minimizers whose elements get too small are pulled back to their cell
// centres, as on the uniform lattice.
#include "mesher/elements/adaptive_simplex_builder.h"

#include "mesher/core/parallel.h"
#include "mesher/elements/simplex_measure.h"
#include "mesher/hermite/interface_crossing.h"
#include "mesher/hermite/slice_interpolation.h"
#include "mesher/minimizers/cell_minimizer.h"
#include "mesher/minimizers/minimizer_positions.h"
#include "mesher/octree/build_octree.h"
#include "mesher/octree/octree_dual.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <tuple>

namespace labelmesh {

namespace {

template <int dim>
struct Crossing {
  Point<dim> position, normal;
};

template <int dim>
class DualMinimizers : public MinimizerPositions<dim> {
public:
  template <typename Box, typename Data>
  DualMinimizers(std::size_t n, const Box& box, const Data& data, const MeshingParameters& p) {
    this->resize(n);
    std::vector<std::size_t> boundary(std::max(1u, p.threads), 0);
    parallel_for_chunks(n, p.threads, [&](std::size_t begin, std::size_t end, unsigned thread) {
      CellMinimizer<dim> minimizer(p.qef_truncation, p.cell_margin);
      std::size_t count = 0; // not boundary[thread]: no false sharing
      for (std::size_t c = begin; c < end; ++c) {
        minimizer.clear();
        data(c, minimizer);
        const CellBox<dim> b = box(c);
        this->set(c, b.centre(), minimizer.solve(b), !minimizer.empty());
        count += !minimizer.empty();
      }
      boundary[thread] = count;
    });
    for (const auto b : boundary)
      n_boundary_cells += b;
  }
  std::size_t n_boundary_cells = 0;
};

template <int dim>
class AdaptiveSimplexBuilder {
public:
  using Dual = OctreeDual<dim>;
  using Unit = typename Dual::EdgeUnit;

  AdaptiveSimplexBuilder(const LabelVolume<dim>& volume, const MeshingParameters& parameters,
                         PhaseLog& log, SimplexBuildStatistics& statistics)
      : volume_(volume), parameters_(parameters), log_(log), statistics_(statistics) {}

  SimplexMesh<dim> run() {
    log_.begin("octree");
    const LabelOctree<dim> octree = build_label_octree(volume_, parameters_);
    return run(octree);
  }

  SimplexMesh<dim> run(const LabelOctree<dim>& octree) {
    const auto meshed_labels = select_meshed_labels(volume_, parameters_);
    statistics_.meshed_labels = meshed_labels;
    geometry_ = octree.geometry;
    statistics_.leaves_per_level = octree.tree.leaves_per_level();
    statistics_.finest_level = geometry_.finest_level;
    statistics_.n_components_refined = octree.components_refined;
    statistics_.n_components_lost = octree.components_lost;
    statistics_.leaf_size = std::ldexp(leaf_unit_size(volume_), geometry_.finest_level);
    if (geometry_.anisotropic())
      slices_.emplace(volume_, thick_axis(volume_), parameters_.threads);
    tree_ = &octree.tree;

    log_.begin("octree dual");
    Dual dual(octree.tree, parameters_.threads);
    dual_ = &dual;
    statistics_.n_leaf_points = dual.points().size();
    statistics_.n_ghost_cells = dual.n_ghost_cells();

    log_.begin("hermite data");
    point_labels();
    meshed_.assign(labels_.size(), 0);
    for (std::size_t p = 0; p < labels_.size(); ++p)
      meshed_[p] = std::binary_search(meshed_labels.begin(), meshed_labels.end(), labels_[p]);
    hermite_data();

    log_.begin("minimizers");
    DualMinimizers<dim> minimizers(
        dual.cells().size(), [&](std::size_t c) { return cell_box(c); },
        [&](std::size_t c, CellMinimizer<dim>& m) {
          const auto [begin, end] = dual.units_of_cell(c);
          for (std::size_t k = begin; k < end; ++k) {
            const std::int64_t h = crossing_of_unit_[dual.cell_units()[k]];
            if (h >= 0)
              m.add(crossings_[h].position, crossings_[h].normal);
          }
        },
        parameters_);
    minimizers_ = &minimizers;
    statistics_.n_boundary_cells = minimizers.n_boundary_cells;

    log_.begin("elements");
    choose_diagonals_and_repair();
    SimplexMesh<dim> mesh = emit();
    if (parameters_.adaptivity.match_volumes) {
      log_.begin("volume matching");
      double voxel = 1;
      for (int d = 0; d < dim; ++d)
        voxel *= volume_.spacing[d];
      // The image's volume of each label: its voxels, or the sum of its fractions.
      std::map<Label, double> image;
      if (volume_.has_fractions())
        for (std::size_t m = 0; m < volume_.fraction_labels.size(); ++m) {
          double sum = 0;
          for (const float f : volume_.fractions[m])
            sum += f;
          image[volume_.fraction_labels[m]] = sum * voxel;
        }
      else
        for (const auto& [label, count] : count_voxels(volume_))
          image[label] = double(count) * voxel;
      std::map<Label, double> targets;
      for (const Label l : meshed_labels)
        if (const auto it = image.find(l); it != image.end())
          targets[l] = it->second;
      statistics_.volume_matching = match_label_volumes(mesh, targets, parameters_.threads);
    }
    log_.end();
    return mesh;
  }

private:
  // Labels of the grid points: the nearest voxel's, or between thick slices the interpolated one.
  void point_labels() {
    const auto& points = dual_->points();
    labels_.resize(points.size());
    parallel_for_chunks(
        points.size(), parameters_.threads, [&](std::size_t begin, std::size_t end, unsigned) {
          for (std::size_t p = begin; p < end; ++p)
            labels_[p] = slices_ ? slice_label(points[p]) : volume_(nearest_voxel(points[p]));
        });
  }

  // A grid point between thick slices: its pixel in the slice, and its index along the slices.
  std::pair<std::array<std::ptrdiff_t, dim>, double>
  slice_position(const typename Dual::Coordinates& x) const {
    const int thick = slices_->thick_axis();
    auto pixel = nearest_voxel(x);
    const double along = std::clamp(geometry_.voxel_coordinate(thick, x[thick]), 0.0,
                                    double(volume_.size[thick] - 1));
    return {pixel, along};
  }

  Label slice_label(const typename Dual::Coordinates& x) const {
    const auto [pixel, along] = slice_position(x);
    return slices_->label(pixel, along);
  }

  // Anisotropic voxels: where the interpolated distances of the two labels are equal, searched
  // in steps of the finest unit along the edge; the normal is their difference's gradient.
  Crossing<dim> slice_crossing(const Unit& unit) const {
    const int axis = unit.axis;
    const auto& x0 = dual_->points()[unit.low];
    const auto& x1 = dual_->points()[unit.high];
    const Label a = labels_[unit.low], b = labels_[unit.high];
    const std::int64_t steps = x1[axis] - x0[axis];
    auto x = x0;
    const auto f_at = [&](const typename Dual::Coordinates& y) {
      const auto [pixel, along] = slice_position(y);
      return slices_->difference(pixel, along, a, b);
    };
    double f0 = f_at(x), t = 0.5;
    auto at = x0;
    for (std::int64_t k = 0; k < steps; ++k) {
      auto y = x;
      ++y[axis];
      const double f1 = f_at(y);
      if (f0 >= 0 && f1 <= 0 && f0 > f1) {
        t = (double(k) + f0 / (f0 - f1)) / double(steps);
        at = x;
        break;
      }
      x = y;
      f0 = f1;
    }
    Crossing<dim> c;
    for (int d = 0; d < dim; ++d)
      c.position[d] = geometry_.voxel_coordinate(d, x0[d]) * volume_.spacing[d];
    c.position[axis] += t * double(steps) * geometry_.unit_voxels(axis) * volume_.spacing[axis];
    const auto [pixel, along] = slice_position(at);
    // At the crossing's position along the slices (the pixel is that of the step's start).
    const int thick = slices_->thick_axis();
    const double crossing_along = axis == thick
                                      ? geometry_.voxel_coordinate(thick, x0[thick]) +
                                            t * double(steps) * geometry_.unit_voxels(thick)
                                      : along;
    const Point<dim> g = slices_->gradient(pixel, crossing_along, a, b);
    const double norm = g.norm();
    c.normal = norm > 0 ? Point<dim>(-g / norm) : Point<dim>::Zero();
    return c;
  }

  std::array<std::ptrdiff_t, dim> nearest_voxel(const typename Dual::Coordinates& x) const {
    std::array<std::ptrdiff_t, dim> v;
    for (int d = 0; d < dim; ++d)
      v[d] = std::clamp<std::ptrdiff_t>(std::llround(geometry_.voxel_coordinate(d, x[d])), 0,
                                        static_cast<std::ptrdiff_t>(volume_.size[d]) - 1);
    return v;
  }

  // Hermite data of every minimal edge whose end points differ.
  void hermite_data() {
    const auto& units = dual_->units();
    crossing_of_unit_.assign(units.size(), -1);
    std::vector<std::size_t> changing;
    for (std::size_t u = 0; u < units.size(); ++u)
      if (!units[u].is_half_edge() && labels_[units[u].low] != labels_[units[u].high])
        changing.push_back(u);
    crossings_.resize(changing.size());
    const bool midpoints = !parameters_.smoothed_interface_positions && !volume_.has_fractions();
    parallel_for_chunks(changing.size(), parameters_.threads,
                        [&](std::size_t begin, std::size_t end, unsigned) {
                          MaterialField<dim> field(volume_, parameters_.indicator_smoothing_passes);
                          for (std::size_t k = begin; k < end; ++k)
                            crossings_[k] = crossing(field, units[changing[k]], midpoints);
                        });
    for (std::size_t k = 0; k < changing.size(); ++k)
      crossing_of_unit_[changing[k]] = static_cast<std::int64_t>(k);
    statistics_.n_material_change_edges = changing.size();
  }

  Crossing<dim> crossing(const MaterialField<dim>& field, const Unit& unit, bool midpoints) const {
    if (slices_)
      return slice_crossing(unit);
    const int axis = unit.axis;
    const auto& x0 = dual_->points()[unit.low];
    const auto& x1 = dual_->points()[unit.high];
    const Label a = labels_[unit.low], b = labels_[unit.high];
    const double length = double(x1[axis] - x0[axis]) * geometry_.unit_voxels(axis);
    Crossing<dim> c;
    if (geometry_.unit_voxels(axis) >= 1 || length >= 1) {
      // End points on voxel centres: the search along the voxels of the edge.
      std::array<std::ptrdiff_t, dim> from;
      for (int d = 0; d < dim; ++d)
        from[d] = std::llround(geometry_.voxel_coordinate(d, x0[d]));
      const std::ptrdiff_t steps = std::llround(length);
      locate_interface<dim>(field, from, axis, steps, a, b, midpoints, c.position, c.normal);
      if (midpoints && steps > 1) {
        // A coarse edge (a flat interface): the face between the first two voxels that differ.
        auto v = from;
        for (std::ptrdiff_t k = 1; k <= steps; ++k) {
          ++v[axis];
          if (volume_(v) != a) {
            c.position[axis] = (double(v[axis]) - 0.5) * volume_.spacing[axis];
            break;
          }
        }
      }
      return c;
    }
    // Below a voxel the labels change where the nearest voxel does: between the voxels of the
    // two end points, kept on the edge.
    const auto from = nearest_voxel(x0);
    locate_interface<dim>(field, from, axis, 1, a, b, midpoints, c.position, c.normal);
    const double h = volume_.spacing[axis];
    const double lo = geometry_.voxel_coordinate(axis, x0[axis]) * h;
    const double span = length * h;
    c.position[axis] = std::clamp(c.position[axis], lo + 0.02 * span, lo + 0.98 * span);
    for (int d = 0; d < dim; ++d)
      if (d != axis)
        c.position[d] = geometry_.voxel_coordinate(d, x0[d]) * volume_.spacing[d];
    // A label map below the voxel size is the voxels' staircase: the interface here is the voxel
    // face, normal to the edge. (Smoothed normals tilt where three or more labels meet, which
    // would move junction lines and planar interfaces off the faces the image puts them on.)
    if (!volume_.has_fractions() && midpoints) {
      c.normal = Point<dim>::Zero();
      c.normal[axis] = 1;
    }
    return c;
  }

  // A dual cell's extent in aligned world coordinates; ghost axes are pinned to the box face.
  CellBox<dim> cell_box(std::size_t c) const {
    const auto& cell = dual_->cells()[c];
    const auto& leaf = tree_->leaves()[cell.leaf];
    CellBox<dim> box;
    for (int d = 0; d < dim; ++d) {
      const double h = volume_.spacing[d];
      if (cell.outside[d] != 0) {
        box.pinned[d] = true;
        box.pinned_value[d] = cell.outside[d] < 0 ? -0.5 * h : (double(volume_.size[d]) - 0.5) * h;
        box.lower[d] = box.upper[d] = box.pinned_value[d];
      } else {
        box.lower[d] = geometry_.voxel_coordinate(d, leaf.anchor[d]) * h;
        box.upper[d] = geometry_.voxel_coordinate(d, leaf.anchor[d] + leaf.width()) * h;
      }
    }
    return box;
  }

  Point<dim> point_position(std::uint32_t p) const {
    const auto& x = dual_->points()[p];
    Point<dim> y;
    for (int d = 0; d < dim; ++d)
      y[d] = geometry_.voxel_coordinate(d, x[d]) * volume_.spacing[d];
    return y;
  }

  bool is_meshed(std::uint32_t p) const { return p != Dual::box_face && meshed_[p]; }
  bool touches_meshed(const Unit& unit) const {
    return is_meshed(unit.low) || is_meshed(unit.high);
  }

  // The facets of a unit's base for a diagonal choice, ordered so that (facet, high end) is a
  // positively oriented simplex.
  static std::vector<std::array<std::uint32_t, dim>> base_facets(const Unit& unit, int diagonal) {
    const auto& m = unit.ring;
    if constexpr (dim == 2)
      return {{m[0], m[1]}};
    else {
      if (unit.n_ring == 3)
        return {{m[0], m[1], m[2]}};
      if (diagonal == 0)
        return {{m[0], m[1], m[2]}, {m[0], m[2], m[3]}};
      return {{m[0], m[1], m[3]}, {m[1], m[2], m[3]}};
    }
  }

  template <typename Visit>
  void for_each_simplex(const Unit& unit, int diagonal, const Visit& visit) const {
    for (const auto& facet : base_facets(unit, diagonal)) {
      if (is_meshed(unit.high))
        visit(facet, unit.high);
      if (is_meshed(unit.low)) {
        auto reversed = facet;
        std::swap(reversed[0], reversed[1]);
        visit(reversed, unit.low);
      }
    }
  }

  double min_relative_volume() const {
    return volume_.has_fractions() ? 0.1 * parameters_.min_relative_volume
                                   : parameters_.min_relative_volume;
  }

  // Smallest measure of the unit's simplices relative to their measure with all minimizers
  // centred, and the cells of those below the threshold.
  double evaluate(const Unit& unit, int diagonal, std::vector<std::size_t>* bad,
                  std::vector<std::size_t>* free = nullptr) const {
    double worst = std::numeric_limits<double>::infinity();
    for_each_simplex(unit, diagonal,
                     [&](const std::array<std::uint32_t, dim>& facet, std::uint32_t apex) {
                       std::array<Point<dim>, dim + 1> x, reference;
                       for (int k = 0; k < dim; ++k) {
                         x[k] = minimizers_->position(facet[k]);
                         reference[k] = minimizers_->centre(facet[k]);
                       }
                       x[dim] = reference[dim] = point_position(apex);
                       const double centred = simplex_measure<dim>(reference);
                       const double ratio = centred > 0 ? simplex_measure<dim>(x) / centred
                                                        : -std::numeric_limits<double>::infinity();
                       worst = std::min(worst, ratio);
                       if (bad && ratio < min_relative_volume())
                         for (int k = 0; k < dim; ++k) {
                           if (!minimizers_->is_centred(facet[k]))
                             bad->push_back(facet[k]);
                           if (free && !minimizers_->has_data(facet[k]) && !relocated_[facet[k]])
                             free->push_back(facet[k]);
                         }
                     });
    return worst;
  }

  // The unit's better diagonal and its worst relative measure with it.
  std::pair<int, double> best_diagonal(const Unit& unit) const {
    const double q0 = evaluate(unit, 0, nullptr);
    if (dim == 3 && unit.n_ring == 4) {
      const double q1 = evaluate(unit, 1, nullptr);
      if (q1 > q0)
        return {1, q1};
    }
    return {0, q0};
  }

  // Units that could emit the same base triangle: the two halves of a coarse leaf's edge split by
  // a finer leaf's corner share the three coarse cells around it, and if both take the diagonal
  // between the two coarse cells beside the finer quadrant, the triangle of those three is a base
  // facet twice. Where the middle point is meshed one of the two choices is inverted, so each
  // unit's best diagonal avoids it; where it is not, nothing does. Such units form a group, and a
  // group's diagonals are chosen together (group_of_[u] is its first unit).
  void find_diagonal_groups() {
    const auto& units = dual_->units();
    group_of_.resize(units.size());
    for (std::size_t u = 0; u < units.size(); ++u)
      group_of_[u] = static_cast<std::uint32_t>(u);
    if constexpr (dim == 3) {
      struct Candidate {
        std::array<std::uint32_t, 3> triangle;
        std::uint32_t unit;
      };
      // Two of a triangle's three cells lie diagonally across the unit, so another unit sharing
      // the triangle lies on the same line, and each of the three cells spans both: only
      // triangles of cells longer than the unit can be shared (never on half edges, whose line
      // holds no other unit on their side).
      const auto& points = dual_->points();
      const auto longer = [&](std::uint32_t cell, std::int64_t length) {
        return tree_->leaves()[dual_->cells()[cell].leaf].width() > length;
      };
      std::vector<Candidate> candidates;
      for (std::size_t u = 0; u < units.size(); ++u) {
        const Unit& unit = units[u];
        if (unit.is_half_edge() || !touches_meshed(unit))
          continue;
        const std::int64_t length = points[unit.high][unit.axis] - points[unit.low][unit.axis];
        for (int diagonal = 0; diagonal < (unit.n_ring == 4 ? 2 : 1); ++diagonal)
          for (auto facet : base_facets(unit, diagonal))
            if (longer(facet[0], length) && longer(facet[1], length) && longer(facet[2], length)) {
              std::sort(facet.begin(), facet.end());
              candidates.push_back({facet, static_cast<std::uint32_t>(u)});
            }
      }
      std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
        return std::tie(a.triangle, a.unit) < std::tie(b.triangle, b.unit);
      });
      const auto find = [&](std::uint32_t u) {
        while (group_of_[u] != u)
          u = group_of_[u] = group_of_[group_of_[u]];
        return u;
      };
      for (std::size_t k = 1; k < candidates.size(); ++k)
        if (candidates[k].triangle == candidates[k - 1].triangle &&
            candidates[k].unit != candidates[k - 1].unit) {
          const std::uint32_t a = find(candidates[k].unit), b = find(candidates[k - 1].unit);
          group_of_[std::max(a, b)] = std::min(a, b);
        }
      for (std::size_t u = 0; u < units.size(); ++u)
        group_of_[u] = find(static_cast<std::uint32_t>(u));
    }
    group_members_.clear();
    in_group_.assign(units.size(), 0);
    for (std::size_t u = 0; u < units.size(); ++u)
      if (group_of_[u] != u) {
        group_members_.emplace_back(group_of_[u], static_cast<std::uint32_t>(u));
        in_group_[u] = in_group_[group_of_[u]] = 1;
      }
    std::sort(group_members_.begin(), group_members_.end());
  }

  // Whether the units' base triangles, with these diagonals, are all distinct.
  bool distinct_base_facets(const std::vector<std::uint32_t>& members,
                            const std::vector<std::uint8_t>& diagonals) const {
    std::vector<std::array<std::uint32_t, dim>> facets;
    for (std::size_t k = 0; k < members.size(); ++k)
      for (auto facet : base_facets(dual_->units()[members[k]], diagonals[k])) {
        std::sort(facet.begin(), facet.end());
        facets.push_back(facet);
      }
    std::sort(facets.begin(), facets.end());
    return std::adjacent_find(facets.begin(), facets.end()) == facets.end();
  }

  // Each unit's better diagonal; in a group, the best choice whose base triangles are distinct
  // (the units' own best choices where those are).
  void settle(std::size_t u, std::vector<std::size_t>& bad, std::vector<std::size_t>& free) {
    const auto& units = dual_->units();
    if (!in_group_[u]) { // nearly every unit: alone
      const int best = best_diagonal(units[u]).first;
      diagonal_[u] = static_cast<std::uint8_t>(best);
      evaluate(units[u], best, &bad, &free);
      return;
    }
    std::vector<std::uint32_t> members{static_cast<std::uint32_t>(u)};
    const auto first = std::lower_bound(group_members_.begin(), group_members_.end(),
                                        std::pair<std::uint32_t, std::uint32_t>(u, 0));
    for (auto it = first; it != group_members_.end() && it->first == u; ++it)
      members.push_back(it->second);
    std::vector<std::uint8_t> chosen(members.size());
    std::vector<std::array<double, 2>> quality(members.size());
    for (std::size_t k = 0; k < members.size(); ++k) {
      const Unit& unit = units[members[k]];
      quality[k][0] = evaluate(unit, 0, nullptr);
      quality[k][1] =
          unit.n_ring == 4 ? evaluate(unit, 1, nullptr) : -std::numeric_limits<double>::infinity();
      chosen[k] = quality[k][1] > quality[k][0];
    }
    if (members.size() > 1 && !distinct_base_facets(members, chosen) && members.size() <= 12) {
      // The valid combination whose worst element is best (first in enumeration order on ties).
      double best_worst = -std::numeric_limits<double>::infinity();
      std::optional<std::vector<std::uint8_t>> best;
      std::vector<std::uint8_t> trial(members.size());
      for (std::uint32_t code = 0; code < (1u << members.size()); ++code) {
        bool possible = true;
        double worst = std::numeric_limits<double>::infinity();
        for (std::size_t k = 0; k < members.size(); ++k) {
          trial[k] = (code >> k) & 1;
          possible = possible && (trial[k] == 0 || units[members[k]].n_ring == 4);
          worst = std::min(worst, quality[k][trial[k]]);
        }
        if (possible && (!best || worst > best_worst) && distinct_base_facets(members, trial)) {
          best = trial;
          best_worst = worst;
        }
      }
      if (best)
        chosen = *best;
    }
    for (std::size_t k = 0; k < members.size(); ++k) {
      diagonal_[members[k]] = chosen[k];
      evaluate(units[members[k]], chosen[k], &bad, &free);
    }
  }

  // A minimizer without Hermite data moved to where the worst element around it is best, among
  // a 3^dim lattice of its cell: this changes no material's shape, so a coarse leaf holding a flat
  // interface next to finer leaves keeps its minimizer on the interface.
  void relocate_free(std::size_t c) {
    relocated_[c] = 1;
    const CellBox<dim> box = cell_box(c);
    const auto [begin, end] = dual_->units_of_cell(c);
    const auto worst_around = [&]() {
      double worst = std::numeric_limits<double>::infinity();
      for (std::size_t k = begin; k < end; ++k) {
        const Unit& unit = dual_->units()[dual_->cell_units()[k]];
        if (touches_meshed(unit))
          worst = std::min(worst, best_diagonal(unit).second);
      }
      return worst;
    };
    Point<dim> best = minimizers_->position(c);
    double best_worst = worst_around();
    for (int k = 0; k < ipow(3, dim); ++k) {
      Point<dim> x;
      for (int d = 0, code = k; d < dim; ++d, code /= 3) {
        const double middle = 0.5 * (box.lower[d] + box.upper[d]);
        x[d] = middle + 0.4 * double(code % 3 - 1) * (box.upper[d] - box.lower[d]);
      }
      minimizers_->relocate(c, x);
      const double w = worst_around();
      if (w > best_worst) {
        best_worst = w;
        best = x;
      }
    }
    minimizers_->relocate(c, best);
  }

  static constexpr int ipow(int b, int e) { return e == 0 ? 1 : b * ipow(b, e - 1); }

  void choose_diagonals_and_repair() {
    const auto& units = dual_->units();
    find_diagonal_groups();
    diagonal_.assign(units.size(), 0);
    const unsigned int threads = std::max(1u, parameters_.threads);
    relocated_.assign(minimizers_->n_cells(), 0);
    std::vector<std::vector<std::size_t>> bad_per_thread(threads), free_per_thread(threads);
    parallel_for_chunks(units.size(), threads,
                        [&](std::size_t begin, std::size_t end, unsigned int thread) {
                          for (std::size_t u = begin; u < end; ++u)
                            if (touches_meshed(units[u]) && group_of_[u] == u)
                              settle(u, bad_per_thread[thread], free_per_thread[thread]);
                        });
    std::vector<std::size_t> bad, free;
    for (unsigned int t = 0; t < threads; ++t) {
      bad.insert(bad.end(), bad_per_thread[t].begin(), bad_per_thread[t].end());
      free.insert(free.end(), free_per_thread[t].begin(), free_per_thread[t].end());
    }
    // Each round moves the free minimizers next to bad elements (once each, in cell order), or
    // when there are none pulls the others halfway to their centres.
    while (!bad.empty() || !free.empty()) {
      ++statistics_.repair_rounds;
      std::vector<std::size_t>& cells = free.empty() ? bad : free;
      std::sort(cells.begin(), cells.end());
      cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
      std::vector<std::uint32_t> around;
      const auto add_units_of = [&](std::size_t c) {
        const auto [begin, end] = dual_->units_of_cell(c);
        around.insert(around.end(), dual_->cell_units().begin() + begin,
                      dual_->cell_units().begin() + end);
      };
      for (const std::size_t c : cells) {
        if (&cells == &free)
          relocate_free(c);
        else
          minimizers_->pull(c);
        add_units_of(c);
      }
      if (&cells == &free) // the elements still bad are found again below
        for (const std::size_t c : bad)
          add_units_of(c);
      for (auto& u : around)
        u = group_of_[u];
      std::sort(around.begin(), around.end());
      around.erase(std::unique(around.begin(), around.end()), around.end());
      bad.clear();
      free.clear();
      for (const auto u : around)
        if (touches_meshed(units[u]))
          settle(u, bad, free);
    }
    for (std::size_t c = 0; c < minimizers_->n_cells(); ++c)
      if (minimizers_->was_pulled(c)) {
        ++statistics_.n_pulled_minimizers;
        if (minimizers_->is_centred(c))
          ++statistics_.n_centred_minimizers;
      }
  }

  SimplexMesh<dim> emit() {
    SimplexMesh<dim> mesh;
    const std::size_t n_points = dual_->points().size();
    const std::size_t n_provisional = n_points + dual_->cells().size();
    if (n_provisional >= std::numeric_limits<std::uint32_t>::max())
      throw Error("the octree is too large for 32-bit vertex numbers; use a larger --min-size");
    std::vector<std::array<std::uint32_t, dim + 1>> cells;
    std::vector<Label> materials;
    std::vector<std::array<std::uint32_t, dim>> boundary, interfaces;
    std::vector<BoundaryId> boundary_ids;
    std::vector<std::array<Label, 2>> interface_materials;
    const auto cell_vertex = [&](std::uint32_t c) {
      return static_cast<std::uint32_t>(n_points + c);
    };
    const auto& units = dual_->units();
    for (std::size_t u = 0; u < units.size(); ++u) {
      const Unit& unit = units[u];
      if (!touches_meshed(unit))
        continue;
      const int diagonal = diagonal_[u];
      // The level of a minimal edge is that of its length (the finest leaf around it).
      unsigned int level = 0;
      if (!unit.is_half_edge()) {
        const std::int64_t length =
            dual_->points()[unit.high][unit.axis] - dual_->points()[unit.low][unit.axis];
        while ((std::int64_t(2) << level) <= length)
          ++level;
      } else {
        level = std::numeric_limits<unsigned int>::max();
        for (int r = 0; r < unit.n_ring; ++r)
          level = std::min<unsigned int>(level,
                                         tree_->leaves()[dual_->cells()[unit.ring[r]].leaf].level);
      }
      if (statistics_.cells_per_level.size() <= level)
        statistics_.cells_per_level.resize(level + 1, 0);
      const std::size_t cells_before = cells.size();
      for_each_simplex(unit, diagonal,
                       [&](const std::array<std::uint32_t, dim>& facet, std::uint32_t apex) {
                         std::array<std::uint32_t, dim + 1> cell;
                         for (int k = 0; k < dim; ++k)
                           cell[k] = cell_vertex(facet[k]);
                         cell[dim] = apex;
                         cells.push_back(cell);
                         materials.push_back(labels_[apex]);
                       });
      statistics_.cells_per_level[level] += cells.size() - cells_before;
      const bool low = is_meshed(unit.low), high = is_meshed(unit.high);
      for (const auto& facet : base_facets(unit, diagonal)) {
        std::array<std::uint32_t, dim> up;
        for (int k = 0; k < dim; ++k)
          up[k] = cell_vertex(facet[k]);
        if (dim == 2)
          std::swap(up[0], up[1]);
        auto down = up;
        std::swap(down[0], down[1]);
        if (unit.is_half_edge()) {
          boundary.push_back(unit.backward() ? down : up);
          boundary_ids.push_back(
              static_cast<BoundaryId>(2 * unit.axis + (unit.backward() ? 0 : 1)));
        } else if (low != high) {
          boundary.push_back(low ? up : down);
          boundary_ids.push_back(label_surface_boundary_id);
        } else if (low && high && labels_[unit.low] != labels_[unit.high]) {
          const Label a = labels_[unit.low], b = labels_[unit.high];
          interfaces.push_back(a < b ? up : down);
          interface_materials.push_back({std::min(a, b), std::max(a, b)});
        }
      }
    }

    std::vector<std::uint32_t> number(n_provisional, std::numeric_limits<std::uint32_t>::max());
    for (const auto& cell : cells)
      for (const auto v : cell)
        number[v] = 0;
    std::uint32_t next = 0;
    for (std::size_t v = 0; v < n_provisional; ++v)
      if (number[v] == 0)
        number[v] = next++;
    mesh.vertices.resize(next);
    const Matrix<dim>& direction = volume_.direction;
    for (std::size_t v = 0; v < n_provisional; ++v)
      if (number[v] != std::numeric_limits<std::uint32_t>::max()) {
        const Point<dim> aligned = v < n_points ? point_position(static_cast<std::uint32_t>(v))
                                                : minimizers_->position(v - n_points);
        mesh.vertices[number[v]] = volume_.origin + direction * aligned;
      }
    const bool mirrored = direction.determinant() < 0;
    const auto renumber = [&](auto& list) {
      for (auto& item : list) {
        for (auto& v : item)
          v = number[v];
        if (mirrored)
          std::swap(item[0], item[1]);
      }
    };
    renumber(cells);
    renumber(boundary);
    renumber(interfaces);
    mesh.cells = std::move(cells);
    mesh.materials = std::move(materials);
    mesh.boundary_facets = std::move(boundary);
    mesh.boundary_ids = std::move(boundary_ids);
    mesh.interface_facets = std::move(interfaces);
    mesh.interface_materials = std::move(interface_materials);
    return mesh;
  }

  const LabelVolume<dim>& volume_;
  const MeshingParameters& parameters_;
  PhaseLog& log_;
  SimplexBuildStatistics& statistics_;
  LeafGeometry<dim> geometry_;
  const AdaptiveOctree<dim>* tree_ = nullptr;
  const Dual* dual_ = nullptr;
  std::vector<Label> labels_;
  std::vector<char> meshed_;
  std::vector<std::int64_t> crossing_of_unit_;
  std::vector<Crossing<dim>> crossings_;
  DualMinimizers<dim>* minimizers_ = nullptr;
  std::vector<std::uint8_t> diagonal_;
  std::vector<std::uint32_t> group_of_; // units choosing their diagonals together
  std::vector<std::pair<std::uint32_t, std::uint32_t>> group_members_; // (first, other member)
  std::vector<char> in_group_;                    // units with others in their group
  std::vector<char> relocated_;                   // free minimizers moved by the repair (each once)
  std::optional<SliceInterpolation<dim>> slices_; // anisotropic voxels only
};

} // namespace

template <int dim>
SimplexMesh<dim> mesh_simplices_adaptive(const LabelVolume<dim>& volume,
                                         const MeshingParameters& parameters, PhaseLog& log,
                                         SimplexBuildStatistics& statistics) {
  AdaptiveSimplexBuilder<dim> builder(volume, parameters, log, statistics);
  return builder.run();
}

template <int dim>
SimplexMesh<dim> mesh_simplices_on_octree(const LabelVolume<dim>& volume,
                                          const MeshingParameters& parameters,
                                          const LabelOctree<dim>& octree, PhaseLog& log,
                                          SimplexBuildStatistics& statistics) {
  if (!octree.tree.is_balanced())
    throw Error("the octree handed to the mesher is not 2:1 balanced (call balance())");
  AdaptiveSimplexBuilder<dim> builder(volume, parameters, log, statistics);
  return builder.run(octree);
}

template SimplexMesh<2> mesh_simplices_on_octree<2>(const LabelVolume<2>&, const MeshingParameters&,
                                                    const LabelOctree<2>&, PhaseLog&,
                                                    SimplexBuildStatistics&);
template SimplexMesh<3> mesh_simplices_on_octree<3>(const LabelVolume<3>&, const MeshingParameters&,
                                                    const LabelOctree<3>&, PhaseLog&,
                                                    SimplexBuildStatistics&);
template SimplexMesh<2> mesh_simplices_adaptive<2>(const LabelVolume<2>&, const MeshingParameters&,
                                                   PhaseLog&, SimplexBuildStatistics&);
template SimplexMesh<3> mesh_simplices_adaptive<3>(const LabelVolume<3>&, const MeshingParameters&,
                                                   PhaseLog&, SimplexBuildStatistics&);

} // namespace labelmesh
