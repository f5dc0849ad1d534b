// Sliver removal by local optimization of vertex positions: a vertex of a bad tet moves to
// maximize the smallest dihedral angle of its incident tets (a non-smooth max-min problem,
// solved by steepest ascent along the smallest vector in the convex hull of the gradients of
// the nearly smallest angles, with a backtracking line search, as in Freitag and
// Ollivier-Gooch); the worst Liu-Joe ratio may not drop below min(before, 0.2), and no needle
// may appear.
//
// The vertex keeps its constraint: inside it moves freely, on a surface in its tangent plane, on a
// curve along the curve, corners stay; box-face vertices stay in their planes, and feature
// vertices stay within max_feature_displacement of their input positions.
#pragma once

#include "mesher/improvement/tet/improvement_mesh.h"
#include "mesher/improvement/tet/tet_improvement_parameters.h"

#include <vector>

namespace labelmesh::tet {

// Whether a tet is bad enough for sliver removal: Liu-Joe ratio or smallest dihedral angle
// below the parameters' thresholds.
bool is_sliver_candidate(const ImprovementMesh& mesh, std::uint32_t cell,
                         const TetImprovementParameters& parameters);

// Moves v to a better position; returns whether it moved. The largest incident edge ratio may
// grow to max(before, edge_ratio_threshold), no further.
// A corner moves only with corner_cap > 0, in any direction (in its box-face planes), at most
// corner_cap from its input position (in the units of feature_cap). The volume drift goes to
// the log if one is given (concurrent moves).
bool optimize_vertex(ImprovementMesh& mesh, std::uint32_t v, double feature_cap,
                     double edge_ratio_threshold, double corner_cap = 0, DriftLog* log = nullptr);

struct VertexOptimizationStatistics {
  std::size_t candidates = 0; // vertices of bad tets
  std::size_t moves = 0;
  std::size_t corner_moves = 0; // corners of tets still below the target floors
};

// Sweeps over the vertices of the bad tets; then, for the tets still below the target floors
// (and below the 1st-percentile target while the percentile misses it), over their corners
// (parameters.corner_displacement).
VertexOptimizationStatistics optimize_vertices(ImprovementMesh& mesh,
                                               const TetImprovementParameters& parameters);

} // namespace labelmesh::tet
