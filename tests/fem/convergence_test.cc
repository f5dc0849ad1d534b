// End-to-end convergence of image -> labelmesh -> P1 on the nested-spheres benchmark
// (fem/nested_spheres.h): -div(k grad u) = 1, core k1 = 1 and shell k2 = k2/k1, exact radial
// solution, errors on each cell against the branch of its material.
//  * From soft segmentations (exact volume fractions), P1 on labelmesh tets must converge
//    optimally: L2 rate >= 1.8 and H1 rate >= 0.9 on each of the refinements 16^3 -> 32^3 and
//    32^3 -> 64^3.
//  * From binary label maps, labelmesh's P1 errors at 64^3 must be no larger than those of Q1 on
//    the voxel staircase hex mesh of the same image.
#include "fem/mesh.h"
#include "fem/nested_spheres.h"

#include <deal.II/base/mpi.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <sstream>

using namespace labelmesh;
using namespace labelmesh::fem;

namespace {

SolverSettings amg() {
  SolverSettings s;
  s.kind = SolverKind::cg_amg;
  s.tolerance = 1e-10;
  return s;
}

NestedSpheres problem(const double ratio) {
  NestedSpheres p;
  p.k_core = 1;
  p.k_shell = ratio;
  return p;
}

std::string ratio_name(const ::testing::TestParamInfo<double>& info) {
  return info.param == 10 ? "ShellTenTimesCore" : "ShellTenthOfCore";
}

} // namespace

class SoftSegmentation : public ::testing::TestWithParam<double> {};

TEST_P(SoftSegmentation, P1OnLabelmeshTetsConvergesOptimally) {
  const double ratio = GetParam();
  const unsigned int ns[] = {16, 32, 64};
  double l2[3], h1[3];
  std::ostringstream table;
  table << "soft segmentation, labelmesh P1, k2/k1 = " << ratio << "\n"
        << "   n     DoFs        L2   rate        H1   rate  L2@iface H1@iface\n";
  for (int i = 0; i < 3; ++i) {
    const auto tria =
        nested_spheres_triangulation(ns[i], ImageForm::soft, MeshKind::labelmesh, MPI_COMM_SELF);
    const SphereResult r = solve_nested_spheres(*tria, problem(ratio), 1, amg());
    l2[i] = r.l2;
    h1[i] = r.h1;
    char line[200];
    std::snprintf(line, sizeof line, "%4u %8u %9.3e %6s %9.3e %6s %8.2f %8.2f\n", ns[i],
                  unsigned(r.n_dofs), r.l2,
                  i ? std::to_string(std::log2(l2[i - 1] / l2[i])).substr(0, 4).c_str() : "-", r.h1,
                  i ? std::to_string(std::log2(h1[i - 1] / h1[i])).substr(0, 4).c_str() : "-",
                  r.l2_share_interface, r.h1_share_interface);
    table << line;
  }
  std::cout << table.str();
  for (int i = 1; i < 3; ++i) {
    EXPECT_GE(std::log2(l2[i - 1] / l2[i]), 1.8)
        << "L2 rate " << ns[i - 1] << "^3 -> " << ns[i] << "^3";
    EXPECT_GE(std::log2(h1[i - 1] / h1[i]), 0.9)
        << "H1 rate " << ns[i - 1] << "^3 -> " << ns[i] << "^3";
  }
}

INSTANTIATE_TEST_SUITE_P(CoefficientRatio, SoftSegmentation, ::testing::Values(10.0, 0.1),
                         ratio_name);

class BinaryLabelMap : public ::testing::TestWithParam<double> {};

TEST_P(BinaryLabelMap, LabelmeshP1NoWorseThanStaircaseQ1At64) {
  const double ratio = GetParam();
  const auto tets =
      nested_spheres_triangulation(64, ImageForm::binary, MeshKind::labelmesh, MPI_COMM_SELF);
  const SphereResult t = solve_nested_spheres(*tets, problem(ratio), 1, amg());
  const auto hexes =
      nested_spheres_triangulation(64, ImageForm::binary, MeshKind::staircase, MPI_COMM_SELF);
  const SphereResult s = solve_nested_spheres(*hexes, problem(ratio), 1, amg());
  std::cout << "binary 64^3, k2/k1 = " << ratio << ": labelmesh P1 " << t.n_dofs << " DoFs, L2 "
            << t.l2 << ", H1 " << t.h1 << "; staircase Q1 " << s.n_dofs << " DoFs, L2 " << s.l2
            << ", H1 " << s.h1 << std::endl;
  EXPECT_LE(t.l2, s.l2);
  EXPECT_LE(t.h1, s.h1);
}

INSTANTIATE_TEST_SUITE_P(CoefficientRatio, BinaryLabelMap, ::testing::Values(10.0, 0.1),
                         ratio_name);
