#include "fem/elasticity.h"

#include <deal.II/base/mpi.h>
#include <deal.II/base/symmetric_tensor.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/fe_values_extractors.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_iterator.h>
#include <deal.II/lac/full_matrix.h>
#include <deal.II/numerics/data_component_interpretation.h>
#include <deal.II/numerics/data_out.h>
#include <deal.II/numerics/data_postprocessor.h>
#include <deal.II/numerics/error_estimator.h>
#include <deal.II/numerics/vector_tools.h>

#include <cmath>
#include <limits>
#include <sstream>

namespace labelmesh::fem {

using namespace dealii;

std::pair<double, double> lame_parameters(const double E, const double nu,
                                          const types::material_id label) {
  if (!(E > 0))
    throw Error("Young's modulus of label " + std::to_string(label) + " is " + std::to_string(E) +
                ", it must be positive");
  if (!(nu > -1 && nu < 0.5))
    throw Error("Poisson's ratio of label " + std::to_string(label) + " is " + std::to_string(nu) +
                ", it must lie in (-1, 0.5)");
  return {E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))};
}

namespace {

std::string zeros(const int dim) {
  std::string s = "0";
  for (int d = 1; d < dim; ++d)
    s += ", 0";
  return s;
}

// von Mises stress of sigma = lambda tr(eps) I + 2 mu eps; in 2D the plane strain sigma_zz.
template <int dim>
double von_mises(const SymmetricTensor<2, dim>& eps, const double lambda, const double mu) {
  const double tr = trace(eps);
  double s[3][3] = {};
  for (int i = 0; i < dim; ++i)
    for (int j = 0; j < dim; ++j)
      s[i][j] = 2 * mu * eps[i][j] + (i == j ? lambda * tr : 0);
  if (dim == 2)
    s[2][2] = lambda * tr;
  const double p = (s[0][0] + s[1][1] + s[2][2]) / 3;
  double ss = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const double d = s[i][j] - (i == j ? p : 0);
      ss += d * d;
    }
  return std::sqrt(1.5 * ss);
}

} // namespace

template <int dim>
void ElasticitySettings<dim>::declare_parameters(ParameterHandler& prm) {
  prm.enter_subsection("Elasticity");
  prm.declare_entry("Degree", "1", Patterns::Integer(1, 2), "Polynomial degree (1 or 2)");
  prm.declare_entry("Young's modulus", "*: 1", Patterns::Anything(),
                    "E per label: 'label: E, ...'; '*: E' for all other labels");
  prm.declare_entry("Poisson's ratio", "*: 0.3", Patterns::Anything(),
                    "nu per label: 'label: nu, ...'; '*: nu' for all other labels");
  prm.declare_entry("Body force", zeros(dim), Patterns::Anything(),
                    "Body force per volume, one expression per component");
  prm.declare_entry("Displacement", "", Patterns::Anything(),
                    "Prescribed displacement: 'id: g_x, g_y, g_z; ...', '*' leaves a component "
                    "free (e.g. '0: 0, *, *' is a roller on boundary id 0)");
  prm.declare_entry("Traction", "", Patterns::Anything(),
                    "Surface traction sigma n = t: 'id: t_x, t_y, t_z; ...' (others: t = 0)");
  prm.leave_subsection();
  SolverSettings::declare_parameters(prm);
}

template <int dim>
void ElasticitySettings<dim>::parse_parameters(ParameterHandler& prm) {
  prm.enter_subsection("Elasticity");
  degree = prm.get_integer("Degree");
  youngs_modulus = MaterialTable::parse("Young's modulus", prm.get("Young's modulus"));
  poissons_ratio = MaterialTable::parse("Poisson's ratio", prm.get("Poisson's ratio"));
  body_force = make_function<dim>(prm.get("Body force"), dim, "Body force");
  displacement.clear();
  for (const auto& [id, b] : parse_boundary_data("Displacement", prm.get("Displacement"), dim))
    displacement[id] = {make_function<dim>(b.expressions, "Displacement"), b.mask()};
  traction.clear();
  for (const auto& [id, b] : parse_boundary_data("Traction", prm.get("Traction"), dim)) {
    for (const auto& e : b.expressions)
      if (e == "*")
        throw Error("Traction: '*' is meaningless on boundary id " + std::to_string(id) +
                    " (a free component has zero traction: write 0)");
    traction[id] = make_function<dim>(b.expressions, "Traction");
  }
  prm.leave_subsection();
  solver.parse_parameters(prm);
}

template <int dim>
Elasticity<dim>::Elasticity(const Triangulation<dim>& tria, const ElasticitySettings<dim>& settings)
    : LinearProblem<dim>(tria, settings.degree, dim), settings_(settings) {
  if (!settings_.body_force)
    settings_.body_force = std::make_shared<Functions::ZeroFunction<dim>>(dim);
  settings_.youngs_modulus.check_covers(tria);
  settings_.poissons_ratio.check_covers(tria);
  for (const auto m : [&] {
         std::set<types::material_id> ids;
         for (const auto& cell : tria.active_cell_iterators())
           if (cell->is_locally_owned())
             ids.insert(cell->material_id());
         return ids;
       }())
    lame_parameters(settings_.youngs_modulus(m), settings_.poissons_ratio(m), m);
  std::set<types::boundary_id> ids;
  for (const auto& [id, g] : settings_.displacement) {
    ids.insert(id);
    if (settings_.traction.count(id) && g.mask.n_selected_components() == dim)
      throw Error("boundary id " + std::to_string(id) +
                  " has both a full displacement and a traction");
  }
  check_boundary_ids(tria, ids, "Displacement");
  ids.clear();
  for (const auto& [id, t] : settings_.traction)
    ids.insert(id);
  check_boundary_ids(tria, ids, "Traction");
  if (settings_.displacement.empty())
    throw Error("Elasticity: no displacement boundary condition: rigid motions are free");

  this->setup_system([&](AffineConstraints<double>& constraints) {
    for (const auto& [id, g] : settings_.displacement)
      VectorTools::interpolate_boundary_values(*this->mapping_, this->dof_handler_, id, *g.value,
                                               constraints, g.mask);
  });
}

template <int dim>
void Elasticity<dim>::assemble() {
  const auto& fe = *this->fe_;
  const FEValuesExtractors::Vector u(0);
  FEValues<dim> fe_values(*this->mapping_, fe, this->quadrature_,
                          update_values | update_gradients | update_quadrature_points |
                              update_JxW_values);
  FEFaceValues<dim> fe_face_values(*this->mapping_, fe, this->face_quadrature_,
                                   update_values | update_quadrature_points | update_JxW_values);
  const unsigned int n = fe.n_dofs_per_cell();
  FullMatrix<double> cell_matrix(n, n);
  Vector<double> cell_rhs(n);
  std::vector<types::global_dof_index> dofs(n);
  std::vector<Vector<double>> b(this->quadrature_.size(), Vector<double>(dim));
  std::vector<Vector<double>> t(this->face_quadrature_.size(), Vector<double>(dim));
  std::vector<SymmetricTensor<2, dim>> eps(n);
  std::vector<double> div(n);
  std::vector<unsigned int> component(n);
  for (unsigned int i = 0; i < n; ++i)
    component[i] = fe.system_to_component_index(i).first;

  this->system_matrix_ = 0;
  this->system_rhs_ = 0;
  for (const auto& cell : this->dof_handler_.active_cell_iterators()) {
    if (!cell->is_locally_owned())
      continue;
    fe_values.reinit(cell);
    const auto [lambda, mu] =
        lame_parameters(settings_.youngs_modulus(cell->material_id()),
                        settings_.poissons_ratio(cell->material_id()), cell->material_id());
    settings_.body_force->vector_value_list(fe_values.get_quadrature_points(), b);
    cell_matrix = 0;
    cell_rhs = 0;
    for (const unsigned int q : fe_values.quadrature_point_indices()) {
      const double JxW = fe_values.JxW(q);
      for (unsigned int i = 0; i < n; ++i) {
        eps[i] = fe_values[u].symmetric_gradient(i, q);
        div[i] = trace(eps[i]);
      }
      for (unsigned int i = 0; i < n; ++i) {
        for (unsigned int j = 0; j <= i; ++j)
          cell_matrix(i, j) += (lambda * div[i] * div[j] + 2 * mu * (eps[i] * eps[j])) * JxW;
        cell_rhs(i) += b[q][component[i]] * fe_values.shape_value(i, q) * JxW;
      }
    }
    for (unsigned int i = 0; i < n; ++i)
      for (unsigned int j = i + 1; j < n; ++j)
        cell_matrix(i, j) = cell_matrix(j, i);
    if (!settings_.traction.empty())
      for (const unsigned int face : cell->face_indices()) {
        if (!cell->face(face)->at_boundary())
          continue;
        const auto it = settings_.traction.find(cell->face(face)->boundary_id());
        if (it == settings_.traction.end())
          continue;
        fe_face_values.reinit(cell, face);
        it->second->vector_value_list(fe_face_values.get_quadrature_points(), t);
        for (const unsigned int q : fe_face_values.quadrature_point_indices())
          for (unsigned int i = 0; i < n; ++i)
            cell_rhs(i) +=
                t[q][component[i]] * fe_face_values.shape_value(i, q) * fe_face_values.JxW(q);
      }
    cell->get_dof_indices(dofs);
    this->constraints_.distribute_local_to_global(cell_matrix, cell_rhs, dofs, this->system_matrix_,
                                                  this->system_rhs_);
  }
  this->system_matrix_.compress(VectorOperation::add);
  this->system_rhs_.compress(VectorOperation::add);
}

template <int dim>
SolveReport Elasticity<dim>::run() {
  assemble();
  return solve();
}

template <int dim>
Vector<float> Elasticity<dim>::kelly_indicators() const {
  Vector<float> indicators(this->tria_.n_active_cells());
  KellyErrorEstimator<dim>::estimate(*this->mapping_, this->dof_handler_, this->face_quadrature_,
                                     {}, this->solution_, indicators);
  return indicators;
}

template <int dim>
Vector<float> Elasticity<dim>::traction_jump_indicators() const {
  if (this->tria_.has_hanging_nodes())
    throw Error(
        "Elasticity::traction_jump_indicators: meshes with hanging nodes are not supported");
  const auto& fe = *this->fe_;
  const FEValuesExtractors::Vector u(0);
  const bool second_derivatives = this->degree_ > 1; // P1: div sigma(u_h) = 0 in each cell
  FEValues<dim> fe_values(*this->mapping_, fe, this->quadrature_,
                          update_values | update_quadrature_points | update_JxW_values |
                              (second_derivatives ? update_hessians : update_default));
  const UpdateFlags face_flags =
      update_gradients | update_quadrature_points | update_normal_vectors | update_JxW_values;
  FEFaceValues<dim> here(*this->mapping_, fe, this->face_quadrature_, face_flags);
  FEFaceValues<dim> there(*this->mapping_, fe, this->face_quadrature_, face_flags);
  const unsigned int n_q = this->quadrature_.size(), n_face_q = this->face_quadrature_.size();
  std::vector<Vector<double>> b(n_q, Vector<double>(dim)), t(n_face_q, Vector<double>(dim));
  std::vector<Tensor<3, dim>> hessians(n_q);
  std::vector<SymmetricTensor<2, dim>> eps_here(n_face_q), eps_there(n_face_q);
  const auto stress = [](const SymmetricTensor<2, dim>& eps, double lambda, double mu) {
    return lambda * trace(eps) * unit_symmetric_tensor<dim>() + 2 * mu * eps;
  };
  const auto lame = [&](types::material_id m) {
    return lame_parameters(settings_.youngs_modulus(m), settings_.poissons_ratio(m), m);
  };
  Vector<float> indicators(this->tria_.n_active_cells());
  for (const auto& cell : this->dof_handler_.active_cell_iterators()) {
    if (!cell->is_locally_owned())
      continue;
    const types::material_id m = cell->material_id();
    const double E = settings_.youngs_modulus(m);
    const auto [lambda, mu] = lame(m);
    double eta2 = 0;
    // Element residual b + div sigma(u_h).
    fe_values.reinit(cell);
    settings_.body_force->vector_value_list(fe_values.get_quadrature_points(), b);
    if (second_derivatives)
      fe_values[u].get_function_hessians(this->solution_, hessians);
    double residual = 0;
    for (unsigned int q = 0; q < n_q; ++q)
      for (int i = 0; i < dim; ++i) {
        double r = b[q][i];
        if (second_derivatives) // div sigma = mu laplace u + (lambda + mu) grad div u
          for (int j = 0; j < dim; ++j)
            r += mu * hessians[q][i][j][j] + (lambda + mu) * hessians[q][j][j][i];
        residual += r * r * fe_values.JxW(q);
      }
    eta2 += cell->diameter() * cell->diameter() / E * residual;
    for (const unsigned int face : cell->face_indices()) {
      const auto face_iterator = cell->face(face);
      here.reinit(cell, face);
      here[u].get_function_symmetric_gradients(this->solution_, eps_here);
      double E_face = E, integral = 0;
      if (face_iterator->at_boundary()) {
        const types::boundary_id id = face_iterator->boundary_id();
        if (settings_.displacement.count(id))
          continue;
        const auto traction = settings_.traction.find(id);
        for (auto& v : t)
          v = 0;
        if (traction != settings_.traction.end())
          traction->second->vector_value_list(here.get_quadrature_points(), t);
        for (unsigned int q = 0; q < n_face_q; ++q) {
          const Tensor<1, dim> sigma_n = stress(eps_here[q], lambda, mu) * here.normal_vector(q);
          for (int i = 0; i < dim; ++i)
            integral += std::pow(sigma_n[i] - t[q][i], 2) * here.JxW(q);
        }
      } else {
        const auto neighbor = cell->neighbor(face);
        there.reinit(neighbor, cell->neighbor_of_neighbor(face));
        there[u].get_function_symmetric_gradients(this->solution_, eps_there);
        const auto [lambda_there, mu_there] = lame(neighbor->material_id());
        E_face = std::max(E, settings_.youngs_modulus(neighbor->material_id()));
        for (unsigned int q = 0; q < n_face_q; ++q) {
          const unsigned int p = matching_face_point(here, q, there);
          const Tensor<1, dim> jump =
              (stress(eps_here[q], lambda, mu) - stress(eps_there[p], lambda_there, mu_there)) *
              here.normal_vector(q);
          integral += jump.norm_square() * here.JxW(q);
        }
      }
      eta2 += face_iterator->diameter() / (24 * E_face) * integral;
    }
    indicators[cell->active_cell_index()] = float(std::sqrt(eta2));
  }
  return indicators;
}

template <int dim>
double Elasticity<dim>::compliance() const {
  const auto& fe = *this->fe_;
  const FEValuesExtractors::Vector u(0);
  FEValues<dim> fe_values(*this->mapping_, fe, this->quadrature_,
                          update_values | update_quadrature_points | update_JxW_values);
  FEFaceValues<dim> face_values(*this->mapping_, fe, this->face_quadrature_,
                                update_values | update_quadrature_points | update_JxW_values);
  std::vector<Vector<double>> b(this->quadrature_.size(), Vector<double>(dim));
  std::vector<Vector<double>> t(this->face_quadrature_.size(), Vector<double>(dim));
  std::vector<Tensor<1, dim>> values(this->quadrature_.size()),
      face_values_u(this->face_quadrature_.size());
  double work = 0;
  for (const auto& cell : this->dof_handler_.active_cell_iterators()) {
    if (!cell->is_locally_owned())
      continue;
    fe_values.reinit(cell);
    settings_.body_force->vector_value_list(fe_values.get_quadrature_points(), b);
    fe_values[u].get_function_values(this->solution_, values);
    for (const unsigned int q : fe_values.quadrature_point_indices())
      for (int i = 0; i < dim; ++i)
        work += b[q][i] * values[q][i] * fe_values.JxW(q);
    for (const unsigned int face : cell->face_indices()) {
      if (!cell->face(face)->at_boundary())
        continue;
      const auto it = settings_.traction.find(cell->face(face)->boundary_id());
      if (it == settings_.traction.end())
        continue;
      face_values.reinit(cell, face);
      it->second->vector_value_list(face_values.get_quadrature_points(), t);
      face_values[u].get_function_values(this->solution_, face_values_u);
      for (const unsigned int q : face_values.quadrature_point_indices())
        for (int i = 0; i < dim; ++i)
          work += t[q][i] * face_values_u[q][i] * face_values.JxW(q);
    }
  }
  return Utilities::MPI::sum(work, this->communicator());
}

template <int dim>
Vector<float> Elasticity<dim>::von_mises_per_cell() const {
  Vector<float> result(this->tria_.n_active_cells());
  const FEValuesExtractors::Vector u(0);
  FEValues<dim> fe_values(*this->mapping_, *this->fe_, this->quadrature_,
                          update_gradients | update_JxW_values);
  std::vector<SymmetricTensor<2, dim>> eps(this->quadrature_.size());
  for (const auto& cell : this->dof_handler_.active_cell_iterators())
    if (cell->is_locally_owned()) {
      fe_values.reinit(cell);
      fe_values[u].get_function_symmetric_gradients(this->solution_, eps);
      const auto [lambda, mu] =
          lame_parameters(settings_.youngs_modulus(cell->material_id()),
                          settings_.poissons_ratio(cell->material_id()), cell->material_id());
      double sum = 0, volume = 0;
      for (const unsigned int q : fe_values.quadrature_point_indices()) {
        sum += von_mises<dim>(eps[q], lambda, mu) * fe_values.JxW(q);
        volume += fe_values.JxW(q);
      }
      result[cell->active_cell_index()] = float(sum / volume);
    }
  return result;
}

namespace {

template <int dim>
class VonMisesPostprocessor : public DataPostprocessorScalar<dim> {
public:
  explicit VonMisesPostprocessor(const ElasticitySettings<dim>& s)
      : DataPostprocessorScalar<dim>("von_Mises", update_gradients), s_(s) {}

  void evaluate_vector_field(const DataPostprocessorInputs::Vector<dim>& inputs,
                             std::vector<Vector<double>>& computed) const override {
    const auto cell = inputs.template get_cell<dim>();
    const auto [lambda, mu] =
        lame_parameters(s_.youngs_modulus(cell->material_id()),
                        s_.poissons_ratio(cell->material_id()), cell->material_id());
    for (unsigned int p = 0; p < inputs.solution_gradients.size(); ++p) {
      SymmetricTensor<2, dim> eps;
      for (int i = 0; i < dim; ++i)
        for (int j = i; j < dim; ++j)
          eps[i][j] =
              0.5 * (inputs.solution_gradients[p][i][j] + inputs.solution_gradients[p][j][i]);
      computed[p][0] = von_mises<dim>(eps, lambda, mu);
    }
  }

private:
  const ElasticitySettings<dim>& s_;
};

} // namespace

template <int dim>
std::string Elasticity<dim>::write_vtu(
    const std::string& basename,
    const std::vector<std::pair<std::string, Vector<float>>>& cell_data) const {
  DataOut<dim> data_out;
  data_out.attach_dof_handler(this->dof_handler_);
  const std::vector<std::string> names(dim, "displacement");
  const std::vector<DataComponentInterpretation::DataComponentInterpretation> kinds(
      dim, DataComponentInterpretation::component_is_part_of_vector);
  data_out.add_data_vector(this->solution_, names, DataOut<dim>::type_dof_data, kinds);
  const VonMisesPostprocessor<dim> von_mises(settings_);
  data_out.add_data_vector(this->solution_, von_mises);

  auto E = std::make_unique<Vector<float>>(this->tria_.n_active_cells());
  auto nu = std::make_unique<Vector<float>>(this->tria_.n_active_cells());
  for (const auto& cell : this->tria_.active_cell_iterators())
    if (cell->is_locally_owned()) {
      (*E)[cell->active_cell_index()] = float(settings_.youngs_modulus(cell->material_id()));
      (*nu)[cell->active_cell_index()] = float(settings_.poissons_ratio(cell->material_id()));
    }
  data_out.add_data_vector(*E, "youngs_modulus", DataOut<dim>::type_cell_data);
  data_out.add_data_vector(*nu, "poissons_ratio", DataOut<dim>::type_cell_data);
  this->output_cell_data_.push_back(std::move(E));
  this->output_cell_data_.push_back(std::move(nu));
  for (const auto& [name, values] : cell_data)
    data_out.add_data_vector(values, name, DataOut<dim>::type_cell_data);
  return this->write_output(data_out, basename);
}

template struct ElasticitySettings<2>;
template struct ElasticitySettings<3>;
template class Elasticity<2>;
template class Elasticity<3>;

} // namespace labelmesh::fem
