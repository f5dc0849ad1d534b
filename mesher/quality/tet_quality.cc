#include "mesher/quality/tet_quality.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace labelmesh {

namespace {

constexpr double degrees_per_radian = 57.295779513082320876798154814105;

// Normals of the faces opposite a, b, c, d, all scaled alike and consistently oriented (inward
// for a positive tet, outward for an inverted one): the barycentric gradients times 6 V.
std::array<Point<3>, 4> face_normals(const Point<3>& ab, const Point<3>& ac, const Point<3>& ad) {
  std::array<Point<3>, 4> n;
  n[1] = ac.cross(ad);
  n[2] = ad.cross(ab);
  n[3] = ab.cross(ac);
  n[0] = -(n[1] + n[2] + n[3]);
  return n;
}

// The faces opposite (i, j) meet at the edge of the two other vertices; listed in the order of
// the edges ab, ac, ad, bc, bd, cd.
constexpr int face_pairs[6][2] = {{2, 3}, {1, 3}, {1, 2}, {0, 3}, {0, 2}, {0, 1}};

// Interior dihedral angle between the faces with normals m, n: pi minus the angle between the
// normals. atan2 stays accurate near 0 and 180 degrees where acos does not.
double dihedral(const Point<3>& m, const Point<3>& n) {
  return std::atan2(m.cross(n).norm(), -m.dot(n)) * degrees_per_radian;
}

} // namespace

std::array<double, 6> dihedral_angles(const Point<3>& a, const Point<3>& b, const Point<3>& c,
                                      const Point<3>& d) {
  const std::array<Point<3>, 4> n = face_normals(b - a, c - a, d - a);
  std::array<double, 6> angles;
  for (int e = 0; e < 6; ++e)
    angles[e] = dihedral(n[face_pairs[e][0]], n[face_pairs[e][1]]);
  return angles;
}

TetQuality tet_quality(const Point<3>& a, const Point<3>& b, const Point<3>& c, const Point<3>& d) {
  TetQuality q;

  const Point<3> ab = b - a, ac = c - a, ad = d - a, bc = c - b, bd = d - b, cd = d - c;
  const double det = ab.dot(ac.cross(ad));
  q.volume = det / 6.;

  const std::array<double, 6> l2 = {ab.squaredNorm(), ac.squaredNorm(), ad.squaredNorm(),
                                    bc.squaredNorm(), bd.squaredNorm(), cd.squaredNorm()};
  double sum_l2 = 0.;
  for (const double x : l2)
    sum_l2 += x;
  const auto [min_l2, max_l2] = std::minmax_element(l2.begin(), l2.end());

  q.liu_joe = sum_l2 > 0.
                  ? std::copysign(12. * std::cbrt(9. * q.volume * q.volume) / sum_l2, q.volume)
                  : 0.;
  q.edge_ratio =
      *min_l2 > 0. ? std::sqrt(*max_l2 / *min_l2) : std::numeric_limits<double>::infinity();

  // The dihedral angle grows with -cos = m.n / (|m| |n|): pick the extreme edges by that, then
  // take just those two angles with atan2 (six would double the cost of this function).
  const std::array<Point<3>, 4> n = face_normals(ab, ac, ad);
  std::array<double, 4> inverse_norm;
  for (int k = 0; k < 4; ++k) {
    const double norm = n[k].norm();
    inverse_norm[k] = norm > 0. ? 1. / norm : 0.;
  }
  int e_min = 0, e_max = 0;
  double c_min = 2., c_max = -2.;
  for (int e = 0; e < 6; ++e) {
    const int i = face_pairs[e][0], j = face_pairs[e][1];
    const double minus_cos = n[i].dot(n[j]) * inverse_norm[i] * inverse_norm[j];
    if (minus_cos < c_min) {
      c_min = minus_cos;
      e_min = e;
    }
    if (minus_cos > c_max) {
      c_max = minus_cos;
      e_max = e;
    }
  }
  q.min_dihedral = dihedral(n[face_pairs[e_min][0]], n[face_pairs[e_min][1]]);
  q.max_dihedral = dihedral(n[face_pairs[e_max][0]], n[face_pairs[e_max][1]]);

  // Verdict divides the (corner-independent) determinant by the largest product of the three
  // edge lengths meeting at a corner; for a positive tet that is the minimum over the corners.
  const std::array<double, 4> corner = {l2[0] * l2[1] * l2[2], l2[0] * l2[3] * l2[4],
                                        l2[1] * l2[3] * l2[5], l2[2] * l2[4] * l2[5]};
  const double max_corner = std::sqrt(*std::max_element(corner.begin(), corner.end()));
  q.scaled_jacobian = max_corner > 0. ? std::sqrt(2.) * det / max_corner : 0.;
  return q;
}

} // namespace labelmesh
