// Shape figures of one triangle, the 2D counterpart of tet_quality.h.
#pragma once

#include "mesher/core/types.h"

namespace labelmesh {

struct TriangleQuality {
  double area;       // signed: negative for a clockwise (inverted) triangle
  double min_angle;  // degrees
  double max_angle;  // degrees
  double edge_ratio; // longest / shortest edge, >= 1
  double mean_ratio; // 4 sqrt(3) A / sum l^2: 1 equilateral, 0 flat, sign of A
};

TriangleQuality triangle_quality(const Point<2>& a, const Point<2>& b, const Point<2>& c);

} // namespace labelmesh
