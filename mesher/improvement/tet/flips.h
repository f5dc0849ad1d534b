// Sliver removal by flips inside one material: a 2-3 flip replaces two tets sharing a face by
// three around a new edge; edge removal replaces the n tets (3 <= n <= 7) around an edge by the
// best triangulation of their ring (Shewchuk's dynamic programme), 2n - 4 tets: n = 3 is the
// 3-2 flip, n = 4 the 4-4 flip. Faces and edges on an interface or the boundary are never
// flipped, so every interface and boundary facet stays as it is. A flip is made only if the
// smallest dihedral angle of the tets it replaces gets strictly larger; new tets are never
// inverted.
#pragma once

#include "mesher/improvement/tet/improvement_mesh.h"
#include "mesher/improvement/tet/tet_improvement_parameters.h"

namespace labelmesh::tet {

struct FlipStatistics {
  std::size_t face_flips = 0;    // 2-3
  std::size_t edge_removals = 0; // n-(2n-4), n = 3..7
  unsigned int rounds = 0;
};

// The reasons a bad tet could not be flipped, for the report.
enum class FlipRefusal {
  none,
  interface,     // every face and edge of the tet that could be flipped lies on an interface
                 // or the boundary (or between two materials)
  no_improvement // flips were possible but none improves
};

// Whether some flip would improve the tet, and if not, why.
FlipRefusal check_flips(const ImprovementMesh& mesh, std::uint32_t cell,
                        double edge_ratio_threshold);

FlipStatistics flip_slivers(ImprovementMesh& mesh, const TetImprovementParameters& parameters);

} // namespace labelmesh::tet
