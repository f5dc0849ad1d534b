// Meshes for the finite element problems: the labelmesh pipeline from a .prm file, the
// distribution of one serial mesh over MPI ranks, and the voxel staircase hex mesh of a label
// map (the reference discretization of segmented images).
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/dealii/declare_parameter_table.h"
#include "mesher/elements/simplex_mesh.h"
#include "mesher/improvement/tet/tet_improvement_parameters.h"
#include "mesher/parameters/parameter_table.h"
#include "mesher/volume/label_volume.h"

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/grid/tria.h>

#include <functional>
#include <memory>
#include <set>
#include <string>

namespace labelmesh::fem {

// The mesh of a problem's .prm file, in the subsections `labelmesh mesh` has: "Input" (Image,
// and Crop here), "Mesh" (MeshingParameters) and "Improvement" (Improve and the tet
// improvement), the same entries with the same defaults (mesher/parameters/declare_parameters.h).
struct MeshSettings {
  std::string input; // a label map (any format read_label_volume reads)
  // Voxel index box i0,j0,k0,i1,j1,k1 (half open) to cut out before meshing; empty: all.
  std::vector<std::size_t> crop;
  MeshingParameters meshing;
  // Run labelmesh's tetrahedral improvement stage after meshing, as the labelmesh CLI does.
  bool improve = true;
  // improvement.slabs: the slabs the image is cut into to mesh and improve it per MPI rank
  // (mesh_per_rank.h; at least one slab per rank): the mesh depends on them, not on the number
  // of ranks. 0: one per rank on several ranks, the whole image at once on one.
  TetImprovementParameters improvement;

  // Declares the entries, bound to this object (which, like table, must outlive the parsing);
  // the current field values are the defaults. A program reading them with a deal.II
  // ParameterHandler declares the table there (declare_parameter_table).
  void add_parameters(ParameterTable& table);
  // Relative input paths that do not exist from the working directory are taken relative to
  // search_root (the source tree, so that the bundled maps are found from any build directory).
  void resolve_input(const std::string& search_root);
};

// Reads settings.input, crops, meshes and improves it with make_tet_mesh (verbose prints a
// summary).
TetMesh mesh_label_map(const MeshSettings& settings, bool verbose = false);

// The triangulation of settings' label map on comm's ranks. With uniform leaves on several
// ranks, or with Slabs set: every rank meshes and improves its own slabs of the image
// (mesher/dealii/mesh_per_rank.h), and no rank ever holds the whole mesh; with Slabs set the
// cells are the same on any number of ranks. One rank without Slabs: mesh_label_map and
// to_dealii. Adaptive leaves on several ranks: rank 0 meshes and make_triangulation
// distributes (the adaptive octree is not per rank yet). Every rank first reserves its heap on
// huge pages (mesher/dealii/huge_page_heap_on_ranks.h), for the rest of the run.
std::unique_ptr<dealii::Triangulation<3>>
label_map_triangulation(const MPI_Comm comm, const MeshSettings& settings, bool verbose = false);

// The mesh a problem runs on. With one rank: the serial Triangulation that generate fills. With
// several: a parallel::fullydistributed::Triangulation; generate runs on rank 0 only (the whole
// mesh exists on that rank alone, briefly), METIS partitions it, and every rank receives its
// cells and one layer of ghosts through TriangulationDescription::Utilities::
// create_description_from_triangulation_in_groups. Simplices and hexes alike; no refinement.
template <int dim>
std::unique_ptr<dealii::Triangulation<dim>>
make_triangulation(const MPI_Comm comm,
                   const std::function<void(dealii::Triangulation<dim>&)>& generate);

// Every voxel whose label is in labels becomes one hexahedron (a cube between voxel corners,
// in world coordinates) with material id = label: the "staircase" mesh that voxel-based FE codes
// use. Boundary ids as to_dealii: 0..2*dim-1 on the image box faces (x-, x+, y-, ...),
// label_surface_boundary_id (6) against voxels of other labels.
template <int dim>
void voxel_hex_mesh(const LabelVolume<dim>& volume, const std::set<Label>& labels,
                    dealii::Triangulation<dim>& tria);

// All material ids of tria's locally owned cells, united over tria's ranks.
template <int dim>
std::set<dealii::types::material_id> material_ids(const dealii::Triangulation<dim>& tria);

// Number of active cells over all ranks.
template <int dim>
std::size_t n_global_cells(const dealii::Triangulation<dim>& tria);

} // namespace labelmesh::fem
