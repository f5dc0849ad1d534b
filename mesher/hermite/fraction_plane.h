// Interface planes from volume fractions (PLIC, Scardovelli & Zaleski 2000).
//
// A voxel with a fraction f strictly between 0 and 1 of material A holds the A|B interface. If
// the interface is a plane with unit normal n (from A towards B), f fixes its signed offset d
// from the voxel centre: A = {x : n.(x - c) < d}. Linear interpolation of fractions between
// voxel centres is only first-order accurate (off by up to ~0.1 voxel for a flat interface),
// while the plane through the offset is exact for planes and second order for curved
// interfaces: what the FE convergence on soft segmentations needs.
#pragma once

#include "mesher/core/types.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace labelmesh {

// Volume fraction of the unit box [0,1]^dim below the plane m.u = alpha, for m_i >= 0 with
// sum 1: the distribution function of a sum of uniform variables, by inclusion-exclusion.
template <int dim>
double unit_box_fraction_below(const std::array<double, dim>& m, double alpha) {
  if (alpha <= 0)
    return 0;
  if (alpha >= 1)
    return 1;
  // Symmetry keeps the cancellation in the inclusion-exclusion sum small.
  if (alpha > 0.5)
    return 1 - unit_box_fraction_below<dim>(m, 1 - alpha);
  double sum = 0, product = 1, factorial = 1;
  for (int i = 0; i < dim; ++i) {
    product *= m[i];
    factorial *= i + 1;
  }
  for (unsigned int subset = 0; subset < (1u << dim); ++subset) {
    double shift = 0;
    int sign = 1;
    for (int i = 0; i < dim; ++i)
      if (subset & (1u << i)) {
        shift += m[i];
        sign = -sign;
      }
    const double r = alpha - shift;
    if (r > 0)
      sum += sign * std::pow(r, dim);
  }
  return std::clamp(sum / (factorial * product), 0.0, 1.0);
}

// Signed offset d of the plane with unit normal n that leaves the fraction `fraction` of the
// box with edge lengths `spacing` on its side {n.(x - c) < d}.
template <int dim>
double plane_offset_from_fraction(double fraction, const Point<dim>& n,
                                  const std::array<double, dim>& spacing) {
  // Normalised, in the box reflected so that every component is >= 0. Components are kept
  // away from 0 so that the inclusion-exclusion sum stays well conditioned; the offset this
  // changes is far below a thousandth of a voxel.
  std::array<double, dim> m;
  double largest = 0;
  for (int i = 0; i < dim; ++i)
    largest = std::max(largest, std::abs(n[i]) * spacing[i]);
  double total = 0;
  for (int i = 0; i < dim; ++i) {
    m[i] = std::max(std::abs(n[i]) * spacing[i], 1e-3 * largest);
    total += m[i];
  }
  for (int i = 0; i < dim; ++i)
    m[i] /= total;
  double lo = 0, hi = 1;
  for (int iteration = 0; iteration < 60; ++iteration) {
    const double mid = 0.5 * (lo + hi);
    (unit_box_fraction_below<dim>(m, mid) < fraction ? lo : hi) = mid;
  }
  // n.(x - c) = total * (m.u - 1/2) for u in the reflected unit box.
  return total * (0.5 * (lo + hi) - 0.5);
}

} // namespace labelmesh
