// The hexahedral pipeline in one call, as make_tet_mesh.h is for tetrahedra:
//
//   elements      mesh_cubes (elements/hex_builder.h): one hexahedron (quadrilateral) per
//                 meshed grid point, its corners the QEF minimizers of the cells around it;
//   improvement   improve_hex_mesh (improvement/hex/): pillowing, geometric flow and the
//                 Jacobian optimization with Ceres;
//   checks        statistics, quality, the conformity check.
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/elements/conformity.h"
#include "mesher/elements/cube_mesh.h"
#include "mesher/elements/mesh_statistics.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/improvement/hex/improve_hex_mesh.h"
#include "mesher/quality/quality_summary.h"
#include "mesher/report/phase_log.h"
#include "mesher/volume/label_volume.h"

#include <optional>
#include <utility>
#include <vector>

namespace labelmesh {

struct HexMeshParameters {
  MeshingParameters meshing;
  // improvement.threads and improvement.progress are taken from the meshing and the log.
  bool improve = true;
  HexImprovementParameters improvement;
  bool check_conformity = true;
};

struct HexMeshReport {
  SimplexBuildStatistics build;
  std::optional<HexImprovementReport> improvement; // with improve
  MeshStatistics statistics;
  QualitySummary quality;
  std::optional<ConformityReport> conformity; // with check_conformity
  // Meshed labels that have no cell at this size, with their voxel counts.
  std::vector<std::pair<Label, std::size_t>> vanished_labels;
};

template <int dim>
struct HexMeshResult {
  CubeMesh<dim> mesh;
  HexMeshReport report;
};

// Throws Error as make_simplex_mesh does.
template <int dim>
HexMeshResult<dim> make_cube_mesh(const LabelVolume<dim>& volume,
                                  const HexMeshParameters& parameters, PhaseLog* log = nullptr);

inline HexMeshResult<3> make_hex_mesh(const LabelVolume<3>& volume,
                                      const HexMeshParameters& parameters = {},
                                      PhaseLog* log = nullptr) {
  return make_cube_mesh<3>(volume, parameters, log);
}

inline HexMeshResult<2> make_quad_mesh(const LabelVolume<2>& volume,
                                       const HexMeshParameters& parameters = {},
                                       PhaseLog* log = nullptr) {
  return make_cube_mesh<2>(volume, parameters, log);
}

} // namespace labelmesh
