#include "mesher/elements/hex_conformity.h"

#include "mesher/elements/conformity_tally.h"
#include "mesher/quality/hex_quality.h"

#include <algorithm>

namespace labelmesh {

namespace {

template <int dim>
struct FacetEntry {
  typename CubeMesh<dim>::Facet key; // canonical
  std::uint32_t item;                // cell, or listed facet
  bool forward;

  bool operator<(const FacetEntry& o) const {
    return key < o.key || (key == o.key && item < o.item);
  }
};

template <int dim, typename List>
std::vector<FacetEntry<dim>> listed_entries(const List& facets) {
  std::vector<FacetEntry<dim>> entries(facets.size());
  for (std::size_t f = 0; f < facets.size(); ++f) {
    entries[f].key = canonical_facet(facets[f], &entries[f].forward);
    entries[f].item = static_cast<std::uint32_t>(f);
  }
  std::sort(entries.begin(), entries.end());
  return entries;
}

template <int dim>
std::pair<const FacetEntry<dim>*, const FacetEntry<dim>*>
find_all(const std::vector<FacetEntry<dim>>& entries, const typename CubeMesh<dim>::Facet& key) {
  const auto less = [](const FacetEntry<dim>& a, const FacetEntry<dim>& b) {
    return a.key < b.key;
  };
  FacetEntry<dim> probe{key, 0, false};
  const auto lo = std::lower_bound(entries.begin(), entries.end(), probe, less);
  const auto hi = std::upper_bound(lo, entries.end(), probe, less);
  return {entries.data() + (lo - entries.begin()), entries.data() + (hi - entries.begin())};
}

} // namespace

template <int dim>
double cell_measure(const CubeMesh<dim>& mesh, std::size_t c) {
  return cube_measure<dim>(cell_points(mesh, c));
}

template <int dim>
double facet_measure(const CubeMesh<dim>& mesh, const typename CubeMesh<dim>::Facet& facet) {
  if constexpr (dim == 2)
    return (mesh.vertices[facet[1]] - mesh.vertices[facet[0]]).norm();
  else {
    // Bilinear patch x(u, v) through the cyclic a b c d; 3x3 Gauss for |x_u x x_v|.
    const Point<3>& a = mesh.vertices[facet[0]];
    const Point<3>& b = mesh.vertices[facet[1]];
    const Point<3>& c = mesh.vertices[facet[2]];
    const Point<3>& d = mesh.vertices[facet[3]];
    const double g[3] = {0.5 - 0.5 * std::sqrt(0.6), 0.5, 0.5 + 0.5 * std::sqrt(0.6)};
    const double w[3] = {5. / 18, 8. / 18, 5. / 18};
    double area = 0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        const double u = g[i], v = g[j];
        const Point<3> xu = (1 - v) * (b - a) + v * (c - d);
        const Point<3> xv = (1 - u) * (d - a) + u * (c - b);
        area += w[i] * w[j] * xu.cross(xv).norm();
      }
    return area;
  }
}

template <int dim>
ConformityReport check_conformity(const CubeMesh<dim>& mesh) {
  using Facet = typename CubeMesh<dim>::Facet;
  constexpr int n_faces = CubeMesh<dim>::facets_per_cell;
  constexpr auto faces = cube_faces<dim>();
  ConformityReport report;
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    if (!cube_is_valid<dim>(cell_points(mesh, c)))
      ++report.non_positive_cells;

  std::vector<FacetEntry<dim>> cells(mesh.n_cells() * n_faces);
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    for (int f = 0; f < n_faces; ++f) {
      Facet facet;
      for (int v = 0; v < CubeMesh<dim>::vertices_per_facet; ++v)
        facet[v] = mesh.cells[c][faces[f][v]];
      auto& e = cells[c * n_faces + f];
      e.key = canonical_facet(facet, &e.forward);
      e.item = static_cast<std::uint32_t>(c);
    }
  std::sort(cells.begin(), cells.end());
  const auto boundary = listed_entries<dim>(mesh.boundary_facets);
  const auto interfaces = listed_entries<dim>(mesh.interface_facets);
  ConformityTally<dim, CubeMesh<dim>, bool (*)(const FacetEntry<dim>&)> tally(
      mesh, report, [](const FacetEntry<dim>& e) { return e.forward; }, true);
  for (auto e = cells.begin(); e != cells.end();) {
    auto group_end = e + 1;
    while (group_end != cells.end() && group_end->key == e->key)
      ++group_end;
    tally.add(
        e, group_end, [&] { return find_all<dim>(boundary, e->key); },
        [&] { return find_all<dim>(interfaces, e->key); }, report);
    e = group_end;
  }
  tally.finish(1);
  return report;
}

template <int dim>
MeshStatistics compute_statistics(const CubeMesh<dim>& mesh) {
  using Facet = typename CubeMesh<dim>::Facet;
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
  if (mesh.boundary_facets.empty())
    return s;
  const auto boundary = listed_entries<dim>(mesh.boundary_facets);
  constexpr auto faces = cube_faces<dim>();
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    for (int f = 0; f < CubeMesh<dim>::facets_per_cell; ++f) {
      Facet facet;
      for (int v = 0; v < CubeMesh<dim>::vertices_per_facet; ++v)
        facet[v] = mesh.cells[c][faces[f][v]];
      const auto [lo, hi] = find_all<dim>(boundary, canonical_facet(facet));
      if (lo == hi)
        continue;
      const double a = facet_measure<dim>(mesh, mesh.boundary_facets[lo->item]);
      s.materials[mesh.materials[c]].surface_area += a;
      s.boundary_area += a;
    }
  return s;
}

template ConformityReport check_conformity<2>(const CubeMesh<2>&);
template ConformityReport check_conformity<3>(const CubeMesh<3>&);
template double cell_measure<2>(const CubeMesh<2>&, std::size_t);
template double cell_measure<3>(const CubeMesh<3>&, std::size_t);
template double facet_measure<2>(const CubeMesh<2>&, const CubeMesh<2>::Facet&);
template double facet_measure<3>(const CubeMesh<3>&, const CubeMesh<3>::Facet&);
template MeshStatistics compute_statistics<2>(const CubeMesh<2>&);
template MeshStatistics compute_statistics<3>(const CubeMesh<3>&);

} // namespace labelmesh
