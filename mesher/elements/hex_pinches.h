// Pinches of a quad / hex mesh: vertices and edges where the cells around them are not connected
// through faces containing them (two regions of the meshed domain touching only at a point or
// along an edge, as voxels touching diagonally do). deal.II's serial Triangulation takes such
// meshes, p4est's 2:1 balance does not: for parallel::distributed::Triangulation the pinched
// vertices are split, one copy (at the same position) per face-connected group of cells.
#pragma once

#include "mesher/elements/cube_mesh.h"

namespace labelmesh {

struct PinchCount {
  std::size_t vertices = 0;       // vertices whose cells form more than one face-connected group
  std::size_t extra_vertices = 0; // copies a split adds
  std::size_t edges = 0;          // 3D: edges whose cells form more than one group around them
  std::size_t edges_with_connected_ends = 0; // of those, edges a vertex split does not separate
};

template <int dim>
PinchCount count_pinches(const CubeMesh<dim>& mesh);

// Gives every face-connected group of cells around a pinched vertex its own copy of the vertex
// (appended, same position); boundary and interface facets follow their cells. Returns the number
// of vertices added. The mesh stays face conforming; the copies are duplicate vertices.
template <int dim>
std::size_t split_pinched_vertices(CubeMesh<dim>& mesh);

} // namespace labelmesh
