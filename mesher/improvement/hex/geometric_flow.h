// Geometric flow for quad / hex meshes (seed paper, 5.2): boundary and interface vertices move
// along their normal by surface diffusion flow and in their tangent plane for aspect ratio;
// interior vertices move to the volume-weighted average of the centroids of their cells.
//
// Surface diffusion V_n = -Laplace-Beltrami(H) is discretized with umbrella operators on each
// surface (one material pair, or one material's boundary id): h_v, the normal component of v's
// offset to the centroid of its surface neighbours, stands for the mean curvature, and v moves by
// -normal_step * umbrella(h)_v along its normal. Per surface the normal speeds are made to sum to
// zero weighted by vertex area, so the flow keeps every material's volume to first order. Box face
// vertices move only in their face planes (no normal motion); curve vertices (triple lines,
// interfaces meeting the box or the label surface) move along their curve towards the midpoint of
// their two curve neighbours; corners stay.
//
// Every move is guarded: tried as it is and halved up to three times, it is made only if no cell
// around the vertex becomes invalid (cube_is_valid: det J <= 0 at a corner, edge midpoint, face
// centre or the centre) and their worst scaled Jacobian does not drop below min(before,
// flow_quality_floor).
#pragma once

#include "mesher/elements/cube_mesh.h"
#include "mesher/improvement/hex/hex_improvement_parameters.h"

namespace labelmesh::hex {

struct FlowStatistics {
  std::size_t surface_moves = 0, curve_moves = 0, interior_moves = 0, refused_moves = 0;
};

template <int dim>
FlowStatistics smooth_by_geometric_flow(CubeMesh<dim>& mesh,
                                        const HexImprovementParameters& parameters);

// The worst scaled Jacobian of the cells around v (the guard of every vertex move); false if one
// of them is not cube_is_valid.
template <int dim>
bool cells_around_are_valid(const CubeMesh<dim>& mesh, const std::uint32_t* begin,
                            const std::uint32_t* end, double* worst_scaled_jacobian);

} // namespace labelmesh::hex
