#include "mesher/elements/mesh_statistics.h"

#include "mesher/elements/conformity.h"
#include "mesher/elements/facet_buckets.h"

#include <algorithm>

namespace labelmesh {

template <int dim>
double facet_measure(const SimplexMesh<dim>& mesh, const std::array<std::uint32_t, dim>& facet) {
  if constexpr (dim == 2)
    return (mesh.vertices[facet[1]] - mesh.vertices[facet[0]]).norm();
  else
    return 0.5 * (mesh.vertices[facet[1]] - mesh.vertices[facet[0]])
                     .cross(mesh.vertices[facet[2]] - mesh.vertices[facet[0]])
                     .norm();
}

template <int dim>
MeshStatistics compute_statistics(const SimplexMesh<dim>& mesh) {
  MeshStatistics s;
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    auto& m = s.materials[mesh.materials[c]];
    ++m.cells;
    const double v = cell_measure(mesh, c);
    m.volume += v;
    s.total_volume += v;
  }
  for (std::size_t f = 0; f < mesh.interface_facets.size(); ++f) {
    const double a = facet_measure<dim>(mesh, mesh.interface_facets[f]);
    const auto& pair = mesh.interface_materials[f];
    s.interface_areas[{pair[0], pair[1]}] += a;
    s.materials[pair[0]].surface_area += a;
    s.materials[pair[1]].surface_area += a;
  }
  // The material of each boundary facet is that of the one cell it bounds.
  using Facet = std::array<std::uint32_t, dim>;
  const FacetBuckets<dim> boundary(mesh.n_vertices(), mesh.boundary_facets.size(),
                                   [&](std::size_t i, Facet& f, std::uint32_t& item) {
                                     f = mesh.boundary_facets[i];
                                     item = static_cast<std::uint32_t>(i);
                                   });
  for (std::size_t c = 0; c < mesh.n_cells() && !mesh.boundary_facets.empty(); ++c)
    for (int k = 0; k <= dim; ++k) {
      Facet f;
      int j = 0;
      for (int i = 0; i <= dim; ++i)
        if (i != k)
          f[j++] = mesh.cells[c][i];
      const std::uint32_t smallest = *std::min_element(f.begin(), f.end());
      if (boundary.begin(smallest) == boundary.end(smallest))
        continue;
      sort_with_parity(f);
      const auto [lo, hi] = boundary.find(f);
      if (lo == hi)
        continue;
      const double a = facet_measure<dim>(mesh, mesh.boundary_facets[lo->item]);
      s.materials[mesh.materials[c]].surface_area += a;
      s.boundary_area += a;
    }
  return s;
}

template MeshStatistics compute_statistics<2>(const SimplexMesh<2>&);
template MeshStatistics compute_statistics<3>(const SimplexMesh<3>&);
template double facet_measure<2>(const SimplexMesh<2>&, const std::array<std::uint32_t, 2>&);
template double facet_measure<3>(const SimplexMesh<3>&, const std::array<std::uint32_t, 3>&);

} // namespace labelmesh
