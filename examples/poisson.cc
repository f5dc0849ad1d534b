// examples/poisson: from a label map to a finite element solution in one program.
//
// What it does
// ------------
// It meshes a segmented image with labelmesh (one conforming tetrahedral mesh of all labels at
// once, material id = label) and solves the heterogeneous Poisson problem
//   -div(k grad u) = f  in the meshed region,   k = k_m in the region of label m,
//   u = g on Dirichlet boundary ids,  k du/dn = h on Neumann ids,  k du/dn = 0 elsewhere,
// with P1 (or P2) elements on the tetrahedra. The default input, parameters/poisson.prm, is the
// Brodmann atlas bundled in examples/data/brodmann (41 cortical areas of a brain at 1 mm): with
// u = E.x on the brain surface it computes the potential of a uniform applied field (10 V/m
// along x, as in a crude model of transcranial stimulation) perturbed by the conductivities.
// The atlas labels cortical areas, which are all grey matter, so the per-area conductivities in
// poisson.prm are made up to show the heterogeneity. For a tissue model, mesh the FSL tissue
// segmentation examples/data/mni152_pveseg instead (1 CSF, 2 grey, 3 white matter; typical
// conductivities 1.79, 0.33 and 0.14 S/m).
//
// The pieces
// ----------
// 1. Parameters (deal.II ParameterHandler, fem/parameters.h): subsections "Mesh" (input image,
//    element size, labels), "Poisson" (degree, conductivity table 'label: k', source, boundary
//    data 'id: expression'), "Solver" (CG + BoomerAMG, or MUMPS) and "Output".
// 2. The mesh (fem/mesh.h). labelmesh's boundary ids: 0..5 are the image box faces (x-, x+, y-,
//    y+, z-, z+), 6 is the surface against unmeshed labels (here the background 0 around the
//    brain). On one MPI rank the mesh goes straight into a deal.II Triangulation. On N ranks
//    every rank meshes and improves its own slab of the image and builds its part of a
//    parallel::fullydistributed::Triangulation: no rank ever holds the whole mesh
//    (mesher/dealii/mesh_per_rank.h). Set Slabs (subsection Improvement) to get the same cells
//    on any number of ranks.
// 3. The problem (fem/poisson.h): FE_SimplexP with MappingFE(FE_SimplexP(1)) and QGaussSimplex on
//    tetrahedra. A label of the mesh with no conductivity in the table stops the program with a
//    one-line error naming the label. The conforming mesh puts every material interface on
//    element faces, so the jump of k needs no special treatment: flux continuity is the natural
//    interface condition of the weak form.
// 4. The solution, the flux -k grad u, the conductivity, material ids, MPI ranks and the Kelly
//    error indicator go to poisson.vtu (one rank) or poisson.pvtu (several). In ParaView: colour
//    by u, or clip and show glyphs of flux; threshold on material_id to pick one area.
//
// Running it
// ----------
//   build/examples/poisson                         parameters/poisson.prm (Size 4: about 15 s)
//   build/examples/poisson my.prm                  any other parameter file
//   mpirun -np 2 build/examples/poisson            the same on two ranks (poisson.pvtu)
// Relative input paths are looked up in the working directory, then in the source tree.
#include "fem/poisson.h"
#include "fem/mesh.h"
#include "fem/parameters.h"

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/timer.h>
#include <deal.II/grid/tria.h>

#include <iostream>

using namespace labelmesh;
using namespace labelmesh::fem;

int main(int argc, char** argv) {
  dealii::Utilities::MPI::MPI_InitFinalize mpi(argc, argv, 1);
  const MPI_Comm comm = MPI_COMM_WORLD;
  const bool root = dealii::Utilities::MPI::this_mpi_process(comm) == 0;
  try {
    // 1. Parameters.
    dealii::ParameterHandler prm;
    ParameterTable table; // the mesher's entries, bound to mesh_settings, declared in prm
    MeshSettings mesh_settings;
    mesh_settings.input = "examples/data/brodmann/brodmann.nii.gz";
    mesh_settings.meshing.size = 4;
    mesh_settings.add_parameters(table);
    declare_parameter_table(table, prm);
    PoissonSettings<3>::declare_parameters(prm);
    prm.enter_subsection("Output");
    prm.declare_entry("File", "poisson", dealii::Patterns::Anything(),
                      "Base name: FILE.vtu on one rank, FILE.pvtu (+ pieces) on several");
    prm.leave_subsection();
    parse_parameter_file(prm, argc > 1 ? argv[1] : LABELMESH_SOURCE_DIR "/parameters/poisson.prm");
    mesh_settings.resolve_input(LABELMESH_SOURCE_DIR);
    PoissonSettings<3> settings;
    settings.parse_parameters(prm);
    prm.enter_subsection("Output");
    const std::string output = prm.get("File");
    prm.leave_subsection();

    // 2. The mesh: on one rank, or distributed over several (per rank, or from rank 0).
    dealii::Timer timer;
    if (root)
      std::cout << "Meshing " << mesh_settings.input << " on "
                << dealii::Utilities::MPI::n_mpi_processes(comm) << " rank(s)" << std::endl;
    const auto tria = label_map_triangulation(comm, mesh_settings, true);
    // Both counts are collective: every rank computes them, rank 0 prints.
    const std::size_t n_cells = n_global_cells(*tria);
    const std::size_t n_materials = material_ids(*tria).size();
    if (root)
      std::cout << "  " << n_cells << " cells, " << n_materials << " materials ("
                << timer.wall_time() << " s)" << std::endl;

    // 3. Set up, assemble and solve.
    timer.restart();
    Poisson<3> poisson(*tria, settings);
    if (root)
      std::cout << "Poisson, P" << settings.degree << ": " << poisson.n_dofs() << " DoFs"
                << std::endl;
    poisson.assemble();
    const SolveReport report = poisson.solve();
    if (root)
      std::cout << "  " << report.method << ": " << report.iterations
                << " iterations, relative residual " << report.relative_residual << " ("
                << report.seconds << " s; setup, assembly and solve " << timer.wall_time() << " s)"
                << std::endl;

    // 4. Error indicator and output.
    timer.restart();
    const dealii::Vector<float> kelly = poisson.kelly_indicators();
    const std::string file = poisson.write_vtu(output, {{"kelly", kelly}});
    const double u_min = -dealii::Utilities::MPI::max(-poisson.solution().min(), comm);
    const double u_max = dealii::Utilities::MPI::max(poisson.solution().max(), comm);
    if (root)
      std::cout << "  u in [" << u_min << ", " << u_max << "]; wrote " << file << " ("
                << timer.wall_time() << " s)" << std::endl;
  } catch (const std::exception& e) {
    if (root)
      std::cerr << "poisson: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
