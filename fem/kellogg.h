// Kellogg's checkerboard problem (R. B. Kellogg, "On the Poisson equation with intersecting
// interfaces", 1975), the standard benchmark of adaptive finite elements (Morin, Nochetto and
// Siebert, SIAM J. Numer. Anal. 38, 2000), extruded along z:
//
//   -div(k grad u) = 0  in [-1, 1]^2 x [0, L],   k = R in quadrants 1 and 3, 1 in 2 and 4,
//   u = r^gamma mu(theta)  (cylindrical coordinates about the z axis) on the four sides,
//   k du/dn = 0 on z = 0 and z = L (u does not depend on z),
//
// with, for theta in quadrant q (q = 1: [0, pi/2), ..., 4: [3 pi/2, 2 pi)),
//   mu_1 = cos((pi/2 - sigma) gamma) cos((theta - pi/2 + rho) gamma)
//   mu_2 = cos(rho gamma)            cos((theta - pi + sigma) gamma)
//   mu_3 = cos(sigma gamma)          cos((theta - pi - rho) gamma)
//   mu_4 = cos((pi/2 - rho) gamma)   cos((theta - 3 pi/2 - sigma) gamma).
// u is continuous and k du/dn is continuous across the four half-planes where the quadrants
// meet exactly when (gamma, R, rho, sigma) solve Kellogg's transmission conditions; check() says
// whether they do. u is in H^(1+gamma-eps) only: the z axis is a singular edge, and with gamma =
// 0.1 the gradient blows up like r^-0.9 there. Uniform refinement converges in H1 like
// h^gamma; adaptive refinement gathers elements at the axis.
//
// The label map of the quadrants (label q for quadrant q, z along the third axis) is what the
// mesher sees: the interfaces are the planes x = 0 and y = 0, at voxel faces.
#pragma once

#include "fem/linear_problem.h"
#include "fem/parameters.h"
#include "mesher/volume/label_volume.h"

#include <deal.II/base/function.h>
#include <deal.II/base/parameter_handler.h>

#include <memory>

namespace labelmesh::fem {

struct Kellogg {
  // Morin, Nochetto and Siebert's parameter set (gamma = 0.1).
  double gamma = 0.1;
  double R = 161.4476387975881;
  double rho = 0.7853981633974483; // pi / 4
  double sigma = -14.92256510455152;

  // The quadrant (1..4) of the point (x, y): the label of the image there.
  static unsigned int quadrant(double x, double y);

  // u and grad u of the branch of quadrant q, extended smoothly (theta taken within pi of the
  // quadrant's centre), at a point off the z axis; 0 on it.
  double value(double x, double y, unsigned int q) const;
  dealii::Tensor<1, 3> gradient(double x, double y, unsigned int q) const;

  // The largest relative defect of continuity of u and of k du/dtheta across the four
  // half-planes (about 1e-10 for the published sets, O(1) for parameters that are not a
  // solution).
  double transmission_defect() const;
  // Throws Error if transmission_defect() > 1e-6: those parameters solve no Kellogg problem.
  void check() const;

  // k by label: R for labels 1 and 3, 1 for 2 and 4.
  MaterialTable conductivity() const;
  // The exact solution by material (label = quadrant), for LinearProblem::error.
  PiecewiseSolution<3> exact() const;
  // u at any point (by the quadrant it is in), as Dirichlet data.
  std::shared_ptr<const dealii::Function<3>> boundary_values() const;

  // The energy error ||k^(1/2) grad(u - u_h)|| of a conforming u_h (tets, or hexes with hanging
  // nodes; any degree), without quadrature of the singular gradient. In each quadrant u is
  // harmonic, so by Green's identity
  //   ||u - u_h||_E^2 = sum_m int_(boundary of Omega_m) k (u - 2 u_h) du/dn + ||u_h||_E^2,
  // and across the interfaces the boundary terms cancel (u, u_h and k du/dn are continuous), as
  // they vanish on the faces z = const (du/dz = 0): what is left is an integral over the four
  // sides, where u is smooth (r >= 1), and the discrete energy. That is exact for a mesh whose
  // interfaces lie on x = 0 and y = 0 (labelmesh's meshes of kellogg_image, to the improvement's
  // moves of interface vertices). A quadrature of |grad(u - u_h)|^2 is not: with gamma = 0.1,
  // |grad u|^2 ~ r^-1.8 at the axis, and no Gauss rule of practical size integrates it to a
  // percent in the elements there.
  double energy_error(const LinearProblem<3>& problem) const;

  // Subsection "Kellogg": Gamma, R, Rho, Sigma.
  static void declare_parameters(dealii::ParameterHandler& prm);
  void parse_parameters(dealii::ParameterHandler& prm);
};

// The label map of the four quadrants: cubic voxels of width h = 2 / n (n even), n + 1 across x
// and y and round(length / h) + 1 along z, so that the voxel centres span n voxels (a multiple
// of the leaf widths: no strips of smaller leaves along the far faces) and the quadrants meet at
// voxel faces. The image box, which the mesh fills, is [-1, 1 + h]^2 x [0, length + h].
LabelVolume<3> kellogg_image(unsigned int n, double length);

} // namespace labelmesh::fem
