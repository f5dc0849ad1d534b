#include "mesher/elements/mesh_statistics.h"

#include "mesher/elements/conformity.h"

#include <algorithm>
#include <unordered_map>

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
  const auto key = [](std::array<std::uint32_t, dim> f) {
    std::sort(f.begin(), f.end());
    std::uint64_t h = 1469598103934665603ull;
    for (const auto v : f)
      h = (h ^ v) * 1099511628211ull;
    return h;
  };
  std::unordered_map<std::uint64_t, std::size_t> boundary;
  boundary.reserve(mesh.boundary_facets.size());
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f)
    boundary.emplace(key(mesh.boundary_facets[f]), f);
  for (std::size_t c = 0; c < mesh.n_cells() && !boundary.empty(); ++c)
    for (int k = 0; k <= dim; ++k) {
      std::array<std::uint32_t, dim> f;
      int j = 0;
      for (int i = 0; i <= dim; ++i)
        if (i != k)
          f[j++] = mesh.cells[c][i];
      const auto it = boundary.find(key(f));
      if (it == boundary.end())
        continue;
      auto sorted_listed = mesh.boundary_facets[it->second];
      std::sort(sorted_listed.begin(), sorted_listed.end());
      std::sort(f.begin(), f.end());
      if (sorted_listed != f)
        continue;
      const double a = facet_measure<dim>(mesh, mesh.boundary_facets[it->second]);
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
