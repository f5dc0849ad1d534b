// examples/elasticity: a heterogeneous elastic body straight from a segmentation.
//
// What it does
// ------------
// The bundled frog tissue map (examples/data/frogtissue, LBNL Whole Frog project) labels organs:
// 13 is the skeleton, 10 the largest organ of the torso, and so on (25 labels; 17-29 are a few
// stray voxels each). The organs alone do not form one body (they float in unlabelled tissue),
// so this example cuts a block around the torso out of the image and meshes every label in it,
// the background 0 included: the background becomes a soft matrix, as if the organs were cast
// in a gel block. The block is clamped at its bottom face and pressed on its top face, and we
// solve linear elasticity
//   -div sigma(u) = b,   sigma = lambda_m tr(eps) I + 2 mu_m eps,
// with Young's modulus E_m and Poisson's ratio nu_m per label m (lambda, mu from E, nu), then
// write the displacement and the von Mises stress. The stiff skeleton carries the load around
// the soft organs: the von Mises field shows where stress concentrates at the interfaces.
//
// The material values in parameters/elasticity.prm are illustrative (kPa; lengths in mm, so
// displacements are in mm): the matrix 5 kPa, organs 10-40 kPa, and the skeleton only 1 MPa,
// 10^4 times softer than real bone: the stiffness contrast decides how hard the linear system
// is for algebraic multigrid (CG + BoomerAMG needed about 70 iterations at a contrast of 200 and
// 250 at 5000). For vector problems fem/ tells PETSc the block size (the 3 components of a
// node), so that BoomerAMG coarsens node by node (hypre's systems AMG) instead of treating all
// components as one scalar unknown. The boundary conditions use labelmesh's boundary ids of the
// cut block: 0..5 are its faces x-, x+, y-, y+, z-, z+ (6 would be a surface against unmeshed
// labels; there is none when the background is meshed):
//   Displacement = 4: 0, 0, 0          clamps the bottom face z-,
//   Traction     = 5: 0, 0, -0.2       presses the top face with 0.2 kPa (sigma n = t),
// and the side faces are free (sigma n = 0). A component written '*' stays free: '0: 0, *, *'
// would be a roller on the x- face.
//
// The pieces are those of examples/poisson (read it first): parameters, a mesh distributed over
// the ranks, the problem (fem/elasticity.h: FESystem of FE_SimplexP, one
// copy per displacement component, MappingFE, QGaussSimplex), CG + BoomerAMG (or MUMPS) through
// PETSc, and VTU output with material ids.
//
// Running it
// ----------
//   build/examples/elasticity                      parameters/elasticity.prm (Size 8: ~15 s)
//   mpirun -np 2 build/examples/elasticity         two ranks, elasticity.pvtu
// In ParaView: colour by von_Mises (log scale), or apply "Warp By Vector" with displacement;
// threshold material_id >= 1 to hide the gel.
#include "fem/elasticity.h"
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
    mesh_settings.input = "examples/data/frogtissue/frogtissue.mhd";
    mesh_settings.meshing.size = 8;
    mesh_settings.add_parameters(table);
    declare_parameter_table(table, prm);
    ElasticitySettings<3>::declare_parameters(prm);
    prm.enter_subsection("Output");
    prm.declare_entry("File", "elasticity", dealii::Patterns::Anything(),
                      "Base name: FILE.vtu on one rank, FILE.pvtu (+ pieces) on several");
    prm.leave_subsection();
    parse_parameter_file(prm,
                         argc > 1 ? argv[1] : LABELMESH_SOURCE_DIR "/parameters/elasticity.prm");
    mesh_settings.resolve_input(LABELMESH_SOURCE_DIR);
    ElasticitySettings<3> settings;
    settings.parse_parameters(prm);
    prm.enter_subsection("Output");
    const std::string output = prm.get("File");
    prm.leave_subsection();

    // 2. The mesh of the cut-out block, every label meshed (Mesh background = true).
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

    // 3. Set up (checks that every label has E and nu), assemble and solve.
    timer.restart();
    Elasticity<3> elasticity(*tria, settings);
    if (root)
      std::cout << "Elasticity, P" << settings.degree << ": " << elasticity.n_dofs() << " DoFs"
                << std::endl;
    elasticity.assemble();
    const SolveReport report = elasticity.solve();
    if (root)
      std::cout << "  " << report.method << ": " << report.iterations
                << " iterations, relative residual " << report.relative_residual << " ("
                << report.seconds << " s; setup, assembly and solve " << timer.wall_time() << " s)"
                << std::endl;

    // 4. Stresses, error indicator, output.
    timer.restart();
    const dealii::Vector<float> von_mises = elasticity.von_mises_per_cell();
    const dealii::Vector<float> kelly = elasticity.kelly_indicators();
    const std::string file =
        elasticity.write_vtu(output, {{"von_Mises_cell_average", von_mises}, {"kelly", kelly}});
    const double max_u = dealii::Utilities::MPI::max(elasticity.solution().linfty_norm(), comm);
    const double max_vm = dealii::Utilities::MPI::max(double(von_mises.linfty_norm()), comm);
    if (root)
      std::cout << "  largest displacement component " << max_u
                << ", largest cell-average von Mises stress " << max_vm << "; wrote " << file
                << " (" << timer.wall_time() << " s)" << std::endl;
  } catch (const std::exception& e) {
    if (root)
      std::cerr << "elasticity: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
