// The statistics and quality report of one meshing run (--report R.json): numbers a user can check
// against the image (voxel volumes) and against other meshers.
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/elements/conformity.h"
#include "mesher/elements/cube_mesh.h"
#include "mesher/elements/mesh_statistics.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/pipeline/make_hex_mesh.h"
#include "mesher/pipeline/make_tet_mesh.h"
#include "mesher/quality/quality_summary.h"
#include "mesher/report/phase_log.h"
#include "mesher/volume/label_volume.h"

#include <optional>
#include <string>

namespace labelmesh {

// The --report file of one run: where it came from and went, and the pipeline's typed report
// (make_tet_mesh.h / make_hex_mesh.h), one of tet or hex.
template <int dim>
struct MeshReport {
  std::string input;
  std::string output;
  const LabelVolume<dim>* volume = nullptr;
  const MeshingParameters* parameters = nullptr;
  const SimplexMesh<dim>* mesh = nullptr;
  const TetMeshReport* tet = nullptr;
  // Set instead of mesh and tet for a quad / hex mesh.
  const CubeMesh<dim>* cube_mesh = nullptr;
  const HexMeshReport* hex = nullptr;
  const PhaseLog* phases = nullptr;

  const SimplexBuildStatistics& build() const { return hex ? hex->build : tet->build; }
  const MeshStatistics& statistics() const { return hex ? hex->statistics : tet->statistics; }
  const QualitySummary& quality() const { return hex ? hex->quality : tet->quality; }
  const std::optional<ConformityReport>& conformity() const {
    return hex ? hex->conformity : tet->conformity;
  }
};

template <int dim>
std::string to_json(const MeshReport<dim>& report);

// A short human-readable summary for the terminal.
template <int dim>
std::string to_text(const MeshReport<dim>& report);

} // namespace labelmesh
