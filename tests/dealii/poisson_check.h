// A Poisson solve as a test of a simplex triangulation: P1 reproduces a linear (piecewise linear
// across aligned material interfaces) solution exactly, so any error beyond round-off means a
// wrong cell (inverted, mis-ordered, wrong material) or wrong boundary data. Header-only for the
// deal.II tests; it is one more deal.II-heavy include, keep it out of everything else.
#pragma once

#include <deal.II/base/function.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_simplex_p.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping_fe.h>
#include <deal.II/grid/tria.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/full_matrix.h>
#include <deal.II/lac/precondition.h>
#include <deal.II/lac/solver_cg.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/lac/sparse_matrix.h>
#include <deal.II/lac/sparsity_pattern.h>
#include <deal.II/lac/vector.h>
#include <deal.II/numerics/vector_tools.h>

#include <algorithm>
#include <cmath>
#include <functional>

namespace labelmesh {

// Solves -div(k grad u) = 0 with P1 on the (all simplex) triangulation tria, k = coefficient(the
// cell's material id), u = exact on every boundary id present (Dirichlet all round), and returns
// the largest nodal error |u_h - exact|. CG with SSOR to a relative residual of 1e-13; throws
// deal.II's SolverControl::NoConvergence if that is not reached.
template <int dim>
double
poisson_exactness_error(const dealii::Triangulation<dim>& tria, const dealii::Function<dim>& exact,
                        const std::function<double(dealii::types::material_id)>& coefficient) {
  using namespace dealii;
  const FE_SimplexP<dim> fe(1);
  const MappingFE<dim> mapping(FE_SimplexP<dim>(1));
  const QGaussSimplex<dim> quadrature(2);

  DoFHandler<dim> dof_handler(tria);
  dof_handler.distribute_dofs(fe);

  AffineConstraints<double> constraints;
  for (const types::boundary_id id : tria.get_boundary_ids())
    VectorTools::interpolate_boundary_values(mapping, dof_handler, id, exact, constraints);
  constraints.close();

  DynamicSparsityPattern dsp(dof_handler.n_dofs());
  DoFTools::make_sparsity_pattern(dof_handler, dsp, constraints, false);
  SparsityPattern sparsity;
  sparsity.copy_from(dsp);
  SparseMatrix<double> matrix(sparsity);
  Vector<double> rhs(dof_handler.n_dofs()), solution(dof_handler.n_dofs());

  FEValues<dim> fe_values(mapping, fe, quadrature, update_gradients | update_JxW_values);
  FullMatrix<double> cell_matrix(fe.n_dofs_per_cell(), fe.n_dofs_per_cell());
  Vector<double> cell_rhs(fe.n_dofs_per_cell()); // f = 0: only the boundary data drives u
  std::vector<types::global_dof_index> dofs(fe.n_dofs_per_cell());
  for (const auto& cell : dof_handler.active_cell_iterators()) {
    fe_values.reinit(cell);
    const double k = coefficient(cell->material_id());
    cell_matrix = 0;
    for (const unsigned int q : fe_values.quadrature_point_indices())
      for (const unsigned int i : fe_values.dof_indices())
        for (const unsigned int j : fe_values.dof_indices())
          cell_matrix(i, j) +=
              k * fe_values.shape_grad(i, q) * fe_values.shape_grad(j, q) * fe_values.JxW(q);
    cell->get_dof_indices(dofs);
    // Moves the Dirichlet values to the right-hand side.
    constraints.distribute_local_to_global(cell_matrix, cell_rhs, dofs, matrix, rhs);
  }

  if (rhs.l2_norm() > 0) {
    SolverControl control(std::max<unsigned int>(1000, 10 * dof_handler.n_dofs()),
                          1e-13 * rhs.l2_norm());
    SolverCG<Vector<double>> cg(control);
    PreconditionSSOR<SparseMatrix<double>> ssor;
    ssor.initialize(matrix, 1.2);
    cg.solve(matrix, solution, rhs, ssor);
  }
  constraints.distribute(solution);

  Vector<double> interpolant(dof_handler.n_dofs());
  VectorTools::interpolate(mapping, dof_handler, exact, interpolant);
  solution -= interpolant;
  return solution.linfty_norm();
}

// The constant-coefficient check for any mesh: u = x + 2y (+ 3z), k = 1. The error is absolute;
// |u| is up to 6 times the largest coordinate, so scale the tolerance with the mesh.
template <int dim>
double poisson_linear_exactness_error(const dealii::Triangulation<dim>& tria) {
  const dealii::ScalarFunctionFromFunctionObject<dim> exact([](const dealii::Point<dim>& p) {
    double u = 0;
    for (int d = 0; d < dim; ++d)
      u += (d + 1) * p[d];
    return u;
  });
  return poisson_exactness_error<dim>(tria, exact, [](dealii::types::material_id) { return 1.; });
}

} // namespace labelmesh
