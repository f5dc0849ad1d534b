#include "mesher/improvement/hex/pillowing.h"

#include "mesher/core/parallel.h"
#include "mesher/elements/hex_conformity.h"
#include "mesher/improvement/hex/topology.h"
#include "mesher/quality/hex_quality.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <numeric>
#include <sstream>
#include <unordered_map>

namespace labelmesh::hex {

namespace {

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t x) {
    while (parent[x] != x)
      x = parent[x] = parent[parent[x]];
    return x;
  }
  void join(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b)
      parent[std::max(a, b)] = std::min(a, b);
  }
};

template <int dim>
constexpr bool face_has_slot(int f, int k) {
  for (const int s : cube_faces<dim>()[f])
    if (s == k)
      return true;
  return false;
}

// Which cell faces are material boundary: against another material, or on the label surface.
template <int dim>
std::vector<char> material_boundary_faces(const CubeMesh<dim>& mesh,
                                          const CubeTopology<dim>& topology) {
  constexpr int nf = 2 * dim;
  std::vector<typename CubeMesh<dim>::Facet> surface;
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f)
    if (mesh.boundary_ids[f] >= 2 * dim)
      surface.push_back(canonical_facet(mesh.boundary_facets[f]));
  std::sort(surface.begin(), surface.end());
  std::vector<char> mb(mesh.n_cells() * nf, 0);
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    for (int f = 0; f < nf; ++f) {
      const auto n = topology.across(c, f);
      if (n != no_cell)
        mb[c * nf + f] = mesh.materials[n] != mesh.materials[c];
      else {
        typename CubeMesh<dim>::Facet facet;
        for (int v = 0; v < CubeMesh<dim>::vertices_per_facet; ++v)
          facet[v] = mesh.cells[c][cube_faces<dim>()[f][v]];
        mb[c * nf + f] = std::binary_search(surface.begin(), surface.end(), canonical_facet(facet));
      }
    }
  return mb;
}

template <int dim>
BoundaryDefects defects(const CubeMesh<dim>& mesh, const CubeTopology<dim>& topology,
                        const std::vector<char>& mb, std::vector<char>* bad_cells) {
  constexpr int nf = 2 * dim;
  BoundaryDefects d;
  if (bad_cells)
    bad_cells->assign(mesh.n_cells(), 0);
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    int count = 0;
    bool adjacent = false;
    for (int f = 0; f < nf; ++f)
      if (mb[c * nf + f]) {
        ++count;
        for (int g = 0; g < f; ++g)
          if (mb[c * nf + g] && g / 2 != f / 2)
            adjacent = true;
      }
    bool doublet = false;
    for (int f = 0; f < nf; ++f)
      for (int g = 0; g < f; ++g) {
        const auto n = topology.across(c, f);
        if (n != no_cell && n == topology.across(c, g)) {
          doublet = true;
          if (c < n)
            ++d.doublets;
        }
      }
    d.cells_with_two_boundary_faces += count >= 2;
    d.cells_with_two_adjacent_boundary_faces += adjacent;
    if (bad_cells)
      (*bad_cells)[c] = count >= 2 || doublet;
  }
  return d;
}

// A new cell flatter than this at a corner counts as inverted: a copy direction in the plane
// of a boundary face passes "det J > 0" by rounding, and no later step can move it.
constexpr double min_new_cell_quality = 0.01;

// How acceptable a cell with corners x is for a new sheet: if it is valid (new cells: with a
// scaled Jacobian above min_new_cell_quality), its worst scaled Jacobian or inverse condition
// number, whichever is lower (a copy next to its original makes a thin cell, right-angled but
// useless); else a negative value that rises towards validity (its smallest 27-point Jacobian
// relative to its size).
template <int dim>
double points_score(const CubePoints<dim, double>& x, bool new_cell) {
  constexpr int nv = 1 << dim;
  double sj = std::numeric_limits<double>::infinity(), inverse_condition = sj;
  for (int at = 0; at <= nv; ++at) {
    const auto j = cube_jacobian<dim, double>(x, at);
    const double s = scaled_jacobian_of<double, dim>(j);
    sj = std::min(sj, std::isfinite(s) ? s : 0.0);
    const double ic = inverse_condition_of<double, dim>(j);
    inverse_condition = std::min(inverse_condition, std::isfinite(ic) ? ic : 0.0);
  }
  const double det = cube_min_subcell_jacobian<dim, double>(x);
  if (det > 0 && (!new_cell || sj > min_new_cell_quality))
    return std::min(sj, inverse_condition);
  const double length = cube_mean_edge_length<dim>(x);
  return std::min(sj, 0.0) - 1 + std::tanh(det / std::pow(std::max(length, 1e-300), dim));
}

// One step of a compass search: x moves by move if that raises worst() above best.
template <int dim, class Worst>
bool keep_if_better(Point<dim>& x, const Point<dim>& move, const Worst& worst, double& best) {
  const Point<dim> old = x;
  x += move;
  const double w = worst();
  if (w > best + 1e-9) {
    best = w;
    return true;
  }
  x = old;
  return false;
}

// The new cell on face f of a cell with vertices outer whose vertices become inner.
template <int dim>
typename CubeMesh<dim>::Cell sheet_cell(const typename CubeMesh<dim>::Cell& outer,
                                        const typename CubeMesh<dim>::Cell& inner, int f) {
  const auto& face = cube_faces<dim>()[f];
  if constexpr (dim == 2) {
    // (a, b) has the cell on its left: a b a' b' is right-handed.
    return {outer[face[0]], outer[face[1]], inner[face[0]], inner[face[1]]};
  } else {
    // (a, b, c, d) is outward: the copies lie below, a' b' d' c' a b d c is right-handed.
    const auto o = [&](int i) { return outer[face[i]]; };
    const auto r = [&](int i) { return inner[face[i]]; };
    return {r(0), r(1), r(3), r(2), o(0), o(1), o(3), o(2)};
  }
}

// The cells still with two faces on their material boundary (left out of a shrink set, or in
// a region that was given up) or in a doublet get a sheet of their own: a shrunk copy of the
// cell inside it, and a new cell on each of its faces. Its faces stay where they were, so the
// mesh stays conforming, and each new cell has at most one face on the material boundary.
// Cells for which no shrink keeps all the new cells valid are left as they are (with search,
// after a search for the inner corners). Brodmann at 2 voxels: 136 -> 1 such cells left, frog
// at 3 mm: 351 -> 13 (measured).
template <int dim>
std::size_t pillow_cells_alone(CubeMesh<dim>& mesh, std::vector<std::uint8_t>& box_mask,
                               bool search) {
  constexpr int nv = 1 << dim, nf = 2 * dim;
  using Cell = typename CubeMesh<dim>::Cell;
  const CubeTopology<dim> topology(mesh);
  std::vector<char> bad;
  defects(mesh, topology, material_boundary_faces(mesh, topology), &bad);
  std::size_t done = 0;
  const std::size_t n_cells = mesh.n_cells();
  for (std::size_t c = 0; c < n_cells; ++c) {
    if (!bad[c])
      continue;
    const Cell outer = mesh.cells[c];
    Cell inner;
    const std::uint32_t first = static_cast<std::uint32_t>(mesh.n_vertices());
    for (int k = 0; k < nv; ++k)
      inner[k] = first + k;
    std::vector<Cell> cells = {inner};
    for (int f = 0; f < nf; ++f)
      cells.push_back(sheet_cell<dim>(outer, inner, f));
    mesh.vertices.resize(first + nv);
    const auto all_valid = [&] {
      for (const auto& cell : cells) {
        CubePoints<dim, double> x;
        for (int k = 0; k < nv; ++k)
          x[k] = mesh.vertices[cell[k]];
        if (!(cube_is_valid<dim>(x) && cube_min_scaled_jacobian<dim>(x) > min_new_cell_quality))
          return false;
      }
      return true;
    };
    // Fewer unacceptable cells first, then a higher worst score (as for the copies).
    const auto worst = [&] {
      double w = std::numeric_limits<double>::infinity();
      int unacceptable = 0;
      for (const auto& cell : cells) {
        CubePoints<dim, double> x;
        for (int k = 0; k < nv; ++k)
          x[k] = mesh.vertices[cell[k]];
        const double score = points_score<dim>(x, true);
        unacceptable += !(score > 0);
        w = std::min(w, score);
      }
      return w - 4 * unacceptable;
    };
    bool ok = false;
    double best = -std::numeric_limits<double>::infinity();
    std::array<Point<dim>, nv> best_inner;
    best_inner.fill(Point<dim>::Zero());
    // The inner corners are the images of the corners of [t, 1 - t]^dim under the cell's
    // multilinear map: on a warped face, scaling towards the centroid folds the new cell.
    for (const double t : {0.25, 0.15, 0.35}) {
      for (int k = 0; k < nv; ++k) {
        Point<dim> y = Point<dim>::Zero();
        for (int m = 0; m < nv; ++m) {
          double weight = 1;
          for (int d = 0; d < dim; ++d) {
            const double xi = (k & (1 << d)) ? 1 - t : t;
            weight *= (m & (1 << d)) ? xi : 1 - xi;
          }
          y += weight * mesh.vertices[outer[m]];
        }
        mesh.vertices[first + k] = y;
      }
      ok = all_valid();
      if (ok && !search)
        break;
      const double w = worst();
      if (w > best) {
        best = w;
        for (int k = 0; k < nv; ++k)
          best_inner[k] = mesh.vertices[first + k];
      }
    }
    if (search) {
      // A compass search over the inner corners, from the best shrink, for the worst new cell:
      // where no shrink is valid (a face warped against its neighbours), and where one is, for
      // the inner cell, which inherits the cell's worst angle. Brodmann at 1 mm, the 12 new cells
      // of 2 cells: worst 0.140 with the shrink alone, 0.155 searched (measured).
      for (int k = 0; k < nv; ++k)
        mesh.vertices[first + k] = best_inner[k];
      const double length = cube_mean_edge_length<dim>(cell_points(mesh, c));
      double step = 0.1 * length;
      for (int iteration = 0; iteration < 60 && step > 1e-3 * length; ++iteration) {
        bool improved = false;
        for (int k = 0; k < nv; ++k)
          for (int d = 0; d < 2 * dim; ++d) {
            Point<dim> move = Point<dim>::Zero();
            move[d / 2] = d % 2 ? -step : step;
            improved = keep_if_better(mesh.vertices[first + k], move, worst, best) || improved;
          }
        if (!improved)
          step *= 0.5;
      }
      ok = all_valid();
    }
    if (!ok) {
      mesh.vertices.resize(first);
      continue;
    }
    mesh.cells[c] = inner;
    for (std::size_t i = 1; i < cells.size(); ++i) {
      mesh.cells.push_back(cells[i]);
      mesh.materials.push_back(mesh.materials[c]);
    }
    box_mask.resize(mesh.n_vertices(), 0);
    ++done;
  }
  return done;
}

template <int dim>
class Pillower {
public:
  static constexpr int nv = 1 << dim, nf = 2 * dim;
  using Cell = typename CubeMesh<dim>::Cell;

  Pillower(CubeMesh<dim>& mesh, const HexImprovementParameters& parameters)
      : mesh_(mesh), parameters_(parameters), topology_(mesh), box_mask_(box_face_masks(mesh)),
        mb_(material_boundary_faces(mesh, topology_)) {
    plane_normal_ = box_plane_normals(mesh);
  }

  PillowStatistics run() {
    PillowStatistics s;
    std::vector<char> bad;
    s.before = defects(mesh_, topology_, mb_, &bad);
    // Regions: face-connected cells of one material.
    UnionFind regions(mesh_.n_cells());
    for (std::size_t c = 0; c < mesh_.n_cells(); ++c)
      for (int f = 0; f < nf; ++f) {
        const auto n = topology_.across(c, f);
        if (n != no_cell && mesh_.materials[n] == mesh_.materials[c])
          regions.join(static_cast<std::uint32_t>(c), n);
      }
    region_.resize(mesh_.n_cells());
    std::vector<char> is_root(mesh_.n_cells(), 0);
    for (std::size_t c = 0; c < mesh_.n_cells(); ++c) {
      region_[c] = regions.find(static_cast<std::uint32_t>(c));
      is_root[region_[c]] = 1;
    }
    s.regions = static_cast<std::size_t>(std::count(is_root.begin(), is_root.end(), 1));
    pillowed_.assign(mesh_.n_cells(), 0); // per region root
    for (std::size_t c = 0; c < mesh_.n_cells(); ++c)
      if (bad[c])
        pillowed_[region_[c]] = 1;
    s.regions_needing = static_cast<std::size_t>(std::count(pillowed_.begin(), pillowed_.end(), 1));

    const CubeMesh<dim> original = mesh_;
    excluded_.assign(mesh_.n_cells(), 0);
    adjustments_.assign(mesh_.n_cells(), 0);
    std::vector<char> failed_nonmanifold(mesh_.n_cells(), 0), failed_invalid(mesh_.n_cells(), 0);
    for (;;) {
      mesh_ = original;
      std::vector<std::uint32_t> failed_regions;
      bool adjusted = false;
      const bool ok = attempt(failed_regions, failed_nonmanifold, failed_invalid, adjusted);
      if (ok)
        break;
      for (const auto r : failed_regions)
        pillowed_[r] = 0;
    }
    s.cell_status.assign(original.n_cells(), PillowCell::untouched);
    for (std::size_t c = 0; c < original.n_cells(); ++c) {
      const auto r = region_[c];
      if (pillowed_[r])
        s.cell_status[c] = excluded_[c] ? PillowCell::left_out : PillowCell::shrink_set;
      else if (failed_nonmanifold[r] || failed_invalid[r])
        s.cell_status[c] = PillowCell::skipped;
      s.cells_left_out += pillowed_[r] && excluded_[c];
    }
    for (std::size_t r = 0; r < original.n_cells(); ++r)
      s.regions_adjusted += pillowed_[r] && adjustments_[r] > 0;
    s.regions_pillowed =
        static_cast<std::size_t>(std::count(pillowed_.begin(), pillowed_.end(), 1));
    s.regions_skipped_nonmanifold = static_cast<std::size_t>(
        std::count(failed_nonmanifold.begin(), failed_nonmanifold.end(), 1));
    s.regions_skipped_invalid =
        static_cast<std::size_t>(std::count(failed_invalid.begin(), failed_invalid.end(), 1));
    s.cells_pillowed_alone = pillow_cells_alone(mesh_, box_mask_, false);
    s.new_cells = mesh_.n_cells() - original.n_cells();
    s.new_vertices = mesh_.n_vertices() - original.n_vertices();
    rebuild_facets(mesh_, box_mask_);
    const CubeTopology<dim> after(mesh_);
    s.after = defects(mesh_, after, material_boundary_faces(mesh_, after), nullptr);
    return s;
  }

private:
  struct Copy {
    std::uint32_t original;
    std::uint64_t key; // the original and the first cell of its group
    Point<dim> offset; // where it starts, from the original
  };

  // Cell c is in its region's shrink set: the region is pillowed and c was not left out.
  bool in_shrink(std::size_t c) const {
    return c < excluded_.size() && pillowed_[region_[c]] && !excluded_[c];
  }
  // Face f of shrink cell c carries the sheet: material boundary, or against a cell of the same
  // region left out of the shrink set.
  bool sheet_face(std::size_t c, int f) const {
    if (mb_[c * nf + f])
      return true;
    const auto n = topology_.across(c, f);
    return n != no_cell && excluded_[n] && region_[n] == region_[c];
  }

  bool attempt(std::vector<std::uint32_t>& failed_regions, std::vector<char>& failed_nonmanifold,
               std::vector<char>& failed_invalid, bool& adjusted) {
    const std::size_t n_cells = mesh_.n_cells();
    std::vector<std::uint32_t> replacement(n_cells * nv);
    for (std::size_t c = 0; c < n_cells; ++c)
      for (int k = 0; k < nv; ++k)
        replacement[c * nv + k] = mesh_.cells[c][k];
    std::vector<Copy> copies;
    const std::uint32_t first_copy = static_cast<std::uint32_t>(mesh_.n_vertices());

    // Copies of the boundary vertices, per connected group of a pillowed region's cells.
    std::vector<std::pair<std::uint32_t, int>> group; // (cell, slot)
    for (std::size_t v = 0; v < mesh_.n_vertices(); ++v) {
      group.clear();
      for (auto it = topology_.cells_begin(v); it != topology_.cells_end(v); ++it)
        if (in_shrink(*it))
          for (int k = 0; k < nv; ++k)
            if (mesh_.cells[*it][k] == v)
              group.emplace_back(*it, k);
      std::sort(group.begin(), group.end(), [&](const auto& a, const auto& b) {
        return region_[a.first] < region_[b.first] ||
               (region_[a.first] == region_[b.first] && a.first < b.first);
      });
      for (std::size_t i = 0; i < group.size();) {
        std::size_t j = i;
        while (j < group.size() && region_[group[j].first] == region_[group[i].first])
          ++j;
        make_copies(static_cast<std::uint32_t>(v), group, i, j, replacement, copies);
        i = j;
      }
    }
    if (copies.empty())
      return true;

    // New cells on the material boundary faces of pillowed regions; pillowed cells take copies.
    std::vector<Cell> new_cells;
    std::vector<Label> new_materials;
    std::vector<std::uint32_t> new_region, new_source;
    for (std::size_t c = 0; c < n_cells; ++c) {
      if (!in_shrink(c))
        continue;
      for (int f = 0; f < nf; ++f) {
        if (!sheet_face(c, f))
          continue;
        Cell inner;
        for (int k = 0; k < nv; ++k)
          inner[k] = replacement[c * nv + k];
        new_cells.push_back(sheet_cell<dim>(mesh_.cells[c], inner, f));
        new_materials.push_back(mesh_.materials[c]);
        new_region.push_back(region_[c]);
        new_source.push_back(static_cast<std::uint32_t>(c));
      }
    }
    for (std::size_t c = 0; c < n_cells; ++c)
      for (int k = 0; k < nv; ++k)
        mesh_.cells[c][k] = replacement[c * nv + k];
    std::vector<std::uint32_t> cell_region(region_);
    mesh_.cells.insert(mesh_.cells.end(), new_cells.begin(), new_cells.end());
    mesh_.materials.insert(mesh_.materials.end(), new_materials.begin(), new_materials.end());
    cell_region.insert(cell_region.end(), new_region.begin(), new_region.end());
    mesh_.vertices.resize(first_copy + copies.size());

    // The cells that contain copies, and which cells each copy is in.
    std::vector<std::uint32_t> affected;
    for (std::size_t c = 0; c < mesh_.n_cells(); ++c)
      for (const auto v : mesh_.cells[c])
        if (v >= first_copy) {
          affected.push_back(static_cast<std::uint32_t>(c));
          break;
        }
    // Per copy, the affected cells that contain it (CSR).
    std::vector<std::uint32_t> copy_offsets(copies.size() + 1, 0), copy_cells;
    for (const auto c : affected)
      for (const auto v : mesh_.cells[c])
        if (v >= first_copy)
          ++copy_offsets[v - first_copy + 1];
    for (std::size_t i = 0; i < copies.size(); ++i)
      copy_offsets[i + 1] += copy_offsets[i];
    copy_cells.resize(copy_offsets.back());
    {
      std::vector<std::uint32_t> fill(copy_offsets.begin(), copy_offsets.end() - 1);
      for (const auto c : affected)
        for (const auto v : mesh_.cells[c])
          if (v >= first_copy)
            copy_cells[fill[v - first_copy]++] = c;
    }
    // Move the copies of bad cells (see place_copies) until none is left, a few rounds.
    std::vector<char> region_failed(n_cells, 0);
    std::vector<char> adjusted_now(n_cells, 0); // per region: cells left out in this attempt
    for (std::size_t i = 0; i < copies.size(); ++i)
      mesh_.vertices[first_copy + i] = mesh_.vertices[copies[i].original] + copies[i].offset;
    for (int round = 0;; ++round) {
      std::vector<std::uint32_t> bad;
      for (const auto c : affected)
        if (!cube_is_valid<dim>(cell_points(mesh_, c)) ||
            (c >= n_cells &&
             !(cube_min_scaled_jacobian<dim>(cell_points(mesh_, c)) > min_new_cell_quality)))
          bad.push_back(c);
      if (bad.empty())
        break;
      if (round == placement_rounds) {
        // Leave the region's cells around the boundary vertices of the still inverted cells out
        // of its shrink set (the sheet passes around them, inside the region: no saddle there),
        // a few times per region; then give the region up.
        std::vector<std::uint32_t> regions_hit;
        for (const auto c : bad)
          regions_hit.push_back(cell_region[c]);
        std::sort(regions_hit.begin(), regions_hit.end());
        regions_hit.erase(std::unique(regions_hit.begin(), regions_hit.end()), regions_hit.end());
        std::vector<char> may_adjust(n_cells, 0);
        for (const auto r : regions_hit)
          may_adjust[r] = adjustments_[r] < parameters_.pillow_adjustments;
        for (const auto c : bad) {
          const auto r = cell_region[c];
          if (!may_adjust[r])
            continue;
          // The bad cell itself leaves (a new cell: the cell whose face it stands on). Leaving
          // out all the region's cells around its copies' originals (up to 8 per copy) left out
          // many more cells, which then keep two faces on the material boundary (Brodmann at 2
          // voxels: 785 -> 136, frog at 3 mm: 2,354 -> 351). A region still failing after half
          // its adjustments leaves out the cells around the copy whose cells are worst.
          const std::uint32_t own = c < n_cells ? c : new_source[c - n_cells];
          if (2 * adjustments_[r] < parameters_.pillow_adjustments) {
            if (!excluded_[own]) {
              excluded_[own] = 1;
              adjusted_now[r] = 1;
            }
            continue;
          }
          std::uint32_t culprit = no_cell;
          double lowest = std::numeric_limits<double>::infinity();
          for (const auto v : mesh_.cells[c])
            if (v >= first_copy) {
              const auto i = v - first_copy;
              double w = std::numeric_limits<double>::infinity();
              for (auto k = copy_offsets[i]; k < copy_offsets[i + 1]; ++k)
                w = std::min(w, placement_score(copy_cells[k], n_cells));
              if (w < lowest) {
                lowest = w;
                culprit = v;
              }
            }
          const auto o = copies[culprit - first_copy].original;
          for (auto it = topology_.cells_begin(o); it != topology_.cells_end(o); ++it)
            if (region_[*it] == r && !excluded_[*it]) {
              excluded_[*it] = 1;
              adjusted_now[r] = 1;
            }
        }
        for (const auto r : regions_hit)
          if (adjusted_now[r]) {
            ++adjustments_[r];
            adjusted = true;
          } else if (!region_failed[r]) {
            region_failed[r] = 1;
            failed_invalid[r] = 1;
            failed_regions.push_back(r);
          }
        break;
      }
      place_copies(bad, first_copy, copies, copy_cells, copy_offsets, n_cells);
    }
    // Conformity: a face may belong to at most two cells, in opposite directions.
    struct Entry {
      typename CubeMesh<dim>::Facet key;
      std::uint32_t cell;
      bool forward;
      bool operator<(const Entry& o) const { return key < o.key; }
    };
    std::vector<Entry> entries;
    entries.reserve(affected.size() * nf);
    std::vector<char> is_affected(mesh_.n_cells(), 0);
    for (const auto c : affected)
      is_affected[c] = 1;
    // Faces of affected cells can only be shared with affected cells or with their old neighbours,
    // which keep the original vertices; checking the affected cells' faces among themselves and
    // against all cells' faces is what matters: collect all.
    for (std::size_t c = 0; c < mesh_.n_cells(); ++c)
      for (int f = 0; f < nf; ++f) {
        typename CubeMesh<dim>::Facet facet;
        for (int v = 0; v < CubeMesh<dim>::vertices_per_facet; ++v)
          facet[v] = mesh_.cells[c][cube_faces<dim>()[f][v]];
        Entry e;
        e.key = canonical_facet(facet, &e.forward);
        e.cell = static_cast<std::uint32_t>(c);
        entries.push_back(e);
      }
    std::sort(entries.begin(), entries.end());
    for (std::size_t i = 0; i < entries.size();) {
      std::size_t j = i + 1;
      while (j < entries.size() && entries[j].key == entries[i].key)
        ++j;
      const bool broken = j - i > 2 || (j - i == 2 && entries[i].forward == entries[i + 1].forward);
      if (broken)
        for (std::size_t k = i; k < j; ++k) {
          const auto r = cell_region[entries[k].cell];
          if (!pillowed_[r] || region_failed[r])
            continue;
          // As for inverted cells: the region's cells around the face leave its shrink set.
          bool excluded_some = false;
          if (adjustments_[r] < parameters_.pillow_adjustments)
            for (const auto v : entries[k].key) {
              const auto o = v >= first_copy ? copies[v - first_copy].original : v;
              for (auto it = topology_.cells_begin(o); it != topology_.cells_end(o); ++it)
                if (region_[*it] == r && !excluded_[*it]) {
                  excluded_[*it] = 1;
                  excluded_some = true;
                }
            }
          if (excluded_some) {
            if (!adjusted_now[r]) {
              adjusted_now[r] = 1;
              ++adjustments_[r];
            }
            adjusted = true;
          } else if (!adjusted_now[r]) {
            region_failed[r] = 1;
            failed_nonmanifold[r] = 1;
            failed_regions.push_back(r);
          }
        }
      i = j;
    }
    if (std::getenv("LABELMESH_HEX_DEBUG")) {
      std::size_t left = 0;
      for (const char e : excluded_)
        left += e;
      std::cerr << "pillowing attempt: " << failed_regions.size() << " regions failed, "
                << (adjusted ? "adjusted" : "not adjusted") << ", " << left << " cells left out\n";
    }
    // The copies of the regions that came through keep their places for the next attempt: a
    // region's copies are in its own cells only, so they would end there again.
    placed_.clear();
    for (std::size_t i = 0; i < copies.size(); ++i) {
      const auto r = region_[static_cast<std::uint32_t>(copies[i].key)];
      if (!adjusted_now[r] && !region_failed[r])
        placed_[copies[i].key] =
            mesh_.vertices[first_copy + i] - mesh_.vertices[copies[i].original];
    }
    if (!failed_regions.empty() || adjusted)
      return false;
    for (std::size_t i = 0; i < copies.size(); ++i)
      box_mask_.push_back(box_mask_[copies[i].original]);
    return true;
  }

  // points_score of cell c (a new cell if c >= n_cells).
  double placement_score(std::uint32_t c, std::size_t n_cells) const {
    return points_score<dim>(cell_points(mesh_, c), c >= n_cells);
  }

  // Compass search for the copies of the bad cells, one at a time in index order: each moves
  // where the worst placement score of its cells is highest (inside its box planes). A copy whose
  // straight offset fails often has a valid place off that line; moving it back towards the
  // boundary (the old remedy) flattens its new cells instead. Brodmann at 2 voxels: 1,898 -> 785
  // cells left with two faces on their material boundary, and a better start for the optimizer
  // (worst scaled Jacobian at the end 0.027 -> 0.052, measured).
  void place_copies(const std::vector<std::uint32_t>& bad, std::uint32_t first_copy,
                    const std::vector<Copy>& copies, const std::vector<std::uint32_t>& copy_cells,
                    const std::vector<std::uint32_t>& copy_offsets, std::size_t n_cells) {
    std::vector<std::uint32_t> todo;
    for (const auto c : bad)
      for (const auto v : mesh_.cells[c])
        if (v >= first_copy)
          todo.push_back(v - first_copy);
    // By region, then index: a region's copies are in its cells only, so regions are searched in
    // parallel with the result of a serial search.
    const auto region_of = [&](std::uint32_t i) {
      return region_[static_cast<std::uint32_t>(copies[i].key)];
    };
    std::sort(todo.begin(), todo.end(), [&](std::uint32_t a, std::uint32_t b) {
      return region_of(a) < region_of(b) || (region_of(a) == region_of(b) && a < b);
    });
    todo.erase(std::unique(todo.begin(), todo.end()), todo.end());
    std::vector<std::size_t> spans = {0};
    for (std::size_t k = 1; k <= todo.size(); ++k)
      if (k == todo.size() || region_of(todo[k]) != region_of(todo[k - 1]))
        spans.push_back(k);
    parallel_for_chunks(
        spans.size() - 1, parameters_.threads, [&](std::size_t b, std::size_t e, unsigned int) {
          for (std::size_t k = spans[b]; k < spans[e]; ++k)
            place_copy(todo[k], first_copy, copies[todo[k]], copy_cells, copy_offsets, n_cells);
        });
  }

  void place_copy(std::uint32_t i, std::uint32_t first_copy, const Copy& copy,
                  const std::vector<std::uint32_t>& copy_cells,
                  const std::vector<std::uint32_t>& copy_offsets, std::size_t n_cells) {
    Point<dim>& x = mesh_.vertices[first_copy + i];
    // Fewer unacceptable cells first, then a higher worst score: raising the worst of two bad
    // cells must not make a good one bad.
    const auto worst = [&] {
      double w = std::numeric_limits<double>::infinity();
      int unacceptable = 0;
      for (auto k = copy_offsets[i]; k < copy_offsets[i + 1]; ++k) {
        const double score = placement_score(copy_cells[k], n_cells);
        unacceptable += !(score > 0);
        w = std::min(w, score);
      }
      return w - 4 * unacceptable;
    };
    double best = worst();
    double step = 0.5 * copy.offset.norm();
    for (int iteration = 0; iteration < 12 && step > 0; ++iteration) {
      bool improved = false;
      // The axis moves, and half the way back to the original (the old remedy, which some
      // copies still need: next to a thin part of the region).
      for (int d = 0; d <= 2 * dim && !improved; ++d) {
        Point<dim> move = Point<dim>::Zero();
        if (d < 2 * dim)
          move[d / 2] = d % 2 ? -step : step;
        else if ((x - mesh_.vertices[copy.original]).norm() > 0.25 * copy.offset.norm())
          move = 0.5 * (mesh_.vertices[copy.original] - x);
        move = project_to_planes<dim>(move, box_mask_[copy.original], plane_normal_);
        if (move.norm() > 0)
          improved = keep_if_better(x, move, worst, best);
      }
      if (!improved)
        step *= 0.5;
    }
  }

  // The unit direction d (in the box planes of mask) that maximizes min_i -n_i . d, the worst
  // corner Jacobian of the new cells at a copy v + eps d: the centre of the smallest cap holding
  // all -n_i. The optimum is equidistant to one, two or three of them (dim of them in 2D), so
  // those candidates, plus the way to the region's centroid, contain it.
  Point<dim> most_inward_direction(const Point<dim>& to_centroid,
                                   const std::vector<Point<dim>>& normals,
                                   std::uint8_t mask) const {
    const std::size_t n = normals.size();
    std::vector<Point<dim>> candidates = {to_centroid};
    Point<dim> sum = Point<dim>::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      sum -= normals[i];
      candidates.push_back(-normals[i]);
      for (std::size_t j = 0; j < i; ++j) {
        candidates.push_back(-(normals[i] + normals[j]));
        if constexpr (dim == 3)
          for (std::size_t k = 0; k < j; ++k) {
            const Point<dim> c = (normals[i] - normals[j]).cross(normals[i] - normals[k]);
            candidates.push_back(c);
            candidates.push_back(-c);
          }
      }
    }
    candidates.push_back(sum);
    Point<dim> direction = Point<dim>::Zero();
    double best = -2;
    for (auto d : candidates) {
      d = project_to_planes<dim>(d, mask, plane_normal_);
      if (!(d.norm() > 1e-12))
        continue;
      d.normalize();
      double score = 2;
      for (const auto& nn : normals)
        score = std::min(score, -nn.dot(d));
      // Ties (several directions equally inward): prefer the one closer to the centroid.
      if (score > best + 1e-12) {
        best = score;
        direction = d;
      }
    }
    return direction;
  }

  // The copies of vertex v for the cells group[i, j) of one region around it.
  void make_copies(std::uint32_t v, const std::vector<std::pair<std::uint32_t, int>>& group,
                   std::size_t i, std::size_t j, std::vector<std::uint32_t>& replacement,
                   std::vector<Copy>& copies) {
    bool on_boundary = false;
    for (std::size_t g = i; g < j && !on_boundary; ++g)
      for (int f = 0; f < nf; ++f)
        if (sheet_face(group[g].first, f) && face_has_slot<dim>(f, group[g].second))
          on_boundary = true;
    if (!on_boundary)
      return;
    // Groups connected through faces containing v.
    const std::size_t n = j - i;
    UnionFind components(n);
    for (std::size_t a = i; a < j; ++a)
      for (int f = 0; f < nf; ++f) {
        if (!face_has_slot<dim>(f, group[a].second))
          continue;
        const auto other = topology_.across(group[a].first, f);
        for (std::size_t b = i; b < j; ++b)
          if (group[b].first == other)
            components.join(static_cast<std::uint32_t>(a - i), static_cast<std::uint32_t>(b - i));
      }
    const Point<dim>& x = mesh_.vertices[v];
    for (std::size_t root = 0; root < n; ++root) {
      if (components.find(static_cast<std::uint32_t>(root)) != root)
        continue;
      // The corner normals at v of the region's boundary faces in this group: a copy a' makes
      // the new cells valid for small offsets iff (a' - v) . n < 0 for all of them.
      Point<dim> centroid = Point<dim>::Zero();
      std::vector<Point<dim>> corner_normals;
      int count = 0;
      for (std::size_t a = 0; a < n; ++a) {
        if (components.find(static_cast<std::uint32_t>(a)) != root)
          continue;
        const auto c = group[i + a].first;
        Point<dim> cc = Point<dim>::Zero();
        for (const auto w : mesh_.cells[c])
          cc += mesh_.vertices[w] / nv;
        centroid += cc;
        ++count;
        for (int f = 0; f < nf; ++f) {
          if (!sheet_face(c, f) || !face_has_slot<dim>(f, group[i + a].second))
            continue;
          const auto& face = cube_faces<dim>()[f];
          const int m = static_cast<int>(face.size());
          int at = 0;
          while (face[at] != group[i + a].second)
            ++at;
          Point<dim> normal;
          if constexpr (dim == 2) {
            // Outward normal of the segment, turned clockwise from its direction.
            const Point<2> t =
                mesh_.vertices[mesh_.cells[c][face[1]]] - mesh_.vertices[mesh_.cells[c][face[0]]];
            normal = Point<2>(t[1], -t[0]);
          } else {
            const Point<3> next = mesh_.vertices[mesh_.cells[c][face[(at + 1) % m]]] - x;
            const Point<3> prev = mesh_.vertices[mesh_.cells[c][face[(at + m - 1) % m]]] - x;
            normal = next.cross(prev);
          }
          if (normal.norm() > 0)
            corner_normals.push_back(normal.normalized());
        }
      }
      if (corner_normals.empty())
        continue;
      centroid /= count;
      const double length = (centroid - x).norm();
      const Point<dim> direction =
          most_inward_direction(centroid - x, corner_normals, box_mask_[v]) * length;

      const std::uint32_t id = static_cast<std::uint32_t>(mesh_.n_vertices() + copies.size());
      // Where the last attempt placed this copy, if it made one (the search starts there).
      const std::uint64_t key = (std::uint64_t(v) << 32) | group[i + root].first;
      const auto placed = placed_.find(key);
      copies.push_back(
          {v, key,
           placed != placed_.end() ? placed->second : parameters_.pillow_offset * direction});
      for (std::size_t a = 0; a < n; ++a)
        if (components.find(static_cast<std::uint32_t>(a)) == root)
          replacement[group[i + a].first * nv + group[i + a].second] = id;
    }
  }

  // Rounds of the copy search before the cells of still bad ones leave the shrink set.
  static constexpr int placement_rounds = 8;

  CubeMesh<dim>& mesh_;
  const HexImprovementParameters& parameters_;
  CubeTopology<dim> topology_;
  std::vector<std::uint8_t> box_mask_;
  std::vector<char> mb_;
  std::array<Point<dim>, 2 * dim> plane_normal_;
  std::vector<std::uint32_t> region_;
  std::vector<char> pillowed_;
  std::vector<char> excluded_;            // per cell: left out of its region's shrink set
  std::vector<unsigned int> adjustments_; // per region root
  // Per copy key: its place in the last attempt, from the original.
  std::unordered_map<std::uint64_t, Point<dim>> placed_;
};

} // namespace

template <int dim>
BoundaryDefects count_boundary_defects(const CubeMesh<dim>& mesh) {
  const CubeTopology<dim> topology(mesh);
  return defects(mesh, topology, material_boundary_faces(mesh, topology), nullptr);
}

template <int dim>
std::vector<char> boundary_defect_cells(const CubeMesh<dim>& mesh) {
  const CubeTopology<dim> topology(mesh);
  std::vector<char> bad;
  defects(mesh, topology, material_boundary_faces(mesh, topology), &bad);
  return bad;
}

template <int dim>
std::size_t pillow_remaining_defects(CubeMesh<dim>& mesh) {
  std::vector<std::uint8_t> box_mask = box_face_masks(mesh);
  const std::size_t done = pillow_cells_alone(mesh, box_mask, true);
  if (done > 0)
    rebuild_facets(mesh, box_mask);
  return done;
}

template <int dim>
PillowStatistics pillow(CubeMesh<dim>& mesh, const HexImprovementParameters& parameters) {
  Pillower<dim> pillower(mesh, parameters);
  return pillower.run();
}

std::string PillowStatistics::to_json() const {
  std::ostringstream o;
  const auto d = [&](const BoundaryDefects& b) {
    std::ostringstream s;
    s << "{\"cells_with_two_boundary_faces\": " << b.cells_with_two_boundary_faces
      << ", \"cells_with_two_adjacent_boundary_faces\": "
      << b.cells_with_two_adjacent_boundary_faces << ", \"doublets\": " << b.doublets << "}";
    return s.str();
  };
  o << "{\"regions\": " << regions << ", \"regions_needing\": " << regions_needing
    << ", \"regions_pillowed\": " << regions_pillowed
    << ", \"regions_skipped_nonmanifold\": " << regions_skipped_nonmanifold
    << ", \"regions_skipped_invalid\": " << regions_skipped_invalid
    << ", \"regions_adjusted\": " << regions_adjusted << ", \"cells_left_out\": " << cells_left_out
    << ", \"cells_pillowed_alone\": " << cells_pillowed_alone
    << ", \"cells_pillowed_after_optimization\": " << cells_pillowed_after_optimization
    << ", \"new_cells\": " << new_cells << ", \"new_vertices\": " << new_vertices
    << ", \"before\": " << d(before) << ", \"after\": " << d(after) << "}";
  return o.str();
}

template BoundaryDefects count_boundary_defects<2>(const CubeMesh<2>&);
template BoundaryDefects count_boundary_defects<3>(const CubeMesh<3>&);
template std::vector<char> boundary_defect_cells<2>(const CubeMesh<2>&);
template std::vector<char> boundary_defect_cells<3>(const CubeMesh<3>&);
template std::size_t pillow_remaining_defects<2>(CubeMesh<2>&);
template std::size_t pillow_remaining_defects<3>(CubeMesh<3>&);
template PillowStatistics pillow<2>(CubeMesh<2>&, const HexImprovementParameters&);
template PillowStatistics pillow<3>(CubeMesh<3>&, const HexImprovementParameters&);

} // namespace labelmesh::hex
