// Where an interface crosses a leaf edge, and its normal there (seed paper, 4.1): the Hermite
// data of one material change edge, shared by the uniform lattice and the adaptive octree.
#pragma once

#include "mesher/hermite/fraction_plane.h"
#include "mesher/hermite/material_field.h"

#include <algorithm>

namespace labelmesh {

// Where the A|B interface crosses the segment between the neighbouring voxel centres v (in A)
// and w = v + e_axis (in B), as a fraction of the segment: each voxel with a partial pair
// fraction contributes the crossing of its PLIC plane (normal from the field gradient g),
// weighted by how squarely that plane cuts the segment. Without one, the linear interpolation
// `fallback` stands.
template <int dim>
inline double crossing_from_fraction_planes(const MaterialField<dim>& field,
                                            const std::array<std::ptrdiff_t, dim>& v,
                                            const std::array<std::ptrdiff_t, dim>& w, int axis,
                                            Label a, Label b, const Point<dim>& gv,
                                            const Point<dim>& gw, double fallback) {
  const auto& spacing = field.volume().spacing;
  const double h = spacing[axis];
  double weighted = 0, weights = 0;
  const auto add = [&](const std::array<std::ptrdiff_t, dim>& voxel, const Point<dim>& g,
                       bool from_start) {
    const double f = field.pair_fraction(voxel, a, b);
    const double length = g.norm();
    if (!(f > 1e-6 && f < 1 - 1e-6) || length <= 0)
      return;
    const Point<dim> n = -g / length; // from A towards B
    const double cosine = n[axis];
    if (cosine < 0.2)
      return; // the plane runs almost along the segment: its crossing is ill-conditioned
    const double d = plane_offset_from_fraction<dim>(f, n, spacing);
    // Crossing of n.(x - c) = d with the segment, measured from v.
    const double t = from_start ? d / (cosine * h) : 1 + d / (cosine * h);
    weighted += cosine * std::clamp(t, 0.0, 1.0);
    weights += cosine;
  };
  add(v, gv, true);
  add(w, gw, false);
  return weights > 0 ? weighted / weights : fallback;
}

// Interface crossing on the leaf edge from voxel `from` to `from + steps * e_axis`: the first
// sign change of f_AB along the voxels of the edge, linearly interpolated, and the normal there.
template <int dim>
inline void locate_interface(const MaterialField<dim>& field, std::array<std::ptrdiff_t, dim> from,
                             int axis, std::ptrdiff_t steps, Label a, Label b, bool midpoint,
                             Point<dim>& position, Point<dim>& normal) {
  const auto& volume = field.volume();
  double f0, f1;
  Point<dim> g0, g1;
  // Soft segmentations: the sign change is searched on the given fractions (where the labels,
  // their argmax, change), smoothing only steadies the normals.
  const bool fractions = volume.has_fractions();
  field.value_and_gradient(from, a, b, f0, g0);
  if (fractions)
    f0 = field.raw_value(from, a, b);
  double t = -1;
  std::array<std::ptrdiff_t, dim> v = from;
  for (std::ptrdiff_t s = 0; s < steps; ++s) {
    std::array<std::ptrdiff_t, dim> w = v;
    ++w[axis];
    field.value_and_gradient(w, a, b, f1, g1);
    if (fractions)
      f1 = field.raw_value(w, a, b);
    // (Fractions: argmax ties, such as a voxel split in halves, carry f_AB = 0 on the A side.)
    if ((f0 > 0 || (fractions && f0 >= 0 && f0 > f1)) && f1 <= 0) {
      double local = f0 / (f0 - f1);
      if (fractions)
        local = crossing_from_fraction_planes<dim>(field, v, w, axis, a, b, g0, g1, local);
      t = (double(s) + std::clamp(local, 0.0, 1.0)) / double(steps);
      normal = -((1 - local) * g0 + local * g1);
      break;
    }
    v = w;
    f0 = f1;
    g0 = g1;
  }
  if (t < 0) {
    // No sign change of the smoothed field (thin sheets, noise): the middle of the edge, with
    // the normal along the edge.
    t = 0.5;
    normal = Point<dim>::Zero();
  }
  if (midpoint)
    t = 0.5;
  // Keep crossings off the end points: a crossing at a grid point would give flat elements.
  t = std::clamp(t, 0.02, 0.98);
  for (int d = 0; d < dim; ++d)
    position[d] = double(from[d]) * volume.spacing[d];
  position[axis] += t * double(steps) * volume.spacing[axis];
  const double length = normal.norm();
  if (length > 1e-12)
    normal /= length;
  else {
    normal = Point<dim>::Zero();
    normal[axis] = 1;
  }
}

} // namespace labelmesh
