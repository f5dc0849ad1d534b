// examples/adaptive_elasticity: the remeshing loop on an elastic body with a stiff inclusion.
//
// The question
// ------------
// A stiff particle in a soft matrix (a mineral grain in bone, a filler in a polymer, a calcified
// nodule in tissue) concentrates stress at its edges and corners: there the stress of the exact
// solution is singular, and a uniform mesh spends nearly all its elements where nothing happens.
// Where must the elements be small, and how much does the loop save?
//
// The problem
// -----------
// A cube of side 2 with a cube inclusion of side 2a at its centre, pressed on its top and bottom
// faces. By symmetry the program meshes one eighth, [0, 1]^3 (one voxel more, see section 1)
// with the inclusion [0, a]^3 in the corner at the origin (a label map made here, section 1, label
// 2 the inclusion, 1 the matrix), with symmetry rollers on the faces x = 0, y = 0, z = 0 (ids 0, 2,
// 4) and the pressure p on z = 1 (id 5):
//   -div sigma(u) = 0,   sigma = lambda_m tr(eps) I + 2 mu_m eps,   sigma n = (0, 0, -p) on z = 1,
// the other faces free. The inclusion is E_2 / E_1 = 100 times stiffer than the matrix (the
// "Elasticity" subsection). The inclusion's three free edges, where the faces x = a, y = a and
// z = a meet, and its corner (a, a, a) are where the stress is singular.
//
// The estimate and the measure of the error
// -----------------------------------------
// Per cell, Elasticity::traction_jump_indicators: the jumps of the traction sigma(u_h) n across
// faces and its misfit on loaded and free faces, weighted by 1/E. Kelly's jumps of grad u_h
// ("Estimator = kelly") flag every face of the inclusion, where the exact strain jumps by 100 : 1.
//
// There is no exact solution, but there is an exact measure of the error: with zero prescribed
// displacements the energy of the error is
//   a(u - u_h, u - u_h) = C - C_h,   C_h = (t, u_h)_{z = 1} = a(u_h, u_h),
// the compliance C_h (the work of the load) is at most C on every mesh and tends to it. So of two
// meshes of the same body, the one with the larger compliance has the smaller energy error,
// whatever C is (the meshes are not nested, so C_h need not grow every cycle): at equal DoFs, the
// loop's compliance against uniform remeshing's is a comparison of their energy errors. The program
// prints both tables, the gap between the loop's compliance (interpolated) and the finest uniform
// mesh's at that mesh's DoFs (the difference of their squared energy errors), and where the finest
// leaves are.
//
// What to expect
// --------------
// At the defaults (24 voxels across, cycle 0 at 4 voxels, 8 cycles, about 40 s) the loop's
// energy error falls below the finest uniform mesh's (1 voxel, 100 k DoFs) with under half of
// its DoFs, the estimate falls at a rate of about 0.27 against DoFs (uniform: 0.21), and every
// leaf of the finest level (1/16 voxel) lies within 2 voxels of the inclusion's edges.
//
// The loop
// --------
// As in examples/adaptive_poisson (fem/remeshing_loop.h): each cycle meshes the image on the
// octree, solves, estimates, and splits the leaves holding Refine fraction of the squared
// estimate; leaves go below the voxels where the estimate asks. Each cycle writes
// adaptive_elasticity-CYCLE.vtu (displacement, von Mises stress, indicator, leaf level); the
// table has the compliance and the largest cell-average von Mises stress in the matrix, which
// grows as the elements at the singular edges shrink (the exact stress there is unbounded).
//
// Running it
// ----------
//   build/examples/adaptive_elasticity [parameters/adaptive_elasticity.prm]     (~40 s)
//   mpirun -np 2 build/examples/adaptive_elasticity          (as root add --allow-run-as-root)
#include "fem/elasticity.h"
#include "fem/mesh.h"
#include "fem/remeshing_loop.h"

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/timer.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>

using namespace labelmesh;
using namespace labelmesh::fem;

namespace {

// The eighth of the body: (n + 1)^3 voxels of width 1/n from the origin, label 2 where the voxel
// centre lies in [0, a]^3, else 1. (The mesher's lattice runs between the first and last voxel
// centres, n voxel widths here, so that leaves of 4 voxels tile it when n is a multiple of 4; the
// body is the voxels' box, [0, 1 + 1/n]^3.)
LabelVolume<3> inclusion_image(unsigned int n, double a) {
  LabelVolume<3> image;
  const double h = 1.0 / n;
  const std::size_t m = n + 1;
  for (int d = 0; d < 3; ++d) {
    image.size[d] = m;
    image.spacing[d] = h;
    image.origin[d] = h / 2;
  }
  image.labels.resize(image.n_points());
  for (std::size_t k = 0; k < m; ++k)
    for (std::size_t j = 0; j < m; ++j)
      for (std::size_t i = 0; i < m; ++i) {
        const bool inside = std::max({double(i), double(j), double(k)}) * h + h / 2 < a;
        image.labels[(k * m + j) * m + i] = Label(inside ? 2 : 1);
      }
  return image;
}

// Distance from x to the inclusion's singular edges: the segments where two of its faces
// x = a, y = a, z = a meet (the corner is on all three).
double distance_to_edges(const dealii::Point<3>& x, double a) {
  double d = std::numeric_limits<double>::infinity();
  for (int along = 0; along < 3; ++along) {
    double s = 0;
    for (int c = 0; c < 3; ++c) {
      const double y = c == along ? std::clamp(x[c], 0.0, a) : a;
      s += (x[c] - y) * (x[c] - y);
    }
    d = std::min(d, std::sqrt(s));
  }
  return d;
}

} // namespace

int main(int argc, char** argv) {
  dealii::Utilities::MPI::MPI_InitFinalize mpi(argc, argv, 1);
  const MPI_Comm comm = MPI_COMM_WORLD;
  const bool root = dealii::Utilities::MPI::this_mpi_process(comm) == 0;
  try {
    // 1. Parameters and the image.
    dealii::ParameterHandler prm;
    ParameterTable table; // the mesher's entries, declared in prm
    MeshSettings mesh_settings;
    mesh_settings.meshing.adaptivity.enabled = true;
    mesh_settings.add_parameters(table);
    declare_parameter_table(table, prm);
    ElasticitySettings<3>::declare_parameters(prm);
    RemeshingLoopSettings::declare_parameters(prm);
    prm.enter_subsection("Image");
    prm.declare_entry("Resolution", "24", dealii::Patterns::Integer(4),
                      "Voxels across [0, 1] (their width is 1 / Resolution)");
    prm.declare_entry("Inclusion", "0.5", dealii::Patterns::Double(0, 1),
                      "Half the inclusion's side, a: the inclusion is [0, a]^3");
    prm.leave_subsection();
    prm.enter_subsection("Estimate");
    prm.declare_entry("Estimator", "traction jump",
                      dealii::Patterns::Selection("traction jump|kelly"),
                      "traction jump: Elasticity::traction_jump_indicators; kelly: "
                      "KellyErrorEstimator on the displacement");
    prm.leave_subsection();
    prm.enter_subsection("Comparison");
    prm.declare_entry("Uniform sizes", "4, 2, 1", dealii::Patterns::Anything(),
                      "Leaf sizes in voxels of the uniform meshes to compare with (empty: none)");
    prm.leave_subsection();
    parse_parameter_file(
        prm, argc > 1 ? argv[1] : LABELMESH_SOURCE_DIR "/parameters/adaptive_elasticity.prm");
    ElasticitySettings<3> elasticity;
    elasticity.parse_parameters(prm);
    RemeshingLoopSettings loop_settings;
    loop_settings.parse_parameters(prm);
    prm.enter_subsection("Image");
    const auto resolution = unsigned(prm.get_integer("Resolution"));
    const double a = prm.get_double("Inclusion");
    prm.leave_subsection();
    prm.enter_subsection("Estimate");
    const bool kelly = prm.get("Estimator") == "kelly";
    prm.leave_subsection();
    prm.enter_subsection("Comparison");
    std::vector<double> uniform_sizes;
    for (const auto& s : split_top_level(prm.get("Uniform sizes"), ','))
      uniform_sizes.push_back(std::stod(s));
    prm.leave_subsection();
    const LabelVolume<3> image = inclusion_image(resolution, a);
    if (root)
      std::cout << "A stiff inclusion [0, " << a << "]^3 in [0, 1]^3 (" << image.size[0]
                << "^3 voxels of 1/" << resolution << "), E = " << elasticity.youngs_modulus(2)
                << " in a matrix of E = " << elasticity.youngs_modulus(1) << "; "
                << (kelly ? "Kelly" : "traction-jump") << " indicators" << std::endl;

    // 2. One cycle: solve, estimate, the compliance and the largest von Mises stress in the
    // matrix (cell averages, over all ranks), and the cycle's output.
    const CycleSolver<3> solve = [&](const CycleInput<3>& input) {
      Elasticity<3> problem(*input.tria, elasticity);
      CycleOutput out;
      out.n_dofs = problem.n_dofs();
      out.solve_seconds = problem.run().seconds;
      dealii::Timer timer;
      out.indicators = kelly ? problem.kelly_indicators() : problem.traction_jump_indicators();
      out.estimate = std::sqrt(
          dealii::Utilities::MPI::sum(double(out.indicators.norm_sqr()), problem.communicator()));
      out.estimate_seconds = timer.wall_time();
      const dealii::Vector<float> von_mises = problem.von_mises_per_cell();
      double largest = 0;
      for (const auto& cell : input.tria->active_cell_iterators())
        if (cell->is_locally_owned() && cell->material_id() == 1)
          largest = std::max(largest, double(von_mises[cell->active_cell_index()]));
      out.quantities = {{"compliance", problem.compliance()},
                        {"max von Mises", dealii::Utilities::MPI::max(largest, comm)}};
      if (!input.output.empty())
        problem.write_vtu(input.output,
                          {{"indicator", out.indicators}, {"leaf_level", input.leaf_level}});
      return out;
    };

    // 3. The loop, then uniform remeshing of the same image.
    TetMeshParameters mesh;
    mesh.meshing = mesh_settings.meshing;
    mesh.improve = mesh_settings.improve;
    mesh.improvement = mesh_settings.improvement;
    RemeshingLoop<3> loop(image, mesh, loop_settings, comm);
    loop.run(solve);
    const auto uniform = uniform_remeshing<3>(image, mesh, uniform_sizes, solve, comm);

    // 4. The comparison, and where the finest leaves are.
    if (root) {
      std::cout << "\nAdaptive remeshing (rates of the estimate against DoFs):\n";
      loop.convergence_table().write_text(std::cout);
      if (!uniform.empty()) {
        std::cout << "\nUniform remeshing:\n";
        convergence_table(uniform).write_text(std::cout);
      }
      // The loop's compliance at the finest uniform mesh's DoFs, interpolated against log N.
      const auto compliance = [](const CycleRecord& r) { return r.quantities.front().second; };
      const auto& cycles = loop.records();
      if (!uniform.empty()) {
        const CycleRecord& finest = uniform.back();
        for (std::size_t i = 0; i + 1 < cycles.size(); ++i)
          if (cycles[i].n_dofs <= finest.n_dofs && finest.n_dofs <= cycles[i + 1].n_dofs) {
            const double t = std::log(double(finest.n_dofs) / double(cycles[i].n_dofs)) /
                             std::log(double(cycles[i + 1].n_dofs) / double(cycles[i].n_dofs));
            const double c = (1 - t) * compliance(cycles[i]) + t * compliance(cycles[i + 1]);
            std::cout << "\nAt the finest uniform mesh's " << finest.n_dofs << " DoFs: compliance "
                      << c << " (loop, interpolated) against " << compliance(finest)
                      << " (uniform): the loop's squared energy error is "
                      << (c > compliance(finest) ? "smaller" : "larger") << " by "
                      << std::abs(c - compliance(finest)) << std::endl;
          }
        for (const CycleRecord& r : cycles)
          if (compliance(r) >= compliance(finest)) {
            std::cout << "The loop's energy error is below the finest uniform mesh's from cycle "
                      << r.cycle << " on, with " << r.n_dofs << " DoFs ("
                      << double(r.n_dofs) / double(finest.n_dofs) << " of its " << finest.n_dofs
                      << ")" << std::endl;
            break;
          }
      }
      const auto& octree = loop.octree();
      unsigned int finest = ~0u;
      for (const auto& leaf : octree.tree.leaves())
        finest = std::min(finest, leaf.level);
      std::size_t n_finest = 0, near = 0;
      const double voxel = 1.0 / resolution;
      const double a_image = std::ceil(a / voxel - 0.5) * voxel; // the voxel face the map gives
      for (const auto& leaf : octree.tree.leaves())
        if (leaf.level == finest) {
          ++n_finest;
          Point<3> index;
          for (int d = 0; d < 3; ++d)
            index[d] = octree.geometry.voxel_coordinate(d, leaf.anchor[d] + leaf.width() / 2);
          const Point<3> x = image.to_world(index);
          near += distance_to_edges(dealii::Point<3>(x[0], x[1], x[2]), a_image) <= 2 * voxel;
        }
      std::cout << n_finest << " leaves of the finest level ("
                << std::ldexp(1.0, octree.geometry.finest_level + int(finest)) << " voxel), "
                << near << " of them within 2 voxels of the inclusion's edges" << std::endl;
    }
  } catch (const std::exception& e) {
    if (root)
      std::cerr << "adaptive_elasticity: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
