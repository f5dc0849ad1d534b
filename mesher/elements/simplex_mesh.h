// The output of the simplex pipeline: a conforming triangle (dim = 2) or tetrahedron (dim = 3) mesh
// of all meshed materials at once.
#pragma once

#include "mesher/core/types.h"

#include <vector>

namespace labelmesh {

// Boundary ids of boundary facets: 0 .. 2*dim-1 are the image box faces in the order
// x-, x+, y-, y+, z-, z+ (as deal.II's colorized GridGenerator); a facet that bounds the meshed
// region against an unmeshed label (usually the background) gets label_surface_boundary_id.
using BoundaryId = std::uint32_t;
inline constexpr BoundaryId label_surface_boundary_id = 6;

template <int dim>
struct SimplexMesh {
  static constexpr int vertices_per_cell = dim + 1;

  std::vector<Point<dim>> vertices;                      // world coordinates
  std::vector<std::array<std::uint32_t, dim + 1>> cells; // positively oriented
  std::vector<Label> materials;                          // per cell: the input label value

  std::vector<std::array<std::uint32_t, dim>> boundary_facets; // outward oriented
  std::vector<BoundaryId> boundary_ids;                        // per boundary facet

  // Facets between two meshed materials, each once, oriented from interface_materials[f][0]
  // (the smaller label) towards interface_materials[f][1]. Where 3+ materials meet, these
  // surfaces (curves in 2D) share their non-manifold edges (points) exactly.
  std::vector<std::array<std::uint32_t, dim>> interface_facets;
  std::vector<std::array<Label, 2>> interface_materials;

  std::size_t n_vertices() const { return vertices.size(); }
  std::size_t n_cells() const { return cells.size(); }
};

using TriMesh = SimplexMesh<2>;
using TetMesh = SimplexMesh<3>;

} // namespace labelmesh
