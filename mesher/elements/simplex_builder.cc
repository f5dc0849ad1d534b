#include "mesher/elements/simplex_builder.h"

#include "mesher/core/parallel.h"
#include "mesher/elements/adaptive_simplex_builder.h"
#include "mesher/elements/simplex_measure.h"
#include "mesher/hermite/hermite_data.h"
#include "mesher/minimizers/leaf_minimizers.h"
#include "mesher/octree/leaf_lattice.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <set>
#include <sstream>

namespace labelmesh {

namespace {

using Index = std::ptrdiff_t;

// An edge unit: the edge from grid point p along +axis (slot axis) or, at the lower box face, the
// half edge from p to that face (slot dim + axis). A forward slot at the upper box face is the half
// edge from p to the upper face.
template <int dim>
struct Unit {
  int axis;
  bool backward;
  std::int64_t low_apex = -1, high_apex = -1;   // grid points, -1 where the box face is
  std::array<std::size_t, 2 * (dim - 1)> cells; // around the edge, counter-clockwise from +axis
};

// The grid points at the low and high end of the edge of unit (p, slot), -1 where the box face
// is; i is p's index.
template <int dim>
std::array<std::int64_t, 2> unit_apexes(const LeafLattice<dim>& lattice, std::size_t p, int slot,
                                        const std::array<Index, std::size_t(dim)>& i) {
  const int d = slot % dim;
  if (slot >= dim)
    return {-1, static_cast<std::int64_t>(p)};
  if (i[d] + 1 < static_cast<Index>(lattice.n_points[d]))
    return {static_cast<std::int64_t>(p), static_cast<std::int64_t>(p + lattice.point_stride[d])};
  return {static_cast<std::int64_t>(p), -1};
}

template <int dim>
Unit<dim> make_unit(const LeafLattice<dim>& lattice, std::size_t p, int slot,
                    const std::array<Index, std::size_t(dim)>& i) {
  Unit<dim> unit;
  unit.axis = slot % dim;
  unit.backward = slot >= dim;
  const int d = unit.axis;
  const auto apexes = unit_apexes(lattice, p, slot, i);
  unit.low_apex = apexes[0];
  unit.high_apex = apexes[1];
  std::array<Index, dim> s;
  s[d] = unit.backward ? 0 : i[d] + 1;
  if constexpr (dim == 2) {
    const int u = 1 - d;
    std::array<Index, 2> lo = s, hi = s;
    lo[u] = i[u];
    hi[u] = i[u] + 1;
    // Ordered so that (m0, m1, high apex) is counter-clockwise.
    if (d == 0)
      unit.cells = {lattice.cell(hi), lattice.cell(lo)};
    else
      unit.cells = {lattice.cell(lo), lattice.cell(hi)};
  } else {
    const int u = (d + 1) % 3, v = (d + 2) % 3;
    const Index around[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    for (int k = 0; k < 4; ++k) {
      std::array<Index, 3> c = s;
      c[u] = i[u] + around[k][0];
      c[v] = i[v] + around[k][1];
      unit.cells[k] = lattice.cell(c);
    }
  }
  return unit;
}

template <int dim>
Unit<dim> make_unit(const LeafLattice<dim>& lattice, std::size_t p, int slot) {
  return make_unit(lattice, p, slot, lattice.point_index(p));
}

// The facets of a unit's base (the minimizers' segment or quad) for a diagonal choice, ordered so
// that (facet, high apex) is a positively oriented simplex.
// (An array, not a vector: this runs for every unit, and a heap allocation each time shows.)
template <int dim>
std::array<std::array<std::size_t, dim>, dim - 1> base_facets(const Unit<dim>& unit, int diagonal) {
  const auto& m = unit.cells;
  if constexpr (dim == 2)
    return {{m[0], m[1]}};
  else {
    if (diagonal == 0)
      return {{{m[0], m[1], m[2]}, {m[0], m[2], m[3]}}};
    return {{{m[0], m[1], m[3]}, {m[1], m[2], m[3]}}};
  }
}

template <int dim>
class SimplexBuilder {
public:
  // With a slab, the builder works on the slab's layers and its margins only, and makes the
  // elements the slab owns (lattice_slab.h).
  SimplexBuilder(const LabelVolume<dim>& volume, const MeshingParameters& parameters, PhaseLog& log,
                 SimplexBuildStatistics& statistics, const LatticeSlab* slab = nullptr)
      : volume_(volume), parameters_(parameters), log_(log), statistics_(statistics),
        whole_(volume.size, leaf_level_for_size(volume, parameters.size)),
        view_first_(slab && slab->begin > slab->margin ? slab->begin - slab->margin : 0),
        octree_(slab ? whole_.slab(view_first_,
                                   std::min(slab->end + slab->margin, whole_.n_points()[dim - 1]) -
                                       view_first_)
                     : whole_),
        lattice_(octree_), slab_(slab) {}

  // after_repair: as mesh_simplex_slab's; when it returns false, run returns an empty mesh.
  SimplexMesh<dim> run(std::vector<std::uint64_t>* vertex_ids = nullptr,
                       std::array<IndexRange, 3>* owned = nullptr,
                       const AfterSlabRepair& after_repair = {}) {
    const auto meshed_labels = select_meshed_labels(volume_, parameters_);
    statistics_.meshed_labels = meshed_labels;
    if (slab_ && (slab_->n_layers != whole_.n_points()[dim - 1] || slab_->begin >= slab_->end ||
                  slab_->end > slab_->n_layers || slab_->ghost_layers > slab_->margin))
      throw Error("the slab's layers are not those of the leaf lattice at this size");
    for (int d = 0; d < dim; ++d)
      if (whole_.n_points()[d] < 2) {
        std::ostringstream message;
        message << "the image (" << volume_.size[0];
        for (int e = 1; e < dim; ++e)
          message << " x " << volume_.size[e];
        if (octree_.leaf_level() == 0)
          message << " voxels) is too small to mesh: every axis needs at least 2 voxels";
        else
          message << " voxels) is too small to hold one leaf cell at size "
                  << leaf_width_geometric_mean() << "; use a smaller --size";
        throw Error(message.str());
      }
    statistics_.leaf_level = octree_.leaf_level();
    statistics_.leaf_size = leaf_width_geometric_mean();
    statistics_.n_leaf_points = lattice_.total_points;

    log_.begin("hermite data");
    std::optional<HermiteData<dim>> hermite;
    hermite.emplace(volume_, octree_, parameters_.indicator_smoothing_passes,
                    !parameters_.smoothed_interface_positions, parameters_.threads);
    statistics_.n_material_change_edges = hermite->edges().size();
    labels_ = &hermite->point_labels();
    meshed_.assign(labels_->size(), 0);
    parallel_for_chunks(
        labels_->size(), parameters_.threads, [&](std::size_t begin, std::size_t end, unsigned) {
          for (std::size_t p = begin; p < end; ++p)
            meshed_[p] =
                std::binary_search(meshed_labels.begin(), meshed_labels.end(), (*labels_)[p]);
        });

    log_.begin("minimizers");
    LeafMinimizers<dim> minimizers(volume_, octree_, lattice_, *hermite, parameters_);
    minimizers_ = &minimizers;
    // The elements need the point labels and the minimizers, no more of the Hermite data.
    point_labels_ = hermite->take_point_labels();
    labels_ = &point_labels_;
    hermite.reset();
    statistics_.n_boundary_cells = minimizers.n_boundary_cells();

    log_.begin("elements");
    choose_diagonals_and_repair();
    if (after_repair && !after_repair(statistics_.repair_rounds)) {
      log_.end();
      return {};
    }
    SimplexMesh<dim> mesh = emit(vertex_ids, owned);
    log_.end();
    return mesh;
  }

private:
  double leaf_width_geometric_mean() const {
    double product = 1;
    for (int d = 0; d < dim; ++d)
      product *= volume_.spacing[d] * double(octree_.stride());
    return std::pow(product, 1.0 / dim);
  }

  Point<dim> position(std::size_t s) const { return minimizers_->position(s); }

  Point<dim> point_position(std::int64_t p) const {
    const auto i = lattice_.point_index(static_cast<std::size_t>(p));
    Point<dim> x;
    for (int d = 0; d < dim; ++d)
      x[d] = double(octree_.voxel_of(d, i[d])) * volume_.spacing[d];
    return x;
  }

  bool is_meshed(std::int64_t p) const { return p >= 0 && meshed_[static_cast<std::size_t>(p)]; }

  // Where the unit of grid point p goes: 0 below the slab's owned layers (a ghost), 1 owned,
  // 2 above them (a ghost), 3 not made.
  int part_of(std::size_t p) const {
    if (!slab_)
      return 1;
    const std::size_t layer = p / lattice_.point_stride[dim - 1] + view_first_;
    if (layer < slab_->begin)
      return layer + slab_->ghost_layers >= slab_->begin ? 0 : 3;
    if (layer < slab_->end)
      return 1;
    return layer < slab_->end + slab_->ghost_layers ? 2 : 3;
  }

  std::size_t n_units() const { return lattice_.total_points * 2 * dim; }

  // Backward units (half edges to the box) exist only at the first grid point along their axis;
  // i is the point's index.
  static bool unit_exists(int slot, const std::array<Index, dim>& i) {
    return slot < dim || i[slot - dim] == 0;
  }

  // The simplices of a unit for a diagonal: each is (base facet reversed as needed, apex) so that
  // it is positively oriented. Calls visit(cells of the base, apex point, apex is high).
  template <typename Visit>
  void for_each_simplex(const Unit<dim>& unit, int diagonal, const Visit& visit) const {
    for (const auto& facet : base_facets(unit, diagonal)) {
      // A high apex completes the facet positively, a low apex needs it reversed.
      if (is_meshed(unit.high_apex))
        visit(facet, unit.high_apex, true);
      if (is_meshed(unit.low_apex)) {
        auto reversed = facet;
        std::swap(reversed[0], reversed[1]);
        visit(reversed, unit.low_apex, false);
      }
    }
  }

  // Soft segmentations place interface points to second order; pulling a minimizer towards its
  // cell centre moves the interface by O(h), and the share of pulled cells grows with resolution
  // (nested spheres: 0 / 0.8% / 1.3% of boundary cells at 32^3 / 64^3 / 128^3 with 0.02), which
  // stalled P1 convergence at 128^3. A tenth of the threshold pulls none there and restores the
  // rates (64^3 -> 128^3: L2 2.03-2.06, H1 1.02-1.08); label maps keep the full threshold.
  double min_relative_volume() const {
    return volume_.has_fractions() ? 0.1 * parameters_.min_relative_volume
                                   : parameters_.min_relative_volume;
  }

  // Smallest relative measure of the unit's meshed simplices for a diagonal, and the cells of
  // those below the threshold.
  double evaluate(const Unit<dim>& unit, int diagonal, std::vector<std::size_t>* bad) const {
    double worst = std::numeric_limits<double>::infinity();
    for_each_simplex(
        unit, diagonal, [&](const std::array<std::size_t, dim>& facet, std::int64_t apex, bool) {
          std::array<Point<dim>, dim + 1> x, reference;
          for (int k = 0; k < dim; ++k) {
            x[k] = position(facet[k]);
            reference[k] = minimizers_->centre(facet[k]);
          }
          x[dim] = reference[dim] = point_position(apex);
          const double ratio = simplex_measure<dim>(x) / simplex_measure<dim>(reference);
          worst = std::min(worst, ratio);
          if (bad && ratio < min_relative_volume())
            for (int k = 0; k < dim; ++k)
              if (!minimizers_->is_centred(facet[k]))
                bad->push_back(facet[k]);
        });
    return worst;
  }

  // Picks the better diagonal of the unit; returns false (and the cells to pull) if even the
  // better one has a simplex below the threshold.
  bool settle(std::size_t p, int slot, std::vector<std::size_t>& bad) {
    return settle(p, slot, lattice_.point_index(p), bad);
  }
  bool settle(std::size_t p, int slot, const std::array<Index, dim>& i,
              std::vector<std::size_t>& bad) {
    const Unit<dim> unit = make_unit(lattice_, p, slot, i);
    int best = 0;
    if constexpr (dim == 3) {
      const double q0 = evaluate(unit, 0, nullptr), q1 = evaluate(unit, 1, nullptr);
      best = q1 > q0 ? 1 : 0;
    }
    diagonal_[p * 2 * dim + slot] = static_cast<std::uint8_t>(best);
    const std::size_t before = bad.size();
    evaluate(unit, best, &bad);
    return bad.size() == before;
  }

  void choose_diagonals_and_repair() {
    diagonal_.assign(n_units(), 0);
    // First pass over all units, in blocks taken by the threads as they become free (the units
    // that touch meshed points gather where the labels are). Each unit's diagonal is its own,
    // and the cells to pull are sorted below: the same on any number of threads.
    const unsigned int threads = std::max(1u, parameters_.threads);
    std::vector<std::vector<std::size_t>> bad_per_thread(threads);
    parallel_for_blocks(lattice_.total_points, 1 << 12, threads,
                        [&](std::size_t, std::size_t begin, std::size_t end, unsigned int thread) {
                          for (std::size_t p = begin; p < end; ++p) {
                            const auto i = lattice_.point_index(p); // once for the 2 dim units
                            for (int slot = 0; slot < 2 * dim; ++slot)
                              if (unit_exists(slot, i) &&
                                  touches_meshed(unit_apexes(lattice_, p, slot, i)))
                                settle(p, slot, i, bad_per_thread[thread]);
                          }
                        });
    std::vector<std::size_t> bad;
    for (auto& b : bad_per_thread)
      bad.insert(bad.end(), b.begin(), b.end());

    while (!bad.empty()) {
      ++statistics_.repair_rounds;
      std::sort(bad.begin(), bad.end());
      bad.erase(std::unique(bad.begin(), bad.end()), bad.end());
      std::vector<std::pair<std::size_t, int>> units;
      for (const std::size_t s : bad) {
        minimizers_->pull(s);
        units_around_cell(s, units);
      }
      std::sort(units.begin(), units.end());
      units.erase(std::unique(units.begin(), units.end()), units.end());
      bad.clear();
      for (const auto& [p, slot] : units)
        if (touches_meshed(p, slot))
          settle(p, slot, bad);
    }
    for (std::size_t s = 0; s < lattice_.total_cells; ++s)
      if (minimizers_->was_pulled(s)) {
        ++statistics_.n_pulled_minimizers;
        if (minimizers_->is_centred(s))
          ++statistics_.n_centred_minimizers;
      }
  }

  bool touches_meshed(std::size_t p, int slot) const {
    return touches_meshed(unit_apexes(lattice_, p, slot, lattice_.point_index(p)));
  }
  bool touches_meshed(const std::array<std::int64_t, 2>& apexes) const {
    return is_meshed(apexes[0]) || is_meshed(apexes[1]);
  }

  // Units whose base contains cell s: the cell's edges (and half edges to the box).
  void units_around_cell(std::size_t s, std::vector<std::pair<std::size_t, int>>& units) const {
    const auto c = lattice_.cell_index(s);
    for (int d = 0; d < dim; ++d)
      for (int corner = 0; corner < (1 << dim); ++corner) {
        if (corner & (1 << d))
          continue;
        std::array<Index, dim> k;
        bool real = true;
        for (int e = 0; e < dim; ++e) {
          k[e] = c[e] - 1 + ((corner >> e) & 1);
          if (e != d)
            real = real && k[e] >= 0 && k[e] < static_cast<Index>(lattice_.n_points[e]);
        }
        if (!real)
          continue;
        const Index n = static_cast<Index>(lattice_.n_points[d]);
        if (k[d] < 0) {
          k[d] = 0;
          units.emplace_back(lattice_.point(k), dim + d);
        } else if (k[d] < n)
          units.emplace_back(lattice_.point(k), d);
      }
  }

  SimplexMesh<dim> emit(std::vector<std::uint64_t>* vertex_ids,
                        std::array<IndexRange, 3>* owned = nullptr) {
    SimplexMesh<dim> mesh;
    // Provisional vertex numbers: grid point p is p, cell s is total_points + s.
    const std::size_t n_provisional = lattice_.total_points + lattice_.total_cells;
    if (n_provisional >= std::numeric_limits<std::uint32_t>::max())
      throw Error("the leaf lattice is too large for 32-bit vertex numbers; use a larger --size");
    auto& cells = mesh.cells;
    auto& materials = mesh.materials;
    auto& boundary = mesh.boundary_facets;
    auto& boundary_ids = mesh.boundary_ids;
    auto& interfaces = mesh.interface_facets;
    auto& interface_materials = mesh.interface_materials;
    auto& cells_before_layer = statistics_.cells_before_layer;
    const auto cell_vertex = [&](std::size_t s) {
      return static_cast<std::uint32_t>(lattice_.total_points + s);
    };

    // Twice over the points in the same ranges: the first pass counts what each range makes, the
    // second writes it at the range's offsets. The lists come out in point order, as on one
    // thread, and at their exact sizes.
    struct Counts {
      std::size_t cells = 0, boundary = 0, interfaces = 0;
      // Of them, those of the units below and above a slab's owned layers.
      std::array<std::size_t, 3> below{}, above{};
    };
    const unsigned int threads = std::max(1u, parameters_.threads);
    std::vector<Counts> offsets(threads + 1);
    const auto visit_units = [&](const std::size_t begin, const std::size_t end, Counts& at,
                                 const bool write) {
      // The whole lattice's writing pass notes where each layer's cells begin.
      const std::size_t layer_points = lattice_.point_stride[dim - 1];
      const bool note_layers = write && !slab_;
      std::size_t next_layer = (begin + layer_points - 1) / layer_points;
      for (std::size_t p = begin; p < end; ++p) {
        if (note_layers && p == next_layer * layer_points)
          cells_before_layer[next_layer++] = at.cells;
        const int part = part_of(p);
        if (part == 3)
          continue;
        const auto i = lattice_.point_index(p); // once for the 2 dim units
        for (int slot = 0; slot < 2 * dim; ++slot) {
          if (!unit_exists(slot, i) || !touches_meshed(unit_apexes(lattice_, p, slot, i)))
            continue;
          const Counts start = at;
          const Unit<dim> unit = make_unit(lattice_, p, slot, i);
          const int diagonal = diagonal_[p * 2 * dim + slot];
          for_each_simplex(unit, diagonal,
                           [&](const std::array<std::size_t, dim>& facet, std::int64_t apex, bool) {
                             if (write) {
                               auto& cell = cells[at.cells];
                               for (int k = 0; k < dim; ++k)
                                 cell[k] = cell_vertex(facet[k]);
                               cell[dim] = static_cast<std::uint32_t>(apex);
                               materials[at.cells] = (*labels_)[static_cast<std::size_t>(apex)];
                             }
                             ++at.cells;
                           });
          const bool low = is_meshed(unit.low_apex), high = is_meshed(unit.high_apex);
          for (const auto& facet : base_facets(unit, diagonal)) {
            // Facets are oriented by their right-hand normal ((b-a) x (c-a) in 3D, (b-a) turned
            // clockwise in 2D); `up` has it along +axis.
            std::array<std::uint32_t, dim> up;
            for (int k = 0; k < dim; ++k)
              up[k] = cell_vertex(facet[k]);
            if (dim == 2)
              std::swap(up[0], up[1]);
            auto down = up;
            std::swap(down[0], down[1]);
            if (unit.low_apex < 0 || unit.high_apex < 0) {
              // Half edge: the base lies on a box face; outward is away from the apex.
              if (write) {
                boundary[at.boundary] = unit.backward ? down : up;
                boundary_ids[at.boundary] =
                    static_cast<BoundaryId>(2 * unit.axis + (unit.backward ? 0 : 1));
              }
              ++at.boundary;
            } else if (low != high) {
              if (write) {
                boundary[at.boundary] = low ? up : down;
                boundary_ids[at.boundary] = label_surface_boundary_id;
              }
              ++at.boundary;
            } else if (low && high) {
              const Label a = (*labels_)[static_cast<std::size_t>(unit.low_apex)];
              const Label b = (*labels_)[static_cast<std::size_t>(unit.high_apex)];
              if (a != b) {
                if (write) {
                  interfaces[at.interfaces] = a < b ? up : down;
                  interface_materials[at.interfaces] = {std::min(a, b), std::max(a, b)};
                }
                ++at.interfaces;
              }
            }
          }
          if (part != 1 && !write) {
            auto& counts = part == 0 ? at.below : at.above;
            counts[0] += at.cells - start.cells;
            counts[1] += at.boundary - start.boundary;
            counts[2] += at.interfaces - start.interfaces;
          }
        }
      }
    };
    parallel_for_chunks(lattice_.total_points, threads,
                        [&](std::size_t begin, std::size_t end, unsigned int t) {
                          visit_units(begin, end, offsets[t + 1], false);
                        });
    std::array<std::size_t, 3> below{}, above{};
    for (unsigned int t = 0; t < threads; ++t) {
      for (int k = 0; k < 3; ++k) {
        below[k] += offsets[t + 1].below[k];
        above[k] += offsets[t + 1].above[k];
      }
      offsets[t + 1].cells += offsets[t].cells;
      offsets[t + 1].boundary += offsets[t].boundary;
      offsets[t + 1].interfaces += offsets[t].interfaces;
    }
    if (owned) {
      const std::array<std::size_t, 3> total = {offsets[threads].cells, offsets[threads].boundary,
                                                offsets[threads].interfaces};
      for (int k = 0; k < 3; ++k)
        (*owned)[k] = {below[k], total[k] - above[k]};
    }
    reserve_on_threads(cells, offsets[threads].cells, threads);
    reserve_on_threads(materials, offsets[threads].cells, threads);
    cells.resize(offsets[threads].cells);
    materials.resize(offsets[threads].cells);
    // The whole lattice's cells come in layer order: where each layer begins (for its slabs).
    cells_before_layer.clear();
    if (!slab_) {
      cells_before_layer.resize(lattice_.n_points[dim - 1] + 1);
      cells_before_layer.back() = offsets[threads].cells;
    }
    reserve_on_threads(boundary, offsets[threads].boundary, threads);
    reserve_on_threads(interfaces, offsets[threads].interfaces, threads);
    boundary.resize(offsets[threads].boundary);
    boundary_ids.resize(offsets[threads].boundary);
    interfaces.resize(offsets[threads].interfaces);
    interface_materials.resize(offsets[threads].interfaces);
    parallel_for_chunks(lattice_.total_points, threads,
                        [&](std::size_t begin, std::size_t end, unsigned int t) {
                          Counts at = offsets[t];
                          visit_units(begin, end, at, true);
                        });

    // Number the used vertices in provisional order: mark them, count per fixed block, then
    // number block by block.
    constexpr std::uint32_t unused = std::numeric_limits<std::uint32_t>::max();
    std::vector<std::uint32_t> number;
    reserve_on_threads(number, n_provisional, threads);
    number.assign(n_provisional, unused);
    parallel_for_chunks(cells.size(), threads, [&](std::size_t begin, std::size_t end, unsigned) {
      for (std::size_t c = begin; c < end; ++c)
        for (const auto v : cells[c])
          store_mark(number[v], 0u);
    });
    constexpr std::size_t block = std::size_t(1) << 16;
    std::vector<std::uint32_t> used_before(number_of_blocks(n_provisional, block) + 1, 0);
    parallel_for_blocks(n_provisional, block, threads,
                        [&](std::size_t b, std::size_t begin, std::size_t end, unsigned) {
                          used_before[b + 1] = static_cast<std::uint32_t>(
                              std::count(number.begin() + begin, number.begin() + end, 0u));
                        });
    for (std::size_t b = 1; b < used_before.size(); ++b)
      used_before[b] += used_before[b - 1];
    parallel_for_blocks(n_provisional, block, threads,
                        [&](std::size_t b, std::size_t begin, std::size_t end, unsigned) {
                          std::uint32_t next = used_before[b];
                          for (std::size_t v = begin; v < end; ++v)
                            if (number[v] == 0)
                              number[v] = next++;
                        });
    const std::uint32_t next = used_before.back();
    reserve_on_threads(mesh.vertices, next, threads);
    mesh.vertices.resize(next);
    if (vertex_ids)
      vertex_ids->resize(next);
    // Provisional numbers in the whole lattice: the view's layers start at view_first_.
    std::size_t whole_points = 1;
    for (int d = 0; d < dim; ++d)
      whole_points *= whole_.n_points()[d];
    const std::uint64_t point_shift = view_first_ * lattice_.point_stride[dim - 1];
    const std::uint64_t cell_shift =
        whole_points - lattice_.total_points + view_first_ * lattice_.cell_stride[dim - 1];
    const Matrix<dim>& direction = volume_.direction;
    parallel_for_chunks(n_provisional, threads, [&](std::size_t begin, std::size_t end, unsigned) {
      for (std::size_t v = begin; v < end; ++v)
        if (number[v] != std::numeric_limits<std::uint32_t>::max()) {
          if (vertex_ids)
            (*vertex_ids)[number[v]] = v + (v < lattice_.total_points ? point_shift : cell_shift);
          const Point<dim> aligned = v < lattice_.total_points
                                         ? point_position(static_cast<std::int64_t>(v))
                                         : position(v - lattice_.total_points);
          mesh.vertices[number[v]] = volume_.origin + direction * aligned;
        }
    });
    // A mirroring direction matrix (common in NIfTI) flips orientation: swap two vertices back.
    const bool mirrored = direction.determinant() < 0;
    const auto renumber = [&](auto& list) {
      parallel_for_chunks(list.size(), threads, [&](std::size_t begin, std::size_t end, unsigned) {
        for (std::size_t i = begin; i < end; ++i) {
          for (auto& v : list[i])
            v = number[v];
          if (mirrored)
            std::swap(list[i][0], list[i][1]);
        }
      });
    };
    renumber(cells);
    renumber(boundary);
    renumber(interfaces);
    return mesh;
  }

  const LabelVolume<dim>& volume_;
  const MeshingParameters& parameters_;
  PhaseLog& log_;
  SimplexBuildStatistics& statistics_;
  Octree<dim> whole_;      // the leaf level over the whole image
  std::size_t view_first_; // the first layer of whole_ that octree_ has
  Octree<dim> octree_;     // whole_, or a slab's layers with their margins
  LeafLattice<dim> lattice_;
  const LatticeSlab* slab_; // null: the whole lattice
  std::vector<Label> point_labels_;
  const std::vector<Label>* labels_ = nullptr;
  std::vector<char> meshed_;
  LeafMinimizers<dim>* minimizers_ = nullptr;
  std::vector<std::uint8_t> diagonal_;
};

} // namespace

template <int dim>
unsigned int leaf_level_for_size(const LabelVolume<dim>& volume, double size) {
  if (!(size >= 0) || !std::isfinite(size))
    throw Error("--size must be a positive number of world units");
  if (size == 0)
    return 0;
  double product = 1;
  for (int d = 0; d < dim; ++d)
    product *= volume.spacing[d];
  const double voxel = std::pow(product, 1.0 / dim);
  const double ratio = size / voxel;
  std::size_t largest = 0;
  for (int d = 0; d < dim; ++d)
    largest = std::max(largest, volume.size[d]);
  if (ratio > double(largest)) {
    std::ostringstream message;
    message << "--size " << size << " is larger than the image";
    throw Error(message.str());
  }
  return static_cast<unsigned int>(std::max(0.0, std::round(std::log2(ratio))));
}

template <int dim>
std::vector<Label> select_meshed_labels(const LabelVolume<dim>& volume,
                                        const MeshingParameters& parameters) {
  if (volume.n_points() == 0 || volume.labels.size() != volume.n_points())
    throw Error("the label volume is empty");
  return select_meshed_labels(count_voxels(volume, parameters.threads), parameters);
}

std::vector<Label> select_meshed_labels(const std::map<Label, std::size_t>& voxel_counts,
                                        const MeshingParameters& parameters) {
  std::vector<Label> present;
  for (const auto& [label, count] : voxel_counts)
    present.push_back(label);
  std::vector<Label> selected;
  if (!parameters.meshed_labels.empty()) {
    for (const Label l : parameters.meshed_labels) {
      if (!std::binary_search(present.begin(), present.end(), l))
        throw Error("label " + std::to_string(l) + " is not in the image");
      selected.push_back(l);
    }
  } else
    for (const Label l : present)
      if (parameters.mesh_background || l != parameters.background_label)
        selected.push_back(l);
  std::sort(selected.begin(), selected.end());
  if (selected.empty())
    throw Error("nothing to mesh: the image holds only background (label " +
                std::to_string(parameters.background_label) +
                "); use --mesh-background or --labels");
  return selected;
}

template <int dim>
SimplexMesh<dim> mesh_simplices(const LabelVolume<dim>& volume, const MeshingParameters& parameters,
                                PhaseLog* log, SimplexBuildStatistics* statistics) {
  PhaseLog quiet;
  SimplexBuildStatistics ignored;
  if (parameters.adaptivity.enabled) {
    if (parameters.size > 0)
      throw Error("--size makes a uniform mesh; adaptive meshes take --min-size and --max-size");
    return mesh_simplices_adaptive(volume, parameters, log ? *log : quiet,
                                   statistics ? *statistics : ignored);
  }
  SimplexBuilder<dim> builder(volume, parameters, log ? *log : quiet,
                              statistics ? *statistics : ignored);
  return builder.run();
}

template <int dim>
SimplexSlabMesh<dim> mesh_simplex_slab(const LabelVolume<dim>& volume,
                                       const MeshingParameters& parameters, const LatticeSlab& slab,
                                       PhaseLog* log, SimplexBuildStatistics* statistics,
                                       const AfterSlabRepair& after_repair) {
  if (parameters.adaptivity.enabled)
    throw Error("meshing in slabs needs uniform leaves (no adaptive octree yet)");
  PhaseLog quiet;
  SimplexBuildStatistics own;
  SimplexBuildStatistics& s = statistics ? *statistics : own;
  SimplexBuilder<dim> builder(volume, parameters, log ? *log : quiet, s, &slab);
  SimplexSlabMesh<dim> result;
  std::array<IndexRange, 3> owned;
  result.mesh = builder.run(&result.vertex_ids, &owned, after_repair);
  result.cells_owned = owned[0];
  result.boundary_owned = owned[1];
  result.interfaces_owned = owned[2];
  result.repair_rounds = s.repair_rounds;
  return result;
}

template SimplexSlabMesh<2> mesh_simplex_slab<2>(const LabelVolume<2>&, const MeshingParameters&,
                                                 const LatticeSlab&, PhaseLog*,
                                                 SimplexBuildStatistics*, const AfterSlabRepair&);
template SimplexSlabMesh<3> mesh_simplex_slab<3>(const LabelVolume<3>&, const MeshingParameters&,
                                                 const LatticeSlab&, PhaseLog*,
                                                 SimplexBuildStatistics*, const AfterSlabRepair&);
template SimplexMesh<2> mesh_simplices<2>(const LabelVolume<2>&, const MeshingParameters&,
                                          PhaseLog*, SimplexBuildStatistics*);
template SimplexMesh<3> mesh_simplices<3>(const LabelVolume<3>&, const MeshingParameters&,
                                          PhaseLog*, SimplexBuildStatistics*);
template unsigned int leaf_level_for_size<2>(const LabelVolume<2>&, double);
template unsigned int leaf_level_for_size<3>(const LabelVolume<3>&, double);
template std::vector<Label> select_meshed_labels<2>(const LabelVolume<2>&,
                                                    const MeshingParameters&);
template std::vector<Label> select_meshed_labels<3>(const LabelVolume<3>&,
                                                    const MeshingParameters&);

} // namespace labelmesh
