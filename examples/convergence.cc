// examples/convergence: does a mesh made from an image converge like a mesh made from geometry?
//
// The question
// ------------
// A finite element solution on a mesh of a segmented image carries two errors: the usual
// discretization error, and the geometric error of the material interfaces, which the image only
// knows up to its voxels. Textbook rates (P1: L2 error O(h^2), H1 error O(h)) need the interface
// to be resolved to O(h^2). A binary label map cannot do that: it says on which side of the
// interface each voxel centre lies, so any mesh of it places the interface to O(h) only, and the
// L2 error is capped near O(h). A soft segmentation (per-voxel volume fractions, as partial
// volume estimates or probabilistic segmentations give) carries sub-voxel information. labelmesh
// reads it the way volume-of-fluid codes do (PLIC, mesher/hermite/fraction_plane.h): in a voxel
// with a partial fraction the interface is the plane, normal to the fraction gradient, that cuts
// off exactly that fraction, and the mesh interface crosses each voxel-centre edge where those
// planes do. That is exact for planes and second order for curved interfaces; the plain linear
// interpolation of fractions between voxel centres is not (it is off by up to a tenth of a voxel
// even for a flat interface, and its H1 error drifts towards O(h^1/2)). The question is whether
// it is good enough for optimal rates.
//
// The benchmark
// -------------
// Nested spheres in the unit box (mesher/volume/phantoms.h): core (label 1, r < 0.25) with
// conductivity k1, shell (label 2, 0.25 < r < 0.40) with k2, background not meshed. We solve
//   -div(k grad u) = 1,   u = 0 on r = 0.4,
// whose exact solution is radial. From -(1/r^2)(r^2 k u')' = 1 we get k r^2 u' = -r^3/3 + C;
// regularity at the centre and flux continuity at r = 0.25 make C = 0 in both materials, so
//   u_shell(r) = (0.4^2 - r^2) / (6 k2),
//   u_core(r)  = (0.25^2 - r^2) / (6 k1) + (0.4^2 - 0.25^2) / (6 k2).
// The gradient jumps at the interface by k2/k1 (we run k2/k1 = 10 and 0.1), which is exactly
// what makes interface placement matter. Two details keep the measurement honest:
//  * the meshed outer boundary is a polyhedron near r = 0.4, not the sphere, so the Dirichlet
//    data is u_shell evaluated at each boundary node's own radius (the smooth extension of the
//    exact solution), which adds no boundary error of its own;
//  * a cell of material m is compared with the branch u_m of ITS material wherever the cell lies
//    (both branches are polynomials, defined everywhere), so a cell on the wrong side of the true
//    interface is charged with the jump in gradient that it misses.
// (fem/nested_spheres.h has the code; the errors are integrated with degree + 2 Gauss points.)
//
// What is compared
// ----------------
// For each resolution n^3 (h = 1/n) and each form of the image (soft fractions, binary labels):
//  * labelmesh tetrahedra (MeshingParameters defaults) with P1 and P2 (FE_SimplexP, MappingFE,
//    QGaussSimplex), and
//  * labelmesh hexahedra (one per grid point, pillowed, smoothed and Jacobian-optimized) with Q1
//    and Q2 (FE_Q, QGauss), and
//  * the voxel "staircase" mesh of the same image, one hexahedron per voxel of labels 1 and 2
//    (fem/mesh.h: voxel_hex_mesh), with Q1 and Q2: what voxel-based FE codes do.
// For reference, measured on this machine on exactly this problem from the binary maps (issue 5):
// CGAL Mesh_3 tetrahedra (P1, 2-voxel cells) reach L2 rates between 1.0 and 1.9, scattered by
// where voxel centres fall, and H1 rates of 0.5 - 0.9; the staircase about 1.0 and 0.5.
// Each series is printed as a deal.II ConvergenceTable; the rate columns are log2 of the error
// ratio between successive rows (h halves from row to row). Since the methods spend very
// different numbers of unknowns at one h, a last table interpolates every series (log-log) at
// common DoF counts. The linear systems are solved with CG + BoomerAMG to a relative residual of
// 1e-10 (subsection "Solver").
//
// Running it
// ----------
//   build/examples/convergence [parameters/convergence.prm]      (about a minute, 16^3 to 64^3)
//   build/examples/convergence parameters/convergence_full.prm   (16^3 to 128^3, about 20 min)
//   mpirun -np 2 build/examples/convergence                      (same numbers, two ranks)
// It writes convergence.vtu (or .pvtu) with the soft-segmentation P1 solution at the "Output
// resolution" (32^3 in convergence.prm, the finest by default), its per-cell
// L2 and H1 errors and the Kelly indicators: colour by h1_error in ParaView to see where the
// error sits. The shares of the squared errors in the interface layer (cells with a vertex on the
// core/shell interface) are printed for the labelmesh runs.
#include "fem/mesh.h"
#include "fem/nested_spheres.h"
#include "fem/parameters.h"

#include <deal.II/base/convergence_table.h>
#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/timer.h>

#include <cmath>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>
#include <tuple>

using namespace labelmesh;
using namespace labelmesh::fem;

namespace {

// One series of the study: image form, mesh kind, degree and conductivity ratio.
struct Series {
  ImageForm form;
  MeshKind mesh;
  unsigned int degree;
  double ratio;
  std::string name() const {
    std::ostringstream s;
    s << to_string(form) << " image, " << to_string(mesh) << " "
      << (mesh == MeshKind::labelmesh ? "P" : "Q") << degree << ", k2/k1 = " << ratio;
    return s.str();
  }
  bool operator<(const Series& o) const {
    return std::tie(form, mesh, degree, ratio) < std::tie(o.form, o.mesh, o.degree, o.ratio);
  }
};

struct Row {
  unsigned int n;
  SphereResult result;
};

std::vector<std::string> split(const std::string& text) {
  return dealii::Utilities::split_string_list(text, ',');
}

// log-log interpolation of error(dofs) at the given DoF count; NaN outside the measured range.
double at_dofs(const std::vector<Row>& rows, const double dofs, const bool h1) {
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const double d0 = double(rows[i - 1].result.n_dofs), d1 = double(rows[i].result.n_dofs);
    if (dofs < d0 || dofs > d1)
      continue;
    const double e0 = h1 ? rows[i - 1].result.h1 : rows[i - 1].result.l2;
    const double e1 = h1 ? rows[i].result.h1 : rows[i].result.l2;
    const double t = std::log(dofs / d0) / std::log(d1 / d0);
    return std::exp((1 - t) * std::log(e0) + t * std::log(e1));
  }
  return std::nan("");
}

} // namespace

int main(int argc, char** argv) {
  dealii::Utilities::MPI::MPI_InitFinalize mpi(argc, argv, 1);
  const MPI_Comm comm = MPI_COMM_WORLD;
  const bool root = dealii::Utilities::MPI::this_mpi_process(comm) == 0;
  try {
    // 1. Parameters: the study's extent and the solver.
    dealii::ParameterHandler prm;
    prm.enter_subsection("Convergence");
    prm.declare_entry("Resolutions", "16, 32, 64", dealii::Patterns::Anything(),
                      "Voxels per axis of the nested-spheres images");
    prm.declare_entry("Conductivity ratios", "10, 0.1", dealii::Patterns::Anything(),
                      "k2/k1 (shell over core), k1 = 1");
    prm.declare_entry("Image forms", "soft, binary", dealii::Patterns::Anything(),
                      "soft (volume fractions) and/or binary (label map)");
    prm.declare_entry("Degrees", "1, 2", dealii::Patterns::Anything(), "Element degrees");
    prm.declare_entry("Maximum resolution for degree 2", "32", dealii::Patterns::Integer(1),
                      "Skip degree 2 above this resolution (its cost grows 8x per level)");
    prm.declare_entry("Labelmesh hexahedra", "true", dealii::Patterns::Bool(),
                      "Also solve with Q elements on labelmesh's hexahedral meshes");
    prm.declare_entry("Maximum resolution for labelmesh hexahedra", "32",
                      dealii::Patterns::Integer(1),
                      "Skip labelmesh hexahedra above this resolution (their pillowing and "
                      "Jacobian optimization take most of the study's time)");
    prm.declare_entry("Staircase", "true", dealii::Patterns::Bool(),
                      "Also solve on the voxel staircase hex mesh of each image");
    prm.declare_entry("Improve labelmesh meshes", "false", dealii::Patterns::Bool(),
                      "Run labelmesh's tet improvement stage on the labelmesh meshes");
    prm.declare_entry("Output", "convergence", dealii::Patterns::Anything(),
                      "Base name of the VTU output (empty: none)");
    prm.declare_entry("Output resolution", "0", dealii::Patterns::Integer(0),
                      "Resolution whose soft-image P1 solution is written (0: the finest; "
                      "writing the errors and Kelly indicators of 64^3 takes half a minute)");
    prm.leave_subsection();
    SolverSettings::declare_parameters(prm);
    parse_parameter_file(prm,
                         argc > 1 ? argv[1] : LABELMESH_SOURCE_DIR "/parameters/convergence.prm");

    prm.enter_subsection("Convergence");
    std::vector<unsigned int> resolutions;
    for (const auto& s : split(prm.get("Resolutions")))
      resolutions.push_back(unsigned(std::stoul(s)));
    std::vector<double> ratios;
    for (const auto& s : split(prm.get("Conductivity ratios")))
      ratios.push_back(std::stod(s));
    std::vector<ImageForm> forms;
    for (const auto& s : split(prm.get("Image forms")))
      forms.push_back(s == "binary" ? ImageForm::binary : ImageForm::soft);
    std::vector<unsigned int> degrees;
    for (const auto& s : split(prm.get("Degrees")))
      degrees.push_back(unsigned(std::stoul(s)));
    const unsigned int max_n_degree2 = prm.get_integer("Maximum resolution for degree 2");
    const bool staircase = prm.get_bool("Staircase");
    const bool labelmesh_hexes = prm.get_bool("Labelmesh hexahedra");
    const unsigned int max_n_hexes = prm.get_integer("Maximum resolution for labelmesh hexahedra");
    const std::string output = prm.get("Output");
    const unsigned int output_n = prm.get_integer("Output resolution") > 0
                                      ? prm.get_integer("Output resolution")
                                      : resolutions.back();
    const bool improve = prm.get_bool("Improve labelmesh meshes");
    prm.leave_subsection();
    SolverSettings solver;
    solver.parse_parameters(prm);

    // 2. The study: one mesh per (image form, mesh kind, resolution), every degree and ratio on it.
    std::map<Series, std::vector<Row>> table;
    dealii::Timer total;
    for (const ImageForm form : forms)
      for (const MeshKind kind :
           {MeshKind::labelmesh, MeshKind::labelmesh_hex, MeshKind::staircase}) {
        if ((kind == MeshKind::staircase && !staircase) ||
            (kind == MeshKind::labelmesh_hex && !labelmesh_hexes))
          continue;
        for (const unsigned int n : resolutions) {
          if (kind == MeshKind::labelmesh_hex && n > max_n_hexes)
            continue;
          dealii::Timer timer;
          const auto tria = nested_spheres_triangulation(n, form, kind, comm, {}, improve);
          const double mesh_seconds = timer.wall_time();
          for (const unsigned int degree : degrees) {
            if (degree == 2 && n > max_n_degree2)
              continue;
            for (const double ratio : ratios) {
              NestedSpheres problem;
              problem.k_core = 1;
              problem.k_shell = ratio;
              const bool write = !output.empty() && form == ImageForm::soft &&
                                 kind == MeshKind::labelmesh && degree == 1 && n == output_n &&
                                 ratio == ratios.front();
              const SphereResult r =
                  solve_nested_spheres(*tria, problem, degree, solver, write ? output : "");
              table[{form, kind, degree, ratio}].push_back({n, r});
              if (root)
                std::cout << std::setw(6) << to_string(form) << " " << std::setw(13)
                          << to_string(kind) << " n=" << std::setw(3) << n << " degree " << degree
                          << " k2/k1=" << std::setw(4) << ratio << ": " << std::setw(8) << r.n_dofs
                          << " DoFs, L2 " << std::scientific << std::setprecision(3) << r.l2
                          << ", H1 " << r.h1 << std::defaultfloat << "  (mesh "
                          << std::setprecision(2) << mesh_seconds << " s, solve "
                          << r.solve.iterations << " its, " << r.seconds << " s)"
                          << std::setprecision(6) << std::endl;
            }
          }
        }
      }

    // 3. The tables.
    if (root) {
      for (const auto& [series, rows] : table) {
        dealii::ConvergenceTable t;
        for (const Row& row : rows) {
          t.add_value("n", row.n);
          t.add_value("h", 1.0 / row.n);
          t.add_value("cells", row.result.n_cells);
          t.add_value("DoFs", row.result.n_dofs);
          t.add_value("L2", row.result.l2);
          t.add_value("H1", row.result.h1);
          if (series.mesh != MeshKind::staircase) {
            t.add_value("L2@iface", row.result.l2_share_interface);
            t.add_value("H1@iface", row.result.h1_share_interface);
          }
        }
        t.set_scientific("h", true);
        t.set_scientific("L2", true);
        t.set_scientific("H1", true);
        t.set_precision("L2", 3);
        t.set_precision("H1", 3);
        t.evaluate_convergence_rates("L2", dealii::ConvergenceTable::reduction_rate_log2);
        t.evaluate_convergence_rates("H1", dealii::ConvergenceTable::reduction_rate_log2);
        if (series.mesh != MeshKind::staircase) {
          t.set_precision("L2@iface", 2);
          t.set_precision("H1@iface", 2);
        }
        std::cout << "\n" << series.name() << "\n";
        t.write_text(std::cout, dealii::TableHandler::org_mode_table);
      }
      std::cout << "\n(L2@iface, H1@iface: share of the squared error in the cells touching the "
                   "core/shell interface)\n"
                << "Reference, binary images (measured for issue 5): CGAL Mesh_3 P1 L2 rates "
                   "1.0 - 1.9, H1 0.5 - 0.9; staircase Q1 about 1.0 and 0.5.\n";

      // Errors at equal numbers of DoFs.
      for (const ImageForm form : forms)
        for (const double ratio : ratios) {
          std::cout << "\nErrors at equal DoFs, " << to_string(form) << " image, k2/k1 = " << ratio
                    << " (L2 / H1, log-log interpolated; - : outside the measured range)\n";
          std::vector<const Series*> columns;
          for (const auto& [series, rows] : table)
            if (series.form == form && series.ratio == ratio)
              columns.push_back(&series);
          std::cout << std::setw(9) << "DoFs";
          for (const Series* s : columns)
            std::cout << std::setw(24)
                      << (to_string(s->mesh) + (s->mesh == MeshKind::labelmesh ? " P" : " Q") +
                          std::to_string(s->degree));
          std::cout << "\n";
          for (const double dofs : {1e4, 3e4, 1e5, 3e5, 1e6}) {
            std::ostringstream line;
            bool any = false;
            line << std::setw(9) << std::defaultfloat << dofs;
            for (const Series* s : columns) {
              const double l2 = at_dofs(table.at(*s), dofs, false);
              const double h1 = at_dofs(table.at(*s), dofs, true);
              std::ostringstream cell;
              if (std::isnan(l2))
                cell << "-";
              else {
                any = true;
                cell << std::scientific << std::setprecision(2) << l2 << " / " << h1;
              }
              line << std::setw(24) << cell.str();
            }
            if (any)
              std::cout << line.str() << "\n";
          }
        }
      std::cout << "\nTotal " << total.wall_time() << " s";
      if (!output.empty())
        std::cout << "; wrote the " << output_n << "^3 soft-image P1 solution to " << output
                  << (dealii::Utilities::MPI::n_mpi_processes(comm) > 1 ? ".pvtu" : ".vtu");
      std::cout << std::endl;
    }
  } catch (const std::exception& e) {
    if (root)
      std::cerr << "convergence: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
