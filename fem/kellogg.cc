#include "fem/kellogg.h"

#include <deal.II/base/mpi.h>
#include <deal.II/base/numbers.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_iterator.h>
#include <deal.II/lac/petsc_vector.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

namespace labelmesh::fem {

using dealii::numbers::PI;

namespace {

// mu_q and its derivative at theta (the branch formula of quadrant q, anywhere).
struct Branch {
  double amplitude, shift;
};

Branch branch(const Kellogg& k, unsigned int q) {
  switch (q) {
  case 1:
    return {std::cos((PI / 2 - k.sigma) * k.gamma), -PI / 2 + k.rho};
  case 2:
    return {std::cos(k.rho * k.gamma), -PI + k.sigma};
  case 3:
    return {std::cos(k.sigma * k.gamma), -PI - k.rho};
  default:
    return {std::cos((PI / 2 - k.rho) * k.gamma), -3 * PI / 2 - k.sigma};
  }
}

double mu(const Kellogg& k, unsigned int q, double theta) {
  const Branch b = branch(k, q);
  return b.amplitude * std::cos((theta + b.shift) * k.gamma);
}

double mu_derivative(const Kellogg& k, unsigned int q, double theta) {
  const Branch b = branch(k, q);
  return -b.amplitude * k.gamma * std::sin((theta + b.shift) * k.gamma);
}

// theta of (x, y) within pi of quadrant q's centre (q - 1/2) pi/2.
double theta_near(double x, double y, unsigned int q) {
  const double centre = (double(q) - 0.5) * PI / 2;
  double theta = std::atan2(y, x);
  while (theta < centre - PI)
    theta += 2 * PI;
  while (theta >= centre + PI)
    theta -= 2 * PI;
  return theta;
}

double k_of(const Kellogg& k, unsigned int q) {
  return q % 2 == 1 ? k.R : 1.0;
}

class KelloggBoundaryValues : public dealii::Function<3> {
public:
  explicit KelloggBoundaryValues(const Kellogg& k) : k_(k) {}
  double value(const dealii::Point<3>& p, unsigned int) const override {
    return k_.value(p[0], p[1], Kellogg::quadrant(p[0], p[1]));
  }

private:
  Kellogg k_;
};

} // namespace

unsigned int Kellogg::quadrant(double x, double y) {
  if (y >= 0)
    return x >= 0 ? 1 : 2;
  return x < 0 ? 3 : 4;
}

double Kellogg::value(double x, double y, unsigned int q) const {
  const double r = std::hypot(x, y);
  if (r == 0)
    return 0;
  return std::pow(r, gamma) * mu(*this, q, theta_near(x, y, q));
}

dealii::Tensor<1, 3> Kellogg::gradient(double x, double y, unsigned int q) const {
  dealii::Tensor<1, 3> g;
  const double r = std::hypot(x, y);
  if (r == 0)
    return g;
  const double theta = theta_near(x, y, q);
  const double radial = gamma * std::pow(r, gamma - 1) * mu(*this, q, theta);
  const double angular = std::pow(r, gamma - 1) * mu_derivative(*this, q, theta);
  g[0] = radial * std::cos(theta) - angular * std::sin(theta);
  g[1] = radial * std::sin(theta) + angular * std::cos(theta);
  return g;
}

double Kellogg::transmission_defect() const {
  // Between quadrant q and q + 1 at theta = q pi/2 (quadrant 4 meets 1 at 2 pi = 0).
  double defect = 0;
  for (unsigned int q = 1; q <= 4; ++q) {
    const unsigned int next = q % 4 + 1;
    const double theta = q * PI / 2;
    const double theta_next = next == 1 ? 0.0 : theta;
    const double u = mu(*this, q, theta), u_next = mu(*this, next, theta_next);
    const double flux = k_of(*this, q) * mu_derivative(*this, q, theta);
    const double flux_next = k_of(*this, next) * mu_derivative(*this, next, theta_next);
    const double scale_u = std::max({std::abs(u), std::abs(u_next), 1e-300});
    const double scale_flux = std::max({std::abs(flux), std::abs(flux_next), 1e-300});
    defect =
        std::max({defect, std::abs(u - u_next) / scale_u, std::abs(flux - flux_next) / scale_flux});
  }
  return defect;
}

void Kellogg::check() const {
  if (!(gamma > 0 && gamma <= 1) || !(R > 0))
    throw Error("Kellogg: Gamma must be in (0, 1] and R positive");
  const double defect = transmission_defect();
  if (!(defect <= 1e-6)) {
    std::ostringstream message;
    message << "Kellogg: Gamma = " << gamma << ", R = " << R << ", Rho = " << rho
            << ", Sigma = " << sigma
            << " do not satisfy the transmission conditions (relative defect " << defect
            << "); give a published parameter set";
    throw Error(message.str());
  }
}

MaterialTable Kellogg::conductivity() const {
  return MaterialTable("Kellogg coefficient", {{1, R}, {2, 1.0}, {3, R}, {4, 1.0}});
}

PiecewiseSolution<3> Kellogg::exact() const {
  PiecewiseSolution<3> solution;
  const Kellogg k = *this;
  solution.value = [k](const dealii::Point<3>& x, dealii::types::material_id m, unsigned int) {
    return k.value(x[0], x[1], m);
  };
  solution.gradient = [k](const dealii::Point<3>& x, dealii::types::material_id m, unsigned int) {
    return k.gradient(x[0], x[1], m);
  };
  return solution;
}

double Kellogg::energy_error(const LinearProblem<3>& problem) const {
  using namespace dealii;
  if (problem.fe().n_components() != 1)
    throw Error("Kellogg::energy_error: a scalar problem is needed");
  const MaterialTable k = conductivity();
  // Rules exact for |grad u_h|^2 on affine cells and for the smooth boundary integrand.
  const unsigned int degree = problem.degree();
  const Quadrature<2> face_quadrature = problem.simplex()
                                            ? Quadrature<2>(QGaussSimplex<2>(degree + 3))
                                            : Quadrature<2>(QGauss<2>(degree + 3));
  const Quadrature<3> cell_quadrature = problem.simplex() ? Quadrature<3>(QGaussSimplex<3>(degree))
                                                          : Quadrature<3>(QGauss<3>(degree + 1));
  FEFaceValues<3> face_values(problem.mapping(), problem.fe(), face_quadrature,
                              update_values | update_quadrature_points | update_normal_vectors |
                                  update_JxW_values);
  FEValues<3> cell_values(problem.mapping(), problem.fe(), cell_quadrature,
                          update_gradients | update_JxW_values);
  std::vector<Tensor<1, 3>> grad(cell_quadrature.size());
  std::vector<double> uh(face_quadrature.size());
  double sum = 0;
  for (const auto& cell : problem.dof_handler().active_cell_iterators()) {
    if (!cell->is_locally_owned())
      continue;
    const unsigned int m = cell->material_id();
    cell_values.reinit(cell);
    cell_values.get_function_gradients(problem.solution(), grad);
    for (unsigned int q = 0; q < cell_quadrature.size(); ++q)
      sum += k(m) * grad[q].norm_square() * cell_values.JxW(q);
    for (const unsigned int f : cell->face_indices())
      if (cell->face(f)->at_boundary() && cell->face(f)->boundary_id() < 4) {
        face_values.reinit(cell, f);
        face_values.get_function_values(problem.solution(), uh);
        for (unsigned int q = 0; q < face_quadrature.size(); ++q) {
          const dealii::Point<3>& x = face_values.quadrature_point(q);
          sum += k(m) * (value(x[0], x[1], m) - 2 * uh[q]) *
                 (gradient(x[0], x[1], m) * face_values.normal_vector(q)) * face_values.JxW(q);
        }
      }
  }
  sum = Utilities::MPI::sum(sum, problem.communicator());
  if (!(sum >= 0))
    throw Error("Kellogg::energy_error: negative squared error (is the mesh one of "
                "kellogg_image, with the interfaces on x = 0 and y = 0?)");
  return std::sqrt(sum);
}

std::shared_ptr<const dealii::Function<3>> Kellogg::boundary_values() const {
  return std::make_shared<KelloggBoundaryValues>(*this);
}

void Kellogg::declare_parameters(dealii::ParameterHandler& prm) {
  const Kellogg defaults;
  prm.enter_subsection("Kellogg");
  const auto number = [](double v) {
    std::ostringstream s;
    s.precision(16);
    s << v;
    return s.str();
  };
  prm.declare_entry("Gamma", number(defaults.gamma), dealii::Patterns::Double(0, 1),
                    "Exponent of the singularity, u = r^Gamma mu(theta)");
  prm.declare_entry("R", number(defaults.R), dealii::Patterns::Double(0),
                    "Coefficient in quadrants 1 and 3 (1 in quadrants 2 and 4)");
  prm.declare_entry("Rho", number(defaults.rho), dealii::Patterns::Double(),
                    "Kellogg's rho (pi/4 in the published sets)");
  prm.declare_entry("Sigma", number(defaults.sigma), dealii::Patterns::Double(),
                    "Kellogg's sigma; Gamma, R, Rho and Sigma must solve the transmission "
                    "conditions (gamma = 0.5: R = 5.8284271247461907, Sigma = "
                    "-2.3561944901923448)");
  prm.leave_subsection();
}

void Kellogg::parse_parameters(dealii::ParameterHandler& prm) {
  prm.enter_subsection("Kellogg");
  gamma = prm.get_double("Gamma");
  R = prm.get_double("R");
  rho = prm.get_double("Rho");
  sigma = prm.get_double("Sigma");
  prm.leave_subsection();
  check();
}

LabelVolume<3> kellogg_image(unsigned int n, double length) {
  if (n < 2 || n % 2 != 0)
    throw Error("Kellogg image: the resolution must be even and at least 2");
  if (!(length > 0))
    throw Error("Kellogg image: the length must be positive");
  LabelVolume<3> volume;
  const double h = 2.0 / n;
  const std::size_t m = n + 1;
  const auto nz = std::max<std::size_t>(1, std::size_t(std::llround(length / h))) + 1;
  volume.size = {m, m, nz};
  volume.spacing = {h, h, h};
  volume.origin = Point<3>(-1 + h / 2, -1 + h / 2, h / 2);
  volume.labels.resize(volume.n_points());
  for (std::size_t k = 0; k < nz; ++k)
    for (std::size_t j = 0; j < m; ++j)
      for (std::size_t i = 0; i < m; ++i)
        volume.labels[(k * m + j) * m + i] =
            Label(Kellogg::quadrant(-1 + (double(i) + 0.5) * h, -1 + (double(j) + 0.5) * h));
  return volume;
}

} // namespace labelmesh::fem
