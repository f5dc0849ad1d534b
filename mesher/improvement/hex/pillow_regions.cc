// The region search of pillowing: which faces are material boundary, which cells are defects,
// the regions (shrink sets) and, where an attempt's copies leave cells inverted or the mesh
// nonconforming, which cells leave a region's shrink set. Kept apart from the copies
// (pillow_copies.cc): this part decides where sheets go, that one where their vertices lie.
#include "mesher/improvement/hex/pillowing_internal.h"

#include "mesher/core/union_find.h"

#include "mesher/elements/hex_conformity.h"

#include <algorithm>
#include <limits>

namespace labelmesh::hex {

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
void find_regions(PillowState<dim>& state, const std::vector<char>& bad,
                  PillowStatistics& statistics) {
  const CubeMesh<dim>& mesh = state.mesh;
  UnionFind regions(mesh.n_cells());
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    for (int f = 0; f < PillowState<dim>::nf; ++f) {
      const auto n = state.topology.across(c, f);
      if (n != no_cell && mesh.materials[n] == mesh.materials[c])
        regions.join(static_cast<std::uint32_t>(c), n);
    }
  state.region.resize(mesh.n_cells());
  std::vector<char> is_root(mesh.n_cells(), 0);
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    state.region[c] = regions.find(static_cast<std::uint32_t>(c));
    is_root[state.region[c]] = 1;
  }
  statistics.regions = static_cast<std::size_t>(std::count(is_root.begin(), is_root.end(), 1));
  state.pillowed.assign(mesh.n_cells(), 0); // per region root
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    if (bad[c])
      state.pillowed[state.region[c]] = 1;
  statistics.regions_needing =
      static_cast<std::size_t>(std::count(state.pillowed.begin(), state.pillowed.end(), 1));
}

namespace {

// The copy among those of bad cell c whose cells are worst (by placement score).
template <int dim>
std::uint32_t worst_copy(const PillowState<dim>& state, const PillowAttempt<dim>& a,
                         std::uint32_t c) {
  std::uint32_t culprit = no_cell;
  double lowest = std::numeric_limits<double>::infinity();
  for (const auto v : state.mesh.cells[c])
    if (v >= a.first_copy) {
      const auto i = v - a.first_copy;
      double w = std::numeric_limits<double>::infinity();
      for (auto k = a.copy_offsets[i]; k < a.copy_offsets[i + 1]; ++k)
        w = std::min(w, placement_score(state.mesh, a.copy_cells[k], a.n_cells));
      if (w < lowest) {
        lowest = w;
        culprit = v;
      }
    }
  return culprit;
}

} // namespace

template <int dim>
void leave_out_around_inverted(PillowState<dim>& state, PillowAttempt<dim>& a,
                               const std::vector<std::uint32_t>& bad) {
  // Leave the region's cells around the boundary vertices of the still inverted cells out
  // of its shrink set (the sheet passes around them, inside the region: no saddle there),
  // a few times per region; then give the region up.
  const unsigned int max_adjustments = state.parameters.pillow_adjustments;
  std::vector<std::uint32_t> regions_hit;
  for (const auto c : bad)
    regions_hit.push_back(a.cell_region[c]);
  std::sort(regions_hit.begin(), regions_hit.end());
  regions_hit.erase(std::unique(regions_hit.begin(), regions_hit.end()), regions_hit.end());
  std::vector<char> may_adjust(a.n_cells, 0);
  for (const auto r : regions_hit)
    may_adjust[r] = state.adjustments[r] < max_adjustments;
  for (const auto c : bad) {
    const auto r = a.cell_region[c];
    if (!may_adjust[r])
      continue;
    // The bad cell itself leaves (a new cell: the cell whose face it stands on). Leaving
    // out all the region's cells around its copies' originals (up to 8 per copy) left out
    // many more cells, which then keep two faces on the material boundary (Brodmann at 2
    // voxels: 785 -> 136, frog at 3 mm: 2,354 -> 351). A region still failing after half
    // its adjustments leaves out the cells around the copy whose cells are worst.
    const std::uint32_t own = c < a.n_cells ? c : a.new_source[c - a.n_cells];
    if (2 * state.adjustments[r] < max_adjustments) {
      if (!state.excluded[own]) {
        state.excluded[own] = 1;
        a.adjusted_now[r] = 1;
      }
      continue;
    }
    const std::uint32_t culprit = worst_copy(state, a, c);
    if (state.leave_out_around(a.copies[culprit - a.first_copy].original, r))
      a.adjusted_now[r] = 1;
  }
  for (const auto r : regions_hit)
    if (a.adjusted_now[r]) {
      ++state.adjustments[r];
      a.adjusted = true;
    } else if (!a.region_failed[r]) {
      a.region_failed[r] = 1;
      state.failed_invalid[r] = 1;
      a.failed_regions.push_back(r);
    }
}

template <int dim>
void leave_out_around_nonconforming(PillowState<dim>& state, PillowAttempt<dim>& a) {
  constexpr int nf = PillowState<dim>::nf;
  const CubeMesh<dim>& mesh = state.mesh;
  struct Entry {
    typename CubeMesh<dim>::Facet key;
    std::uint32_t cell;
    bool forward;
    bool operator<(const Entry& o) const { return key < o.key; }
  };
  std::vector<Entry> entries;
  entries.reserve(a.affected.size() * nf);
  // Faces of affected cells can only be shared with affected cells or with their old neighbours,
  // which keep the original vertices; checking the affected cells' faces among themselves and
  // against all cells' faces is what matters: collect all.
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    for (int f = 0; f < nf; ++f) {
      typename CubeMesh<dim>::Facet facet;
      for (int v = 0; v < CubeMesh<dim>::vertices_per_facet; ++v)
        facet[v] = mesh.cells[c][cube_faces<dim>()[f][v]];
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
        const auto r = a.cell_region[entries[k].cell];
        if (!state.pillowed[r] || a.region_failed[r])
          continue;
        // As for inverted cells: the region's cells around the face leave its shrink set.
        bool excluded_some = false;
        if (state.adjustments[r] < state.parameters.pillow_adjustments)
          for (const auto v : entries[k].key) {
            const auto o = v >= a.first_copy ? a.copies[v - a.first_copy].original : v;
            if (state.leave_out_around(o, r))
              excluded_some = true;
          }
        if (excluded_some) {
          if (!a.adjusted_now[r]) {
            a.adjusted_now[r] = 1;
            ++state.adjustments[r];
          }
          a.adjusted = true;
        } else if (!a.adjusted_now[r]) {
          a.region_failed[r] = 1;
          state.failed_nonmanifold[r] = 1;
          a.failed_regions.push_back(r);
        }
      }
    i = j;
  }
}

template std::vector<char> material_boundary_faces<2>(const CubeMesh<2>&, const CubeTopology<2>&);
template std::vector<char> material_boundary_faces<3>(const CubeMesh<3>&, const CubeTopology<3>&);
template BoundaryDefects defects<2>(const CubeMesh<2>&, const CubeTopology<2>&,
                                    const std::vector<char>&, std::vector<char>*);
template BoundaryDefects defects<3>(const CubeMesh<3>&, const CubeTopology<3>&,
                                    const std::vector<char>&, std::vector<char>*);
template BoundaryDefects count_boundary_defects<2>(const CubeMesh<2>&);
template BoundaryDefects count_boundary_defects<3>(const CubeMesh<3>&);
template std::vector<char> boundary_defect_cells<2>(const CubeMesh<2>&);
template std::vector<char> boundary_defect_cells<3>(const CubeMesh<3>&);
template void find_regions<2>(PillowState<2>&, const std::vector<char>&, PillowStatistics&);
template void find_regions<3>(PillowState<3>&, const std::vector<char>&, PillowStatistics&);
template void leave_out_around_inverted<2>(PillowState<2>&, PillowAttempt<2>&,
                                           const std::vector<std::uint32_t>&);
template void leave_out_around_inverted<3>(PillowState<3>&, PillowAttempt<3>&,
                                           const std::vector<std::uint32_t>&);
template void leave_out_around_nonconforming<2>(PillowState<2>&, PillowAttempt<2>&);
template void leave_out_around_nonconforming<3>(PillowState<3>&, PillowAttempt<3>&);

} // namespace labelmesh::hex
