#include "mesher/elements/conformity.h"

#include "mesher/core/parallel.h"
#include "mesher/elements/conformity_tally.h"
#include "mesher/elements/facet_buckets.h"
#include "mesher/elements/vertex_star.h"

#include <algorithm>
#include <sstream>

namespace labelmesh {

template <int dim>
double cell_measure(const SimplexMesh<dim>& mesh, std::size_t c) {
  const auto& v = mesh.cells[c];
  Matrix<dim> m;
  for (int d = 0; d < dim; ++d)
    m.col(d) = mesh.vertices[v[d + 1]] - mesh.vertices[v[0]];
  return m.determinant() / (dim == 3 ? 6.0 : 2.0);
}

template <int dim>
ConformityReport check_conformity(const SimplexMesh<dim>& mesh, unsigned int threads) {
  using Facet = std::array<std::uint32_t, dim>;
  using Entry = typename FacetBuckets<dim>::Entry;
  threads = std::max(1u, threads);
  ConformityReport report;
  std::vector<std::size_t> non_positive(threads, 0);
  parallel_for_chunks(mesh.n_cells(), threads, [&](std::size_t begin, std::size_t end, unsigned t) {
    std::size_t count = 0; // not non_positive[t]: no false sharing
    for (std::size_t c = begin; c < end; ++c)
      count += !(cell_measure(mesh, c) > 0);
    non_positive[t] = count;
  });
  for (const auto n : non_positive)
    report.non_positive_cells += n;

  const FacetBuckets<dim> boundary(mesh.n_vertices(), mesh.boundary_facets.size(),
                                   [&](std::size_t i, Facet& f, std::uint32_t& item) {
                                     f = mesh.boundary_facets[i];
                                     item = static_cast<std::uint32_t>(i);
                                   });
  const FacetBuckets<dim> interfaces(mesh.n_vertices(), mesh.interface_facets.size(),
                                     [&](std::size_t i, Facet& f, std::uint32_t& item) {
                                       f = mesh.interface_facets[i];
                                       item = static_cast<std::uint32_t>(i);
                                     });
  // The cells' facets are found from the cells around their smallest vertex, vertex by vertex,
  // rather than all listed at once: a star is a quarter of the facet list's memory.
  VertexStar cells_of;
  cells_of.build(mesh.n_vertices(), mesh.cells, {}, threads);
  // Unlike the hex check, two cells on the same side of a facet are not counted (as before).
  ConformityTally<dim, SimplexMesh<dim>, bool (*)(const Entry&)> tally(
      mesh, report, [](const Entry& e) { return e.even; }, false);
  // Fixed blocks of vertices, taken by threads as they become free (vertices differ in the
  // number of cells around them); the counts are integers, the same in any order.
  std::vector<PerThread<ConformityReport>> counts(threads);
  constexpr std::size_t vertices_per_block = 1 << 14;
  parallel_for_blocks(
      mesh.n_vertices(), vertices_per_block, threads,
      [&](std::size_t, const std::size_t begin, const std::size_t end, const unsigned int thread) {
        std::vector<Entry> entries;
        for (std::size_t v = begin; v < end; ++v) {
          // The outward facets of the cells around v whose smallest vertex is v.
          entries.clear();
          for (auto c = cells_of.begin(v); c != cells_of.end(v); ++c) {
            // A facet of the cell has v as its smallest vertex only if at most one of the cell's
            // vertices is smaller than v, and then only the facet opposite that one.
            const auto& cell = mesh.cells[*c];
            int smaller = 0, opposite = -1;
            for (int k = 0; k <= dim; ++k)
              if (cell[k] < v) {
                ++smaller;
                opposite = k;
              }
            if (smaller > 1)
              continue;
            for (int k = 0; k <= dim; ++k) {
              if (cell[k] == v || (smaller == 1 && k != opposite))
                continue;
              Facet f = outward_simplex_facet<dim>(cell, k);
              const bool even = sort_with_parity(f); // and f[0] == v, by the test above
              Entry e;
              std::copy(f.begin() + 1, f.end(), e.rest.begin());
              e.item = *c;
              e.even = even;
              entries.push_back(e);
            }
          }
          std::sort(entries.begin(), entries.end());
          for (auto e = entries.begin(); e != entries.end();) {
            auto group_end = e + 1;
            while (group_end != entries.end() && group_end->rest == e->rest)
              ++group_end;
            Facet f;
            f[0] = static_cast<std::uint32_t>(v);
            std::copy(e->rest.begin(), e->rest.end(), f.begin() + 1);
            tally.add(
                e, group_end, [&] { return boundary.find(f); }, [&] { return interfaces.find(f); },
                counts[thread].value);
            e = group_end;
          }
        }
      });
  for (const auto& [c] : counts) {
    report.over_shared_facets += c.over_shared_facets;
    report.open_facets += c.open_facets;
    report.unmatched_boundary_facets += c.unmatched_boundary_facets;
    report.misoriented_boundary_facets += c.misoriented_boundary_facets;
    report.interface_mismatches += c.interface_mismatches;
    report.interior_facets += c.interior_facets;
    report.boundary_facets += c.boundary_facets;
    report.interface_facets += c.interface_facets;
  }
  tally.finish(threads);
  return report;
}

std::string ConformityReport::summary() const {
  std::ostringstream s;
  s << "non-positive cells " << non_positive_cells << ", facets shared by >2 cells "
    << over_shared_facets << ", open facets " << open_facets << ", unmatched boundary facets "
    << unmatched_boundary_facets << ", misoriented boundary facets " << misoriented_boundary_facets
    << ", interface mismatches " << interface_mismatches << ", duplicate vertices "
    << duplicate_vertices << ", unused vertices " << unused_vertices << " (interior facets "
    << interior_facets << ", interface facets " << interface_facets << ", boundary facets "
    << boundary_facets << ")";
  return s.str();
}

template ConformityReport check_conformity<2>(const SimplexMesh<2>&, unsigned int);
template ConformityReport check_conformity<3>(const SimplexMesh<3>&, unsigned int);
template double cell_measure<2>(const SimplexMesh<2>&, std::size_t);
template double cell_measure<3>(const SimplexMesh<3>&, std::size_t);

} // namespace labelmesh
