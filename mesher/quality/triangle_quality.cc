#include "mesher/quality/triangle_quality.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace labelmesh {

namespace {

constexpr double degrees_per_radian = 57.295779513082320876798154814105;

double cross(const Point<2>& u, const Point<2>& v) {
  return u[0] * v[1] - u[1] * v[0];
}

// Unsigned angle between u and v; atan2 keeps it accurate near 0 and 180 degrees.
double angle(const Point<2>& u, const Point<2>& v) {
  return std::atan2(std::abs(cross(u, v)), u.dot(v)) * degrees_per_radian;
}

} // namespace

TriangleQuality triangle_quality(const Point<2>& a, const Point<2>& b, const Point<2>& c) {
  TriangleQuality q;
  const Point<2> ab = b - a, bc = c - b, ca = a - c;
  q.area = cross(ab, c - a) / 2.;

  const std::array<double, 3> l2 = {ab.squaredNorm(), bc.squaredNorm(), ca.squaredNorm()};
  const double sum_l2 = l2[0] + l2[1] + l2[2];
  const auto [min_l2, max_l2] = std::minmax_element(l2.begin(), l2.end());
  q.edge_ratio =
      *min_l2 > 0. ? std::sqrt(*max_l2 / *min_l2) : std::numeric_limits<double>::infinity();
  q.mean_ratio = sum_l2 > 0. ? 4. * std::sqrt(3.) * q.area / sum_l2 : 0.;

  const std::array<double, 3> angles = {angle(ab, -ca), angle(bc, -ab), angle(ca, -bc)};
  const auto [min_angle, max_angle] = std::minmax_element(angles.begin(), angles.end());
  q.min_angle = *min_angle;
  q.max_angle = *max_angle;
  return q;
}

} // namespace labelmesh
