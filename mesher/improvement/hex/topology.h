// Adjacency of a quad / hex mesh and the features its improvement must respect: face neighbours,
// the cells around each vertex, which vertices lie on which box faces, and what kind of feature
// (interior, surface, curve, corner) each vertex belongs to.
//
// Feature facets are the boundary facets and the interface facets, each with a key: the two
// materials it separates, or its material and boundary id. A vertex is
//   interior (dim): on no feature facet;
//   surface (dim - 1): on feature facets of one key only, and (3D) on no feature edge;
//   curve (1, 3D only): on exactly two feature edges, where a feature edge is an edge of feature
//     facets that are not exactly two of one key (triple lines, interfaces meeting the box or the
//     label surface, box edges, non-manifold interface edges);
//   corner (0): everything else. Corners never move.
// Box-face vertices also keep the planes of their box faces: every move stays in them.
#pragma once

#include "mesher/elements/cube_mesh.h"

#include <cstdint>
#include <vector>

namespace labelmesh::hex {

inline constexpr std::uint32_t no_cell = ~std::uint32_t(0);

template <int dim>
struct CubeTopology {
  static constexpr int n_faces = 2 * dim;

  // neighbour[c * n_faces + f]: the cell across local face f of cell c, or no_cell.
  std::vector<std::uint32_t> neighbour;
  // Cells around each vertex (CSR).
  std::vector<std::uint32_t> cell_offsets, vertex_cells;

  explicit CubeTopology(const CubeMesh<dim>& mesh);

  std::uint32_t across(std::size_t c, int f) const { return neighbour[c * n_faces + f]; }
  const std::uint32_t* cells_begin(std::size_t v) const { return &vertex_cells[cell_offsets[v]]; }
  const std::uint32_t* cells_end(std::size_t v) const {
    return vertex_cells.data() + cell_offsets[v + 1];
  }
};

// Bit k (k < 2 dim) set: the vertex lies on box face k (a vertex of a boundary facet with id k).
template <int dim>
std::vector<std::uint8_t> box_face_masks(const CubeMesh<dim>& mesh);

// Replaces the boundary and interface facets by those of the cells: faces of one cell keep the id
// of the listed facet with the same vertices, or get box face k if all their vertices lie on box
// face k (box_mask), or label_surface_boundary_id. Interfaces point away from the smaller label.
template <int dim>
void rebuild_facets(CubeMesh<dim>& mesh, const std::vector<std::uint8_t>& box_mask);

enum class Feature : std::uint8_t { corner = 0, curve = 1, surface = 2, interior = 3 };

template <int dim>
struct VertexFeatures {
  std::vector<Feature> feature;
  std::vector<std::uint8_t> box_mask;
  // Curve vertices: their two neighbours along the curve.
  std::vector<std::array<std::uint32_t, 2>> curve_neighbours;
  // Surface vertices: the other vertices of their feature facets' edges through them (the 1-ring
  // on the surface), CSR.
  std::vector<std::uint32_t> ring_offsets, ring;
  // Surface vertices: the key of their surface (index into keys).
  std::vector<std::uint32_t> surface_key;
  std::size_t n_keys = 0;
};

template <int dim>
VertexFeatures<dim> classify_vertices(const CubeMesh<dim>& mesh);

// The feature facets (boundary then interface facets) and their keys (dense numbers).
template <int dim>
void feature_facets(const CubeMesh<dim>& mesh, std::vector<typename CubeMesh<dim>::Facet>& facets,
                    std::vector<std::uint32_t>& keys, std::size_t& n_keys);

// The facets around each vertex (CSR): vertex v's are vertex_facets[offsets[v], offsets[v + 1]).
template <std::size_t n>
void facets_by_vertex(const std::vector<std::array<std::uint32_t, n>>& facets,
                      std::size_t n_vertices, std::vector<std::uint32_t>& offsets,
                      std::vector<std::uint32_t>& vertex_facets) {
  offsets.assign(n_vertices + 1, 0);
  for (const auto& f : facets)
    for (const auto v : f)
      ++offsets[v + 1];
  for (std::size_t v = 0; v < n_vertices; ++v)
    offsets[v + 1] += offsets[v];
  vertex_facets.resize(offsets.back());
  std::vector<std::uint32_t> fill(offsets.begin(), offsets.end() - 1);
  for (std::size_t f = 0; f < facets.size(); ++f)
    for (const auto v : facets[f])
      vertex_facets[fill[v]++] = static_cast<std::uint32_t>(f);
}

// Vector area of a facet: for a quad the half cross product of its diagonals (exact for the
// bilinear patch's projected area), for a segment its length along the right-hand normal.
template <int dim>
Point<dim> facet_vector_area(const CubeMesh<dim>& mesh, const typename CubeMesh<dim>::Facet& facet);

// Unit normals of the box face planes (from the boundary facets with ids 0 .. 2 dim - 1; zero for a
// face without facets).
template <int dim>
std::array<Point<dim>, 2 * dim> box_plane_normals(const CubeMesh<dim>& mesh);

// d without its components along the planes of mask: a move that keeps a vertex in its box faces.
template <int dim>
Point<dim> project_to_planes(Point<dim> d, std::uint8_t mask,
                             const std::array<Point<dim>, 2 * dim>& normals) {
  std::array<Point<dim>, 2 * dim> basis;
  int n = 0;
  for (int k = 0; k < 2 * dim; ++k)
    if ((mask & (1u << k)) && normals[k].norm() > 0) {
      Point<dim> b = normals[k];
      for (int i = 0; i < n; ++i)
        b -= b.dot(basis[i]) * basis[i];
      if (b.norm() > 1e-9)
        basis[n++] = b.normalized();
    }
  for (int i = 0; i < n; ++i)
    d -= d.dot(basis[i]) * basis[i];
  return d;
}

} // namespace labelmesh::hex
