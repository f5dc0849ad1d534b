// What the Poisson and elasticity problems share: the choice of element, mapping and quadrature
// for the cells of the mesh, DoFs and constraints on one or many MPI ranks, the PETSc system and
// its solvers, errors against a piecewise (per material) exact solution, the gathering of nodal
// values for comparisons, and VTU/PVTU output with material ids.
//
// The discretization follows the cells: on simplices FE_SimplexP<dim>(degree) with the affine
// MappingFE<dim>(FE_SimplexP<dim>(1)) and QGaussSimplex quadratures, on hexahedra FE_Q<dim>(degree)
// with MappingQ<dim>(1) and QGauss (a hex quadrature on simplices is silently wrong in deal.II
// 9.4, and the reverse, so this is decided in one place). Mixed meshes are rejected.
//
// Parallel model: the triangulation is either a serial Triangulation (one rank, communicator
// MPI_COMM_SELF) or a parallel::fullydistributed::Triangulation (see fem/mesh.h). Everything
// here uses tria.get_communicator(), so the same code runs in both cases.
#pragma once

#include "fem/parameters.h"

#include <deal.II/base/index_set.h>
#include <deal.II/base/quadrature.h>
#include <deal.II/base/tensor.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/fe/fe.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping.h>
#include <deal.II/grid/tria.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/petsc_sparse_matrix.h>
#include <deal.II/lac/petsc_vector.h>
#include <deal.II/lac/vector.h>
#include <deal.II/numerics/data_out.h>

#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace labelmesh::fem {

// An exact solution that may differ per material: on a cell with material id m, the error is
// measured against value(x, m, component) and gradient(x, m, component). Each branch should be
// defined (extended smoothly) everywhere, since a mesh cell of material m may stick out of the
// region where m is exact.
template <int dim>
struct PiecewiseSolution {
  unsigned int n_components = 1;
  std::function<double(const dealii::Point<dim>&, dealii::types::material_id, unsigned int)> value;
  std::function<dealii::Tensor<1, dim>(const dealii::Point<dim>&, dealii::types::material_id,
                                       unsigned int)>
      gradient;
};

struct ErrorNorms {
  double l2 = 0;          // ||u - u_h||_L2
  double h1_seminorm = 0; // ||grad (u - u_h)||_L2
  // Per active cell (indexed by active_cell_index, zero on cells not owned here): the squares of
  // the cell's contributions, so that sums over cell subsets give the squared norms.
  dealii::Vector<float> l2_squared_per_cell, h1_squared_per_cell;
};

struct SolveReport {
  std::string method;
  unsigned int iterations = 0;
  double relative_residual = 0; // ||b - A x|| / ||b|| after solving
  double seconds = 0;
};

// The quadrature point of face values b at the place of point q of face values a: the two sides
// of a face may number its points differently (face orientations on simplices).
template <int dim>
unsigned int matching_face_point(const dealii::FEFaceValuesBase<dim>& a, unsigned int q,
                                 const dealii::FEFaceValuesBase<dim>& b) {
  unsigned int p = 0;
  double best = std::numeric_limits<double>::max();
  for (unsigned int r = 0; r < b.n_quadrature_points; ++r) {
    const double d = a.quadrature_point(q).distance_square(b.quadrature_point(r));
    if (d < best) {
      best = d;
      p = r;
    }
  }
  return p;
}

// Value of one DoF at its support point, for comparing solutions across meshes with the same
// vertices (serial and distributed).
template <int dim>
struct NodalValue {
  dealii::Point<dim> point;
  unsigned int component;
  double value;
};

template <int dim>
class LinearProblem {
public:
  LinearProblem(const dealii::Triangulation<dim>& tria, unsigned int degree,
                unsigned int n_components);
  virtual ~LinearProblem();

  bool simplex() const { return simplex_; }
  unsigned int degree() const { return degree_; }
  MPI_Comm communicator() const { return tria_.get_communicator(); }
  dealii::types::global_dof_index n_dofs() const { return dof_handler_.n_dofs(); }
  const dealii::Triangulation<dim>& triangulation() const { return tria_; }
  const dealii::DoFHandler<dim>& dof_handler() const { return dof_handler_; }
  const dealii::FiniteElement<dim>& fe() const { return *fe_; }
  const dealii::Mapping<dim>& mapping() const { return *mapping_; }
  const dealii::Quadrature<dim>& cell_quadrature() const { return quadrature_; }
  const dealii::Quadrature<dim - 1>& face_quadrature() const { return face_quadrature_; }
  // The solution with ghost entries (readable on locally relevant DoFs).
  const dealii::PETScWrappers::MPI::Vector& solution() const { return solution_; }

  // Solves the assembled system; throws Error if CG does not reach the tolerance.
  SolveReport solve(const SolverSettings& settings);

  // Errors against exact, integrated with a quadrature of degree + 2 points per direction.
  ErrorNorms error(const PiecewiseSolution<dim>& exact) const;

  // Every DoF's support point, component and value, on rank 0 (empty elsewhere), sorted by
  // component, then coordinates.
  std::vector<NodalValue<dim>> gather_nodal_values() const;

  // Largest cell diameter over all ranks.
  double max_cell_diameter() const;

protected:
  // Distributes DoFs, builds constraints (add_constraints receives them after reinit, before
  // close), the sparsity pattern, matrix and vectors.
  void setup_system(const std::function<void(dealii::AffineConstraints<double>&)>& add_constraints);

  // Writes basename.vtu (one rank) or basename.pvtu with basename.RANK.vtu, adding the cells'
  // material ids and MPI ranks as cell data. Returns the name of the file to open.
  std::string write_output(dealii::DataOut<dim>& data_out, const std::string& basename) const;

  const dealii::Triangulation<dim>& tria_;
  const unsigned int degree_;
  bool simplex_ = true;
  std::unique_ptr<dealii::FiniteElement<dim>> fe_;
  std::unique_ptr<dealii::Mapping<dim>> mapping_;
  dealii::Quadrature<dim> quadrature_, error_quadrature_;
  dealii::Quadrature<dim - 1> face_quadrature_;

  dealii::DoFHandler<dim> dof_handler_;
  dealii::IndexSet locally_owned_, locally_relevant_;
  dealii::AffineConstraints<double> constraints_;
  dealii::PETScWrappers::MPI::SparseMatrix system_matrix_;
  dealii::PETScWrappers::MPI::Vector system_rhs_;
  dealii::PETScWrappers::MPI::Vector solution_; // ghosted
  bool node_blocks_ = false;                    // PETSc block size = n_components is set
  // Cell data kept alive until the output is written (DataOut stores pointers).
  mutable std::vector<std::unique_ptr<dealii::Vector<float>>> output_cell_data_;
};

} // namespace labelmesh::fem
