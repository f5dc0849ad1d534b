// Validity and conformity of a quad / hex mesh (what the tests assert and the CLI reports), and
// its per-material statistics: the CubeMesh counterparts of conformity.h and mesh_statistics.h.
#pragma once

#include "mesher/elements/conformity.h"
#include "mesher/elements/cube_mesh.h"
#include "mesher/elements/mesh_statistics.h"

namespace labelmesh {

// non_positive_cells counts cells that are not cube_is_valid (det J <= 0 at a corner, edge
// midpoint, face centre or the centre: inverted, or inverted after one refinement). Facets match
// when they
// have the same vertices in the same cyclic order (up to rotation and direction): a facet shared
// by two cells must run in opposite directions in them, a listed boundary facet in the direction
// of its one cell (outward), a listed interface facet outward of the smaller label's cell.
template <int dim>
ConformityReport check_conformity(const CubeMesh<dim>& mesh);

// Exact measure of the multilinear cell c.
template <int dim>
double cell_measure(const CubeMesh<dim>& mesh, std::size_t c);

// Area of a (bilinear) quadrilateral facet, length of a segment.
template <int dim>
double facet_measure(const CubeMesh<dim>& mesh, const typename CubeMesh<dim>::Facet& facet);

template <int dim>
MeshStatistics compute_statistics(const CubeMesh<dim>& mesh);

// A facet's vertices rotated to start at the smallest and turned to continue with the smaller of
// its two neighbours; `forward` tells whether that kept the direction.
template <std::size_t n>
std::array<std::uint32_t, n> canonical_facet(const std::array<std::uint32_t, n>& f,
                                             bool* forward = nullptr) {
  std::size_t m = 0;
  for (std::size_t i = 1; i < n; ++i)
    if (f[i] < f[m])
      m = i;
  std::array<std::uint32_t, n> c;
  const bool keep = n == 2 ? m == 0 : f[(m + 1) % n] < f[(m + n - 1) % n];
  for (std::size_t i = 0; i < n; ++i)
    c[i] = keep ? f[(m + i) % n] : f[(m + n - i) % n];
  if (forward)
    *forward = keep;
  return c;
}

} // namespace labelmesh
