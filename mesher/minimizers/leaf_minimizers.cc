#include "mesher/minimizers/leaf_minimizers.h"

#include "mesher/core/parallel.h"

#include <algorithm>
#include <optional>

namespace labelmesh {

template <int dim>
CellBox<dim> LeafMinimizers<dim>::cell_box(std::size_t s) const {
  using Index = std::ptrdiff_t;
  const auto c = lattice_.cell_index(s);
  CellBox<dim> box;
  for (int d = 0; d < dim; ++d) {
    const Index real = c[d] - 1; // the cell spans grid points real and real + 1
    const double h = volume_.spacing[d];
    if (real < 0) {
      box.pinned[d] = true;
      box.pinned_value[d] = -0.5 * h;
    } else if (real + 1 >= static_cast<Index>(lattice_.n_points[d])) {
      box.pinned[d] = true;
      box.pinned_value[d] = (double(volume_.size[d]) - 0.5) * h;
    }
    box.lower[d] = box.pinned[d] ? box.pinned_value[d] : double(octree_.voxel_of(d, real)) * h;
    box.upper[d] = box.pinned[d] ? box.pinned_value[d] : double(octree_.voxel_of(d, real + 1)) * h;
  }
  return box;
}

template <int dim>
LeafMinimizers<dim>::LeafMinimizers(const LabelVolume<dim>& volume, const Octree<dim>& octree,
                                    const LeafLattice<dim>& lattice,
                                    const HermiteData<dim>& hermite,
                                    const MeshingParameters& parameters)
    : volume_(volume), octree_(octree), lattice_(lattice) {
  using Index = std::ptrdiff_t;
  const std::size_t n = lattice.total_cells;
  this->resize(n, parameters.threads);
  std::vector<std::size_t> boundary_cells(std::max(1u, parameters.threads), 0);
  const std::vector<Label>& labels = hermite.point_labels();
  // Blocks taken by the threads as they become free: the cells with Hermite data, the costly
  // ones, gather where the labels are. Each cell's minimizer is its own, on any thread.
  std::vector<std::optional<CellMinimizer<dim>>> minimizers(std::max(1u, parameters.threads));
  parallel_for_blocks(
      n, 1 << 12, parameters.threads,
      [&](std::size_t, std::size_t begin, std::size_t end, unsigned int thread) {
        if (!minimizers[thread])
          minimizers[thread].emplace(parameters.qef_truncation, parameters.cell_margin);
        CellMinimizer<dim>& minimizer = *minimizers[thread];
        for (std::size_t s = begin; s < end; ++s) {
          const auto box = cell_box(s);
          const auto c = lattice.cell_index(s);
          minimizer.clear();
          // The cell's edges: for each axis, the 2^(dim-1) edges between corners that are real grid
          // points. All materials' Hermite data go into the one QEF.
          for (int d = 0; d < dim; ++d)
            for (int corner = 0; corner < (1 << dim); ++corner) {
              if (corner & (1 << d))
                continue;
              std::array<Index, dim> k;
              bool real = true;
              for (int e = 0; e < dim; ++e) {
                k[e] = c[e] - 1 + ((corner >> e) & 1);
                const Index limit = static_cast<Index>(lattice.n_points[e]) - (e == d ? 1 : 0);
                real = real && k[e] >= 0 && k[e] < limit;
              }
              if (!real)
                continue;
              // An edge is a material change edge exactly where its ends' labels differ: most
              // are not, and need no search of the edge list.
              const std::size_t p = lattice.point(k);
              if (!labels.empty() && labels[p] == labels[p + lattice.point_stride[d]])
                continue;
              if (const auto* edge = hermite.find(p, d))
                minimizer.add(edge->position, edge->normal);
            }
          this->set(s, box.centre(), minimizer.solve(box), !minimizer.empty());
          if (!minimizer.empty())
            ++boundary_cells[thread];
        }
      });
  for (const auto b : boundary_cells)
    n_boundary_cells_ += b;
}

template class LeafMinimizers<2>;
template class LeafMinimizers<3>;

} // namespace labelmesh
