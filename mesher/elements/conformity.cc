#include "mesher/elements/conformity.h"

#include "mesher/elements/conformity_tally.h"
#include "mesher/elements/facet_buckets.h"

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
ConformityReport check_conformity(const SimplexMesh<dim>& mesh) {
  using Facet = std::array<std::uint32_t, dim>;
  ConformityReport report;
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    if (!(cell_measure(mesh, c) > 0))
      ++report.non_positive_cells;

  // Every cell's facets, outward oriented.
  const auto cells = outward_simplex_facets<dim>(mesh.n_vertices(), mesh.cells);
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
  // Unlike the hex check, two cells on the same side of a facet are not counted (as before).
  ConformityTally<dim, SimplexMesh<dim>, bool (*)(const typename FacetBuckets<dim>::Entry&)> tally(
      mesh, report, [](const typename FacetBuckets<dim>::Entry& e) { return e.even; }, false);
  for (std::size_t v = 0; v < cells.n_vertices(); ++v)
    for (auto e = cells.begin(v); e != cells.end(v);) {
      auto group_end = e + 1;
      while (group_end != cells.end(v) && group_end->rest == e->rest)
        ++group_end;
      Facet f;
      f[0] = static_cast<std::uint32_t>(v);
      std::copy(e->rest.begin(), e->rest.end(), f.begin() + 1);
      tally.add(
          e, group_end, [&] { return boundary.find(f); }, [&] { return interfaces.find(f); });
      e = group_end;
    }
  tally.finish();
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

template ConformityReport check_conformity<2>(const SimplexMesh<2>&);
template ConformityReport check_conformity<3>(const SimplexMesh<3>&);
template double cell_measure<2>(const SimplexMesh<2>&, std::size_t);
template double cell_measure<3>(const SimplexMesh<3>&, std::size_t);

} // namespace labelmesh
