// The output of the hexahedral pipeline: a conforming quadrilateral (dim = 2) or hexahedral
// (dim = 3) mesh of all meshed materials at once (seed paper, 4.3.2 and 4.4.2).
//
// Cells list their 2^dim vertices in deal.II's lexicographic order: vertex k sits at the corner
// (k & 1, (k >> 1) & 1, (k >> 2) & 1) of the reference cube, and every cell is right-handed (all
// corner Jacobians positive), so a CubeMesh hands over to deal.II as it is.
#pragma once

#include "mesher/elements/simplex_mesh.h"

#include <array>
#include <vector>

namespace labelmesh {

template <int dim>
struct CubeMesh {
  static constexpr int vertices_per_cell = 1 << dim;
  static constexpr int vertices_per_facet = 1 << (dim - 1);
  static constexpr int facets_per_cell = 2 * dim;
  using Cell = std::array<std::uint32_t, vertices_per_cell>;
  using Facet = std::array<std::uint32_t, vertices_per_facet>;

  std::vector<Point<dim>> vertices; // world coordinates
  std::vector<Cell> cells;          // lexicographic (deal.II) vertex order, right-handed
  std::vector<Label> materials;     // per cell: the input label value

  // Facets in cyclic order (3D: a quadrilateral whose right-hand normal (b-a) x (c-a) points
  // outward; 2D: a segment with the cell on its left, as for SimplexMesh), with the boundary ids
  // of SimplexMesh: 0 .. 2*dim-1 the box faces, label_surface_boundary_id against unmeshed labels.
  std::vector<Facet> boundary_facets;
  std::vector<BoundaryId> boundary_ids;

  // Facets between two meshed materials, each once, oriented from interface_materials[f][0] (the
  // smaller label) towards interface_materials[f][1].
  std::vector<Facet> interface_facets;
  std::vector<std::array<Label, 2>> interface_materials;

  std::size_t n_vertices() const { return vertices.size(); }
  std::size_t n_cells() const { return cells.size(); }
};

using QuadMesh = CubeMesh<2>;
using HexMesh = CubeMesh<3>;

// The 2*dim faces of the reference cube in deal.II's face numbering (face 2d + s lies where
// coordinate d equals s), each by its local vertices in cyclic order, outward oriented as the
// facets above.
template <int dim>
inline constexpr std::array<std::array<int, (1 << (dim - 1))>, 2 * dim> cube_face_table = {};
template <>
inline constexpr std::array<std::array<int, 2>, 4> cube_face_table<2> = {
    {{{2, 0}}, {{1, 3}}, {{0, 1}}, {{3, 2}}}};
template <>
inline constexpr std::array<std::array<int, 4>, 6> cube_face_table<3> = {{{{0, 4, 6, 2}},
                                                                          {{1, 3, 7, 5}},
                                                                          {{0, 1, 5, 4}},
                                                                          {{2, 6, 7, 3}},
                                                                          {{0, 2, 3, 1}},
                                                                          {{4, 5, 7, 6}}}};

// (A reference to a static table: safe to index and to iterate over.)
template <int dim>
constexpr const std::array<std::array<int, (1 << (dim - 1))>, 2 * dim>& cube_faces() {
  return cube_face_table<dim>;
}

// Local vertex order of a cell in the usual cyclic convention of VTK, gmsh, Medit and Abaqus
// (3D: bottom face counter-clockwise seen from the top, then the top face; 2D:
// counter-clockwise): cyclic[i] is the lexicographic number of the i-th vertex.
template <int dim>
inline constexpr std::array<int, (1 << dim)> cube_cyclic_table = {};
template <>
inline constexpr std::array<int, 4> cube_cyclic_table<2> = {{0, 1, 3, 2}};
template <>
inline constexpr std::array<int, 8> cube_cyclic_table<3> = {{0, 1, 3, 2, 4, 5, 7, 6}};

template <int dim>
constexpr const std::array<int, (1 << dim)>& cube_cyclic_order() {
  return cube_cyclic_table<dim>;
}

} // namespace labelmesh
