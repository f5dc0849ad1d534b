// Linear elasticity on a multi-material mesh (small strains, isotropic materials):
//
//   -div sigma(u) = b,   sigma = lambda_m tr(eps) I + 2 mu_m eps,   eps = (grad u + grad u^T) / 2,
//   with lambda_m = E nu / ((1 + nu)(1 - 2 nu)), mu_m = E / (2 (1 + nu)) from Young's modulus E
//   and Poisson's ratio nu of material m (plane strain in 2D),
//   u_i = g_i on the set components of displacement boundary ids (others are free: a roller
//   sets only the normal component), sigma n = t on traction boundary ids, and sigma n = 0 on
//   every other boundary id.
//
// Weak form: sum_m (lambda_m div u, div v)_m + (2 mu_m eps(u), eps(v))_m = (b, v) + (t,
// v)_{Gamma_t}.
//
// Subsection "Elasticity" of a .prm file:
//   set Degree          = 1
//   set Young's modulus = 1: 1e3, 2: 2e3, *: 10     (label: E)
//   set Poisson's ratio = *: 0.3                    (label: nu)
//   set Body force      = 0, 0, -9.81e-3            (b, one expression per component)
//   set Displacement    = 4: 0, 0, 0; 0: 0, *, *    (id: g per component, '*' = free)
//   set Traction        = 5: 0, 0, -0.1             (id: t per component)
// and subsection "Solver" (fem/parameters.h).
#pragma once

#include "fem/linear_problem.h"

#include <deal.II/base/function.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/fe/component_mask.h>

#include <map>
#include <memory>

namespace labelmesh::fem {

template <int dim>
struct ElasticitySettings {
  struct Displacement {
    std::shared_ptr<const dealii::Function<dim>> value; // dim components
    dealii::ComponentMask mask;                         // the components that are set
  };

  unsigned int degree = 1;
  MaterialTable youngs_modulus, poissons_ratio;
  std::shared_ptr<const dealii::Function<dim>> body_force; // dim components; nullptr: 0
  std::map<dealii::types::boundary_id, Displacement> displacement;
  std::map<dealii::types::boundary_id, std::shared_ptr<const dealii::Function<dim>>> traction;
  SolverSettings solver;

  // Declares subsections "Elasticity" and "Solver".
  static void declare_parameters(dealii::ParameterHandler& prm);
  void parse_parameters(dealii::ParameterHandler& prm);
};

// Lame parameters from E and nu; throws Error (naming the label) for E <= 0 or nu outside
// (-1, 0.5).
std::pair<double, double> lame_parameters(double youngs_modulus, double poissons_ratio,
                                          dealii::types::material_id label);

template <int dim>
class Elasticity : public LinearProblem<dim> {
public:
  // Checks the material tables (every material of tria has E and nu, valid values) and boundary
  // ids (labelmesh::Error otherwise), then distributes DoFs and sets up the system.
  Elasticity(const dealii::Triangulation<dim>& tria, const ElasticitySettings<dim>& settings);

  void assemble();
  SolveReport solve() { return LinearProblem<dim>::solve(settings_.solver); }
  SolveReport run();

  // KellyErrorEstimator on the displacement (jumps of its gradient across faces).
  dealii::Vector<float> kelly_indicators() const;

  // The residual estimator of the energy error for piecewise constant materials, per active cell
  // (zero on cells not owned here), as Poisson::flux_jump_indicators with the traction for the
  // flux:
  //   eta_K^2 = h_K^2 / E_K ||b + div sigma(u_h)||_K^2 + sum_F h_F / (24 E_F) ||J||_F^2,
  // J the jump of sigma(u_h) n across an interior face (E_F the larger E of its sides),
  // sigma(u_h) n - t on a traction or free face, nothing on displacement faces. Unlike Kelly's
  // gradient jumps it is zero across an interface where the traction is continuous, so a stiff
  // inclusion's faces are refined only where the solution asks (its edges and corners).
  // Conforming meshes only (no hanging nodes): the remeshing loop's tets.
  dealii::Vector<float> traction_jump_indicators() const;

  // The work of the loads, (b, u_h) + (t, u_h)_{Gamma_t} over all ranks: the compliance, which
  // for zero prescribed displacements equals the energy a(u_h, u_h) and grows to a(u, u) as
  // the mesh is refined (a(u - u_h, u - u_h) = a(u, u) - a(u_h, u_h)).
  double compliance() const;

  // Cell averages of the von Mises stress sqrt(3/2 s:s), s the deviatoric stress (in 2D with
  // sigma_zz = lambda tr eps of plane strain), per active cell.
  dealii::Vector<float> von_mises_per_cell() const;

  // Writes the displacement, the von Mises stress (at the output points) and the given cell data
  // plus E, nu, material ids and MPI ranks to basename.vtu / .pvtu; returns the file to open.
  std::string
  write_vtu(const std::string& basename,
            const std::vector<std::pair<std::string, dealii::Vector<float>>>& cell_data = {}) const;

  const ElasticitySettings<dim>& settings() const { return settings_; }

private:
  ElasticitySettings<dim> settings_;
};

} // namespace labelmesh::fem
