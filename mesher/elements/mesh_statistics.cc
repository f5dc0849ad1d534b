#include "mesher/elements/mesh_statistics.h"

#include "mesher/core/label_sums.h"
#include "mesher/core/parallel.h"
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

namespace {

// What one block of cells adds: per material and the outer boundary.
struct BlockStatistics {
  std::vector<std::pair<Label, MaterialStatistics>> materials;
  double boundary_area = 0;
};

constexpr std::size_t cells_per_block = 1 << 16;

} // namespace

template <int dim>
MeshStatistics compute_statistics(const SimplexMesh<dim>& mesh, const unsigned int threads) {
  // The material of each boundary facet is that of the one cell it bounds.
  using Facet = std::array<std::uint32_t, dim>;
  const FacetBuckets<dim> boundary(mesh.n_vertices(), mesh.boundary_facets.size(),
                                   [&](std::size_t i, Facet& f, std::uint32_t& item) {
                                     f = mesh.boundary_facets[i];
                                     item = static_cast<std::uint32_t>(i);
                                   });
  std::vector<BlockStatistics> blocks(number_of_blocks(mesh.n_cells(), cells_per_block));
  parallel_for_blocks(
      mesh.n_cells(), cells_per_block, threads,
      [&](const std::size_t b, const std::size_t begin, const std::size_t end, unsigned int) {
        BlockStatistics& block = blocks[b];
        for (std::size_t c = begin; c < end; ++c) {
          MaterialStatistics& m = label_sum(block.materials, mesh.materials[c]);
          ++m.cells;
          m.volume += cell_measure(mesh, c);
          if (mesh.boundary_facets.empty())
            continue;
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
            m.surface_area += a;
            block.boundary_area += a;
          }
        }
      });
  // Merged in block order: the same sums on any number of threads.
  MeshStatistics s;
  for (const BlockStatistics& block : blocks) {
    for (const auto& [label, part] : block.materials) {
      MaterialStatistics& m = s.materials[label];
      m.cells += part.cells;
      m.volume += part.volume;
      m.surface_area += part.surface_area;
      s.total_volume += part.volume;
    }
    s.boundary_area += block.boundary_area;
  }
  for (std::size_t f = 0; f < mesh.interface_facets.size(); ++f) {
    const double a = facet_measure<dim>(mesh, mesh.interface_facets[f]);
    const auto& pair = mesh.interface_materials[f];
    s.interface_areas[{pair[0], pair[1]}] += a;
    s.materials[pair[0]].surface_area += a;
    s.materials[pair[1]].surface_area += a;
  }
  return s;
}

template MeshStatistics compute_statistics<2>(const SimplexMesh<2>&, unsigned int);
template MeshStatistics compute_statistics<3>(const SimplexMesh<3>&, unsigned int);
template double facet_measure<2>(const SimplexMesh<2>&, const std::array<std::uint32_t, 2>&);
template double facet_measure<3>(const SimplexMesh<3>&, const std::array<std::uint32_t, 3>&);

} // namespace labelmesh
