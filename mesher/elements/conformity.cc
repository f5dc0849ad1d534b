#include "mesher/elements/conformity.h"

#include <algorithm>
#include <sstream>

namespace labelmesh {

namespace {

template <int dim>
struct FacetRecord {
  std::array<std::uint32_t, dim> sorted;
  std::uint32_t cell;
  bool even; // the cell's outward orientation of this facet is an even permutation of sorted
};

// Parity of the permutation that sorts a (small) array.
template <std::size_t n>
bool sort_with_parity(std::array<std::uint32_t, n>& a) {
  bool even = true;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j + 1 < n - i; ++j)
      if (a[j] > a[j + 1]) {
        std::swap(a[j], a[j + 1]);
        even = !even;
      }
  return even;
}

} // namespace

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
  ConformityReport report;
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    if (!(cell_measure(mesh, c) > 0))
      ++report.non_positive_cells;

  // Outward facets of each cell: the facet opposite vertex k, ordered so that its right-hand
  // normal points away from vertex k.
  std::vector<FacetRecord<dim>> facets;
  facets.reserve(mesh.n_cells() * (dim + 1));
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    const auto& v = mesh.cells[c];
    for (int k = 0; k <= dim; ++k) {
      std::array<std::uint32_t, dim> f;
      int j = 0;
      for (int i = 0; i <= dim; ++i)
        if (i != k)
          f[j++] = v[i];
      // The facet opposite vertex k of a positive simplex, vertices in cell order, is outward
      // for even k and inward for odd k (in 2D and 3D alike).
      const bool even = sort_with_parity(f);
      const bool flip = k % 2 == 1;
      facets.push_back({f, static_cast<std::uint32_t>(c), flip ? !even : even});
    }
  }
  std::sort(facets.begin(), facets.end(), [](const auto& a, const auto& b) {
    return a.sorted < b.sorted || (a.sorted == b.sorted && a.cell < b.cell);
  });

  // Listed boundary and interface facets, sorted, with their orientation parity.
  const auto list = [](const auto& input) {
    std::vector<std::pair<std::array<std::uint32_t, dim>, bool>> out;
    for (auto f : input) {
      const bool even = sort_with_parity(f);
      out.emplace_back(f, even);
    }
    std::sort(out.begin(), out.end());
    return out;
  };
  const auto boundary = list(mesh.boundary_facets);
  auto interfaces = list(mesh.interface_facets);
  std::vector<char> boundary_matched(boundary.size(), 0), interface_matched(interfaces.size(), 0);
  // Orientation of listed interface facets is from the smaller label to the larger.
  std::vector<std::pair<std::array<std::uint32_t, dim>, std::size_t>> interface_index;
  for (std::size_t i = 0; i < mesh.interface_facets.size(); ++i) {
    auto f = mesh.interface_facets[i];
    sort_with_parity(f);
    interface_index.emplace_back(f, i);
  }
  std::sort(interface_index.begin(), interface_index.end());

  for (std::size_t i = 0; i < facets.size();) {
    std::size_t j = i + 1;
    while (j < facets.size() && facets[j].sorted == facets[i].sorted)
      ++j;
    const auto& f = facets[i].sorted;
    if (j - i > 2)
      ++report.over_shared_facets;
    else if (j - i == 1) {
      ++report.boundary_facets;
      const auto it = std::lower_bound(boundary.begin(), boundary.end(), std::make_pair(f, false));
      const auto match =
          it != boundary.end() && it->first == f
              ? it
              : std::lower_bound(boundary.begin(), boundary.end(), std::make_pair(f, true));
      if (match == boundary.end() || match->first != f)
        ++report.open_facets;
      else {
        boundary_matched[static_cast<std::size_t>(match - boundary.begin())] = 1;
        if (match->second != facets[i].even)
          ++report.misoriented_boundary_facets;
      }
    } else {
      const Label a = mesh.materials[facets[i].cell], b = mesh.materials[facets[i + 1].cell];
      const auto it = std::lower_bound(interface_index.begin(), interface_index.end(),
                                       std::make_pair(f, std::size_t(0)));
      const bool listed = it != interface_index.end() && it->first == f;
      if (a == b) {
        ++report.interior_facets;
        if (listed)
          ++report.interface_mismatches;
      } else {
        ++report.interface_facets;
        bool good = listed && (it + 1 == interface_index.end() || (it + 1)->first != f);
        if (good) {
          const std::size_t k = it->second;
          const auto& pair = mesh.interface_materials[k];
          good = pair[0] == std::min(a, b) && pair[1] == std::max(a, b);
          // Listed orientation must be outward from the smaller label's cell.
          const auto& from = mesh.materials[facets[i].cell] == pair[0] ? facets[i] : facets[i + 1];
          auto listed_facet = mesh.interface_facets[k];
          const bool listed_even = sort_with_parity(listed_facet);
          good = good && listed_even == from.even;
          interface_matched[static_cast<std::size_t>(
              std::lower_bound(interfaces.begin(), interfaces.end(),
                               std::make_pair(f, listed_even)) -
              interfaces.begin())] = 1;
        }
        if (!good)
          ++report.interface_mismatches;
      }
    }
    i = j;
  }
  for (const char m : boundary_matched)
    if (!m)
      ++report.unmatched_boundary_facets;
  for (const char m : interface_matched)
    if (!m)
      ++report.interface_mismatches;

  std::vector<char> used(mesh.n_vertices(), 0);
  for (const auto& cell : mesh.cells)
    for (const auto v : cell)
      used[v] = 1;
  for (const char u : used)
    if (!u)
      ++report.unused_vertices;
  std::vector<std::array<double, dim>> positions(mesh.n_vertices());
  for (std::size_t v = 0; v < mesh.n_vertices(); ++v)
    for (int d = 0; d < dim; ++d)
      positions[v][d] = mesh.vertices[v][d];
  std::sort(positions.begin(), positions.end());
  for (std::size_t v = 1; v < positions.size(); ++v)
    if (positions[v] == positions[v - 1])
      ++report.duplicate_vertices;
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
