// examples/heterogeneous_poisson: labelmesh inside your own deal.II program.
//
// Introduction
// ------------
// The other examples of this directory build on labelmesh's fem/ library. This one does not: it
// is written the way a deal.II user writes a tutorial step, with nothing but deal.II and the
// mesher, to show the few lines by which a segmented image becomes a Triangulation in someone
// else's solver. Read it as you would read deal.II's step-6: the program solves the
// heterogeneous Poisson problem
//
//   -div(k(x) grad u) = f   in Omega,        u = g   on the boundary of Omega,
//
// where Omega is the union of the labelled regions of a 3D image and k is piecewise constant:
// k = k_m in the region of label m. Think of u as a temperature with heat production f, or as an
// electric potential with current sources f; k is the thermal or electrical conductivity of each
// material. Such coefficients jump across material interfaces, and that is the whole point of
// meshing a label map with a *conforming* mesh of all materials at once: every interface then
// lies on element faces, each cell belongs to exactly one material, and the jump of k needs no
// special treatment at all. Continuity of the flux k du/dn across interfaces is the natural
// interface condition of the weak form
//
//   find u in H^1, u = g on the boundary:  (k grad u, grad v) = (f, v)  for all v in H^1_0,
//
// so the assembly below is step-3's, with k looked up from the cell's material id.
//
// Where the mesh comes from
// -------------------------
// labelmesh turns a label map (NIfTI, NRRD, MetaImage, ... read with ITK) into a conforming,
// quality-improved tetrahedral mesh of all its labels by octree dual contouring. Three calls:
//   read_label_volume<3>(file)           the image: labels, voxel size, origin, direction;
//   make_tet_mesh(volume, parameters)    mesh, improve and check; returns {mesh, report};
//   to_dealii(mesh, triangulation)       a deal.II Triangulation<3> of tetrahedra.
// The triangulation carries the image's information in deal.II's own terms:
//   * cell->material_id() is the label value of the cell's region;
//   * boundary faces have boundary ids 0..5 where the mesh ends on the image box (faces x-, x+,
//     y-, y+, z-, z+, as deal.II's colorized GridGenerator numbers them), and id 6
//     (labelmesh::label_surface_boundary_id) where it ends against a label that was not meshed,
//     usually the background 0. Here u = g on all of them.
// Coordinates are the image's world coordinates (for NIfTI: millimetres, ITK's LPS frame).
//
// The input is by default the Brodmann atlas bundled in examples/data/brodmann (41 cortical areas
// at 1 mm; the areas are all grey matter, so the conductivities in the table below are made up to
// make the heterogeneity visible), or any 3D label map given on the command line, or a synthetic
// phantom: two nested spheres in the unit box (core label 1, shell label 2, background 0 not
// meshed), whose exact solution is known.
//
// Tetrahedra in deal.II
// ---------------------
// deal.II 9.3 and later handle simplices, with three differences from hexahedra that every
// program must respect: the finite element is FE_SimplexP instead of FE_Q, quadrature is
// QGaussSimplex instead of QGauss, and there is no default mapping, so every FEValues, every
// VectorTools and DataOut call gets MappingFE(FE_SimplexP(1)) explicitly. Also, with 9.4:
// GridTools::volume() with a MappingFE returns wrong volumes for tetrahedra (we sum cell measures
// instead), and GridTools::check_for_distorted_cells() crashes on them (we test
// cell->measure() > 0 instead). An inverted cell is not caught by a Release build of deal.II: it
// silently gives wrong answers. labelmesh promises positively oriented cells; the program checks.
//
// What the program checks
// -----------------------
// A mesh from an image is only useful if it is the image's geometry and if the solver on it is
// right. The program prints numbers you can verify, and exits with status 1 if a check fails:
//  (a) every cell has positive measure;
//  (b) per material, the meshed volume is close to the voxel volume (voxel count times voxel
//      volume): labelmesh places interfaces half way between voxel centres of different labels,
//      so the two agree up to the discretization of curved surfaces. That only holds for regions
//      the elements resolve: a cortical area a few millimetres thick cannot be kept by 8 mm
//      elements. The program measures each region's mean thickness, 2 * volume / surface area
//      (the thickness of a slab, two thirds of the radius of a ball), and requires the volumes to
//      agree within 5 % for every region at least two leaf sizes thick (two elements across),
//      the whole meshed region included; thinner ones are printed as under-resolved;
//  (c) the patch test: with k = 1, f = 0 and u = g a linear function on the boundary, the exact
//      solution is g itself, which P1 elements reproduce exactly. The computed nodal values must
//      equal g to 1e-8 (relative): a mistake in the mapping, quadrature, assembly, constraints or
//      solver shows up as an error far above round-off. (The same test with k different per
//      material would not be exact: the flux k du/dn of a linear u jumps at the interfaces, so it
//      does not solve the problem.)
//  (d) the heterogeneous problem itself, f = 1 and u = 0 on the boundary: conservation says
//      that the heat flowing out through the boundary equals all the heat produced, the integral
//      of f, i.e. the volume of Omega. The discrete flux that satisfies this exactly is the
//      residual of the unconstrained equations at the boundary nodes ("consistent flux"); the
//      program checks it to 1e-6. For comparison it prints the flux integrated from -k grad u_h
//      on the boundary faces: on the faceted surface of a mesh made from voxels that one is far
//      off and converges slowly (15 % low on the 32^3 phantom, 12 % on 64^3; more on the folded
//      cortex). Use the consistent flux for boundary fluxes of image-based meshes.
//      For the phantom the program also prints the exact maximum of u, at the centre.
// It then writes heterogeneous_poisson.vtu with the solution u, the material id and k per cell.
//
// Running it
// ----------
//   heterogeneous_poisson                          the Brodmann atlas, element size 4 mm
//   heterogeneous_poisson --size 8                 coarser: seconds (what ctest runs)
//   heterogeneous_poisson my_labels.nii.gz         any 3D label map (size 0: the voxel size)
//   heterogeneous_poisson --phantom 32             the nested spheres on 32^3 voxels
// Options: --size S (target element size in world units, rounded by labelmesh to a power of two
// of voxels), --output NAME (NAME.vtu).
//
// In ParaView: open the .vtu, colour by u, clip it, or threshold on material_id to pick one area.

// ---- Include files -----------------------------------------------------------------------------
// The mesher: reading, the pipeline, the phantoms and the hand-over to deal.II. Link
// labelmesh::dealii and labelmesh::io (find_package(labelmesh) outside this source tree).
#include "mesher/dealii/to_dealii.h"
#include "mesher/pipeline/make_tet_mesh.h"
#include "mesher/volume/phantoms.h"
#include "mesher/volume/read_label_volume.h"

// deal.II: the usual suspects of step-3 and step-6, plus the simplex element and its mapping.
#include <deal.II/base/function.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/base/timer.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_simplex_p.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping_fe.h>
#include <deal.II/grid/tria.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_iterator.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/full_matrix.h>
#include <deal.II/lac/precondition.h>
#include <deal.II/lac/solver_cg.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/lac/sparse_matrix.h>
#include <deal.II/lac/sparsity_pattern.h>
#include <deal.II/lac/vector.h>
#include <deal.II/numerics/data_out.h>
#include <deal.II/numerics/vector_tools.h>

#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>

namespace heterogeneous_poisson {
using namespace dealii;

// ---- Command line ------------------------------------------------------------------------------
// Which image, how coarse, where to write. Plain argv parsing keeps the program self-contained.
struct Options {
  std::string image = LABELMESH_SOURCE_DIR "/examples/data/brodmann/brodmann.nii.gz";
  unsigned int phantom = 0; // > 0: nested spheres on phantom^3 voxels instead of an image
  double size = -1;         // element size; < 0: 4 for the atlas, 0 (the voxel size) otherwise
  std::string output = "heterogeneous_poisson";
};

Options parse_command_line(int argc, char** argv) {
  Options options;
  bool image_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc)
        throw std::runtime_error("option " + arg + " needs a value");
      return argv[++i];
    };
    if (arg == "--size")
      options.size = std::stod(value());
    else if (arg == "--phantom")
      options.phantom = static_cast<unsigned int>(std::stoul(value()));
    else if (arg == "--output")
      options.output = value();
    else if (!arg.empty() && arg[0] == '-')
      throw std::runtime_error("unknown option " + arg +
                               " (use: [IMAGE | --phantom N] [--size S] [--output NAME])");
    else {
      options.image = arg;
      image_given = true;
    }
  }
  if (options.size < 0)
    options.size = (options.phantom == 0 && !image_given) ? 4. : 0.;
  return options;
}

// ---- The conductivity table --------------------------------------------------------------------
// k per material id, i.e. per label of the image. Two small tables: the nested spheres get a
// core ten times as conductive as the shell; the Brodmann areas get grey matter's 0.33 S/m except
// for the visual (17-19) and motor (4, 6) areas, which are given other values for illustration
// (the same values as parameters/poisson.prm). A label missing from the table gets the default.
struct Conductivity {
  std::map<types::material_id, double> table;
  double default_value = 1.;

  double operator()(const types::material_id m) const {
    const auto it = table.find(m);
    return it == table.end() ? default_value : it->second;
  }
};

Conductivity conductivity_for(const Options& options) {
  if (options.phantom > 0)
    return {{{1, 10.}, {2, 1.}}, 1.};
  return {{{17, 0.6}, {18, 0.5}, {19, 0.45}, {4, 0.15}, {6, 0.2}}, 0.33};
}

// ---- A linear function -------------------------------------------------------------------------
// The exact solution of the patch test (c): g(x) = c0 + a . x. Any linear function would do;
// run() scales a by the leaf size, so that g changes by about one from element to element in any
// unit of length.
class LinearFunction : public Function<3> {
public:
  LinearFunction(const double c0, const Tensor<1, 3>& a) : c0(c0), a(a) {}
  double value(const Point<3>& p, const unsigned int = 0) const override { return c0 + a * p; }

private:
  const double c0;
  const Tensor<1, 3> a;
};

// ---- The HeterogeneousPoisson class ------------------------------------------------------------
// As in step-6: the triangulation, the finite element and its DoFHandler, the constraints (here
// only the Dirichlet values), the sparse matrix and the vectors. What is new for tetrahedra is the
// mapping member, and that the quadrature is a QGaussSimplex. The triangulation is built once and
// shared by both solves: set_up_system() builds DoFs, constraints and the sparsity pattern for
// given boundary values, assemble_system() the matrix for a given k and f.
class HeterogeneousPoisson {
public:
  explicit HeterogeneousPoisson(const Triangulation<3>& triangulation);

  void set_up_system(const Function<3>& boundary_values);
  void assemble_system(const Conductivity& k, const Function<3>& f);
  unsigned int solve(double relative_tolerance);

  // 1/2 (k grad u, grad u).
  double energy(const Conductivity& k) const;
  // The flux -k du/dn out through the whole boundary, twice: from the residual of the
  // unconstrained equations at the constrained (boundary) nodes, and integrated from the gradient
  // on the boundary faces.
  std::pair<double, double> outward_flux(const Conductivity& k, const Function<3>& f) const;
  void output_results(const Conductivity& k, const std::string& name) const;

  const Vector<double>& solution() const { return solution_; }
  const DoFHandler<3>& dof_handler() const { return dof_handler_; }
  const Mapping<3>& mapping() const { return mapping_; }

private:
  // The cell matrix (k grad phi_i, grad phi_j) and right-hand side (f, phi_i) of one cell: used
  // by assemble_system() and again by outward_flux().
  void local_system(const DoFHandler<3>::active_cell_iterator& cell, FEValues<3>& fe_values,
                    const Conductivity& k, const Function<3>& f, FullMatrix<double>& cell_matrix,
                    Vector<double>& cell_rhs) const;

  const Triangulation<3>& triangulation_;
  const FE_SimplexP<3> fe_;
  const MappingFE<3> mapping_;
  const QGaussSimplex<3> quadrature_;
  DoFHandler<3> dof_handler_;

  AffineConstraints<double> constraints_;
  SparsityPattern sparsity_pattern_;
  SparseMatrix<double> system_matrix_;
  Vector<double> solution_;
  Vector<double> system_rhs_;
};

// Linear elements, their own (affine) mapping, and a quadrature exact for the P1 mass matrix.
HeterogeneousPoisson::HeterogeneousPoisson(const Triangulation<3>& triangulation)
    : triangulation_(triangulation), fe_(1), mapping_(FE_SimplexP<3>(1)), quadrature_(2),
      dof_handler_(triangulation) {}

// ---- set_up_system -----------------------------------------------------------------------------
// Distributes the DoFs (one per vertex for P1) and turns u = g on every boundary id into
// constraints. Note the mapping argument of interpolate_boundary_values: without it deal.II would
// try the default MappingQ1, which does not exist for tetrahedra. All boundary ids of the mesh are
// Dirichlet here: 0..5 (image box) and 6 (the label surface), whichever the mesh has.
void HeterogeneousPoisson::set_up_system(const Function<3>& boundary_values) {
  dof_handler_.distribute_dofs(fe_);

  constraints_.clear();
  for (const types::boundary_id id : triangulation_.get_boundary_ids())
    VectorTools::interpolate_boundary_values(mapping_, dof_handler_, id, boundary_values,
                                             constraints_);
  constraints_.close();

  DynamicSparsityPattern dsp(dof_handler_.n_dofs());
  DoFTools::make_sparsity_pattern(dof_handler_, dsp, constraints_, /*keep constrained*/ false);
  sparsity_pattern_.copy_from(dsp);
  system_matrix_.reinit(sparsity_pattern_);
  solution_.reinit(dof_handler_.n_dofs());
  system_rhs_.reinit(dof_handler_.n_dofs());
}

// ---- local_system ------------------------------------------------------------------------------
// The heart of the program, and the only place the materials enter: k is constant on each cell,
// looked up from the cell's material id, which to_dealii() set to the image's label.
void HeterogeneousPoisson::local_system(const DoFHandler<3>::active_cell_iterator& cell,
                                        FEValues<3>& fe_values, const Conductivity& k,
                                        const Function<3>& f, FullMatrix<double>& cell_matrix,
                                        Vector<double>& cell_rhs) const {
  fe_values.reinit(cell);
  const double k_cell = k(cell->material_id());
  cell_matrix = 0;
  cell_rhs = 0;
  for (const unsigned int q : fe_values.quadrature_point_indices()) {
    const double f_q = f.value(fe_values.quadrature_point(q));
    for (const unsigned int i : fe_values.dof_indices()) {
      for (const unsigned int j : fe_values.dof_indices())
        cell_matrix(i, j) +=
            k_cell * fe_values.shape_grad(i, q) * fe_values.shape_grad(j, q) * fe_values.JxW(q);
      cell_rhs(i) += f_q * fe_values.shape_value(i, q) * fe_values.JxW(q);
    }
  }
}

// ---- assemble_system ---------------------------------------------------------------------------
// The usual loop over cells; distribute_local_to_global() eliminates the Dirichlet values
// (inhomogeneous constraints move to the right-hand side) while it adds the cell's contribution.
void HeterogeneousPoisson::assemble_system(const Conductivity& k, const Function<3>& f) {
  system_matrix_ = 0;
  system_rhs_ = 0;
  FEValues<3> fe_values(mapping_, fe_, quadrature_,
                        update_values | update_gradients | update_quadrature_points |
                            update_JxW_values);
  const unsigned int n = fe_.n_dofs_per_cell();
  FullMatrix<double> cell_matrix(n, n);
  Vector<double> cell_rhs(n);
  std::vector<types::global_dof_index> dof_indices(n);
  for (const auto& cell : dof_handler_.active_cell_iterators()) {
    local_system(cell, fe_values, k, f, cell_matrix, cell_rhs);
    cell->get_dof_indices(dof_indices);
    constraints_.distribute_local_to_global(cell_matrix, cell_rhs, dof_indices, system_matrix_,
                                            system_rhs_);
  }
}

// ---- solve -------------------------------------------------------------------------------------
// The matrix is symmetric positive definite: CG with an SSOR preconditioner, as in step-6. The
// tolerance is relative to the right-hand side; the patch test asks for a tight one. The solution
// is then completed with the constrained (boundary) values.
unsigned int HeterogeneousPoisson::solve(const double relative_tolerance) {
  SolverControl control(20000, relative_tolerance * system_rhs_.l2_norm());
  SolverCG<Vector<double>> cg(control);
  PreconditionSSOR<SparseMatrix<double>> preconditioner;
  preconditioner.initialize(system_matrix_, 1.2);
  solution_ = 0;
  cg.solve(system_matrix_, solution_, system_rhs_, preconditioner);
  constraints_.distribute(solution_);
  return control.last_step();
}

// ---- energy ------------------------------------------------------------------------------------
// 1/2 the integral of k |grad u|^2, cell by cell with the cell's k.
double HeterogeneousPoisson::energy(const Conductivity& k) const {
  FEValues<3> fe_values(mapping_, fe_, quadrature_, update_gradients | update_JxW_values);
  std::vector<Tensor<1, 3>> gradients(quadrature_.size());
  double energy = 0;
  for (const auto& cell : dof_handler_.active_cell_iterators()) {
    fe_values.reinit(cell);
    fe_values.get_function_gradients(solution_, gradients);
    for (const unsigned int q : fe_values.quadrature_point_indices())
      energy += 0.5 * k(cell->material_id()) * gradients[q].norm_square() * fe_values.JxW(q);
  }
  return energy;
}

// ---- outward_flux ------------------------------------------------------------------------------
// For a boundary node i, the residual r_i = (k grad u_h, grad phi_i) - (f, phi_i) of the
// unconstrained equations is the discrete counterpart of the boundary integral of k du/dn phi_i.
// The phi_i sum to one, and the equations of interior nodes hold, so the sum of r_i over the
// boundary nodes is -(f, 1): the consistent flux out of the domain, -sum r_i, is exactly the
// produced heat (to the solver's tolerance). The flux integrated from -k grad u_h . n on the
// boundary faces, with FEFaceValues and a QGaussSimplex<2>, is the naive alternative, and a poor
// one at the many small edges of a surface made from voxels, where grad u_h is least accurate.
// Every cell with a boundary node contributes to the first, also the cells that touch the boundary
// only at a vertex or along an edge: the loop runs over all cells. (The check is one of the solve
// and of conservation, not of the mesh: the identity holds on any mesh once the interior equations
// are solved.)
std::pair<double, double> HeterogeneousPoisson::outward_flux(const Conductivity& k,
                                                             const Function<3>& f) const {
  FEValues<3> fe_values(mapping_, fe_, quadrature_,
                        update_values | update_gradients | update_quadrature_points |
                            update_JxW_values);
  const unsigned int n = fe_.n_dofs_per_cell();
  FullMatrix<double> cell_matrix(n, n);
  Vector<double> cell_rhs(n), u_cell(n), r_cell(n);
  std::vector<types::global_dof_index> dof_indices(n);
  double consistent = 0;
  for (const auto& cell : dof_handler_.active_cell_iterators()) {
    local_system(cell, fe_values, k, f, cell_matrix, cell_rhs);
    cell->get_dof_indices(dof_indices);
    for (unsigned int i = 0; i < n; ++i)
      u_cell(i) = solution_(dof_indices[i]);
    cell_matrix.vmult(r_cell, u_cell);
    r_cell -= cell_rhs;
    for (unsigned int i = 0; i < n; ++i)
      if (constraints_.is_constrained(dof_indices[i]))
        consistent -= r_cell(i);
  }

  FEFaceValues<3> fe_face_values(mapping_, fe_, QGaussSimplex<2>(2),
                                 update_gradients | update_normal_vectors | update_JxW_values);
  std::vector<Tensor<1, 3>> gradients(fe_face_values.n_quadrature_points);
  double from_gradient = 0;
  for (const auto& cell : dof_handler_.active_cell_iterators())
    for (const unsigned int face : cell->face_indices())
      if (cell->face(face)->at_boundary()) {
        fe_face_values.reinit(cell, face);
        fe_face_values.get_function_gradients(solution_, gradients);
        for (const unsigned int q : fe_face_values.quadrature_point_indices())
          from_gradient -= k(cell->material_id()) * gradients[q] * fe_face_values.normal_vector(q) *
                           fe_face_values.JxW(q);
      }
  return {consistent, from_gradient};
}

// ---- output_results ----------------------------------------------------------------------------
// u as nodal data, material id and k as cell data. build_patches() gets the mapping, as every
// other simplex call does.
void HeterogeneousPoisson::output_results(const Conductivity& k, const std::string& name) const {
  Vector<float> material(triangulation_.n_active_cells());
  Vector<float> conductivity(triangulation_.n_active_cells());
  for (const auto& cell : triangulation_.active_cell_iterators()) {
    material(cell->active_cell_index()) = cell->material_id();
    conductivity(cell->active_cell_index()) = k(cell->material_id());
  }
  DataOut<3> data_out;
  data_out.attach_dof_handler(dof_handler_);
  data_out.add_data_vector(solution_, "u");
  data_out.add_data_vector(material, "material_id", DataOut<3>::type_cell_data);
  data_out.add_data_vector(conductivity, "conductivity", DataOut<3>::type_cell_data);
  data_out.build_patches(mapping_);
  std::ofstream out(name);
  data_out.write_vtu(out);
  if (!out)
    throw std::runtime_error("cannot write " + name);
}

// ---- Reading and meshing with labelmesh --------------------------------------------------------
// read_label_volume() reads any label map ITK knows (or we build a phantom), make_tet_mesh() runs
// labelmesh's whole tetrahedral pipeline: octree leaves of the requested size, one dual-contouring
// vertex per leaf cell, tetrahedra, then edge contraction, smoothing and sliver removal, and a
// conformity check. The report tells what it did: the leaf size actually used (the requested size
// rounded to a power of two of voxels), element quality figures by name ("min_dihedral",
// "liu_joe", ...; mesher/quality/quality_summary.h), and the conformity check, which must be ok.
labelmesh::LabelVolume<3> read_input(const Options& options) {
  if (options.phantom > 0) {
    std::cout << "Input: nested spheres phantom, " << options.phantom << "^3 voxels\n";
    return labelmesh::phantoms::nested_spheres<3>(options.phantom);
  }
  std::cout << "Input: " << options.image << '\n';
  return labelmesh::read_label_volume<3>(options.image);
}

labelmesh::TetMesh mesh_volume(const labelmesh::LabelVolume<3>& volume, const Options& options,
                               double& leaf_size) {
  labelmesh::TetMeshParameters parameters; // defaults: mesh every label but the background 0
  parameters.meshing.size = options.size;
  parameters.meshing.threads = 1;
  auto [mesh, report] = labelmesh::make_tet_mesh(volume, parameters);
  leaf_size = report.build.leaf_size;
  std::cout << "  " << volume.size[0] << " x " << volume.size[1] << " x " << volume.size[2]
            << " voxels -> " << mesh.n_cells() << " tetrahedra, " << mesh.n_vertices()
            << " vertices, " << report.build.meshed_labels.size() << " labels, leaf size "
            << report.build.leaf_size << '\n';
  const labelmesh::FigureSummary& dihedral = report.quality.figure("min_dihedral");
  std::cout << "  min dihedral angle " << dihedral.min << " degrees (1st percentile "
            << dihedral.p01 << "), min Liu-Joe quality " << report.quality.figure("liu_joe").min
            << ", conformity " << (report.conformity && report.conformity->ok() ? "ok" : "FAILED")
            << '\n';
  for (const auto& [label, voxels] : report.vanished_labels)
    std::cout << "  label " << label << " (" << voxels << " voxels) is too small for this size\n";
  return std::move(mesh);
}

// ---- Check (a): positive cell measures ---------------------------------------------------------
// deal.II computes each tetrahedron's measure from its vertices; a negative one is an inverted
// cell.
bool check_cell_measures(const Triangulation<3>& triangulation) {
  std::size_t n_bad = 0;
  double smallest = std::numeric_limits<double>::max();
  for (const auto& cell : triangulation.active_cell_iterators()) {
    const double measure = cell->measure();
    smallest = std::min(smallest, measure);
    if (!(measure > 0))
      ++n_bad;
  }
  std::cout << "Check (a), cell measures: " << triangulation.n_active_cells()
            << " cells, smallest measure " << smallest << ", " << n_bad << " not positive -> "
            << (n_bad == 0 ? "ok" : "FAILED") << '\n';
  return n_bad == 0;
}

// ---- Check (b): volumes per material -----------------------------------------------------------
// The meshed volume of material m is the sum of its cells' measures; the image's is its voxel
// count times the voxel volume |det(direction diag(spacing))|. The surface area of each region
// (boundary faces and faces between different materials) gives its mean thickness 2 V / A, which
// decides whether the elements resolve the region at all (see the introduction).
bool check_volumes(const Triangulation<3>& triangulation, const labelmesh::LabelVolume<3>& volume,
                   const double leaf_size) {
  struct Region {
    double mesh_volume = 0, area = 0;
    std::size_t voxels = 0;
  };
  std::map<types::material_id, Region> regions;
  Region all;
  for (const auto& cell : triangulation.active_cell_iterators()) {
    Region& region = regions[cell->material_id()];
    region.mesh_volume += cell->measure();
    for (const unsigned int f : cell->face_indices()) {
      const bool boundary = cell->face(f)->at_boundary();
      if (!boundary && cell->neighbor(f)->material_id() == cell->material_id())
        continue;
      const auto face = cell->face(f);
      const Tensor<1, 3> normal =
          cross_product_3d(face->vertex(1) - face->vertex(0), face->vertex(2) - face->vertex(0));
      region.area += 0.5 * normal.norm();
      if (boundary)
        all.area += 0.5 * normal.norm();
    }
  }
  Tensor<2, 3> voxel_axes;
  for (unsigned int i = 0; i < 3; ++i)
    for (unsigned int j = 0; j < 3; ++j)
      voxel_axes[i][j] = volume.direction(i, j) * volume.spacing[j];
  const double voxel_volume = std::abs(determinant(voxel_axes));
  // Every label but the background 0 is meshed. A label without cells (too small for the leaf
  // size, reported by mesh_volume()) has no region of its own, but its voxels count for "all".
  for (const labelmesh::Label label : volume.labels) {
    if (label == 0)
      continue;
    ++all.voxels;
    if (const auto it = regions.find(label); it != regions.end())
      ++it->second.voxels;
  }

  constexpr double tolerance = 0.05;
  const double min_thickness = 2 * leaf_size;
  bool ok = true;
  const auto check = [&](const std::string& name, const Region& region) {
    const double voxel_volume_m = region.voxels * voxel_volume;
    const double difference = (region.mesh_volume - voxel_volume_m) / voxel_volume_m;
    const double thickness = 2 * region.mesh_volume / region.area;
    const bool resolved = thickness >= min_thickness;
    const bool region_ok = !resolved || std::abs(difference) <= tolerance;
    ok = ok && region_ok;
    std::cout << "  " << std::setw(9) << name << std::setw(13) << region.mesh_volume
              << std::setw(13) << voxel_volume_m << std::setw(10) << std::fixed
              << std::setprecision(2) << 100 * difference << " %" << std::setw(10) << thickness
              << std::defaultfloat << std::setprecision(6) << "  "
              << (!resolved   ? "under-resolved"
                  : region_ok ? "ok"
                              : "FAILED")
              << '\n';
  };
  std::cout << "Check (b), volumes (within " << 100 * tolerance
            << " % where the mean thickness is at least " << min_thickness << "):\n"
            << "   material  mesh volume voxel volume  rel.diff.  thickness\n";
  for (const auto& [id, region] : regions) {
    check("label " + std::to_string(id), region);
    all.mesh_volume += region.mesh_volume;
  }
  check("all", all);
  std::cout << "  -> " << (ok ? "ok" : "FAILED") << '\n';
  return ok;
}

// ---- run ---------------------------------------------------------------------------------------
// The program in order: image, mesh, triangulation, checks (a) and (b), the patch test (c), the
// heterogeneous solve with its conservation check (d), and the output.
int run(const Options& options) {
  Timer timer;
  bool ok = true;

  // The label map and the mesh. to_dealii() builds the Triangulation: vertex i of the mesh is
  // vertex i of the triangulation, cell c is cell c, material id = label, boundary ids 0..6.
  const labelmesh::LabelVolume<3> volume = read_input(options);
  double leaf_size = 0;
  Triangulation<3> triangulation;
  labelmesh::to_dealii(mesh_volume(volume, options, leaf_size), triangulation);
  std::cout << "  boundary ids:";
  for (const types::boundary_id id : triangulation.get_boundary_ids())
    std::cout << ' ' << id;
  std::cout << " (6: the surface against unmeshed labels) (" << timer.wall_time() << " s)\n";

  ok &= check_cell_measures(triangulation);
  ok &= check_volumes(triangulation, volume, leaf_size);

  // Check (c), the patch test: k = 1, f = 0, u = g linear. g varies by about one per element
  // size in x, half that in y, and a quarter in z (any linear function would do).
  HeterogeneousPoisson problem(triangulation);
  {
    timer.restart();
    const Conductivity one{{}, 1.};
    Tensor<1, 3> a;
    a[0] = 1. / leaf_size;
    a[1] = -0.5 / leaf_size;
    a[2] = 0.25 / leaf_size;
    const LinearFunction g(1., a);
    problem.set_up_system(g);
    problem.assemble_system(one, Functions::ZeroFunction<3>());
    const unsigned int iterations = problem.solve(1e-13);
    Vector<double> exact(problem.dof_handler().n_dofs());
    VectorTools::interpolate(problem.mapping(), problem.dof_handler(), g, exact);
    const double scale = exact.linfty_norm();
    exact -= problem.solution();
    const double error = exact.linfty_norm() / scale;
    const bool patch_ok = error < 1e-8;
    ok &= patch_ok;
    std::cout << "Check (c), patch test: " << problem.dof_handler().n_dofs() << " DoFs, CG+SSOR "
              << iterations << " iterations, max nodal error / max |u| = " << error << " -> "
              << (patch_ok ? "ok" : "FAILED") << " (" << timer.wall_time() << " s)\n";
  }

  // Check (d), the heterogeneous problem: k per material, f = 1, u = 0 on the boundary.
  {
    timer.restart();
    const Conductivity k = conductivity_for(options);
    const Functions::ConstantFunction<3> f(1.);
    problem.set_up_system(Functions::ZeroFunction<3>());
    problem.assemble_system(k, f);
    const unsigned int iterations = problem.solve(1e-10);
    double total_source = 0; // the integral of f = 1: the volume, summed over cells
    for (const auto& cell : triangulation.active_cell_iterators())
      total_source += cell->measure();
    const auto [consistent, from_gradient] = problem.outward_flux(k, f);
    const double difference = std::abs(consistent - total_source) / total_source;
    const bool flux_ok = difference < 1e-6;
    ok &= flux_ok;
    std::cout << "Check (d), heterogeneous problem: CG+SSOR " << iterations
              << " iterations, max u = " << problem.solution().linfty_norm()
              << ", energy = " << problem.energy(k) << '\n'
              << "  outward flux: consistent " << consistent << ", from grad u on the faces "
              << from_gradient << "; integral of f " << total_source
              << "; |consistent - integral| / integral = " << difference << " -> "
              << (flux_ok ? "ok" : "FAILED") << '\n';
    if (options.phantom > 0) {
      // The nested spheres (core r < 0.25 with k1, shell to 0.4 with k2) have the radial
      // solution of examples/convergence.cc; its maximum is at the centre.
      const double k1 = k(1), k2 = k(2);
      const double u_centre = 0.25 * 0.25 / (6 * k1) + (0.4 * 0.4 - 0.25 * 0.25) / (6 * k2);
      std::cout << "  exact u at the centre of the spheres " << u_centre << ": max u differs by "
                << 100 * (problem.solution().linfty_norm() - u_centre) / u_centre
                << " % (the mesh's geometry and P1)\n";
    }
    const std::string file = options.output + ".vtu";
    problem.output_results(k, file);
    std::cout << "  wrote " << file << " (" << timer.wall_time() << " s)\n";
  }

  std::cout << (ok ? "All checks passed." : "A check FAILED.") << std::endl;
  return ok ? 0 : 1;
}

} // namespace heterogeneous_poisson

// ---- main --------------------------------------------------------------------------------------
// Errors from labelmesh (labelmesh::Error, e.g. an unreadable image) and deal.II are exceptions:
// one line on stderr and exit status 1.
int main(int argc, char** argv) {
  try {
    return heterogeneous_poisson::run(heterogeneous_poisson::parse_command_line(argc, argv));
  } catch (const std::exception& e) {
    std::cerr << "heterogeneous_poisson: " << e.what() << std::endl;
    return 1;
  }
}
