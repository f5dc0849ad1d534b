// The parts of pillowing (pillowing.h describes the method) and what they share. pillowing.cc runs
// the attempts; pillow_regions.cc finds the regions and their material boundary and leaves cells
// out of shrink sets; pillow_copies.cc makes the copies of the boundary vertices and places them;
// pillow_cells_alone.cc gives the cells still bad at the end a sheet of their own. Callers use
// pillowing.h; this header is for those files only.
#pragma once

#include "mesher/improvement/hex/pillowing.h"
#include "mesher/improvement/hex/topology.h"
#include "mesher/quality/hex_quality.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>
#include <utility>
#include <vector>

namespace labelmesh::hex {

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
                                          const CubeTopology<dim>& topology);

// The defects of the mesh given its material boundary faces mb; bad_cells (if given) gets 1 per
// cell with two faces on the material boundary or in a doublet.
template <int dim>
BoundaryDefects defects(const CubeMesh<dim>& mesh, const CubeTopology<dim>& topology,
                        const std::vector<char>& mb, std::vector<char>* bad_cells);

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

// points_score of cell c of mesh (a new cell if c >= n_cells).
template <int dim>
double placement_score(const CubeMesh<dim>& mesh, std::uint32_t c, std::size_t n_cells) {
  return points_score<dim>(cell_points(mesh, c), c >= n_cells);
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

// The late sheets (pillow_cells_alone.cc): every cell still with two faces on its material
// boundary or in a doublet gets a shrunk copy of itself and a new cell on each face (with search,
// after a compass search for the inner corners). Returns how many cells got one.
template <int dim>
std::size_t pillow_cells_alone(CubeMesh<dim>& mesh, std::vector<std::uint8_t>& box_mask,
                               bool search);

// A copy of a boundary vertex for one group of a region's cells around it.
template <int dim>
struct PillowCopy {
  std::uint32_t original;
  std::uint64_t key; // the original and the first cell of its group
  Point<dim> offset; // where it starts, from the original
};

// What the attempts of one pillow() run share: the mesh as it was, its regions, their shrink sets
// and what the attempts so far have learnt.
template <int dim>
struct PillowState {
  static constexpr int nv = 1 << dim, nf = 2 * dim;

  PillowState(CubeMesh<dim>& mesh, const HexImprovementParameters& parameters)
      : mesh(mesh), parameters(parameters), topology(mesh), box_mask(box_face_masks(mesh)),
        mb(material_boundary_faces(mesh, topology)) {
    plane_normal = box_plane_normals(mesh);
  }

  // Cell c is in its region's shrink set: the region is pillowed and c was not left out.
  bool in_shrink(std::size_t c) const {
    return c < excluded.size() && pillowed[region[c]] && !excluded[c];
  }
  // Face f of shrink cell c carries the sheet: material boundary, or against a cell of the same
  // region left out of the shrink set.
  bool sheet_face(std::size_t c, int f) const {
    if (mb[c * nf + f])
      return true;
    const auto n = topology.across(c, f);
    return n != no_cell && excluded[n] && region[n] == region[c];
  }
  // The cells of region r around vertex v (of the mesh as it was) leave its shrink set; returns
  // whether any was still in it.
  bool leave_out_around(std::uint32_t v, std::uint32_t r) {
    bool left_out = false;
    for (auto it = topology.cells_begin(v); it != topology.cells_end(v); ++it)
      if (region[*it] == r && !excluded[*it]) {
        excluded[*it] = 1;
        left_out = true;
      }
    return left_out;
  }

  CubeMesh<dim>& mesh;
  const HexImprovementParameters& parameters;
  CubeTopology<dim> topology;
  std::vector<std::uint8_t> box_mask;
  std::vector<char> mb;
  std::array<Point<dim>, 2 * dim> plane_normal;
  std::vector<std::uint32_t> region;     // per cell: its region's root cell
  std::vector<char> pillowed;            // per region root
  std::vector<char> excluded;            // per cell: left out of its region's shrink set
  std::vector<unsigned int> adjustments; // per region root
  // Per region root: given up, as its copies cannot make a conforming mesh, or valid cells.
  std::vector<char> failed_nonmanifold, failed_invalid;
  // Per copy key: its place in the last attempt, from the original.
  std::unordered_map<std::uint64_t, Point<dim>> placed;
};

// One attempt: the copies, the new cells, and which regions it adjusted or gave up.
template <int dim>
struct PillowAttempt {
  std::size_t n_cells = 0;                // of the mesh before the attempt (new cells follow)
  std::uint32_t first_copy = 0;           // the copies' vertex numbers follow the original vertices
  std::vector<std::uint32_t> replacement; // per cell and slot: its vertex, or the copy it takes
  std::vector<PillowCopy<dim>> copies;
  std::vector<std::uint32_t> cell_region; // per cell, old and new
  std::vector<std::uint32_t> new_source;  // per new cell: the cell whose face it stands on
  std::vector<std::uint32_t> affected;    // the cells that contain copies
  // Per copy, the affected cells that contain it (CSR).
  std::vector<std::uint32_t> copy_offsets, copy_cells;
  std::vector<char> region_failed; // per region root: given up in this attempt
  std::vector<char> adjusted_now;  // per region root: cells left out in this attempt
  std::vector<std::uint32_t> failed_regions;
  bool adjusted = false;
};

// Regions (face-connected cells of one material; pillow_regions.cc): sets state.region and
// state.pillowed (the regions with a bad cell) and counts them into statistics.
template <int dim>
void find_regions(PillowState<dim>& state, const std::vector<char>& bad,
                  PillowStatistics& statistics);

// The copies of every boundary vertex, per connected group of a pillowed region's cells around
// it, into attempt.copies and attempt.replacement (pillow_copies.cc).
template <int dim>
void copy_boundary_vertices(const PillowState<dim>& state, PillowAttempt<dim>& attempt);

// Compass search for the copies of the bad cells (pillow_copies.cc).
template <int dim>
void place_copies(PillowState<dim>& state, const PillowAttempt<dim>& attempt,
                  const std::vector<std::uint32_t>& bad);

// Where copies still leave cells inverted after the placement rounds: the region's cells around
// them leave its shrink set, or the region is given up (pillow_regions.cc).
template <int dim>
void leave_out_around_inverted(PillowState<dim>& state, PillowAttempt<dim>& attempt,
                               const std::vector<std::uint32_t>& bad);

// Conformity: a face may belong to at most two cells, in opposite directions. Where the copies
// break that, the region's cells around the face leave its shrink set, or the region is given up
// (pillow_regions.cc).
template <int dim>
void leave_out_around_nonconforming(PillowState<dim>& state, PillowAttempt<dim>& attempt);

} // namespace labelmesh::hex
