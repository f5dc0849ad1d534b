// Quality improvement of a tetrahedral mesh from dual contouring (seed paper, 5.1): the
// pipeline stage after elements.
//
// Rounds of three steps, each switchable in the parameters:
//  1. edge contraction of the elements with the worst edge ratio (edge_contraction.h);
//  2. geometric flow smoothing: surface diffusion on interfaces and boundaries, motion along
//     non-manifold curves, volume-weighted averaging inside (geometric_flow.h);
//  3. sliver optimization: flips inside one material and local optimization of vertex
//     positions (tet_flips.h, vertex_optimization.h);
// until the targets hold or a round improves nothing. Every step keeps every tet positive, the
// interfaces on their materials (each facet between the same two materials, curves and corners
// where they were) and the boundary on the box faces and label surfaces; the boundary and
// interface facet lists stay consistent with the cells, and unused vertices are removed.
#pragma once

#include "mesher/elements/simplex_mesh.h"
#include "mesher/improvement/tet/tet_improvement_parameters.h"
#include "mesher/improvement/tet/tet_improvement_report.h"
#include "mesher/report/phase_log.h"

#include <map>

namespace labelmesh {

// A part of a larger mesh (meshing per rank improves slabs and the bands between them): the
// vertices it shares with the rest stay where they are, and the caller learns where each
// vertex went.
struct TetImprovementPart {
  // One flag per vertex of the mesh: frozen vertices never move and are never contracted away.
  const std::vector<char>* frozen = nullptr;
  // Filled: for each vertex of the improved mesh, its number in the mesh given.
  std::vector<std::uint32_t>* input_vertex = nullptr;
};

TetImprovementReport improve_tet_mesh(TetMesh& mesh, const TetImprovementParameters& parameters,
                                      PhaseLog* log = nullptr,
                                      const TetImprovementPart* part = nullptr);

// The closing figures of a report on a mesh improved in parts (improve_in_slabs.h), measured
// on the whole mesh, which stays as it is: after, the misses with their reasons and
// targets_met. report.parameters and report.length_scale must be set; input_volumes are the
// materials' volumes in the mesh before its improvement.
void assess_improved_mesh(TetMesh& mesh, const std::map<Label, double>& input_volumes,
                          TetImprovementReport& report);

} // namespace labelmesh
