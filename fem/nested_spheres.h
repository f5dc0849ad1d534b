// The nested-spheres benchmark with an exact solution: the end-to-end convergence test of the
// image -> mesh -> FE pipeline (examples/convergence.cc explains and prints it, tests/fem checks
// it).
//
// Geometry (mesher/volume/phantoms.h): core 1 for r < a = 0.25, shell 2 for a < r < R = 0.40,
// background 0 (not meshed), sampled on n^3 voxels of the unit box [-0.5, 0.5]^3, either as a
// binary label map or as a soft segmentation (exact per-voxel volume fractions).
//
// Problem: -div(k grad u) = 1, k = k1 in the core and k2 in the shell, u = 0 on r = R.
// In spherical symmetry -(1/r^2)(r^2 k u')' = 1, so k r^2 u' = -r^3/3 + C. Regularity at r = 0
// gives C = 0 in the core; flux continuity k1 u'(a-) = k2 u'(a+) gives C = 0 in the shell too, so
// k u' = -r/3 everywhere and, with u(R) = 0 and u continuous at r = a,
//   shell  u2(r) = (R^2 - r^2) / (6 k2),
//   core   u1(r) = (a^2 - r^2) / (6 k1) + (R^2 - a^2) / (6 k2),
//   grad u = -x / (3 k) on both.
// Each branch is a polynomial defined everywhere: a mesh cell of material m is measured against
// branch m wherever it lies (the mesh's interface is only an approximation of r = a), and the
// Dirichlet data on the meshed outer surface (a polyhedron near r = R) is u2 at each boundary
// DoF's own radius: the smooth extension of the exact solution, so no boundary error is added.
#pragma once

#include "fem/linear_problem.h"
#include "fem/parameters.h"
#include "fem/remeshing_loop.h"

#include <deal.II/grid/tria.h>

#include <memory>
#include <string>

namespace labelmesh::fem {

struct NestedSpheres {
  double r_core = 0.25, r_shell = 0.40;
  double k_core = 1, k_shell = 10;

  double value(double r, dealii::types::material_id m) const;
  // The exact solution by material (1: core, 2: shell), for LinearProblem::error.
  PiecewiseSolution<3> exact() const;
};

enum class ImageForm { soft, binary };
enum class MeshKind {
  labelmesh,     // tetrahedra from make_tet_mesh with default parameters
  labelmesh_hex, // hexahedra from make_hex_mesh (pillowed and optimized)
  staircase      // one hexahedron per voxel of labels 1 and 2 (voxel_hex_mesh)
};

std::string to_string(ImageForm form);
std::string to_string(MeshKind kind);

// The triangulation of the n^3 nested-spheres image in the given form, meshed by labelmesh or as
// a staircase, on the ranks of comm (fem/mesh.h: make_triangulation). improve runs labelmesh's
// tet improvement stage on the labelmesh tetrahedra (not part of the benchmark's default);
// labelmesh hexahedra always get the hex improvement (pillowing, flow, Jacobian optimization)
// that makes them FE-quality.
std::unique_ptr<dealii::Triangulation<3>>
nested_spheres_triangulation(unsigned int n, ImageForm form, MeshKind kind, const MPI_Comm comm,
                             const NestedSpheres& geometry = {}, bool improve = false);

struct SphereResult {
  std::size_t n_cells = 0;
  dealii::types::global_dof_index n_dofs = 0;
  double l2 = 0, h1 = 0;
  // Shares of the squared errors in the cells at the material interface (cells with a vertex on
  // a cell of the other material) and in the cells touching the outer boundary.
  double l2_share_interface = 0, h1_share_interface = 0;
  double l2_share_boundary = 0, h1_share_boundary = 0;
  SolveReport solve;
  double seconds = 0; // setup, assembly, solve and errors
};

// Solves the nested-spheres problem on tria (from nested_spheres_triangulation) with the given
// degree and solver, and measures the errors against the exact solution. With an output name,
// also writes the solution with the per-cell errors and Kelly indicators (VTU/PVTU).
SphereResult solve_nested_spheres(const dealii::Triangulation<3>& tria,
                                  const NestedSpheres& problem, unsigned int degree,
                                  const SolverSettings& solver, const std::string& output = "");

// One cycle of an adaptive study of the nested spheres (the remeshing loop's or deal.II's own
// refinement's): solve with P1/Q1 and CG + AMG, the flux-jump estimator (or, with kelly, the
// Kelly indicator, as deal.II's tutorials refine), and the L2 and H1 errors.
CycleOutput solve_nested_spheres_cycle(const dealii::Triangulation<3>& tria,
                                       const NestedSpheres& problem, bool kelly = false);

} // namespace labelmesh::fem
