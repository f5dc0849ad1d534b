// The last stage of both pipelines: statistics, quality and the conformity check of the finished
// mesh. A mesh that is not conforming is never handed on.
#pragma once

#include "mesher/core/types.h"
#include "mesher/elements/conformity.h"
#include "mesher/elements/hex_conformity.h"
#include "mesher/elements/mesh_statistics.h"
#include "mesher/quality/hex_quality.h"
#include "mesher/quality/quality_summary.h"
#include "mesher/report/phase_log.h"

namespace labelmesh {

namespace internal {
template <int dim>
ConformityReport conformity_of(const SimplexMesh<dim>& mesh, const unsigned int threads) {
  return check_conformity(mesh, threads);
}
template <int dim>
MeshStatistics statistics_of(const SimplexMesh<dim>& mesh, const unsigned int threads) {
  return compute_statistics(mesh, threads);
}
template <int dim>
MeshStatistics statistics_of(const CubeMesh<dim>& mesh, unsigned int) {
  return compute_statistics(mesh);
}
// The hex check sorts one facet list, on one thread.
template <int dim>
ConformityReport conformity_of(const CubeMesh<dim>& mesh, unsigned int) {
  return check_conformity(mesh);
}
} // namespace internal

// Mesh: SimplexMesh<dim> or CubeMesh<dim>; Report: TetMeshReport or HexMeshReport.
template <class Mesh, class Report>
void check_finished_mesh(const Mesh& mesh, const bool check_conformity_too, Report& report,
                         PhaseLog* log, const unsigned int threads) {
  if (log)
    log->begin("statistics and quality");
  report.statistics = internal::statistics_of(mesh, threads);
  report.quality = summarize_quality(mesh, threads);
  if (check_conformity_too) {
    if (log)
      log->begin("conformity check");
    report.conformity = internal::conformity_of(mesh, threads);

    if (!report.conformity->ok())
      throw Error("internal error: the mesh is not conforming (" + report.conformity->summary() +
                  "); please report this input");
  }
  if (log)
    log->end();
}

} // namespace labelmesh
