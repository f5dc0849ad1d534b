// Manifold material regions for grid-point elements (hexahedra, quadrilaterals).
//
// A grid-point hex mesh gives each meshed grid point one cell; the cells around a dual vertex are
// the 2^dim grid points of one leaf cell (a "block"). Pillowing (seed paper, 5.2) copies every
// boundary vertex of a material region and needs a copy position that keeps the new cells valid.
// That exists only where the region's boundary is a manifold at the vertex: where, for each
// face-connected group G of the material's corners of the block, the other corners are one
// face-connected set too. Two other-material corners touching the material only at a point or
// along an edge (a checkerboard, common in label atlases subsampled to coarse leaves) fold the
// boundary: no copy direction points inward for all its faces, and the cells around the vertex
// would keep two faces on the material boundary.
//
// A block may also split a material: its corners of the material are more than one face-connected
// group (the material touches itself at the dual vertex, at a point or along an edge). Pillowing
// then gives each group a copy of its own, so each group is a convex corner of its region there,
// and its sheet cells share one inward edge at the vertex: even a right-angled corner gives them
// a scaled Jacobian of 1/sqrt(3) = 0.58 at best. Where the block holds three or more labels the
// vertex is a junction of triple lines, which the optimizer holds (a MNI152 crop at 2 voxels: 591
// of its 1,028 cells below 0.5 had their worst corner there); with one_piece such split blocks
// are repaired too. Against a single other label the pieces' vertices can move, and joining them
// would thicken every thin diagonal sheet (a one-voxel sheet phantom gained 4.5% volume).
//
// make_point_labels_manifold relabels a few grid points (each to a label found in the same
// block; one point, or two where no single one helps without folding a neighbouring block) until
// no block of a meshed material is folded (or split, with one_piece) or no relabelling helps,
// greedily and in index order, so the result is deterministic. Each flip moves one grid point's
// cell (a leaf cell of volume) between two materials; the statistics count them. Points outside the
// image are absent from a block (the sheet ends on the box faces), not part of either side.
#pragma once

#include "mesher/core/types.h"

#include <array>
#include <cstddef>
#include <vector>

namespace labelmesh {

struct ManifoldRepairStatistics {
  std::size_t folded_blocks_before = 0, folded_blocks_after = 0; // split ones too, with one_piece
  std::size_t relabelled_points = 0; // relabellings made (a point may be relabelled twice)
  unsigned int sweeps = 0;
};

// True if the material corners `mask` of a block with corners `inside` (bit k: corner k,
// lexicographic, bit d of k = upper along axis d) fold the material's boundary.
template <int dim>
bool folded_block(unsigned int inside, unsigned int mask);

// True if those corners are more than one face-connected group.
template <int dim>
bool split_block(unsigned int inside, unsigned int mask);

// labels: the grid point labels, x fastest, n points along each axis; meshed: the sorted labels
// that get cells; one_piece: split blocks count as folded.
template <int dim>
ManifoldRepairStatistics
make_point_labels_manifold(std::vector<Label>& labels, const std::array<std::size_t, dim>& n,
                           const std::vector<Label>& meshed, bool one_piece);

} // namespace labelmesh
