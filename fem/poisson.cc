#include "fem/poisson.h"

#include <deal.II/base/function_parser.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_iterator.h>
#include <deal.II/lac/full_matrix.h>
#include <deal.II/numerics/data_out.h>
#include <deal.II/numerics/data_postprocessor.h>
#include <deal.II/numerics/error_estimator.h>
#include <deal.II/numerics/vector_tools.h>

#include <limits>
#include <optional>

namespace labelmesh::fem {

using namespace dealii;

template <int dim>
void PoissonSettings<dim>::declare_parameters(ParameterHandler& prm) {
  prm.enter_subsection("Poisson");
  prm.declare_entry("Degree", "1", Patterns::Integer(1, 2), "Polynomial degree (1 or 2)");
  prm.declare_entry("Conductivity", "*: 1", Patterns::Anything(),
                    "Coefficient k per label: 'label: k, ...'; '*: k' for all other labels");
  prm.declare_entry("Source", "0", Patterns::Anything(), "Right-hand side f(x, y, z)");
  prm.declare_entry("Dirichlet", "", Patterns::Anything(), "u = g on boundary ids: 'id: g; id: g'");
  prm.declare_entry("Neumann", "", Patterns::Anything(),
                    "k du/dn = h on boundary ids: 'id: h; id: h' (others: k du/dn = 0)");
  prm.leave_subsection();
  SolverSettings::declare_parameters(prm);
}

template <int dim>
void PoissonSettings<dim>::parse_parameters(ParameterHandler& prm) {
  prm.enter_subsection("Poisson");
  degree = prm.get_integer("Degree");
  conductivity = MaterialTable::parse("Conductivity", prm.get("Conductivity"));
  source = make_function<dim>(prm.get("Source"), 1, "Source");
  dirichlet.clear();
  for (const auto& [id, b] : parse_boundary_data("Dirichlet", prm.get("Dirichlet"), 1))
    dirichlet[id] = make_function<dim>(b.expressions, "Dirichlet");
  neumann.clear();
  for (const auto& [id, b] : parse_boundary_data("Neumann", prm.get("Neumann"), 1))
    neumann[id] = make_function<dim>(b.expressions, "Neumann");
  prm.leave_subsection();
  solver.parse_parameters(prm);
}

template <int dim>
Poisson<dim>::Poisson(const Triangulation<dim>& tria, const PoissonSettings<dim>& settings)
    : LinearProblem<dim>(tria, settings.degree, 1), settings_(settings) {
  if (!settings_.source)
    settings_.source = std::make_shared<Functions::ZeroFunction<dim>>();
  settings_.conductivity.check_covers(tria);
  std::set<types::boundary_id> ids;
  for (const auto& [id, g] : settings_.dirichlet) {
    ids.insert(id);
    if (settings_.neumann.count(id))
      throw Error("boundary id " + std::to_string(id) + " is both Dirichlet and Neumann");
  }
  check_boundary_ids(tria, ids, "Dirichlet");
  ids.clear();
  for (const auto& [id, h] : settings_.neumann)
    ids.insert(id);
  check_boundary_ids(tria, ids, "Neumann");
  if (settings_.dirichlet.empty())
    throw Error("Poisson: no Dirichlet boundary: u is determined up to a constant only");

  this->setup_system([&](AffineConstraints<double>& constraints) {
    for (const auto& [id, g] : settings_.dirichlet)
      VectorTools::interpolate_boundary_values(*this->mapping_, this->dof_handler_, id, *g,
                                               constraints);
  });
}

template <int dim>
void Poisson<dim>::assemble() {
  const auto& fe = *this->fe_;
  FEValues<dim> fe_values(*this->mapping_, fe, this->quadrature_,
                          update_values | update_gradients | update_quadrature_points |
                              update_JxW_values);
  FEFaceValues<dim> fe_face_values(*this->mapping_, fe, this->face_quadrature_,
                                   update_values | update_quadrature_points | update_JxW_values);
  const unsigned int n = fe.n_dofs_per_cell();
  FullMatrix<double> cell_matrix(n, n);
  Vector<double> cell_rhs(n);
  std::vector<types::global_dof_index> dofs(n);
  std::vector<double> f(this->quadrature_.size()), h(this->face_quadrature_.size());
  std::vector<Tensor<1, dim>> grad(n);

  this->system_matrix_ = 0;
  this->system_rhs_ = 0;
  for (const auto& cell : this->dof_handler_.active_cell_iterators()) {
    if (!cell->is_locally_owned())
      continue;
    fe_values.reinit(cell);
    const double k = settings_.conductivity(cell->material_id());
    settings_.source->value_list(fe_values.get_quadrature_points(), f);
    cell_matrix = 0;
    cell_rhs = 0;
    for (const unsigned int q : fe_values.quadrature_point_indices()) {
      const double JxW = fe_values.JxW(q);
      for (unsigned int i = 0; i < n; ++i)
        grad[i] = fe_values.shape_grad(i, q);
      for (unsigned int i = 0; i < n; ++i) {
        for (unsigned int j = 0; j <= i; ++j)
          cell_matrix(i, j) += k * (grad[i] * grad[j]) * JxW;
        cell_rhs(i) += f[q] * fe_values.shape_value(i, q) * JxW;
      }
    }
    for (unsigned int i = 0; i < n; ++i)
      for (unsigned int j = i + 1; j < n; ++j)
        cell_matrix(i, j) = cell_matrix(j, i);
    if (!settings_.neumann.empty())
      for (const unsigned int face : cell->face_indices()) {
        if (!cell->face(face)->at_boundary())
          continue;
        const auto it = settings_.neumann.find(cell->face(face)->boundary_id());
        if (it == settings_.neumann.end())
          continue;
        fe_face_values.reinit(cell, face);
        it->second->value_list(fe_face_values.get_quadrature_points(), h);
        for (const unsigned int q : fe_face_values.quadrature_point_indices())
          for (unsigned int i = 0; i < n; ++i)
            cell_rhs(i) += h[q] * fe_face_values.shape_value(i, q) * fe_face_values.JxW(q);
      }
    cell->get_dof_indices(dofs);
    this->constraints_.distribute_local_to_global(cell_matrix, cell_rhs, dofs, this->system_matrix_,
                                                  this->system_rhs_);
  }
  this->system_matrix_.compress(VectorOperation::add);
  this->system_rhs_.compress(VectorOperation::add);
}

template <int dim>
SolveReport Poisson<dim>::run() {
  assemble();
  return solve();
}

template <int dim>
Vector<float> Poisson<dim>::kelly_indicators() const {
  Vector<float> indicators(this->tria_.n_active_cells());
  KellyErrorEstimator<dim>::estimate(*this->mapping_, this->dof_handler_, this->face_quadrature_,
                                     {}, this->solution_, indicators);
  return indicators;
}

template <int dim>
Vector<float> Poisson<dim>::flux_jump_indicators() const {
  const auto& fe = *this->fe_;
  const auto& mapping = *this->mapping_;
  Vector<float> indicators(this->tria_.n_active_cells());
  // P1: u_h is linear in each cell, so the element residual is f alone.
  const bool second_derivatives = this->degree_ > 1;
  FEValues<dim> fe_values(mapping, fe, this->quadrature_,
                          update_values | update_quadrature_points | update_JxW_values |
                              (second_derivatives ? update_hessians : update_default));
  const UpdateFlags face_flags =
      update_gradients | update_quadrature_points | update_normal_vectors | update_JxW_values;
  FEFaceValues<dim> here(mapping, fe, this->face_quadrature_, face_flags);
  FEFaceValues<dim> there(mapping, fe, this->face_quadrature_, face_flags);
  // Hex meshes refined by deal.II have hanging nodes: faces seen from a coarser side are
  // integrated subface by subface.
  std::optional<FESubfaceValues<dim>> here_subface, there_subface;
  if (!this->simplex()) {
    here_subface.emplace(mapping, fe, this->face_quadrature_, face_flags);
    there_subface.emplace(mapping, fe, this->face_quadrature_, face_flags);
  }
  const unsigned int n_face_q = this->face_quadrature_.size();
  std::vector<Tensor<1, dim>> grad_here(n_face_q), grad_there(n_face_q);
  // h_F / (24 k_F) ||k du/dn jump||_F^2 on an interior face (or subface) seen from both sides.
  const auto interior_jump = [&](const FEFaceValuesBase<dim>& a, const FEFaceValuesBase<dim>& b,
                                 double k_a, types::material_id material_b, double diameter) {
    a.get_function_gradients(this->solution_, grad_here);
    b.get_function_gradients(this->solution_, grad_there);
    const double k_b = settings_.conductivity(material_b);
    double integral = 0;
    for (unsigned int q = 0; q < n_face_q; ++q) {
      const unsigned int p = matching_face_point(a, q, b);
      const double jump = (k_a * grad_here[q] - k_b * grad_there[p]) * a.normal_vector(q);
      integral += jump * jump * a.JxW(q);
    }
    return diameter / (24 * std::max(k_a, k_b)) * integral;
  };
  std::vector<Tensor<2, dim>> hessians(this->quadrature_.size());
  std::vector<double> f(this->quadrature_.size()), h(n_face_q), jump(n_face_q);
  for (const auto& cell : this->dof_handler_.active_cell_iterators()) {
    if (!cell->is_locally_owned())
      continue;
    const double k = settings_.conductivity(cell->material_id());
    double eta2 = 0;
    // Element residual f + k laplace u_h (zero Laplacian for P1).
    fe_values.reinit(cell);
    settings_.source->value_list(fe_values.get_quadrature_points(), f);
    if (second_derivatives)
      fe_values.get_function_hessians(this->solution_, hessians);
    double residual = 0;
    for (const unsigned int q : fe_values.quadrature_point_indices()) {
      const double r = f[q] + (second_derivatives ? k * trace(hessians[q]) : 0.0);
      residual += r * r * fe_values.JxW(q);
    }
    eta2 += cell->diameter() * cell->diameter() / k * residual;
    for (const unsigned int face : cell->face_indices()) {
      const auto face_iterator = cell->face(face);
      if (!face_iterator->has_children())
        here.reinit(cell, face);
      if (face_iterator->at_boundary()) {
        here.get_function_gradients(this->solution_, grad_here);
        const types::boundary_id id = face_iterator->boundary_id();
        if (settings_.dirichlet.count(id))
          continue;
        const auto neumann = settings_.neumann.find(id);
        if (neumann != settings_.neumann.end())
          neumann->second->value_list(here.get_quadrature_points(), h);
        else
          std::fill(h.begin(), h.end(), 0.0);
        for (unsigned int q = 0; q < n_face_q; ++q)
          jump[q] = k * (grad_here[q] * here.normal_vector(q)) - h[q];
        double face_integral = 0;
        for (unsigned int q = 0; q < n_face_q; ++q)
          face_integral += jump[q] * jump[q] * here.JxW(q);
        eta2 += face_iterator->diameter() / (24 * k) * face_integral;
      } else if (face_iterator->has_children()) {
        // Finer neighbours (hanging nodes on hex meshes): one subface each.
        for (unsigned int sub = 0; sub < face_iterator->n_active_descendants(); ++sub) {
          const auto neighbor = cell->neighbor_child_on_subface(face, sub);
          here_subface->reinit(cell, face, sub);
          there.reinit(neighbor, cell->neighbor_of_neighbor(face));
          eta2 += interior_jump(*here_subface, there, k, neighbor->material_id(),
                                face_iterator->child(sub)->diameter());
        }
      } else if (cell->neighbor_is_coarser(face)) {
        const auto neighbor = cell->neighbor(face);
        const auto [neighbor_face, sub] = cell->neighbor_of_coarser_neighbor(face);
        there_subface->reinit(neighbor, neighbor_face, sub);
        eta2 += interior_jump(here, *there_subface, k, neighbor->material_id(),
                              face_iterator->diameter());
      } else {
        const auto neighbor = cell->neighbor(face);
        there.reinit(neighbor, cell->neighbor_of_neighbor(face));
        eta2 += interior_jump(here, there, k, neighbor->material_id(), face_iterator->diameter());
      }
    }
    indicators[cell->active_cell_index()] = float(std::sqrt(eta2));
  }
  return indicators;
}

namespace {

// The flux -k grad u at the output points; k comes from the cell's material.
template <int dim>
class FluxPostprocessor : public DataPostprocessorVector<dim> {
public:
  explicit FluxPostprocessor(const MaterialTable& k)
      : DataPostprocessorVector<dim>("flux", update_gradients), k_(k) {}

  void evaluate_scalar_field(const DataPostprocessorInputs::Scalar<dim>& inputs,
                             std::vector<Vector<double>>& computed) const override {
    const auto cell = inputs.template get_cell<dim>();
    const double k = k_(cell->material_id());
    for (unsigned int p = 0; p < inputs.solution_gradients.size(); ++p)
      for (int d = 0; d < dim; ++d)
        computed[p][d] = -k * inputs.solution_gradients[p][d];
  }

private:
  const MaterialTable& k_;
};

} // namespace

template <int dim>
std::string
Poisson<dim>::write_vtu(const std::string& basename,
                        const std::vector<std::pair<std::string, Vector<float>>>& cell_data) const {
  DataOut<dim> data_out;
  data_out.attach_dof_handler(this->dof_handler_);
  data_out.add_data_vector(this->solution_, "u");
  const FluxPostprocessor<dim> flux(settings_.conductivity);
  data_out.add_data_vector(this->solution_, flux);

  auto k = std::make_unique<Vector<float>>(this->tria_.n_active_cells());
  for (const auto& cell : this->tria_.active_cell_iterators())
    if (cell->is_locally_owned())
      (*k)[cell->active_cell_index()] = float(settings_.conductivity(cell->material_id()));
  data_out.add_data_vector(*k, "conductivity", DataOut<dim>::type_cell_data);
  this->output_cell_data_.push_back(std::move(k));
  for (const auto& [name, values] : cell_data)
    data_out.add_data_vector(values, name, DataOut<dim>::type_cell_data);
  return this->write_output(data_out, basename);
}

template struct PoissonSettings<2>;
template struct PoissonSettings<3>;
template class Poisson<2>;
template class Poisson<3>;

} // namespace labelmesh::fem
