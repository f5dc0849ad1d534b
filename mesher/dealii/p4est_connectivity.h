// A quad or hex mesh as p4est's coarse mesh (its "connectivity": one tree per cell), built
// straight from the CubeMesh, without a deal.II triangulation.
//
// parallel::distributed::Triangulation builds the same structure, but from a serial deal.II
// triangulation of the whole coarse mesh on every rank, with per-vertex and per-edge lists of
// cell iterators and a hierarchical reordering (SparsityTools::reorder_hierarchical) of all coarse
// cells. For coarse meshes of millions of cells that costs far more memory and time than p4est
// itself (measured with deal.II 9.4.1: tests/benchmarks/README.md, "p4est for meshes of millions
// of hexes"). Here p4est derives faces, edges and corners from the cells' vertices
// (p8est_connectivity_complete): about 200 bytes per tree.
#pragma once

#include "mesher/elements/cube_mesh.h"

#include <p4est_connectivity.h>
#include <p8est_connectivity.h>

#include <memory>

namespace labelmesh {

template <int dim>
struct P4estConnectivityTypes;
template <>
struct P4estConnectivityTypes<2> {
  using type = p4est_connectivity_t;
};
template <>
struct P4estConnectivityTypes<3> {
  using type = p8est_connectivity_t;
};

template <int dim>
struct P4estConnectivityDeleter {
  void operator()(typename P4estConnectivityTypes<dim>::type* connectivity) const;
};

template <int dim>
using P4estConnectivity =
    std::unique_ptr<typename P4estConnectivityTypes<dim>::type, P4estConnectivityDeleter<dim>>;

// Tree t is cell t of mesh, its corners the cell's vertices (deal.II's lexicographic order is
// p4est's corner order), with the vertex coordinates. Vertices where cells touch only at a point
// or along an edge are split first, as to_dealii does for p4est (split_pinched_vertices), so the
// connectivity's vertices are the mesh's followed by the copies. Throws Error for an empty mesh,
// a material count other than the cell count, a vertex index out of range, more cells or
// vertices than p4est indexes, or a cell that is not cube_is_valid.
template <int dim>
P4estConnectivity<dim> to_p4est_connectivity(CubeMesh<dim> mesh);

} // namespace labelmesh
