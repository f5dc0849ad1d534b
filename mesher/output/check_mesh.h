// Consistency checks every mesh writer runs first: a writer must never emit a file that points at
// vertices that do not exist.
#pragma once

#include "mesher/core/types.h"
#include "mesher/elements/cube_mesh.h"
#include "mesher/elements/simplex_mesh.h"

#include <string>

namespace labelmesh::internal {

// Cell kinds the writers handle: simplices, and quads / hexes (CubeMesh) whose lexicographic
// vertices are written in the formats' cyclic order (order[i] is the local vertex written i-th).
template <typename Mesh>
struct OutputCell;
template <int dim>
struct OutputCell<SimplexMesh<dim>> {
  static constexpr bool cube = false;
  static constexpr int n_vertices = dim + 1, n_facet_vertices = dim;
  static constexpr std::array<int, dim + 1> order() {
    std::array<int, dim + 1> o{};
    for (int i = 0; i <= dim; ++i)
      o[i] = i;
    return o;
  }
};
template <int dim>
struct OutputCell<CubeMesh<dim>> {
  static constexpr bool cube = true;
  static constexpr int n_vertices = 1 << dim, n_facet_vertices = 1 << (dim - 1);
  static constexpr std::array<int, (1 << dim)> order() { return cube_cyclic_order<dim>(); }
};

template <typename Mesh>
void check_mesh_for_output(const Mesh& mesh, const std::string& filename) {
  const auto fail = [&](const std::string& what) {
    throw Error("cannot write " + filename + ": " + what);
  };
  if (mesh.materials.size() != mesh.cells.size())
    fail("mesh has " + std::to_string(mesh.cells.size()) + " cells but " +
         std::to_string(mesh.materials.size()) + " material ids");
  if (mesh.boundary_ids.size() != mesh.boundary_facets.size())
    fail("mesh has " + std::to_string(mesh.boundary_facets.size()) + " boundary facets but " +
         std::to_string(mesh.boundary_ids.size()) + " boundary ids");
  if (mesh.vertices.size() > std::size_t(0x7fffffff))
    fail("too many vertices");
  const auto n_vertices = static_cast<std::uint32_t>(mesh.vertices.size());
  for (const auto& cell : mesh.cells)
    for (const std::uint32_t v : cell)
      if (v >= n_vertices)
        fail("cell refers to vertex " + std::to_string(v) + " of " + std::to_string(n_vertices));
  for (const auto& facet : mesh.boundary_facets)
    for (const std::uint32_t v : facet)
      if (v >= n_vertices)
        fail("boundary facet refers to vertex " + std::to_string(v) + " of " +
             std::to_string(n_vertices));
}

} // namespace labelmesh::internal
