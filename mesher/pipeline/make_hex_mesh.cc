#include "mesher/pipeline/make_hex_mesh.h"

#include "mesher/elements/hex_builder.h"
#include "mesher/pipeline/check_finished_mesh.h"
#include "mesher/pipeline/vanished_labels.h"

namespace labelmesh {

template <int dim>
HexMeshResult<dim> make_cube_mesh(const LabelVolume<dim>& volume,
                                  const HexMeshParameters& parameters, PhaseLog* log) {
  HexMeshResult<dim> result;
  CubeMesh<dim>& mesh = result.mesh;
  HexMeshReport& report = result.report;
  mesh = mesh_cubes<dim>(volume, parameters.meshing, log, &report.build);
  report.vanished_labels =
      check_labels_kept(volume, report.build, mesh.materials, log, parameters.meshing.threads);

  if (parameters.improve) {
    if (log)
      log->begin("hex improvement");
    HexImprovementParameters improvement = parameters.improvement;
    improvement.threads = parameters.meshing.threads;
    if (log && !improvement.progress)
      improvement.progress = [log](const std::string& line) { log->note(line); };
    report.improvement = improve_hex_mesh(mesh, improvement);
  }

  check_finished_mesh(mesh, parameters.check_conformity, report, log, parameters.meshing.threads);
  return result;
}

template HexMeshResult<2> make_cube_mesh<2>(const LabelVolume<2>&, const HexMeshParameters&,
                                            PhaseLog*);
template HexMeshResult<3> make_cube_mesh<3>(const LabelVolume<3>&, const HexMeshParameters&,
                                            PhaseLog*);

} // namespace labelmesh
