// Linear elasticity against analytic solutions that the elements reproduce exactly: a bar of two
// materials in series (label 1 for x < 0, label 2 for x > 0) pulled along x, on labelmesh tets
// and on voxel hexes.
#include "fem/elasticity.h"
#include "fem/parameters.h"
#include "tests/fem/fem_test_meshes.h"

#include <deal.II/base/parameter_handler.h>
#include <deal.II/grid/tria.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_iterator.h>

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

using namespace labelmesh;
using namespace labelmesh::fem;

namespace {

// The bar [-0.5, 0.5] x [-0.25, 0.25]^2 (8 x 4 x 4 voxels of 0.125).
constexpr double x0 = -0.5, y0 = -0.25, z0 = -0.25;

struct Case {
  std::string name;
  bool hexes;
  unsigned int degree;
  std::string parameters; // subsection Elasticity
  // exact displacement component c at p
  std::function<double(const dealii::Point<3>&, unsigned int)> exact;
  // exact cell-average von Mises stress for a material
  std::function<double(dealii::types::material_id)> von_mises;
  double compliance = 0; // exact work of the loads (0: not checked)
};

void check(const Case& c) {
  SCOPED_TRACE(c.name);
  dealii::Triangulation<3> tria;
  test_meshes::mesh_volume(test_meshes::two_halves(8, 4, 4, 0.125), c.hexes, tria);
  dealii::ParameterHandler prm;
  ElasticitySettings<3>::declare_parameters(prm);
  parse_parameter_string(prm, "subsection Elasticity\n  set Degree = " + std::to_string(c.degree) +
                                  "\n" + c.parameters +
                                  "end\nsubsection Solver\n  set Tolerance = 1e-12\nend\n");
  ElasticitySettings<3> settings;
  settings.parse_parameters(prm);
  Elasticity<3> elasticity(tria, settings);
  const SolveReport report = elasticity.run();
  EXPECT_LT(report.relative_residual, 1e-11);

  double max_error = 0, max_u = 0;
  for (const auto& v : elasticity.gather_nodal_values()) {
    max_error = std::max(max_error, std::abs(v.value - c.exact(v.point, v.component)));
    max_u = std::max(max_u, std::abs(v.value));
  }
  EXPECT_GT(max_u, 1e-3);
  EXPECT_LT(max_error, 1e-9 * max_u) << "largest nodal error " << max_error;
  // The solution is exact: the traction is continuous and meets the loads, so the residual
  // estimator vanishes.
  EXPECT_LT(elasticity.traction_jump_indicators().linfty_norm(), 1e-8);
  if (c.compliance != 0)
    EXPECT_NEAR(elasticity.compliance(), c.compliance, 1e-9 * c.compliance);

  if (c.von_mises) {
    const dealii::Vector<float> vm = elasticity.von_mises_per_cell();
    double worst = 0;
    for (const auto& cell : tria.active_cell_iterators())
      worst = std::max(worst,
                       std::abs(vm[cell->active_cell_index()] - c.von_mises(cell->material_id())) /
                           c.von_mises(cell->material_id()));
    EXPECT_LT(worst, 1e-5) << "von Mises stress";
  }
}

// Uniaxial tension by sigma = 0.3 on x+ (id 1), symmetry rollers on x-, y-, z- (ids 0, 2, 4),
// free y+ and z+. With nu/E the same in both halves (E 1, nu 0.2; E 2, nu 0.4) the lateral
// contraction matches at the interface and the exact solution is u_x piecewise linear in x
// (strain sigma/E_m), u_y = -nu/E sigma (y - y0), u_z = -nu/E sigma (z - z0): the series bar.
Case uniaxial(const bool hexes, const unsigned int degree) {
  const double s = 0.3, E1 = 1, E2 = 2, nu_over_E = 0.2;
  Case c;
  c.name =
      std::string("uniaxial ") + (hexes ? "hexes" : "tets") + " degree " + std::to_string(degree);
  c.hexes = hexes;
  c.degree = degree;
  c.parameters = "  set Young's modulus = 1: 1, 2: 2\n"
                 "  set Poisson's ratio = 1: 0.2, 2: 0.4\n"
                 "  set Displacement = 0: 0, *, *; 2: *, 0, *; 4: *, *, 0\n"
                 "  set Traction = 1: 0.3, 0, 0\n";
  c.exact = [=](const dealii::Point<3>& p, const unsigned int k) {
    if (k == 0)
      return p[0] < 0 ? s / E1 * (p[0] - x0) : s / E1 * (0 - x0) + s / E2 * p[0];
    return -nu_over_E * s * (k == 1 ? p[1] - y0 : p[2] - z0);
  };
  c.von_mises = [=](dealii::types::material_id) { return s; };
  c.compliance = s * c.exact(dealii::Point<3>(0.5, 0, 0), 0) * 0.25; // t u_x on the x+ face
  return c;
}

// Confined compression (1D strain): rollers on every face but x+, where sigma = -0.5 pushes.
// Lateral strains vanish, sigma_xx = -0.5 in both materials, u_x is piecewise linear with slope
// sigma / M_m, M = lambda + 2 mu (the P-wave modulus), for any E and nu.
Case confined(const bool hexes) {
  const double s = -0.5;
  const auto M = [](double E, double nu) { return E * (1 - nu) / ((1 + nu) * (1 - 2 * nu)); };
  const double M1 = M(3, 0.25), M2 = M(0.5, 0.45);
  const auto mu = [](double E, double nu) { return E / (2 * (1 + nu)); };
  Case c;
  c.name = std::string("confined ") + (hexes ? "hexes" : "tets");
  c.hexes = hexes;
  c.degree = 1;
  c.parameters = "  set Young's modulus = 1: 3, 2: 0.5\n"
                 "  set Poisson's ratio = 1: 0.25, 2: 0.45\n"
                 "  set Displacement = 0: 0, *, *; 2: *, 0, *; 3: *, 0, *; 4: *, *, 0; 5: *, *, 0\n"
                 "  set Traction = 1: -0.5, 0, 0\n";
  c.exact = [=](const dealii::Point<3>& p, const unsigned int k) {
    if (k != 0)
      return 0.;
    return p[0] < 0 ? s / M1 * (p[0] - x0) : s / M1 * (0 - x0) + s / M2 * p[0];
  };
  // sigma = diag(s, lambda e, lambda e) with e = s / M: von Mises |s - lambda e| = |s| 2 mu / M.
  c.von_mises = [=](dealii::types::material_id m) {
    return m == 1 ? std::abs(s) * 2 * mu(3, 0.25) / M1 : std::abs(s) * 2 * mu(0.5, 0.45) / M2;
  };
  c.compliance = s * c.exact(dealii::Point<3>(0.5, 0, 0), 0) * 0.25;
  return c;
}

// The confined bar under a body force b = 2 along x and traction t = 0.1 on x+: sigma_xx(x) =
// t + b (0.5 - x), so u_x is piecewise quadratic, which P2 (Q2) reproduces exactly.
Case confined_body_force(const bool hexes) {
  const double b = 2, t = 0.1;
  const auto M = [](double E, double nu) { return E * (1 - nu) / ((1 + nu) * (1 - 2 * nu)); };
  const double M1 = M(3, 0.25), M2 = M(0.5, 0.45);
  // integral of sigma from x0 to x
  const auto S = [=](double x) {
    return t * (x - x0) + b * (0.5 * (x - x0) - (x * x - x0 * x0) / 2);
  };
  Case c;
  c.name = std::string("confined with body force, ") + (hexes ? "hexes" : "tets") + " degree 2";
  c.hexes = hexes;
  c.degree = 2;
  c.parameters = "  set Young's modulus = 1: 3, 2: 0.5\n"
                 "  set Poisson's ratio = 1: 0.25, 2: 0.45\n"
                 "  set Body force = 2, 0, 0\n"
                 "  set Displacement = 0: 0, *, *; 2: *, 0, *; 3: *, 0, *; 4: *, *, 0; 5: *, *, 0\n"
                 "  set Traction = 1: 0.1, 0, 0\n";
  c.exact = [=](const dealii::Point<3>& p, const unsigned int k) {
    if (k != 0)
      return 0.;
    return p[0] < 0 ? S(p[0]) / M1 : S(0) / M1 + (S(p[0]) - S(0)) / M2;
  };
  return c;
}

} // namespace

TEST(ElasticityBar, UniaxialTensionTetsP1) {
  check(uniaxial(false, 1));
}
TEST(ElasticityBar, UniaxialTensionTetsP2) {
  check(uniaxial(false, 2));
}
TEST(ElasticityBar, UniaxialTensionHexesQ1) {
  check(uniaxial(true, 1));
}
TEST(ElasticityBar, ConfinedCompressionTetsP1) {
  check(confined(false));
}
TEST(ElasticityBar, ConfinedCompressionHexesQ1) {
  check(confined(true));
}
TEST(ElasticityBar, BodyForceTetsP2) {
  check(confined_body_force(false));
}
TEST(ElasticityBar, BodyForceHexesQ2) {
  check(confined_body_force(true));
}

TEST(Elasticity, TractionJumpsFlagAMismatchedInterface) {
  // Uniaxial tension (the rollers of the exact case above) with nu / E different in the two
  // halves: the lateral contractions differ, the interface carries shear tractions the P1
  // solution cannot balance exactly, and the indicators are largest next to the interface.
  dealii::Triangulation<3> tria;
  test_meshes::mesh_volume(test_meshes::two_halves(8, 4, 4, 0.125), false, tria);
  dealii::ParameterHandler prm;
  ElasticitySettings<3>::declare_parameters(prm);
  parse_parameter_string(prm, "subsection Elasticity\n"
                              "  set Young's modulus = 1: 1, 2: 10\n"
                              "  set Poisson's ratio = 1: 0.45, 2: 0.1\n"
                              "  set Displacement = 0: 0, *, *; 2: *, 0, *; 4: *, *, 0\n"
                              "  set Traction = 1: 0.3, 0, 0\n"
                              "end\n");
  ElasticitySettings<3> settings;
  settings.parse_parameters(prm);
  Elasticity<3> elasticity(tria, settings);
  elasticity.run();
  const auto eta = elasticity.traction_jump_indicators();
  double near = 0, far = 0;
  for (const auto& cell : tria.active_cell_iterators())
    (std::abs(cell->center()[0]) < 0.125 ? near : far) = std::max(
        std::abs(cell->center()[0]) < 0.125 ? near : far, double(eta[cell->active_cell_index()]));
  EXPECT_GT(near, 1e-4);
  EXPECT_GT(near, far);
  // Energy = work of the loads for zero prescribed displacements: positive.
  EXPECT_GT(elasticity.compliance(), 0);
}

TEST(Elasticity, InvalidPoissonsRatioIsAnError) {
  dealii::Triangulation<3> tria;
  test_meshes::mesh_volume(test_meshes::two_halves(4, 2, 2, 0.25), false, tria);
  ElasticitySettings<3> settings;
  settings.youngs_modulus = MaterialTable::parse("Young's modulus", "*: 1");
  settings.poissons_ratio = MaterialTable::parse("Poisson's ratio", "1: 0.3, 2: 0.5");
  settings.displacement[0] = {make_function<3>("0, 0, 0", 3, "Displacement"),
                              dealii::ComponentMask(3, true)};
  try {
    Elasticity<3> e(tria, settings);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("label 2"), std::string::npos) << e.what();
  }
}
