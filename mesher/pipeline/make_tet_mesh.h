// The tetrahedral pipeline in one call, in the manner of CGAL's make_mesh_3: a label map (or soft
// segmentation) in, a conforming, improved mesh of all its materials and one report out.
//
//   elements      mesh_simplices (elements/simplex_builder.h): octree leaves, Hermite data,
//                 one QEF minimizer per cell, edge-based tetrahedra (triangles in 2D);
//   improvement   improve_tet_mesh (improvement/tet/): edge contraction, geometric flow and
//                 sliver removal, 3D only; with improvement.slabs, improve_in_slabs (the mesh
//                 that meshing per MPI rank makes with as many slabs);
//   checks        statistics, quality, the conformity check.
//
// Every stage stays callable on its own; this is what the CLI, fem/ and the examples run.
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/elements/conformity.h"
#include "mesher/elements/label_pieces.h"
#include "mesher/elements/mesh_statistics.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/improvement/tet/tet_improvement_parameters.h"
#include "mesher/improvement/tet/tet_improvement_report.h"
#include "mesher/octree/build_octree.h"
#include "mesher/quality/quality_summary.h"
#include "mesher/report/phase_log.h"
#include "mesher/volume/label_volume.h"

#include <optional>
#include <utility>
#include <vector>

namespace labelmesh {

struct TetMeshParameters {
  MeshingParameters meshing;
  // Tetrahedra only: triangles are kept as built. improvement.threads, (when 0)
  // improvement.length_scale and, for adaptive meshes, improvement.local_feature_scale are
  // taken from the meshing.
  bool improve = true;
  TetImprovementParameters improvement;
  bool check_conformity = true;
};

// What the pipeline did and measured, typed; mesher/report/ turns it into JSON and text.
struct TetMeshReport {
  SimplexBuildStatistics build;
  std::optional<TetImprovementReport> improvement; // tetrahedra with improve
  MeshStatistics statistics;
  QualitySummary quality;
  std::optional<ConformityReport> conformity; // with check_conformity
  // Meshed labels that have no cell at this size, with their voxel counts.
  std::vector<std::pair<Label, std::size_t>> vanished_labels;
  // Face-connected pieces of each meshed label in the image and those the finished mesh keeps
  // (pieces of at least Min component voxels; every piece for uniform meshes).
  std::map<Label, LabelPieces> pieces;
  // Adaptive tetrahedra: elements still below the quality floors after the improvement around
  // which the mesh was made again with the finest leaves (up to two more passes, while they
  // refine the tree; the pass with the fewest elements below the floors is kept, and build and
  // improvement describe it).
  std::size_t cells_remeshed_around = 0;
};

template <int dim>
struct TetMeshResult {
  SimplexMesh<dim> mesh;
  TetMeshReport report;
};

// Throws Error if every meshed label vanishes at this size (the message names them and the
// remedy), and if the finished mesh is not conforming (an internal error).
template <int dim>
TetMeshResult<dim> make_simplex_mesh(const LabelVolume<dim>& volume,
                                     const TetMeshParameters& parameters, PhaseLog* log = nullptr);

// The same on a tree given by the caller (build_label_octree's, refined further by a
// solution-adaptive loop; 2:1 balanced): the elements follow its leaves. Elements still below
// the quality floors after the improvement split the leaves they touch once, on a copy of the
// tree, and the image is meshed again (at most twice), so the caller's tree is never changed.
template <int dim>
TetMeshResult<dim>
make_simplex_mesh_on_octree(const LabelVolume<dim>& volume, const TetMeshParameters& parameters,
                            const LabelOctree<dim>& octree, PhaseLog* log = nullptr);

inline TetMeshResult<3> make_tet_mesh(const LabelVolume<3>& volume,
                                      const TetMeshParameters& parameters = {},
                                      PhaseLog* log = nullptr) {
  return make_simplex_mesh<3>(volume, parameters, log);
}

inline TetMeshResult<2> make_tri_mesh(const LabelVolume<2>& volume,
                                      const TetMeshParameters& parameters = {},
                                      PhaseLog* log = nullptr) {
  return make_simplex_mesh<2>(volume, parameters, log);
}

} // namespace labelmesh
