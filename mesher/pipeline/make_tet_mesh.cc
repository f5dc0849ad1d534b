#include "mesher/pipeline/make_tet_mesh.h"

#include "mesher/improvement/tet/improve_tet_mesh.h"
#include "mesher/pipeline/check_finished_mesh.h"
#include "mesher/pipeline/vanished_labels.h"

#include <algorithm>

namespace labelmesh {

template <int dim>
TetMeshResult<dim> make_simplex_mesh(const LabelVolume<dim>& volume,
                                     const TetMeshParameters& parameters, PhaseLog* log) {
  TetMeshResult<dim> result;
  SimplexMesh<dim>& mesh = result.mesh;
  TetMeshReport& report = result.report;
  mesh = mesh_simplices<dim>(volume, parameters.meshing, log, &report.build);
  report.vanished_labels = check_labels_kept(volume, report.build, mesh.materials, log);

  if constexpr (dim == 3)
    if (parameters.improve) {
      TetImprovementParameters improvement = parameters.improvement;
      improvement.threads = parameters.meshing.threads;
      if (improvement.length_scale == 0)
        improvement.length_scale = report.build.leaf_size;
      report.improvement = improve_tet_mesh(mesh, improvement, log);
    }
  if (log)
    log->note(std::to_string(mesh.n_cells()) + " cells, " + std::to_string(mesh.n_vertices()) +
              " vertices");

  check_finished_mesh(mesh, parameters.check_conformity, report, log);
  const AdaptivityParameters& adaptivity = parameters.meshing.adaptivity;
  report.pieces = count_label_pieces(
      volume, mesh, report.build.meshed_labels,
      adaptivity.enabled ? std::max<std::size_t>(1, adaptivity.min_component_voxels) : 1);
  return result;
}

template TetMeshResult<2> make_simplex_mesh<2>(const LabelVolume<2>&, const TetMeshParameters&,
                                               PhaseLog*);
template TetMeshResult<3> make_simplex_mesh<3>(const LabelVolume<3>&, const TetMeshParameters&,
                                               PhaseLog*);

} // namespace labelmesh
