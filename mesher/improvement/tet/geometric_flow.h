// Geometric flow smoothing (seed paper, 5.1): interface and boundary vertices move by surface
// diffusion flow, interior vertices by volume-weighted averaging.
//
// Surface diffusion V_n = -Laplace-Beltrami(H) is discretized with umbrella weights: h_i, the
// normal component of the umbrella Laplacian (x_i's offset to its neighbours' centroid), stands
// for the mean curvature, and the vertex moves by -step * umbrella(h)_i along its normal; curve
// and corner neighbours enter with zero flux (Neumann). Tangentially the vertex moves a fraction
// of the way to its neighbours' centroid, for aspect ratio. Then every interface (each pair of
// materials, each boundary) gets the uniform normal offset that makes the first-order volume
// change of all its vertices' displacements vanish, so every material keeps its volume. Box-face
// vertices move only in their face planes; vertices on non-manifold curves only along their curve
// (towards the midpoint of their two curve neighbours); curve ends (corners) stay.
//
// Interior vertices whose incident tets are not all good move towards the centroid of their
// star, the volume-weighted average of the cell centroids.
//
// Every move is checked: halved up to twice until no incident tet is inverted and neither
// the worst incident Liu-Joe ratio nor the worst dihedral angle drops below min(before, the
// smoothing thresholds); feature vertices stay within max_feature_displacement of their input
// positions.
#pragma once

#include "mesher/improvement/tet/improvement_mesh.h"
#include "mesher/improvement/tet/tet_improvement_parameters.h"

namespace labelmesh::tet {

struct GeometricFlowStatistics {
  std::size_t surface_moves = 0, curve_moves = 0, interior_moves = 0;
  std::size_t refused_moves = 0;
};

// What a move must keep: the worst incident Liu-Joe ratio and dihedral angle (degrees) may
// drop to min(before, floor), no further; the largest edge ratio may grow to
// max(before, edge_ratio).
struct ShapeFloor {
  double liu_joe, dihedral, edge_ratio;
};

// A guarded move of v by d: tries d, d/2, d/4; returns whether one was made.
// A summary of v's star, if at hand, saves a pass over it. The drift goes to the log if one is
// given (concurrent moves), else to mesh.volume_drift.
bool try_move(ImprovementMesh& mesh, std::uint32_t v, const Point<3>& d, const ShapeFloor& floor,
              double feature_cap, const ImprovementMesh::StarSummary* summary = nullptr,
              DriftLog* log = nullptr);

// Moves all vertices, or (active given) only those with active[v].
GeometricFlowStatistics smooth_by_geometric_flow(ImprovementMesh& mesh,
                                                 const TetImprovementParameters& parameters,
                                                 const std::vector<char>* active = nullptr);

// Gives back the volume drift of every interface (mesh.volume_drift: what refused or shortened
// flow moves, contractions and vertex optimization displaced) by uniform guarded normal offsets
// of its vertices that can move normally; up to three passes.
void restore_volumes(ImprovementMesh& mesh, const TetImprovementParameters& parameters);

} // namespace labelmesh::tet
