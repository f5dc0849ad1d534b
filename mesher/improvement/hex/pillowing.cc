// pillow(): the attempts of pillowing, each with the shrink sets as the last one left them, until
// one comes through; its steps live in pillow_regions.cc (where sheets go), pillow_copies.cc (where
// their vertices lie) and pillow_cells_alone.cc (the cells still bad at the end).
#include "mesher/improvement/hex/pillowing.h"

#include "mesher/improvement/hex/pillowing_internal.h"

#include <algorithm>
#include <cstdlib>
#include <iostream>
#include <sstream>

namespace labelmesh::hex {

namespace {

template <int dim>
class Pillower {
public:
  static constexpr int nv = 1 << dim, nf = 2 * dim;
  using Cell = typename CubeMesh<dim>::Cell;

  Pillower(CubeMesh<dim>& mesh, const HexImprovementParameters& parameters)
      : state_(mesh, parameters), mesh_(mesh) {}

  PillowStatistics run() {
    PillowStatistics s;
    std::vector<char> bad;
    s.before = defects(mesh_, state_.topology, state_.mb, &bad);
    find_regions(state_, bad, s);

    const CubeMesh<dim> original = mesh_;
    state_.excluded.assign(mesh_.n_cells(), 0);
    state_.adjustments.assign(mesh_.n_cells(), 0);
    state_.failed_nonmanifold.assign(mesh_.n_cells(), 0);
    state_.failed_invalid.assign(mesh_.n_cells(), 0);
    for (;;) {
      mesh_ = original;
      PillowAttempt<dim> a;
      if (attempt(a))
        break;
      for (const auto r : a.failed_regions)
        state_.pillowed[r] = 0;
    }
    count_cells(original, s);
    s.cells_pillowed_alone = pillow_cells_alone(mesh_, state_.box_mask, false);
    s.new_cells = mesh_.n_cells() - original.n_cells();
    s.new_vertices = mesh_.n_vertices() - original.n_vertices();
    rebuild_facets(mesh_, state_.box_mask);
    const CubeTopology<dim> after(mesh_);
    s.after = defects(mesh_, after, material_boundary_faces(mesh_, after), nullptr);
    return s;
  }

private:
  // The statistics of the regions and cells once an attempt came through.
  void count_cells(const CubeMesh<dim>& original, PillowStatistics& s) const {
    const auto& pillowed = state_.pillowed;
    const auto& excluded = state_.excluded;
    s.cell_status.assign(original.n_cells(), PillowCell::untouched);
    for (std::size_t c = 0; c < original.n_cells(); ++c) {
      const auto r = state_.region[c];
      if (pillowed[r])
        s.cell_status[c] = excluded[c] ? PillowCell::left_out : PillowCell::shrink_set;
      else if (state_.failed_nonmanifold[r] || state_.failed_invalid[r])
        s.cell_status[c] = PillowCell::skipped;
      s.cells_left_out += pillowed[r] && excluded[c];
    }
    for (std::size_t r = 0; r < original.n_cells(); ++r)
      s.regions_adjusted += pillowed[r] && state_.adjustments[r] > 0;
    s.regions_pillowed = static_cast<std::size_t>(std::count(pillowed.begin(), pillowed.end(), 1));
    s.regions_skipped_nonmanifold = static_cast<std::size_t>(
        std::count(state_.failed_nonmanifold.begin(), state_.failed_nonmanifold.end(), 1));
    s.regions_skipped_invalid = static_cast<std::size_t>(
        std::count(state_.failed_invalid.begin(), state_.failed_invalid.end(), 1));
  }

  // One attempt with the current shrink sets: true if it came through (no region failed or was
  // adjusted), with the copies in the mesh; else the mesh is to be reset.
  bool attempt(PillowAttempt<dim>& a) {
    a.n_cells = mesh_.n_cells();
    a.replacement.resize(a.n_cells * nv);
    for (std::size_t c = 0; c < a.n_cells; ++c)
      for (int k = 0; k < nv; ++k)
        a.replacement[c * nv + k] = mesh_.cells[c][k];
    a.first_copy = static_cast<std::uint32_t>(mesh_.n_vertices());

    copy_boundary_vertices(state_, a);
    if (a.copies.empty())
      return true;
    add_sheet_cells(a);
    index_copy_cells(a);
    a.region_failed.assign(a.n_cells, 0);
    a.adjusted_now.assign(a.n_cells, 0);
    place_or_leave_out(a);
    leave_out_around_nonconforming(state_, a);
    if (std::getenv("LABELMESH_HEX_DEBUG")) {
      std::size_t left = 0;
      for (const char e : state_.excluded)
        left += e;
      std::cerr << "pillowing attempt: " << a.failed_regions.size() << " regions failed, "
                << (a.adjusted ? "adjusted" : "not adjusted") << ", " << left
                << " cells left out\n";
    }
    // The copies of the regions that came through keep their places for the next attempt: a
    // region's copies are in its own cells only, so they would end there again.
    state_.placed.clear();
    for (std::size_t i = 0; i < a.copies.size(); ++i) {
      const auto r = state_.region[static_cast<std::uint32_t>(a.copies[i].key)];
      if (!a.adjusted_now[r] && !a.region_failed[r])
        state_.placed[a.copies[i].key] =
            mesh_.vertices[a.first_copy + i] - mesh_.vertices[a.copies[i].original];
    }
    if (!a.failed_regions.empty() || a.adjusted)
      return false;
    for (std::size_t i = 0; i < a.copies.size(); ++i)
      state_.box_mask.push_back(state_.box_mask[a.copies[i].original]);
    return true;
  }

  // New cells on the material boundary faces of pillowed regions; pillowed cells take copies.
  void add_sheet_cells(PillowAttempt<dim>& a) {
    std::vector<Cell> new_cells;
    std::vector<Label> new_materials;
    std::vector<std::uint32_t> new_region;
    for (std::size_t c = 0; c < a.n_cells; ++c) {
      if (!state_.in_shrink(c))
        continue;
      for (int f = 0; f < nf; ++f) {
        if (!state_.sheet_face(c, f))
          continue;
        Cell inner;
        for (int k = 0; k < nv; ++k)
          inner[k] = a.replacement[c * nv + k];
        new_cells.push_back(sheet_cell<dim>(mesh_.cells[c], inner, f));
        new_materials.push_back(mesh_.materials[c]);
        new_region.push_back(state_.region[c]);
        a.new_source.push_back(static_cast<std::uint32_t>(c));
      }
    }
    for (std::size_t c = 0; c < a.n_cells; ++c)
      for (int k = 0; k < nv; ++k)
        mesh_.cells[c][k] = a.replacement[c * nv + k];
    a.cell_region = state_.region;
    mesh_.cells.insert(mesh_.cells.end(), new_cells.begin(), new_cells.end());
    mesh_.materials.insert(mesh_.materials.end(), new_materials.begin(), new_materials.end());
    a.cell_region.insert(a.cell_region.end(), new_region.begin(), new_region.end());
    mesh_.vertices.resize(a.first_copy + a.copies.size());
  }

  // The cells that contain copies, and which cells each copy is in.
  void index_copy_cells(PillowAttempt<dim>& a) const {
    const std::uint32_t first_copy = a.first_copy;
    for (std::size_t c = 0; c < mesh_.n_cells(); ++c)
      for (const auto v : mesh_.cells[c])
        if (v >= first_copy) {
          a.affected.push_back(static_cast<std::uint32_t>(c));
          break;
        }
    a.copy_offsets.assign(a.copies.size() + 1, 0);
    for (const auto c : a.affected)
      for (const auto v : mesh_.cells[c])
        if (v >= first_copy)
          ++a.copy_offsets[v - first_copy + 1];
    for (std::size_t i = 0; i < a.copies.size(); ++i)
      a.copy_offsets[i + 1] += a.copy_offsets[i];
    a.copy_cells.resize(a.copy_offsets.back());
    std::vector<std::uint32_t> fill(a.copy_offsets.begin(), a.copy_offsets.end() - 1);
    for (const auto c : a.affected)
      for (const auto v : mesh_.cells[c])
        if (v >= first_copy)
          a.copy_cells[fill[v - first_copy]++] = c;
  }

  // Move the copies of bad cells (see place_copies) until none is left, a few rounds; then the
  // cells around those still bad leave their shrink sets.
  void place_or_leave_out(PillowAttempt<dim>& a) {
    for (std::size_t i = 0; i < a.copies.size(); ++i)
      mesh_.vertices[a.first_copy + i] = mesh_.vertices[a.copies[i].original] + a.copies[i].offset;
    for (int round = 0;; ++round) {
      std::vector<std::uint32_t> bad;
      for (const auto c : a.affected)
        if (!cube_is_valid<dim>(cell_points(mesh_, c)) ||
            (c >= a.n_cells &&
             !(cube_min_scaled_jacobian<dim>(cell_points(mesh_, c)) > min_new_cell_quality)))
          bad.push_back(c);
      if (bad.empty())
        break;
      if (round == placement_rounds) {
        leave_out_around_inverted(state_, a, bad);
        break;
      }
      place_copies(state_, a, bad);
    }
  }

  // Rounds of the copy search before the cells of still bad ones leave the shrink set.
  static constexpr int placement_rounds = 8;

  PillowState<dim> state_;
  CubeMesh<dim>& mesh_;
};

} // namespace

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

template PillowStatistics pillow<2>(CubeMesh<2>&, const HexImprovementParameters&);
template PillowStatistics pillow<3>(CubeMesh<3>&, const HexImprovementParameters&);

} // namespace labelmesh::hex
