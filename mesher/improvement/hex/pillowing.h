// Pillowing with automatic shrink sets (seed paper, 5.2, Fig. 12).
//
// Every material region (a face-connected set of cells of one material) is a shrink set; its
// material boundary is the set of its cell faces against another material or against the
// unmeshed label surface (box faces are not material boundary: the sheet ends on them). A region
// that has a cell with two faces on its material boundary, or a doublet (two cells sharing two
// faces), is pillowed: each of its boundary vertices gets a copy for every group of the region's
// cells around it that are connected through faces containing it (so a region touching itself at
// a vertex gets one copy per side), the region's cells take the copies, and every boundary face
// becomes the base of a new cell whose other face is made of the copies. A boundary shared by two
// pillowed regions thus gets two sheets, one shared with an unpillowed region one. Copies start a
// fraction of the way towards the region's interior, along the most inward direction of the
// boundary faces at the vertex (staying in their box face planes); where a cell would be invalid
// (cube_is_valid) or a new cell nearly flat, its copies are moved, one at a time, to where their
// cells are best (a compass search).
//
// Where no copy keeps the new cells valid (at a saddle vertex of the boundary, whose corner normals
// do not fit in one half space), the region's cells around that vertex (for each bad cell, the
// original of its copy whose cells are worst) are left out of its shrink set and the region is
// tried again (at most pillow_adjustments times): the sheet then passes around them inside the
// region, and only they may keep two faces on the material boundary. A region's copies lie in its
// own cells only, so regions are searched in parallel, and the regions that came through an
// attempt keep their copies' places in the next one.
//
// At the end, every cell still with two faces on its material boundary (or in a doublet) gets a
// sheet of its own: a shrunk copy inside it (the image of [t, 1 - t]^dim) and one new cell on
// each of its faces; its faces stay, so the mesh stays conforming.
//
// Where the copies cannot make a conforming mesh (a region touching itself along an edge whose
// two ends are each one connected group: the four new cells at that edge would share one face),
// the region's cells around that face leave the shrink set in the same way. A region that still
// fails after pillow_adjustments tries is left as it is, and the statistics say so.
#pragma once

#include "mesher/elements/cube_mesh.h"
#include "mesher/improvement/hex/hex_improvement_parameters.h"

#include <cstdint>
#include <string>
#include <vector>

namespace labelmesh::hex {

struct BoundaryDefects {
  std::size_t cells_with_two_boundary_faces = 0; // on their own material's boundary
  std::size_t cells_with_two_adjacent_boundary_faces = 0;
  std::size_t doublets = 0; // pairs of cells sharing two or more faces
};

template <int dim>
BoundaryDefects count_boundary_defects(const CubeMesh<dim>& mesh);

// Per cell: 1 if it has two or more faces on its material's boundary or is half of a doublet.
template <int dim>
std::vector<char> boundary_defect_cells(const CubeMesh<dim>& mesh);

// What pillowing did to each input cell (the input cells keep their numbers; new cells follow).
enum class PillowCell : std::uint8_t { untouched = 0, shrink_set = 1, left_out = 2, skipped = 3 };

struct PillowStatistics {
  BoundaryDefects before, after;
  std::size_t regions = 0, regions_needing = 0, regions_pillowed = 0;
  std::size_t regions_skipped_nonmanifold = 0, regions_skipped_invalid = 0;
  // Pillowed regions whose shrink set left cells out (at saddle vertices), and those cells.
  std::size_t regions_adjusted = 0, cells_left_out = 0;
  // Cells left with two faces on their material boundary (or in a doublet) that got a sheet of
  // their own at the end (a shrunk copy and a new cell per face).
  std::size_t cells_pillowed_alone = 0;
  // Those still left after the optimization that got one then (pillow_remaining_defects).
  std::size_t cells_pillowed_after_optimization = 0;
  std::size_t new_cells = 0, new_vertices = 0;
  // Per input cell: in a pillowed shrink set, left out of it, or in a region needing a sheet that
  // was skipped (untouched: in a region that needed none).
  std::vector<PillowCell> cell_status;
  std::string to_json() const;
};

template <int dim>
PillowStatistics pillow(CubeMesh<dim>& mesh, const HexImprovementParameters& parameters);

// After the optimization: every cell still with two faces on its material boundary (or in a
// doublet) gets a sheet of its own, as at the end of pillow(), its inner corners searched for the
// best worst new cell. The optimized cells are far better starts than the raw ones (frog at 3 mm:
// searched there, the 13 cells pillow() leaves had a worst new cell of 0.008 to 0.06, and 2 had
// no valid one). Returns how many cells got a sheet.
template <int dim>
std::size_t pillow_remaining_defects(CubeMesh<dim>& mesh);

} // namespace labelmesh::hex
