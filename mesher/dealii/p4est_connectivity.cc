#include "mesher/dealii/p4est_connectivity.h"

#include "mesher/core/types.h"
#include "mesher/elements/hex_pinches.h"
#include "mesher/quality/hex_quality.h"

#include <cstdint>
#include <limits>
#include <string>

namespace labelmesh {

template <>
void P4estConnectivityDeleter<2>::operator()(p4est_connectivity_t* connectivity) const {
  p4est_connectivity_destroy(connectivity);
}
template <>
void P4estConnectivityDeleter<3>::operator()(p8est_connectivity_t* connectivity) const {
  p8est_connectivity_destroy(connectivity);
}

template <int dim>
P4estConnectivity<dim> to_p4est_connectivity(CubeMesh<dim> mesh) {
  constexpr int nv = CubeMesh<dim>::vertices_per_cell, nf = CubeMesh<dim>::facets_per_cell;
  if (mesh.n_cells() == 0)
    throw Error("cannot hand an empty mesh to p4est");
  if (mesh.materials.size() != mesh.n_cells())
    throw Error("mesh has " + std::to_string(mesh.n_cells()) + " cells but " +
                std::to_string(mesh.materials.size()) + " materials");
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    for (const std::uint32_t v : mesh.cells[c])
      if (v >= mesh.n_vertices())
        throw Error("cell " + std::to_string(c) + " has vertex index " + std::to_string(v) +
                    " but the mesh has " + std::to_string(mesh.n_vertices()) + " vertices");
    if (!cube_is_valid<dim>(cell_points(mesh, c)))
      throw Error("cell " + std::to_string(c) + " (material " + std::to_string(mesh.materials[c]) +
                  ") has a Jacobian <= 0 at a corner, edge midpoint, face centre or its centre");
  }
  // p4est's 2:1 balance cannot handle cells that touch only at a point or along an edge.
  split_pinched_vertices(mesh);

  constexpr auto max_index = static_cast<std::size_t>(std::numeric_limits<p4est_topidx_t>::max());
  if (mesh.n_cells() > max_index / nf || mesh.n_vertices() > max_index)
    throw Error("mesh has too many cells or vertices for p4est (" + std::to_string(mesh.n_cells()) +
                " cells, " + std::to_string(mesh.n_vertices()) + " vertices)");
  const auto n_vertices = static_cast<p4est_topidx_t>(mesh.n_vertices());
  const auto n_trees = static_cast<p4est_topidx_t>(mesh.n_cells());

  // No edges or corners yet: p4est finds them, and the faces, from the trees' vertices.
  P4estConnectivity<dim> connectivity;
  if constexpr (dim == 2)
    connectivity.reset(p4est_connectivity_new(n_vertices, n_trees, 0, 0));
  else
    connectivity.reset(p8est_connectivity_new(n_vertices, n_trees, 0, 0, 0, 0));
  auto* conn = connectivity.get();
  for (std::size_t v = 0; v < mesh.n_vertices(); ++v)
    for (int d = 0; d < 3; ++d)
      conn->vertices[3 * v + d] = d < dim ? mesh.vertices[v][d] : 0.;
  for (std::size_t t = 0; t < mesh.n_cells(); ++t) {
    for (int i = 0; i < nv; ++i)
      conn->tree_to_vertex[nv * t + i] = static_cast<p4est_topidx_t>(mesh.cells[t][i]);
    // Every face on the boundary (its own neighbour) until p4est connects the trees.
    for (int f = 0; f < nf; ++f) {
      conn->tree_to_tree[nf * t + f] = static_cast<p4est_topidx_t>(t);
      conn->tree_to_face[nf * t + f] = static_cast<std::int8_t>(f);
    }
  }
  // Not followed by p4est's connectivity_is_valid: in p4est 2.2 its time grows with the square
  // of the tree count (316,000 trees: 150 s). p4est and deal.II call it in debug builds only;
  // the tests call it on the phantoms.
  if constexpr (dim == 2)
    p4est_connectivity_complete(conn);
  else
    p8est_connectivity_complete(conn);
  return connectivity;
}

template P4estConnectivity<2> to_p4est_connectivity(CubeMesh<2>);
template P4estConnectivity<3> to_p4est_connectivity(CubeMesh<3>);

} // namespace labelmesh
