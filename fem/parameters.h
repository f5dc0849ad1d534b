// Reading finite element problems from deal.II ParameterHandler files (parameters/*.prm): tables
// of material coefficients by label, boundary data by boundary id, and solver settings.
//
// The text formats, as they appear in a .prm file:
//   material table  "1: 1.0, 2: 10, *: 0.5"   label: value; '*' is the value for every other label
//   boundary data   "0: x + y; 6: 0"           boundary id: expression; entries separated by ';'
//   vector data     "1: 0.1, 0, 0; 4: 0, *, *" components separated by ','; '*' leaves a
//                                              component free (a roller: only the others are set)
//   expressions     muparser syntax in x, y, z (as deal.II's FunctionParser), with pi
// A comma or ';' inside parentheses belongs to the expression ("if(x > 0, 1, 2)").
// Every malformed entry throws labelmesh::Error with a one-line message that names the entry.
#pragma once

#include "mesher/core/types.h"

#include <deal.II/base/function.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/types.h>
#include <deal.II/fe/component_mask.h>
#include <deal.II/grid/tria.h>

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace labelmesh::fem {

// A coefficient per material id (= label value of the segmented image).
class MaterialTable {
public:
  MaterialTable() = default;
  // name is what the user calls it in the .prm file ("Conductivity"): it appears in errors.
  MaterialTable(std::string name, std::map<dealii::types::material_id, double> values,
                std::optional<double> fallback = {});
  static MaterialTable parse(const std::string& name, const std::string& text);

  bool has(dealii::types::material_id id) const;
  // Throws Error naming the table and the label if there is no value for id.
  double operator()(dealii::types::material_id id) const;
  // Throws Error for the first material id of tria (all ranks' cells) without a value.
  template <int dim>
  void check_covers(const dealii::Triangulation<dim>& tria) const;

  const std::string& name() const { return name_; }

private:
  std::string name_;
  std::map<dealii::types::material_id, double> values_;
  std::optional<double> fallback_;
};

// Boundary data for one boundary id: one expression per component, "*" for a free component.
struct BoundaryExpression {
  std::vector<std::string> expressions;
  // Components that are set (those that are not "*").
  dealii::ComponentMask mask() const;
};

// "id: expr[, expr...]; id: ..." -> per boundary id. n_components expressions per entry (a single
// expression is accepted for n_components = 1 only).
std::map<dealii::types::boundary_id, BoundaryExpression>
parse_boundary_data(const std::string& name, const std::string& text, unsigned int n_components);

// A function of x, y(, z) from n_components muparser expressions ("*" is read as 0).
template <int dim>
std::shared_ptr<dealii::Function<dim>> make_function(const std::vector<std::string>& expressions,
                                                     const std::string& name);
template <int dim>
std::shared_ptr<dealii::Function<dim>> make_function(const std::string& comma_separated,
                                                     unsigned int n_components,
                                                     const std::string& name);

// Throws Error if a boundary id used by a boundary condition is not on the mesh (all ranks).
template <int dim>
void check_boundary_ids(const dealii::Triangulation<dim>& tria,
                        const std::set<dealii::types::boundary_id>& ids, const std::string& name);

// The linear solver.
enum class SolverKind {
  cg_amg, // conjugate gradients (deal.II) preconditioned by hypre BoomerAMG (PETSc)
  mumps   // sparse direct (PETSc + MUMPS)
};

struct SolverSettings {
  SolverKind kind = SolverKind::cg_amg;
  // CG stops when ||b - A x|| <= tolerance ||b|| (the true, unpreconditioned residual).
  double tolerance = 1e-10;
  unsigned int max_iterations = 2000;
  // BoomerAMG strong connection threshold: hypre recommends 0.25 in 2D and about 0.5 in 3D.
  double amg_strong_threshold = 0.5;
  bool verbose = false;

  // Subsection "Solver": Method (cg-amg | mumps), Tolerance, Maximum iterations,
  // AMG strong threshold, Verbose.
  static void declare_parameters(dealii::ParameterHandler& prm);
  void parse_parameters(dealii::ParameterHandler& prm);
};

// Parses a .prm file into prm (declared beforehand), turning deal.II's multi-line exceptions into
// one-line labelmesh::Error messages.
void parse_parameter_file(dealii::ParameterHandler& prm, const std::string& filename);
void parse_parameter_string(dealii::ParameterHandler& prm, const std::string& text);

// Splits text at separator where no parenthesis is open; trims the pieces, drops empty ones.
std::vector<std::string> split_top_level(const std::string& text, char separator);

} // namespace labelmesh::fem
