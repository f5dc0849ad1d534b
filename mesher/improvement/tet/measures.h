// Cheap shape measures of one tetrahedron for the inner loops of mesh improvement, and the
// gradient of the Liu-Joe mean ratio with respect to one vertex (for vertex optimization).
#pragma once

#include "mesher/core/types.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

namespace labelmesh::tet {

inline double signed_volume(const Point<3>& a, const Point<3>& b, const Point<3>& c,
                            const Point<3>& d) {
  return (b - a).dot((c - a).cross(d - a)) / 6.0;
}

inline double sum_squared_edges(const Point<3>& a, const Point<3>& b, const Point<3>& c,
                                const Point<3>& d) {
  return (b - a).squaredNorm() + (c - a).squaredNorm() + (d - a).squaredNorm() +
         (c - b).squaredNorm() + (d - b).squaredNorm() + (d - c).squaredNorm();
}

// Liu-Joe mean ratio 12 (3|V|)^(2/3) / sum l^2 with the sign of V: 1 regular, 0 flat.
inline double mean_ratio(const Point<3>& a, const Point<3>& b, const Point<3>& c,
                         const Point<3>& d) {
  const double v = signed_volume(a, b, c, d);
  const double s = sum_squared_edges(a, b, c, d);
  if (!(s > 0))
    return 0;
  return std::copysign(12.0 * std::cbrt(9.0 * v * v) / s, v);
}

inline double edge_ratio(const Point<3>& a, const Point<3>& b, const Point<3>& c,
                         const Point<3>& d) {
  const std::array<double, 6> l2 = {(b - a).squaredNorm(), (c - a).squaredNorm(),
                                    (d - a).squaredNorm(), (c - b).squaredNorm(),
                                    (d - b).squaredNorm(), (d - c).squaredNorm()};
  const auto [lo, hi] = std::minmax_element(l2.begin(), l2.end());
  return *lo > 0 ? std::sqrt(*hi / *lo) : std::numeric_limits<double>::infinity();
}

// Gradient of the mean ratio of the positively oriented tet (x, b, c, d) with respect to x.
// log q = const + 2/3 log V - log S, so grad q = q (2/3 grad V / V - grad S / S).
inline Point<3> mean_ratio_gradient(const Point<3>& x, const Point<3>& b, const Point<3>& c,
                                    const Point<3>& d, double* value = nullptr) {
  const double v = signed_volume(x, b, c, d);
  const double s = sum_squared_edges(x, b, c, d);
  const double q = 12.0 * std::cbrt(9.0 * v * v) / s;
  if (value)
    *value = std::copysign(q, v);
  const Point<3> grad_v = -(c - b).cross(d - b) / 6.0;
  const Point<3> grad_s = 2.0 * (3.0 * x - b - c - d);
  return q * (2.0 / 3.0 * grad_v / v - grad_s / s);
}

// Smallest interior dihedral angle in degrees; -1 for an inverted or flat tet, so that it can
// serve as a quality that is positive exactly for valid tets.
inline double min_dihedral(const Point<3>& a, const Point<3>& b, const Point<3>& c,
                           const Point<3>& d) {
  const Point<3> ab = b - a, ac = c - a, ad = d - a;
  // Normals of the faces opposite a, b, c, d, inward for a positive tet, scaled alike.
  const Point<3> n1 = ac.cross(ad), n2 = ad.cross(ab), n3 = ab.cross(ac);
  const double det = ab.dot(n1);
  if (!(det > 0))
    return -1;
  const Point<3> n0 = -(n1 + n2 + n3);
  const std::array<const Point<3>*, 4> n = {&n0, &n1, &n2, &n3};
  const std::array<double, 4> length = {n0.norm(), n1.norm(), n2.norm(), n3.norm()};
  // The dihedral angle at the edge shared by faces i and j grows with their normals' dot product.
  double largest = -2;
  int bi = 0, bj = 1;
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j) {
      const double cosine = -n[i]->dot(*n[j]) / (length[i] * length[j]);
      if (cosine > largest) {
        largest = cosine;
        bi = i;
        bj = j;
      }
    }
  return std::atan2(n[bi]->cross(*n[bj]).norm(), -n[bi]->dot(*n[bj])) * 57.295779513082320876;
}

// Mean ratio and smallest dihedral angle (degrees) from one set of face normals; both -1 for an
// inverted or flat tet.
struct TetShape {
  double liu_joe, min_dihedral;
};

inline TetShape tet_shape(const Point<3>& a, const Point<3>& b, const Point<3>& c,
                          const Point<3>& d) {
  const Point<3> ab = b - a, ac = c - a, ad = d - a;
  const Point<3> n1 = ac.cross(ad), n2 = ad.cross(ab), n3 = ab.cross(ac);
  const double det = ab.dot(n1);
  if (!(det > 0))
    return {-1, -1};
  const Point<3> n0 = -(n1 + n2 + n3);
  const double s = ab.squaredNorm() + ac.squaredNorm() + ad.squaredNorm() + (c - b).squaredNorm() +
                   (d - b).squaredNorm() + (d - c).squaredNorm();
  const std::array<const Point<3>*, 4> n = {&n0, &n1, &n2, &n3};
  const std::array<double, 4> inverse = {1 / n0.norm(), 1 / n1.norm(), 1 / n2.norm(),
                                         1 / n3.norm()};
  double largest = -1; // cosine of the smallest dihedral angle
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j)
      largest = std::max(largest, -n[i]->dot(*n[j]) * inverse[i] * inverse[j]);
  // 12 (3 V)^(2/3) with V = det / 6: 12 cbrt(det^2 / 4).
  return {12.0 * std::cbrt(0.25 * det * det) / s,
          std::acos(std::min(1.0, largest)) * 57.295779513082320876};
}

// Lower bounds on the mean ratio and the smallest dihedral angle, in the form a test without
// roots needs: the cube of the mean ratio, the cosine of the angle (at most 90 degrees).
// Optionally also an upper bound on the edge ratio, as its square.
struct ShapeBounds {
  ShapeBounds(const double min_liu_joe, const double min_dihedral_degrees,
              const double max_edge_ratio = std::numeric_limits<double>::infinity())
      : liu_joe_cubed(min_liu_joe > 0 ? min_liu_joe * min_liu_joe * min_liu_joe : 0),
        dihedral_cosine(
            std::cos(std::clamp(min_dihedral_degrees, 0.0, 90.0) / 57.295779513082320876)),
        edge_ratio_squared(max_edge_ratio * max_edge_ratio) {}
  double liu_joe_cubed, dihedral_cosine, edge_ratio_squared;
};

// Whether a tet is positive with mean ratio and smallest dihedral angle at least the bounds.
inline bool tet_within(const Point<3>& a, const Point<3>& b, const Point<3>& c, const Point<3>& d,
                       const ShapeBounds& bounds) {
  const Point<3> ab = b - a, ac = c - a, ad = d - a;
  const Point<3> n1 = ac.cross(ad), n2 = ad.cross(ab), n3 = ab.cross(ac);
  const double det = ab.dot(n1);
  if (!(det > 0))
    return false;
  // mean ratio^3 = 432 det^2 / S^3.
  const std::array<double, 6> l2 = {ab.squaredNorm(),      ac.squaredNorm(),
                                    ad.squaredNorm(),      (c - b).squaredNorm(),
                                    (d - b).squaredNorm(), (d - c).squaredNorm()};
  const double s = l2[0] + l2[1] + l2[2] + l2[3] + l2[4] + l2[5];
  if (432.0 * det * det < bounds.liu_joe_cubed * s * s * s)
    return false;
  if (bounds.edge_ratio_squared < std::numeric_limits<double>::infinity()) {
    const auto [lo, hi] = std::minmax_element(l2.begin(), l2.end());
    if (*hi > bounds.edge_ratio_squared * *lo)
      return false;
  }
  if (bounds.dihedral_cosine >= 1)
    return true;
  const Point<3> n0 = -(n1 + n2 + n3);
  const std::array<const Point<3>*, 4> n = {&n0, &n1, &n2, &n3};
  const std::array<double, 4> a2 = {n0.squaredNorm(), n1.squaredNorm(), n2.squaredNorm(),
                                    n3.squaredNorm()};
  const double c2 = bounds.dihedral_cosine * bounds.dihedral_cosine;
  // The dihedral angle's cosine is -n_i.n_j / (|n_i| |n_j|) with inward normals.
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j) {
      const double minus_dot = -n[i]->dot(*n[j]);
      if (minus_dot > 0 && minus_dot * minus_dot > c2 * a2[i] * a2[j])
        return false;
    }
  return true;
}

// The six interior dihedral angles (radians) at the edges (0,1), (0,2), (0,3), (1,2), (1,3),
// (2,3) of a positive tet p, and the gradient of the one at edge e with respect to vertex m.
inline constexpr int tet_edges[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};

// The faces opposite the two vertices not on edge e: the faces that meet at e.
inline std::pair<int, int> faces_at_edge(const int e) {
  int k = 0;
  while (k == tet_edges[e][0] || k == tet_edges[e][1])
    ++k;
  int l = k + 1;
  while (l == tet_edges[e][0] || l == tet_edges[e][1])
    ++l;
  return {k, l};
}

// Normals of the faces opposite vertices 0..3, inward for a positive tet, scaled alike.
inline std::array<Point<3>, 4> face_normals(const std::array<Point<3>, 4>& p) {
  const Point<3> ab = p[1] - p[0], ac = p[2] - p[0], ad = p[3] - p[0];
  const Point<3> n1 = ac.cross(ad), n2 = ad.cross(ab), n3 = ab.cross(ac);
  return {-(n1 + n2 + n3), n1, n2, n3};
}

inline std::array<double, 6> dihedral_radians(const std::array<Point<3>, 4>& p) {
  const auto n = face_normals(p);
  std::array<double, 6> angles;
  for (int e = 0; e < 6; ++e) {
    const auto [k, l] = faces_at_edge(e);
    angles[e] = std::atan2(n[k].cross(n[l]).norm(), -n[k].dot(n[l]));
  }
  return angles;
}

inline Point<3> dihedral_gradient(const std::array<Point<3>, 4>& p, const int e, const int m) {
  const int i = tet_edges[e][0], j = tet_edges[e][1];
  const auto [k, l] = faces_at_edge(e);
  const Point<3> edge = p[j] - p[i];
  const double length2 = edge.squaredNorm();
  // Moving an apex along the outward normal of its face (i, j, apex) opens the angle at the
  // rate |e| / (2 area): gradient |e| n / |n|^2 with n the outward area normal.
  const auto apex_gradient = [&](const int apex, const int opposite) {
    Point<3> n = edge.cross(p[apex] - p[i]);
    if (n.dot(p[opposite] - p[i]) > 0)
      n = -n;
    return Point<3>(std::sqrt(length2) * n / n.squaredNorm());
  };
  const Point<3> gk = apex_gradient(k, l), gl = apex_gradient(l, k);
  if (m == k)
    return gk;
  if (m == l)
    return gl;
  // The edge's end points: translation and sliding along the edge leave the angle alone.
  const double sk = (p[k] - p[i]).dot(edge) / length2, sl = (p[l] - p[i]).dot(edge) / length2;
  if (m == i)
    return -(1 - sk) * gk - (1 - sl) * gl;
  return -sk * gk - sl * gl;
}

// The cell's vertices reordered by an even permutation so that vertex k comes first.
inline std::array<int, 4> with_vertex_first(const int k) {
  static constexpr int orders[4][4] = {{0, 1, 2, 3}, {1, 0, 3, 2}, {2, 0, 1, 3}, {3, 0, 2, 1}};
  return {orders[k][0], orders[k][1], orders[k][2], orders[k][3]};
}

} // namespace labelmesh::tet
