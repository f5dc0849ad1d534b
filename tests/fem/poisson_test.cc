// Parameters (material tables, boundary data, .prm files) and the Poisson problem on meshes
// where P1/Q1 reproduce the exact solution: a two-material box with a piecewise linear solution,
// Dirichlet and Neumann data, on labelmesh tets and on voxel hexes, degree 1 and 2.
#include "fem/elasticity.h"
#include "fem/mesh.h"
#include "fem/parameters.h"
#include "fem/poisson.h"
#include "tests/fem/fem_test_meshes.h"

#include <deal.II/base/parameter_handler.h>
#include <deal.II/grid/tria.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

using namespace labelmesh;
using namespace labelmesh::fem;

namespace {

// Expects f() to throw labelmesh::Error whose one-line message contains every given piece.
template <typename F>
void expect_error(F&& f, const std::vector<std::string>& pieces) {
  try {
    f();
    ADD_FAILURE() << "no labelmesh::Error thrown";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    for (const auto& p : pieces)
      EXPECT_NE(what.find(p), std::string::npos) << "'" << p << "' not in: " << what;
  }
}

} // namespace

TEST(MaterialTable, ParsesLabelsAndFallback) {
  const auto t = MaterialTable::parse("Conductivity", "1: 1.5, 2: 10,*: 0.25");
  EXPECT_DOUBLE_EQ(t(1), 1.5);
  EXPECT_DOUBLE_EQ(t(2), 10);
  EXPECT_DOUBLE_EQ(t(7), 0.25);
  const auto u = MaterialTable::parse("Conductivity", "3: 2e-3");
  EXPECT_TRUE(u.has(3));
  EXPECT_FALSE(u.has(4));
}

TEST(MaterialTable, MissingLabelIsAOneLineError) {
  const auto t = MaterialTable::parse("Young's modulus", "1: 1e3");
  expect_error([&] { t(7); }, {"Young's modulus", "label 7"});
}

TEST(MaterialTable, BadEntriesAreErrors) {
  expect_error([] { MaterialTable::parse("Conductivity", "1 1.0"); }, {"Conductivity", "1 1.0"});
  expect_error([] { MaterialTable::parse("Conductivity", "a: 1.0"); }, {"'a'"});
  expect_error([] { MaterialTable::parse("Conductivity", "1: abc"); }, {"abc"});
  expect_error([] { MaterialTable::parse("Conductivity", "1: 1, 1: 2"); }, {"twice"});
}

TEST(BoundaryData, ScalarVectorAndFreeComponents) {
  const auto s = parse_boundary_data("Dirichlet", "0: x + y; 6: if(x > 0, 1, 2)", 1);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s.at(6).expressions[0], "if(x > 0, 1, 2)");
  const auto f = make_function<3>(s.at(6).expressions, "Dirichlet");
  EXPECT_DOUBLE_EQ(f->value(dealii::Point<3>(1, 0, 0)), 1);
  EXPECT_DOUBLE_EQ(f->value(dealii::Point<3>(-1, 0, 0)), 2);

  const auto v = parse_boundary_data("Displacement", "0: 0, *, *; 4: 0.1*x, 0, sin(pi*z)", 3);
  EXPECT_EQ(v.at(0).mask(), dealii::ComponentMask(std::vector<bool>{true, false, false}));
  EXPECT_EQ(v.at(4).mask(), dealii::ComponentMask(3, true));

  expect_error([] { parse_boundary_data("Traction", "5: 0, 0", 3); }, {"Traction", "expected 3"});
  expect_error([] { parse_boundary_data("Dirichlet", "0: x +* y", 1); }, {"Dirichlet", "x +* y"});
  expect_error([] { parse_boundary_data("Dirichlet", "0 x", 1); }, {"Dirichlet"});
}

TEST(ParameterFiles, ShippedPoissonAndElasticityFilesParse) {
  for (const std::string name : {"poisson", "elasticity"}) {
    dealii::ParameterHandler prm;
    ParameterTable table; // the mesher's entries, declared in prm
    MeshSettings mesh;
    mesh.add_parameters(table);
    declare_parameter_table(table, prm);
    if (name == "poisson")
      PoissonSettings<3>::declare_parameters(prm);
    else
      ElasticitySettings<3>::declare_parameters(prm);
    prm.enter_subsection("Output");
    prm.declare_entry("File", "", dealii::Patterns::Anything());
    prm.leave_subsection();
    ASSERT_NO_THROW(parse_parameter_file(prm, LABELMESH_SOURCE_DIR "/parameters/" + name + ".prm"));
    mesh.resolve_input(LABELMESH_SOURCE_DIR);
    EXPECT_TRUE(std::filesystem::exists(mesh.input)) << mesh.input;
    if (name == "poisson") {
      PoissonSettings<3> s;
      EXPECT_NO_THROW(s.parse_parameters(prm));
    } else {
      ElasticitySettings<3> s;
      EXPECT_NO_THROW(s.parse_parameters(prm));
    }
  }
  dealii::ParameterHandler prm;
  PoissonSettings<3>::declare_parameters(prm);
  expect_error([&] { parse_parameter_string(prm, "subsection Poisson\n set Nonsense = 1\nend\n"); },
               {"Nonsense"});
}

// k = 1 for x < 0 and 4 for x > 0; u = x + 2y for x < 0 and x/4 + 2y for x > 0: k du/dx = 1 is
// continuous across the interface x = 0. Dirichlet on the x faces (ids 0, 1), Neumann
// k du/dn = +-2k on the y faces (ids 2, 3), natural k du/dn = 0 on the z faces.
class PoissonExactness : public ::testing::TestWithParam<std::tuple<bool, unsigned int>> {};

TEST_P(PoissonExactness, PiecewiseLinearAcrossTheInterface) {
  const auto [hexes, degree] = GetParam();
  dealii::Triangulation<3> tria;
  test_meshes::mesh_volume(test_meshes::two_halves(8, 4, 4, 0.125), hexes, tria);

  dealii::ParameterHandler prm;
  PoissonSettings<3>::declare_parameters(prm);
  parse_parameter_string(prm, "subsection Poisson\n"
                              "  set Degree = " +
                                  std::to_string(degree) +
                                  "\n"
                                  "  set Conductivity = 1: 1, 2: 4\n"
                                  "  set Dirichlet = 0: x + 2*y; 1: x/4 + 2*y\n"
                                  "  set Neumann = 2: if(x < 0, -2, -8); 3: if(x < 0, 2, 8)\n"
                                  "end\n"
                                  "subsection Solver\n  set Tolerance = 1e-12\nend\n");
  PoissonSettings<3> settings;
  settings.parse_parameters(prm);
  Poisson<3> poisson(tria, settings);
  EXPECT_EQ(poisson.simplex(), !hexes);
  const SolveReport report = poisson.run();
  EXPECT_LT(report.relative_residual, 1e-11);

  double max_error = 0;
  for (const auto& v : poisson.gather_nodal_values()) {
    const double x = v.point[0], y = v.point[1];
    const double exact = (x < 0 ? x : x / 4) + 2 * y;
    max_error = std::max(max_error, std::abs(v.value - exact));
  }
  EXPECT_LT(max_error, 1e-9) << (hexes ? "hexes" : "tets") << ", degree " << degree;
}

// The residual estimator is zero where u_h is exact (the flux k du/dn continuous, the Neumann
// data met), also across the hanging nodes of a hex mesh refined on one side of the interface
// and partly across it, and positive where the Neumann data is not met.
TEST(FluxJumpIndicators, VanishForTheExactSolutionAcrossHangingNodes) {
  for (const bool refined : {false, true}) {
    dealii::Triangulation<3> tria;
    test_meshes::mesh_volume(test_meshes::two_halves(8, 4, 4, 0.125), true, tria);
    if (refined) {
      for (const auto& cell : tria.active_cell_iterators())
        if (cell->center()[0] < 0.2 && cell->center()[1] < 0)
          cell->set_refine_flag();
      tria.execute_coarsening_and_refinement();
    }
    for (const bool exact : {true, false}) {
      dealii::ParameterHandler prm;
      PoissonSettings<3>::declare_parameters(prm);
      parse_parameter_string(prm, std::string("subsection Poisson\n"
                                              "  set Conductivity = 1: 1, 2: 4\n"
                                              "  set Dirichlet = 0: x + 2*y; 1: x/4 + 2*y\n"
                                              "  set Neumann = 2: if(x < 0, -2, -8); 3: ") +
                                      (exact ? "if(x < 0, 2, 8)" : "0") +
                                      "\n"
                                      "end\n"
                                      "subsection Solver\n  set Tolerance = 1e-12\nend\n");
      PoissonSettings<3> settings;
      settings.parse_parameters(prm);
      Poisson<3> poisson(tria, settings);
      poisson.run();
      const auto eta = poisson.flux_jump_indicators();
      if (exact)
        EXPECT_LT(eta.linfty_norm(), 1e-7) << (refined ? "hanging nodes" : "conforming");
      else
        EXPECT_GT(eta.l2_norm(), 0.1) << (refined ? "hanging nodes" : "conforming");
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Meshes, PoissonExactness,
                         ::testing::Combine(::testing::Bool(), ::testing::Values(1u, 2u)),
                         [](const auto& info) {
                           return std::string(std::get<0>(info.param) ? "Hexes" : "Tets") +
                                  "_Degree" + std::to_string(std::get<1>(info.param));
                         });

TEST(Poisson, LabelWithoutConductivityIsAOneLineError) {
  dealii::Triangulation<3> tria;
  test_meshes::mesh_volume(test_meshes::two_halves(4, 2, 2, 0.25), false, tria);
  PoissonSettings<3> settings;
  settings.conductivity = MaterialTable::parse("Conductivity", "1: 1");
  settings.dirichlet[0] = make_function<3>("0", 1, "Dirichlet");
  expect_error([&] { Poisson<3>(tria, settings); }, {"Conductivity", "label 2"});
}

TEST(Poisson, BoundaryIdNotOnTheMeshIsAnError) {
  dealii::Triangulation<3> tria;
  test_meshes::mesh_volume(test_meshes::two_halves(4, 2, 2, 0.25), false, tria);
  PoissonSettings<3> settings;
  settings.conductivity = MaterialTable::parse("Conductivity", "*: 1");
  settings.dirichlet[6] = make_function<3>("0", 1, "Dirichlet");
  expect_error([&] { Poisson<3>(tria, settings); }, {"Dirichlet", "boundary id 6"});
}
