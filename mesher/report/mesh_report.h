// The statistics and quality report of one meshing run (--report R.json): numbers a user can check
// against the image (voxel volumes) and against other meshers.
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/elements/conformity.h"
#include "mesher/elements/cube_mesh.h"
#include "mesher/elements/mesh_statistics.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/improvement/tet/tet_improvement_report.h"
#include "mesher/quality/quality_summary.h"
#include "mesher/report/phase_log.h"
#include "mesher/volume/label_volume.h"

#include <optional>
#include <string>

namespace labelmesh {

template <int dim>
struct MeshReport {
  std::string input;
  std::string output;
  const LabelVolume<dim>* volume = nullptr;
  const MeshingParameters* parameters = nullptr;
  const SimplexMesh<dim>* mesh = nullptr;
  // Set instead of mesh for a quad / hex mesh.
  const CubeMesh<dim>* cube_mesh = nullptr;
  // Further top-level JSON members as (name, JSON value), e.g. the hex improvement steps.
  std::vector<std::pair<std::string, std::string>> sections;
  SimplexBuildStatistics build;
  MeshStatistics statistics;
  QualitySummary quality;
  std::optional<ConformityReport> conformity;
  std::optional<TetImprovementReport> improvement; // 3D, unless --no-improve
  const PhaseLog* phases = nullptr;
};

template <int dim>
std::string to_json(const MeshReport<dim>& report);

// A short human-readable summary for the terminal.
template <int dim>
std::string to_text(const MeshReport<dim>& report);

// Voxel count of every label in the volume.
template <int dim>
std::map<Label, std::size_t> count_voxels(const LabelVolume<dim>& volume);

} // namespace labelmesh
