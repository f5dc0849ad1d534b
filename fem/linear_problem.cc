#include "fem/linear_problem.h"

#include <deal.II/base/mpi.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/base/timer.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_simplex_p.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping_fe.h>
#include <deal.II/fe/mapping_q.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_iterator.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/petsc_precondition.h>
#include <deal.II/lac/petsc_solver.h>
#include <deal.II/lac/solver_cg.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/lac/sparsity_tools.h>

#include <algorithm>
#include <fstream>
#include <set>

namespace labelmesh::fem {

using namespace dealii;

template <int dim>
LinearProblem<dim>::LinearProblem(const Triangulation<dim>& tria, const unsigned int degree,
                                  const unsigned int n_components)
    : tria_(tria), degree_(degree), dof_handler_(tria) {
  if (degree < 1 || degree > 2)
    throw Error("element degree " + std::to_string(degree) + " is not supported (1 or 2)");
  int has_simplex = 0, has_hex = 0;
  for (const auto& cell : tria.active_cell_iterators())
    if (!cell->is_artificial()) {
      if (cell->reference_cell().is_simplex())
        has_simplex = 1;
      else if (cell->reference_cell().is_hyper_cube())
        has_hex = 1;
      else
        throw Error("cells that are neither simplices nor hexahedra are not supported");
    }
  has_simplex = Utilities::MPI::max(has_simplex, tria.get_communicator());
  has_hex = Utilities::MPI::max(has_hex, tria.get_communicator());
  if (has_simplex && has_hex)
    throw Error("meshes of simplices and hexahedra at once are not supported");
  if (!has_simplex && !has_hex)
    throw Error("the mesh has no cells");
  simplex_ = has_simplex;

  if (simplex_) {
    const FE_SimplexP<dim> scalar(degree);
    fe_ =
        n_components == 1 ? scalar.clone() : std::make_unique<FESystem<dim>>(scalar, n_components);
    mapping_ = std::make_unique<MappingFE<dim>>(FE_SimplexP<dim>(1));
    quadrature_ = QGaussSimplex<dim>(degree + 1);
    error_quadrature_ = QGaussSimplex<dim>(degree + 2);
    face_quadrature_ = QGaussSimplex<dim - 1>(degree + 1);
  } else {
    const FE_Q<dim> scalar(degree);
    fe_ =
        n_components == 1 ? scalar.clone() : std::make_unique<FESystem<dim>>(scalar, n_components);
    mapping_ = std::make_unique<MappingQ<dim>>(1);
    quadrature_ = QGauss<dim>(degree + 1);
    error_quadrature_ = QGauss<dim>(degree + 2);
    face_quadrature_ = QGauss<dim - 1>(degree + 1);
  }
}

template <int dim>
LinearProblem<dim>::~LinearProblem() {
  dof_handler_.clear();
}

template <int dim>
void LinearProblem<dim>::setup_system(
    const std::function<void(AffineConstraints<double>&)>& add_constraints) {
  const MPI_Comm comm = communicator();
  dof_handler_.distribute_dofs(*fe_);
  locally_owned_ = dof_handler_.locally_owned_dofs();
  DoFTools::extract_locally_relevant_dofs(dof_handler_, locally_relevant_);

  constraints_.clear();
  constraints_.reinit(locally_relevant_);
  // Hanging nodes of locally refined hex meshes (none on labelmesh's conforming meshes).
  DoFTools::make_hanging_node_constraints(dof_handler_, constraints_);
  add_constraints(constraints_);
  constraints_.close();

  DynamicSparsityPattern dsp(locally_relevant_);
  DoFTools::make_sparsity_pattern(dof_handler_, dsp, constraints_, false);
  SparsityTools::distribute_sparsity_pattern(dsp, locally_owned_, comm, locally_relevant_);
  system_matrix_.reinit(locally_owned_, locally_owned_, dsp, comm);
  system_rhs_.reinit(locally_owned_, comm);

  // Vector problems: if every DoF of component c has a global index = c mod n_components (the
  // components of one node are consecutive, as deal.II numbers FESystem DoFs), tell PETSc the
  // block size, so that BoomerAMG coarsens node by node (systems AMG) instead of treating the
  // displacement components as one scalar unknown, which converges poorly for elasticity.
  node_blocks_ = false;
  const unsigned int n_components = fe_->n_components();
  if (n_components > 1) {
    int interleaved = locally_owned_.n_elements() % n_components == 0;
    std::vector<types::global_dof_index> dofs(fe_->n_dofs_per_cell());
    for (const auto& cell : dof_handler_.active_cell_iterators())
      if (interleaved && cell->is_locally_owned()) {
        cell->get_dof_indices(dofs);
        for (unsigned int i = 0; i < dofs.size(); ++i)
          if (dofs[i] % n_components != fe_->system_to_component_index(i).first)
            interleaved = 0;
      }
    interleaved = Utilities::MPI::min(interleaved, comm);
    if (interleaved) {
      PetscPushErrorHandler(PetscReturnErrorHandler, nullptr);
      const PetscErrorCode ierr =
          MatSetBlockSize(system_matrix_.petsc_matrix(), PetscInt(n_components));
      PetscPopErrorHandler();
      node_blocks_ = Utilities::MPI::min(int(ierr == 0), comm) == 1;
    }
  }
  solution_.reinit(locally_owned_, locally_relevant_, comm);
}

template <int dim>
SolveReport LinearProblem<dim>::solve(const SolverSettings& settings) {
  const MPI_Comm comm = communicator();
  Timer timer;
  SolveReport report;
  PETScWrappers::MPI::Vector x(locally_owned_, comm);
  const double rhs_norm = system_rhs_.l2_norm();
  if (settings.kind == SolverKind::cg_amg) {
    report.method = node_blocks_ ? "CG + BoomerAMG (nodal)" : "CG + BoomerAMG";
    PETScWrappers::PreconditionBoomerAMG::AdditionalData data;
    data.symmetric_operator = true;
    data.strong_threshold = settings.amg_strong_threshold;
    data.output_details = settings.verbose;
    // Systems AMG for vector problems (block size set in setup_system): nodal coarsening on the
    // row-sum norm of each node's block, as hypre recommends for elasticity. (hypre's
    // interpolation of the rigid body modes, vec_interp_variant, made the setup 8 times slower
    // than it saved on the frog example, so it is not used.)
    const char* options[][2] = {{"-pc_hypre_boomeramg_nodal_coarsen", "4"},
                                {"-pc_hypre_boomeramg_nodal_coarsen_diag", "1"}};
    if (node_blocks_)
      for (const auto& o : options)
        PetscOptionsSetValue(nullptr, o[0], o[1]);
    PETScWrappers::PreconditionBoomerAMG amg(system_matrix_, data);
    for (const auto& o : options)
      PetscOptionsClearValue(nullptr, o[0]);
    // deal.II's CG measures the true residual ||b - A x|| (PETSc's KSPCG would test the
    // preconditioned one), so the tolerance means what it says.
    SolverControl control(settings.max_iterations, settings.tolerance * rhs_norm, false, false);
    SolverCG<PETScWrappers::MPI::Vector> cg(control);
    try {
      cg.solve(system_matrix_, x, system_rhs_, amg);
    } catch (const SolverControl::NoConvergence& e) {
      throw Error("CG + BoomerAMG did not converge: residual " + std::to_string(e.last_residual) +
                  " after " + std::to_string(e.last_step) + " iterations (tolerance " +
                  std::to_string(settings.tolerance * rhs_norm) + ")");
    }
    report.iterations = control.last_step();
  } else {
    report.method = "MUMPS";
    SolverControl control(1, 0);
    PETScWrappers::SparseDirectMUMPS mumps(control, comm);
    mumps.set_symmetric_mode(true);
    mumps.solve(system_matrix_, x, system_rhs_);
  }
  PETScWrappers::MPI::Vector residual(locally_owned_, comm);
  report.relative_residual =
      rhs_norm > 0 ? system_matrix_.residual(residual, x, system_rhs_) / rhs_norm : 0;
  constraints_.distribute(x);
  solution_ = x;
  report.seconds = timer.wall_time();
  return report;
}

template <int dim>
ErrorNorms LinearProblem<dim>::error(const PiecewiseSolution<dim>& exact) const {
  const unsigned int n_components = fe_->n_components();
  if (exact.n_components != n_components)
    throw Error("the exact solution has " + std::to_string(exact.n_components) +
                " components, the problem " + std::to_string(n_components));
  ErrorNorms norms;
  norms.l2_squared_per_cell.reinit(tria_.n_active_cells());
  norms.h1_squared_per_cell.reinit(tria_.n_active_cells());
  FEValues<dim> fe_values(*mapping_, *fe_, error_quadrature_,
                          update_values | update_gradients | update_quadrature_points |
                              update_JxW_values);
  const unsigned int n_q = error_quadrature_.size();
  std::vector<Vector<double>> values(n_q, Vector<double>(n_components));
  std::vector<std::vector<Tensor<1, dim>>> gradients(n_q,
                                                     std::vector<Tensor<1, dim>>(n_components));
  double l2 = 0, h1 = 0;
  for (const auto& cell : dof_handler_.active_cell_iterators())
    if (cell->is_locally_owned()) {
      fe_values.reinit(cell);
      fe_values.get_function_values(solution_, values);
      fe_values.get_function_gradients(solution_, gradients);
      const types::material_id m = cell->material_id();
      double cell_l2 = 0, cell_h1 = 0;
      for (unsigned int q = 0; q < n_q; ++q) {
        const dealii::Point<dim>& x = fe_values.quadrature_point(q);
        for (unsigned int c = 0; c < n_components; ++c) {
          const double e = exact.value(x, m, c) - values[q][c];
          cell_l2 += e * e * fe_values.JxW(q);
          cell_h1 += (exact.gradient(x, m, c) - gradients[q][c]).norm_square() * fe_values.JxW(q);
        }
      }
      norms.l2_squared_per_cell[cell->active_cell_index()] = float(cell_l2);
      norms.h1_squared_per_cell[cell->active_cell_index()] = float(cell_h1);
      l2 += cell_l2;
      h1 += cell_h1;
    }
  norms.l2 = std::sqrt(Utilities::MPI::sum(l2, communicator()));
  norms.h1_seminorm = std::sqrt(Utilities::MPI::sum(h1, communicator()));
  return norms;
}

template <int dim>
std::vector<NodalValue<dim>> LinearProblem<dim>::gather_nodal_values() const {
  // Flattened (x, y[, z], component, value) of every locally owned DoF.
  std::vector<double> local;
  std::vector<bool> done(dof_handler_.n_dofs() > 0 ? locally_owned_.n_elements() : 0, false);
  std::vector<types::global_dof_index> dofs(fe_->n_dofs_per_cell());
  for (const auto& cell : dof_handler_.active_cell_iterators())
    if (cell->is_locally_owned()) {
      cell->get_dof_indices(dofs);
      for (unsigned int i = 0; i < dofs.size(); ++i) {
        if (!locally_owned_.is_element(dofs[i]))
          continue;
        const auto k = locally_owned_.index_within_set(dofs[i]);
        if (done[k])
          continue;
        done[k] = true;
        const dealii::Point<dim> x =
            mapping_->transform_unit_to_real_cell(cell, fe_->unit_support_point(i));
        for (int d = 0; d < dim; ++d)
          local.push_back(x[d]);
        local.push_back(fe_->system_to_component_index(i).first);
        local.push_back(solution_[dofs[i]]);
      }
    }
  const auto all = Utilities::MPI::gather(communicator(), local, 0);
  std::vector<NodalValue<dim>> result;
  for (const auto& part : all)
    for (std::size_t k = 0; k + dim + 2 <= part.size(); k += dim + 2) {
      NodalValue<dim> v;
      for (int d = 0; d < dim; ++d)
        v.point[d] = part[k + d];
      v.component = unsigned(part[k + dim]);
      v.value = part[k + dim + 1];
      result.push_back(v);
    }
  std::sort(result.begin(), result.end(), [](const NodalValue<dim>& a, const NodalValue<dim>& b) {
    if (a.component != b.component)
      return a.component < b.component;
    for (int d = 0; d < dim; ++d)
      if (a.point[d] != b.point[d])
        return a.point[d] < b.point[d];
    return false;
  });
  return result;
}

template <int dim>
double LinearProblem<dim>::max_cell_diameter() const {
  double h = 0;
  for (const auto& cell : tria_.active_cell_iterators())
    if (cell->is_locally_owned())
      h = std::max(h, cell->diameter());
  return Utilities::MPI::max(h, communicator());
}

template <int dim>
std::string LinearProblem<dim>::write_output(DataOut<dim>& data_out,
                                             const std::string& basename) const {
  const MPI_Comm comm = communicator();
  const unsigned int rank = Utilities::MPI::this_mpi_process(comm);
  const unsigned int n_ranks = Utilities::MPI::n_mpi_processes(comm);

  auto material = std::make_unique<Vector<float>>(tria_.n_active_cells());
  auto subdomain = std::make_unique<Vector<float>>(tria_.n_active_cells());
  for (const auto& cell : tria_.active_cell_iterators())
    if (cell->is_locally_owned()) {
      (*material)[cell->active_cell_index()] = float(cell->material_id());
      (*subdomain)[cell->active_cell_index()] = float(rank);
    }
  data_out.add_data_vector(*material, "material_id", DataOut<dim>::type_cell_data);
  data_out.add_data_vector(*subdomain, "mpi_rank", DataOut<dim>::type_cell_data);
  output_cell_data_.push_back(std::move(material));
  output_cell_data_.push_back(std::move(subdomain));

  // Degree 2: hexes are drawn with 2 subdivisions per cell, tetrahedra as VTK quadratic
  // tetrahedra (10 nodes), so ParaView sees the whole P2/Q2 field.
  data_out.build_patches(*mapping_, degree_);

  const std::string piece =
      n_ranks == 1 ? basename + ".vtu" : basename + "." + Utilities::int_to_string(rank) + ".vtu";
  {
    std::ofstream out(piece);
    if (!out)
      throw Error("cannot write '" + piece + "'");
    data_out.write_vtu(out);
  }
  if (n_ranks == 1)
    return piece;
  const std::string record = basename + ".pvtu";
  if (rank == 0) {
    std::vector<std::string> pieces;
    // The record refers to its pieces relative to its own directory.
    const auto slash = basename.find_last_of('/');
    const std::string stem = slash == std::string::npos ? basename : basename.substr(slash + 1);
    for (unsigned int r = 0; r < n_ranks; ++r)
      pieces.push_back(stem + "." + Utilities::int_to_string(r) + ".vtu");
    std::ofstream out(record);
    if (!out)
      throw Error("cannot write '" + record + "'");
    data_out.write_pvtu_record(out, pieces);
  }
  return record;
}

template class LinearProblem<2>;
template class LinearProblem<3>;

} // namespace labelmesh::fem
