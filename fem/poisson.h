// The Poisson problem on a multi-material mesh:
//
//   -div(k grad u) = f  in the meshed region,  k = k_m on cells of material m,
//                u = g  on Dirichlet boundary ids,   k du/dn = h  on Neumann boundary ids,
//   and k du/dn = 0 on every other boundary id (natural condition).
//
// Weak form, with V_h the FE_SimplexP / FE_Q space of the chosen degree:
//   sum_m k_m (grad u_h, grad v)_{Omega_m} = (f, v) + (h, v)_{Gamma_N}  for all v in V_h, v = 0
//   on Gamma_D. At material interfaces nothing needs doing: flux continuity is the natural
//   interface condition of this weak form, and the conforming mesh puts the interfaces on faces.
//
// Subsection "Poisson" of a .prm file:
//   set Degree       = 1                  (1 or 2)
//   set Conductivity = 1: 1.0, 2: 10      (label: k; '*: k' for all others)
//   set Source       = 1                  (f(x, y, z))
//   set Dirichlet    = 6: 0; 0: x         (boundary id: g; ';' between ids)
//   set Neumann      = 1: -1              (boundary id: h)
// and subsection "Solver" (fem/parameters.h).
#pragma once

#include "fem/linear_problem.h"

#include <deal.II/base/function.h>
#include <deal.II/base/parameter_handler.h>

#include <map>
#include <memory>

namespace labelmesh::fem {

template <int dim>
struct PoissonSettings {
  unsigned int degree = 1;
  MaterialTable conductivity;
  std::shared_ptr<const dealii::Function<dim>> source; // nullptr: f = 0
  std::map<dealii::types::boundary_id, std::shared_ptr<const dealii::Function<dim>>> dirichlet;
  std::map<dealii::types::boundary_id, std::shared_ptr<const dealii::Function<dim>>> neumann;
  SolverSettings solver;

  // Declares subsections "Poisson" and "Solver".
  static void declare_parameters(dealii::ParameterHandler& prm);
  void parse_parameters(dealii::ParameterHandler& prm);
};

template <int dim>
class Poisson : public LinearProblem<dim> {
public:
  // Checks that every material of tria has a conductivity and every boundary id of the settings
  // is on the mesh (labelmesh::Error otherwise), then distributes DoFs and sets up the system.
  Poisson(const dealii::Triangulation<dim>& tria, const PoissonSettings<dim>& settings);

  void assemble();
  SolveReport solve() { return LinearProblem<dim>::solve(settings_.solver); }
  // assemble() and solve().
  SolveReport run();

  // KellyErrorEstimator's indicator per active cell (zero on cells not owned here). It measures
  // jumps of grad u_h across faces; note that at a material interface the exact gradient jumps
  // too (by k_1/k_2, while k du/dn is continuous), so interfaces between very different
  // conductivities are flagged even where u_h is accurate.
  dealii::Vector<float> kelly_indicators() const;

  // The residual estimator of the energy error ||k^(1/2) grad(u - u_h)|| for a piecewise
  // constant coefficient, per active cell (zero on cells not owned here):
  //   eta_K^2 = h_K^2 / k_K ||f + div(k grad u_h)||_K^2 + sum_F h_F / (24 k_F) ||J||_F^2,
  // where J is the jump of the flux k du_h/dn across an interior face (k of each side) and
  // k_F the larger k of its two sides (Bernardi and Verfuerth's weights, robust in the
  // contrast), k du_h/dn - h on a Neumann face (h = 0 where no data is given), nothing on
  // Dirichlet faces.
  // Unlike Kelly's gradient jumps it is zero where the flux is continuous, so interfaces between
  // materials of very different k (Kellogg's 161 : 1) are refined only where the solution asks.
  dealii::Vector<float> flux_jump_indicators() const;

  // Writes u, the flux -k grad u, the conductivity, material ids, MPI ranks, and the given cell
  // data (indexed by active_cell_index) to basename.vtu / .pvtu; returns the file to open.
  std::string
  write_vtu(const std::string& basename,
            const std::vector<std::pair<std::string, dealii::Vector<float>>>& cell_data = {}) const;

  const PoissonSettings<dim>& settings() const { return settings_; }

private:
  PoissonSettings<dim> settings_;
};

} // namespace labelmesh::fem
