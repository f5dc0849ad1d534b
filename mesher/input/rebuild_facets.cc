#include "mesher/input/rebuild_facets.h"

#include "mesher/elements/facet_buckets.h"
#include "mesher/improvement/hex/topology.h"

#include <algorithm>

namespace labelmesh {

template <int dim>
void rebuild_facets(SimplexMesh<dim>& mesh, bool boundary) {
  using Facet = std::array<std::uint32_t, dim>;
  const auto cells = outward_simplex_facets<dim>(mesh.n_vertices(), mesh.cells);
  mesh.interface_facets.clear();
  mesh.interface_materials.clear();
  if (boundary) {
    mesh.boundary_facets.clear();
    mesh.boundary_ids.clear();
  }
  // A bucket entry as the facet it came from: sorted, turned back if the sort was odd.
  const auto outward = [](std::uint32_t v, const typename FacetBuckets<dim>::Entry& e) {
    Facet f;
    f[0] = v;
    std::copy(e.rest.begin(), e.rest.end(), f.begin() + 1);
    if (!e.even)
      std::swap(f[0], f[1]);
    return f;
  };
  for (std::size_t v = 0; v < cells.n_vertices(); ++v)
    for (auto e = cells.begin(v); e != cells.end(v);) {
      auto group_end = e + 1;
      while (group_end != cells.end(v) && group_end->rest == e->rest)
        ++group_end;
      const auto n = group_end - e;
      if (n == 1 && boundary) {
        mesh.boundary_facets.push_back(outward(static_cast<std::uint32_t>(v), *e));
        mesh.boundary_ids.push_back(label_surface_boundary_id);
      } else if (n == 2) {
        const Label a = mesh.materials[e->item], b = mesh.materials[(e + 1)->item];
        if (a != b) {
          const auto& from = a < b ? *e : *(e + 1);
          mesh.interface_facets.push_back(outward(static_cast<std::uint32_t>(v), from));
          mesh.interface_materials.push_back({std::min(a, b), std::max(a, b)});
        }
      }
      e = group_end;
    }
}

template <int dim>
void rebuild_facets(CubeMesh<dim>& mesh, bool boundary) {
  auto listed_facets = mesh.boundary_facets;
  auto listed_ids = mesh.boundary_ids;
  if (boundary) {
    mesh.boundary_facets.clear();
    mesh.boundary_ids.clear();
  }
  hex::rebuild_facets(mesh, hex::box_face_masks(mesh));
  if (!boundary) {
    mesh.boundary_facets = std::move(listed_facets);
    mesh.boundary_ids = std::move(listed_ids);
  }
}

template void rebuild_facets(SimplexMesh<2>&, bool);
template void rebuild_facets(SimplexMesh<3>&, bool);
template void rebuild_facets(CubeMesh<2>&, bool);
template void rebuild_facets(CubeMesh<3>&, bool);

} // namespace labelmesh
