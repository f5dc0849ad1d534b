// examples/adaptive_poisson: the solution-adaptive remeshing loop on Kellogg's problem.
//
// The question
// ------------
// Where the solution of an elliptic problem is singular (at re-entrant corners, at edges where
// several materials meet, at the rim of an electrode), uniform meshes converge slowly however
// fine they are: the error is dominated by a few elements near the singularity. Adaptive
// finite elements estimate the error per element and refine where it is large. deal.II does
// this by splitting its own cells (step-6); but a child of a cell on a curved interface keeps the
// parent's flat facet, so the interfaces stay where the first mesh put them. labelmesh can do
// better: it refines the octree the mesh was contoured on, and meshes the image again. Every
// cycle's interfaces come from the image, and leaves may become finer than the voxels, since
// labels are sampled from the nearest voxel and interfaces stay on the voxel faces.
//
// The problem
// -----------
// Kellogg's checkerboard (fem/kellogg.h), the standard adaptivity benchmark: four quadrants of
// [-1, 1]^2 extruded along z to [0, L], coefficient R in quadrants 1 and 3 and 1 in 2 and 4,
//   -div(k grad u) = 0,    u = r^gamma mu(theta) on the boundary,
// with the exact solution u = r^gamma mu(theta) everywhere. With gamma = 0.1 (R = 161.45) the
// gradient grows like r^-0.9 at the z axis, where the four materials meet: the P1 H1 error on
// uniform meshes falls like h^gamma = N^(-gamma/3), thirty times slower than the optimal
// N^(-1/3). The image is a label map of the quadrants made by this program (section 1); the
// mesher sees four materials meeting along a line, nothing else.
//
// The loop
// --------
// fem/remeshing_loop.h does, for cycle = 0, 1, ...:
//   mesh the image on the octree -> deal.II triangulation (any number of MPI ranks)
//   -> solve (section 2) -> estimate per cell: the residual estimator of a piecewise constant
//   coefficient, jumps of k du/dn across faces (Kelly's jumps of du/dn would flag the
//   interfaces, across which du/dn jumps by R : 1 in the exact solution too)
//   -> each leaf of the octree gets the squared indicators of the cells whose centroid it holds
//   -> the leaves holding Refine fraction of the squared estimate are split (Doerfler marking),
//   the tree is 2:1-balanced again -> next cycle.
// Each cycle's mesh goes through the whole labelmesh pipeline: improvement, validity,
// conformity, volumes against the voxels, the quality floors (printed per cycle).
//
// The comparison
// --------------
// The same problem is then solved on uniform meshes of the same image (leaf sizes from the
// .prm, e.g. 8, 4, 2, 1 voxels), and refined by deal.II itself: labelmesh's hex mesh of the
// image at cycle 0's leaf size goes into a parallel::distributed::Triangulation, whose cells
// are split with hanging nodes where the same estimator asks (fem/dealii_refinement.h, as in
// step-6 and step-40). The program prints the three ConvergenceTables, the energy-error rates
// against DoFs over the loop's last cycles, how many DoFs the loop needed to reach the finest
// uniform mesh's error, and deal.II's error at the loop's last number of DoFs.
//
// Running it
// ----------
//   build/examples/adaptive_poisson [parameters/adaptive_poisson.prm]
//   mpirun -np 2 build/examples/adaptive_poisson        (as root add --allow-run-as-root)
// Other published parameter sets go in subsection "Kellogg" (gamma = 0.5: R = 5.8284271247461907,
// Rho = pi/4, Sigma = -2.3561944901923448); the program refuses parameters that do not solve
// Kellogg's transmission conditions.
#include "fem/dealii_refinement.h"
#include "fem/kellogg.h"
#include "fem/mesh.h"
#include "fem/poisson.h"
#include "fem/remeshing_loop.h"
#include "mesher/dealii/to_dealii.h"
#include "mesher/pipeline/make_hex_mesh.h"

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/timer.h>
#include <deal.II/distributed/tria.h>

#include <cmath>
#include <iostream>

using namespace labelmesh;
using namespace labelmesh::fem;

int main(int argc, char** argv) {
  dealii::Utilities::MPI::MPI_InitFinalize mpi(argc, argv, 1);
  const MPI_Comm comm = MPI_COMM_WORLD;
  const bool root = dealii::Utilities::MPI::this_mpi_process(comm) == 0;
  try {
    // 1. Parameters and the image.
    //
    // The mesher's entries ("Mesh", "Improvement") are those of labelmesh mesh; cycle 0's octree
    // comes from its adaptive sizes. "Input" is not used: the image is made here.
    dealii::ParameterHandler prm;
    ParameterTable table; // the mesher's entries, declared in prm
    MeshSettings mesh_settings;
    mesh_settings.meshing.adaptivity.enabled = true;
    mesh_settings.add_parameters(table);
    declare_parameter_table(table, prm);
    Kellogg::declare_parameters(prm);
    RemeshingLoopSettings::declare_parameters(prm);
    SolverSettings::declare_parameters(prm);
    prm.enter_subsection("Image");
    prm.declare_entry("Resolution", "32", dealii::Patterns::Integer(2),
                      "Voxels across [-1, 1] (even)");
    prm.declare_entry("Length", "0.5", dealii::Patterns::Double(0),
                      "Extent along z: the domain is [-1, 1]^2 x [0, Length]");
    prm.leave_subsection();
    prm.enter_subsection("Comparison");
    prm.declare_entry("Uniform sizes", "4, 2, 1", dealii::Patterns::Anything(),
                      "Leaf sizes in voxels of the uniform meshes to compare with (empty: none)");
    prm.declare_entry("deal.II refinement", "true", dealii::Patterns::Bool(),
                      "Also refine the hex mesh of cycle 0's leaf size with deal.II's own "
                      "refinement (hanging nodes), up to twice the loop's last DoFs");
    prm.leave_subsection();
    prm.enter_subsection("Finite elements");
    prm.declare_entry("Degree", "1", dealii::Patterns::Integer(1, 2), "Polynomial degree");
    prm.leave_subsection();
    parse_parameter_file(prm, argc > 1 ? argv[1]
                                       : LABELMESH_SOURCE_DIR "/parameters/adaptive_poisson.prm");
    Kellogg kellogg;
    kellogg.parse_parameters(prm);
    RemeshingLoopSettings loop_settings;
    loop_settings.parse_parameters(prm);
    PoissonSettings<3> poisson_settings;
    poisson_settings.solver.parse_parameters(prm);
    prm.enter_subsection("Image");
    const auto resolution = unsigned(prm.get_integer("Resolution"));
    const double length = prm.get_double("Length");
    prm.leave_subsection();
    prm.enter_subsection("Comparison");
    std::vector<double> uniform_sizes;
    for (const auto& s : split_top_level(prm.get("Uniform sizes"), ','))
      uniform_sizes.push_back(std::stod(s));
    const bool dealii_refinement = prm.get_bool("deal.II refinement");
    prm.leave_subsection();
    prm.enter_subsection("Finite elements");
    poisson_settings.degree = unsigned(prm.get_integer("Degree"));
    prm.leave_subsection();

    const LabelVolume<3> image = kellogg_image(resolution, length);
    if (root)
      std::cout << "Kellogg: gamma = " << kellogg.gamma << ", R = " << kellogg.R
                << " (transmission defect " << kellogg.transmission_defect() << "); image "
                << image.size[0] << " x " << image.size[1] << " x " << image.size[2] << " voxels, "
                << dealii::Utilities::MPI::n_mpi_processes(comm) << " rank(s)" << std::endl;

    // 2. The problem of one cycle: u = exact on the four sides of the box, k du/dn = 0 on the
    // faces z = const, k from the quadrants; solve, estimate, measure the exact error, write the
    // cycle's solution.
    poisson_settings.conductivity = kellogg.conductivity();
    for (dealii::types::boundary_id id = 0; id < 4; ++id) // the four sides; z faces: natural
      poisson_settings.dirichlet[id] = kellogg.boundary_values();
    const PiecewiseSolution<3> exact = kellogg.exact();
    const CycleSolver<3> solve = [&](const CycleInput<3>& input) {
      CycleOutput out;
      Poisson<3> poisson(*input.tria, poisson_settings);
      out.n_dofs = poisson.n_dofs();
      const SolveReport report = poisson.run();
      out.solve_seconds = report.seconds;
      dealii::Timer timer;
      out.indicators = poisson.flux_jump_indicators();
      out.estimate = std::sqrt(
          dealii::Utilities::MPI::sum(double(out.indicators.norm_sqr()), poisson.communicator()));
      out.estimate_seconds = timer.wall_time();
      // L2 by Gauss quadrature; the energy error by Galerkin orthogonality (fem/kellogg.h:
      // a Gauss rule would miss most of it at the axis, where |grad u|^2 ~ r^-1.8).
      const ErrorNorms errors = poisson.error(exact);
      out.l2_error = errors.l2;
      out.energy_error = kellogg.energy_error(poisson);
      if (!input.output.empty()) {
        // Per cell, by Gauss quadrature (a picture of where the error is, low at the axis).
        dealii::Vector<float> h1_error(errors.h1_squared_per_cell);
        for (auto& e : h1_error)
          e = std::sqrt(e);
        poisson.write_vtu(input.output, {{"indicator", out.indicators},
                                         {"leaf_level", input.leaf_level},
                                         {"h1_error", h1_error}});
      }
      return out;
    };

    // 3. The loop.
    TetMeshParameters mesh;
    mesh.meshing = mesh_settings.meshing;
    mesh.improve = mesh_settings.improve;
    mesh.improvement = mesh_settings.improvement;
    RemeshingLoop<3> loop(image, mesh, loop_settings, comm);
    loop.run(solve);
    const auto& cycles = loop.records();

    // 4. The uniform meshes of the same image.
    const auto uniform = uniform_remeshing<3>(image, mesh, uniform_sizes, solve, comm);

    // 5. deal.II's own refinement of the hex mesh at cycle 0's leaf size (every rank builds the
    // same coarse mesh; p4est partitions it), up to twice the loop's last DoFs.
    std::vector<CycleRecord> dealii_cycles;
    if (dealii_refinement) {
      HexMeshParameters hex;
      hex.meshing.size = mesh.meshing.adaptivity.min_size;
      dealii::parallel::distributed::Triangulation<3> tria(comm);
      to_dealii(make_hex_mesh(image, hex).mesh, tria);
      RemeshingLoopSettings settings = loop_settings;
      settings.cycles = 30;
      settings.max_dofs = 2 * cycles.back().n_dofs;
      settings.output.clear();
      dealii_cycles = refine_with_dealii(tria, solve, settings);
    }

    // 6. The comparison.
    if (root) {
      std::cout << "\nAdaptive remeshing (rates against DoFs):\n";
      loop.convergence_table().write_text(std::cout);
      if (!uniform.empty()) {
        std::cout << "\nUniform remeshing:\n";
        convergence_table(uniform).write_text(std::cout);
      }
      if (!dealii_cycles.empty()) {
        std::cout << "\ndeal.II's refinement of the hex mesh (hanging nodes):\n";
        convergence_table(dealii_cycles).write_text(std::cout);
      }
      const std::size_t last = cycles.size() - 1;
      if (last >= 3)
        std::cout << "\nEnergy error rate over the last 3 cycles: "
                  << dof_rate(cycles, last - 3, last, ErrorKind::energy)
                  << " (optimal for P1 in 3D: 1/3; uniform refinement: about gamma/3 = "
                  << kellogg.gamma / 3 << ")" << std::endl;
      if (uniform.size() >= 2)
        std::cout << "Energy error rate of the uniform meshes: "
                  << dof_rate(uniform, uniform.size() - 2, uniform.size() - 1, ErrorKind::energy)
                  << std::endl;
      if (dealii_cycles.size() >= 4)
        std::cout << "Energy error rate of deal.II's refinement over its last 3 cycles: "
                  << dof_rate(dealii_cycles, dealii_cycles.size() - 4, dealii_cycles.size() - 1,
                              ErrorKind::energy)
                  << std::endl;
      if (!uniform.empty()) {
        const CycleRecord& finest = uniform.back();
        if (cycles.back().energy_error > finest.energy_error)
          std::cout << "The loop did not reach the finest uniform mesh's energy error "
                    << finest.energy_error << " in " << cycles.size() << " cycles" << std::endl;
        for (const CycleRecord& r : cycles)
          if (r.energy_error <= finest.energy_error) {
            std::cout << "The loop reached the finest uniform mesh's energy error "
                      << finest.energy_error << " at cycle " << r.cycle << " with " << r.n_dofs
                      << " DoFs, " << double(r.n_dofs) / double(finest.n_dofs)
                      << " of the uniform mesh's " << finest.n_dofs << std::endl;
            break;
          }
      }
      if (!dealii_cycles.empty()) {
        const CycleRecord& r = cycles.back();
        const double theirs = error_at_dofs(dealii_cycles, double(r.n_dofs), ErrorKind::energy);
        if (theirs > 0)
          std::cout << "At the loop's last " << r.n_dofs << " DoFs: energy error " << r.energy_error
                    << " (loop) against " << theirs << " (deal.II's refinement)" << std::endl;
      }
    }
  } catch (const std::exception& e) {
    if (root)
      std::cerr << "adaptive_poisson: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
