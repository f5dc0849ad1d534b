// Shape figures of one tetrahedron, as used by the quality report and the tests.
#pragma once

#include "mesher/core/types.h"

#include <array>

namespace labelmesh {

struct TetQuality {
  double volume;          // signed: det(b-a, c-a, d-a) / 6, negative for an inverted tet
  double liu_joe;         // mean ratio 12 (3|V|)^(2/3) / sum l^2: 1 regular, 0 flat, sign of V
  double edge_ratio;      // longest / shortest edge, >= 1
  double min_dihedral;    // degrees
  double max_dihedral;    // degrees
  double scaled_jacobian; // Verdict's: 1 regular, 0 flat, negative inverted
};

TetQuality tet_quality(const Point<3>& a, const Point<3>& b, const Point<3>& c, const Point<3>& d);

// The six interior dihedral angles in degrees, at the edges ab, ac, ad, bc, bd, cd. They do not
// depend on the orientation.
std::array<double, 6> dihedral_angles(const Point<3>& a, const Point<3>& b, const Point<3>& c,
                                      const Point<3>& d);

} // namespace labelmesh
