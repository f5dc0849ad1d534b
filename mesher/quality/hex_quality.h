// Shape figures of quadrilaterals and hexahedra (seed paper, 5.2), as used by the validity repair,
// the quality report, the improvement steps and the tests.
//
// A cell's trilinear (bilinear) map from the reference cube has the Jacobian matrix J(xi); at a
// corner its columns are the cell's edge vectors from that corner along +xi_d, at the centre the
// averages of the parallel edges (Verdict's "principal axes"). At each of the 2^dim corners and
// the centre:
//   jacobian         det J (deal.II checks exactly these corner values for distorted cells)
//   scaled jacobian  det J / prod |J e_d|: 1 for a box, 0 flat, negative inverted (Verdict)
//   condition        |J|_F |J^-1|_F / dim: 1 for a cube, grows with distortion (the seed's
//                    (1/3)|J||J^-1|); for det J <= 0 it is reported as huge (1e30, as Verdict)
//   oddy             (|J^T J|_F^2 - |J|_F^4 / dim) / det(J)^(4/dim): 0 for a cube (Oddy et al.)
// The templates take any scalar type, so the optimizer can differentiate them automatically.
#pragma once

#include "mesher/elements/cube_mesh.h"
#include "mesher/quality/quality_summary.h"

#include <cmath>

namespace labelmesh {

inline constexpr double cube_metric_huge = 1e30;

template <int dim, typename T>
using CubePoints = std::array<Eigen::Matrix<T, dim, 1>, (1 << dim)>;

// J at corner `at` (0 .. 2^dim - 1, lexicographic) or at the centre (at == 2^dim).
template <int dim, typename T>
Eigen::Matrix<T, dim, dim> cube_jacobian(const CubePoints<dim, T>& x, int at) {
  Eigen::Matrix<T, dim, dim> j;
  constexpr int n = 1 << dim;
  for (int d = 0; d < dim; ++d) {
    const int bit = 1 << d;
    if (at < n)
      j.col(d) = x[at | bit] - x[at & ~bit];
    else {
      Eigen::Matrix<T, dim, 1> sum = x[bit] - x[0];
      for (int k = 1; k < n; ++k)
        if (!(k & bit) && k != 0)
          sum += x[k | bit] - x[k];
      j.col(d) = sum * T(2.0 / n);
    }
  }
  return j;
}

template <typename T, int dim>
T determinant_of(const Eigen::Matrix<T, dim, dim>& j) {
  if constexpr (dim == 2)
    return j(0, 0) * j(1, 1) - j(0, 1) * j(1, 0);
  else
    return j.col(0).dot(j.col(1).cross(j.col(2)));
}

// |adj J|_F^2 (|J^-1|_F = |adj J|_F / |det J|).
template <typename T, int dim>
T adjugate_norm2(const Eigen::Matrix<T, dim, dim>& j) {
  if constexpr (dim == 2)
    return j.squaredNorm();
  else
    return j.col(1).cross(j.col(2)).squaredNorm() + j.col(2).cross(j.col(0)).squaredNorm() +
           j.col(0).cross(j.col(1)).squaredNorm();
}

template <typename T, int dim>
T scaled_jacobian_of(const Eigen::Matrix<T, dim, dim>& j) {
  using std::sqrt;
  T lengths = T(1);
  for (int d = 0; d < dim; ++d)
    lengths *= sqrt(j.col(d).squaredNorm());
  return determinant_of<T, dim>(j) / lengths;
}

// Inverse condition number dim det J / (|J| |adj J|): 1 for a cube, 0 flat, negative inverted;
// smooth and bounded, which is what an optimizer wants.
template <typename T, int dim>
T inverse_condition_of(const Eigen::Matrix<T, dim, dim>& j) {
  using std::sqrt;
  return T(dim) * determinant_of<T, dim>(j) / sqrt(j.squaredNorm() * adjugate_norm2<T, dim>(j));
}

template <typename T, int dim>
T oddy_of(const Eigen::Matrix<T, dim, dim>& j) {
  using std::pow;
  const T det = determinant_of<T, dim>(j);
  const Eigen::Matrix<T, dim, dim> g = j.transpose() * j;
  const T f2 = j.squaredNorm();
  return (g.squaredNorm() - f2 * f2 / T(dim)) / pow(det, T(4.0 / dim));
}

struct CornerQuality {
  double jacobian, scaled_jacobian, condition, oddy;
};

template <int dim>
struct CubeQuality {
  std::array<CornerQuality, (1 << dim) + 1> at; // the corners, then the centre
  double volume;                                // area in 2D
  double min_jacobian, min_scaled_jacobian, max_condition, max_oddy;
};

template <int dim>
CubeQuality<dim> cube_quality(const CubePoints<dim, double>& x);

// The mean length of the cell's dim 2^(dim-1) edges: a length scale for searches and tolerances.
template <int dim>
double cube_mean_edge_length(const CubePoints<dim, double>& x) {
  double length = 0;
  for (int k = 0; k < (1 << dim); ++k)
    for (int d = 0; d < dim; ++d)
      if (!(k & (1 << d)))
        length += (x[k | (1 << d)] - x[k]).norm() / (dim << (dim - 1));
  return length;
}

// The cheap figures the repair and the optimizer steer by.
template <int dim>
double cube_min_jacobian(const CubePoints<dim, double>& x);
template <int dim>
double cube_min_scaled_jacobian(const CubePoints<dim, double>& x);

// Validity (stricter than the corners and the centre): det J at the 3^dim points {0, 1/2, 1}^dim
// of the reference cell, i.e. the corners, edge midpoints, face centres and the centre. These are
// the corner Jacobians (times 2^dim) of the cell's 2^dim children after one refinement with a flat
// manifold, whose vertices are the map at these points: a cell positive at all of them gives
// children that deal.II's distorted-cell check accepts. A cell can be positive at its corners and
// centre and still fold between them (its children then invert). Point a = sum_d a_d 3^d with
// xi_d = a_d / 2.
template <int dim>
inline constexpr int cube_subcell_points = dim == 2 ? 9 : 27;

template <int dim, typename T>
std::array<T, cube_subcell_points<dim>> cube_subcell_jacobians(const CubePoints<dim, T>& x) {
  // The map is linear along each axis, so column d of J is the same along axis d: the edge
  // vectors along d, interpolated (bilinearly in 3D) in the other coordinates at {0, 1/2, 1}.
  using Vector = Eigen::Matrix<T, dim, 1>;
  const T half(0.5);
  std::array<T, cube_subcell_points<dim>> det;
  if constexpr (dim == 2) {
    Vector c0[3], c1[3]; // c0[a1], c1[a0]
    c0[0] = x[1] - x[0];
    c0[2] = x[3] - x[2];
    c0[1] = (c0[0] + c0[2]) * half;
    c1[0] = x[2] - x[0];
    c1[2] = x[3] - x[1];
    c1[1] = (c1[0] + c1[2]) * half;
    for (int a1 = 0; a1 < 3; ++a1)
      for (int a0 = 0; a0 < 3; ++a0)
        det[a0 + 3 * a1] = c0[a1][0] * c1[a0][1] - c0[a1][1] * c1[a0][0];
  } else {
    Vector c0[3][3], c1[3][3], c2[3][3]; // c0[a1][a2], c1[a0][a2], c2[a0][a1]
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j) {
        c0[2 * i][2 * j] = x[1 + 2 * i + 4 * j] - x[2 * i + 4 * j];
        c1[2 * i][2 * j] = x[i + 2 + 4 * j] - x[i + 4 * j];
        c2[2 * i][2 * j] = x[i + 2 * j + 4] - x[i + 2 * j];
      }
    for (auto* c : {c0, c1, c2}) {
      c[1][0] = (c[0][0] + c[2][0]) * half;
      c[1][2] = (c[0][2] + c[2][2]) * half;
      c[0][1] = (c[0][0] + c[0][2]) * half;
      c[2][1] = (c[2][0] + c[2][2]) * half;
      c[1][1] = (c[1][0] + c[1][2]) * half;
    }
    for (int a2 = 0; a2 < 3; ++a2)
      for (int a1 = 0; a1 < 3; ++a1)
        for (int a0 = 0; a0 < 3; ++a0)
          det[a0 + 3 * a1 + 9 * a2] = c0[a1][a2].dot(c1[a0][a2].cross(c2[a0][a1]));
  }
  return det;
}

template <int dim, typename T>
T cube_min_subcell_jacobian(const CubePoints<dim, T>& x) {
  const auto det = cube_subcell_jacobians<dim, T>(x);
  T m = det[0];
  for (int a = 1; a < cube_subcell_points<dim> && m == m; ++a) // a NaN is the minimum
    if (!(det[a] >= m))
      m = det[a];
  return m;
}

// The validity test of the repair, the improvement steps, the conformity check and the deal.II
// adapter: det J > 0 at all 3^dim points (false for NaN coordinates).
template <int dim>
bool cube_is_valid(const CubePoints<dim, double>& x) {
  for (const double det : cube_subcell_jacobians<dim, double>(x))
    if (!(det > 0))
      return false;
  return true;
}

// Exact measure of the trilinear (bilinear) cell (2^dim-point Gauss rule).
template <int dim>
double cube_measure(const CubePoints<dim, double>& x);

template <int dim>
CubePoints<dim, double> cell_points(const CubeMesh<dim>& mesh, std::size_t c) {
  CubePoints<dim, double> x;
  for (int k = 0; k < (1 << dim); ++k)
    x[k] = mesh.vertices[mesh.cells[c][k]];
  return x;
}

// Mesh-wide figures: volume (area), min_jacobian, scaled_jacobian (the cell's smallest), condition
// and oddy (the cell's largest), all at the corners and the centre. n_inverted counts the cells
// that are not cube_is_valid (det J <= 0 at a corner, edge midpoint, face centre or the centre).
template <int dim>
QualitySummary summarize_quality(const CubeMesh<dim>& mesh, unsigned int threads = 1);

// SVG histograms of the scaled Jacobian and the condition number (counts on a log scale).
void write_cube_histogram_svg(const QualitySummary& summary, const std::string& filename);

} // namespace labelmesh
