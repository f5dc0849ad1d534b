#include "mesher/elements/hex_pinches.h"

#include "mesher/core/union_find.h"
#include "mesher/elements/hex_conformity.h"

#include <algorithm>

namespace labelmesh {

namespace {

constexpr std::uint32_t none = ~std::uint32_t(0);

template <int dim>
typename CubeMesh<dim>::Facet face_of(const CubeMesh<dim>& mesh, std::size_t c, int f) {
  typename CubeMesh<dim>::Facet facet;
  for (int v = 0; v < CubeMesh<dim>::vertices_per_facet; ++v)
    facet[v] = mesh.cells[c][cube_faces<dim>()[f][v]];
  return facet;
}

// Face neighbours (none at the boundary) and the cells around every vertex.
template <int dim>
struct Adjacency {
  static constexpr int nf = 2 * dim;
  std::vector<std::uint32_t> across, offsets, cells;
  std::vector<std::pair<typename CubeMesh<dim>::Facet, std::uint32_t>> faces; // canonical, c*nf+f

  explicit Adjacency(const CubeMesh<dim>& mesh) {
    across.assign(mesh.n_cells() * nf, none);
    faces.reserve(mesh.n_cells() * nf);
    for (std::size_t c = 0; c < mesh.n_cells(); ++c)
      for (int f = 0; f < nf; ++f)
        faces.emplace_back(canonical_facet(face_of(mesh, c, f)),
                           static_cast<std::uint32_t>(c * nf + f));
    std::sort(faces.begin(), faces.end());
    for (std::size_t i = 0; i + 1 < faces.size(); ++i)
      if (faces[i].first == faces[i + 1].first) {
        across[faces[i].second] = faces[i + 1].second / nf;
        across[faces[i + 1].second] = faces[i].second / nf;
      }
    offsets.assign(mesh.n_vertices() + 1, 0);
    for (const auto& cell : mesh.cells)
      for (const auto v : cell)
        ++offsets[v + 1];
    for (std::size_t v = 0; v < mesh.n_vertices(); ++v)
      offsets[v + 1] += offsets[v];
    cells.resize(offsets.back());
    std::vector<std::uint32_t> fill(offsets.begin(), offsets.end() - 1);
    for (std::size_t c = 0; c < mesh.n_cells(); ++c)
      for (const auto v : mesh.cells[c])
        cells[fill[v]++] = static_cast<std::uint32_t>(c);
  }
};

// The groups of cells around vertex v: group[i] is the group of offsets[v] + i.
template <int dim>
std::vector<std::uint32_t> vertex_groups(const CubeMesh<dim>& mesh, const Adjacency<dim>& a,
                                         std::uint32_t v) {
  const std::size_t begin = a.offsets[v], n = a.offsets[v + 1] - begin;
  UnionFind groups(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = a.cells[begin + i];
    int k = 0;
    while (mesh.cells[c][k] != v)
      ++k;
    for (int f = 0; f < 2 * dim; ++f) {
      const auto& face = cube_faces<dim>()[f];
      if (std::find(face.begin(), face.end(), k) == face.end())
        continue;
      const auto other = a.across[c * 2 * dim + f];
      for (std::size_t j = 0; j < n; ++j)
        if (a.cells[begin + j] == other)
          groups.join(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j));
    }
  }
  std::vector<std::uint32_t> out(n);
  for (std::size_t i = 0; i < n; ++i)
    out[i] = groups.find(static_cast<std::uint32_t>(i));
  return out;
}

} // namespace

template <int dim>
PinchCount count_pinches(const CubeMesh<dim>& mesh) {
  PinchCount count;
  const Adjacency<dim> a(mesh);
  std::vector<char> pinched(mesh.n_vertices(), 0);
  for (std::size_t v = 0; v < mesh.n_vertices(); ++v) {
    const auto groups = vertex_groups(mesh, a, static_cast<std::uint32_t>(v));
    std::size_t distinct = 0;
    for (std::size_t i = 0; i < groups.size(); ++i)
      distinct += groups[i] == i;
    if (distinct > 1) {
      ++count.vertices;
      count.extra_vertices += distinct - 1;
      pinched[v] = 1;
    }
  }
  if constexpr (dim == 3) {
    // Cells around each edge, joined through faces containing the edge.
    std::vector<std::pair<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t>> edges;
    for (std::size_t c = 0; c < mesh.n_cells(); ++c)
      for (int k = 0; k < 8; ++k)
        for (int d = 0; d < 3; ++d)
          if (!(k & (1 << d))) {
            const auto p = mesh.cells[c][k], q = mesh.cells[c][k | (1 << d)];
            edges.push_back({{std::min(p, q), std::max(p, q)}, static_cast<std::uint32_t>(c)});
          }
    std::sort(edges.begin(), edges.end());
    for (std::size_t i = 0; i < edges.size();) {
      std::size_t j = i + 1;
      while (j < edges.size() && edges[j].first == edges[i].first)
        ++j;
      UnionFind groups(j - i);
      const auto [p, q] = edges[i].first;
      for (std::size_t x = i; x < j; ++x) {
        const auto c = edges[x].second;
        for (int f = 0; f < 6; ++f) {
          const auto face = face_of(mesh, c, f);
          if (std::find(face.begin(), face.end(), p) == face.end() ||
              std::find(face.begin(), face.end(), q) == face.end())
            continue;
          const auto other = a.across[c * 6 + f];
          for (std::size_t y = i; y < j; ++y)
            if (edges[y].second == other)
              groups.join(static_cast<std::uint32_t>(x - i), static_cast<std::uint32_t>(y - i));
        }
      }
      std::size_t distinct = 0;
      for (std::size_t x = 0; x < j - i; ++x)
        distinct += groups.find(static_cast<std::uint32_t>(x)) == x;
      if (distinct > 1) {
        ++count.edges;
        if (!pinched[p] && !pinched[q])
          ++count.edges_with_connected_ends;
      }
      i = j;
    }
  }
  return count;
}

template <int dim>
std::size_t split_pinched_vertices(CubeMesh<dim>& mesh) {
  constexpr int nf = 2 * dim;
  const Adjacency<dim> a(mesh);
  // Each listed facet by the cell face it is (boundary: its cell; interface: the smaller label's
  // cell, whose face order the facet has).
  const auto locate = [&](const typename CubeMesh<dim>::Facet& facet, bool interface,
                          Label from) -> std::uint32_t {
    const auto key = canonical_facet(facet);
    auto it =
        std::lower_bound(a.faces.begin(), a.faces.end(), std::make_pair(key, std::uint32_t(0)));
    for (; it != a.faces.end() && it->first == key; ++it)
      if (!interface || mesh.materials[it->second / nf] == from)
        return it->second;
    return none;
  };
  std::vector<std::uint32_t> boundary_face(mesh.boundary_facets.size());
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f)
    boundary_face[f] = locate(mesh.boundary_facets[f], false, 0);
  std::vector<std::uint32_t> interface_face(mesh.interface_facets.size());
  for (std::size_t f = 0; f < mesh.interface_facets.size(); ++f)
    interface_face[f] = locate(mesh.interface_facets[f], true, mesh.interface_materials[f][0]);

  std::size_t added = 0;
  const std::size_t n_vertices = mesh.n_vertices();
  for (std::size_t v = 0; v < n_vertices; ++v) {
    const auto groups = vertex_groups(mesh, a, static_cast<std::uint32_t>(v));
    const std::size_t begin = a.offsets[v];
    for (std::size_t g = 0; g < groups.size(); ++g) {
      if (groups[g] != g || g == groups[0])
        continue; // the group of the first cell keeps v
      const auto copy = static_cast<std::uint32_t>(mesh.vertices.size());
      mesh.vertices.push_back(mesh.vertices[v]);
      ++added;
      for (std::size_t i = 0; i < groups.size(); ++i)
        if (groups[i] == g)
          for (auto& w : mesh.cells[a.cells[begin + i]])
            if (w == v)
              w = copy;
    }
  }
  if (added == 0)
    return 0;
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f)
    if (boundary_face[f] != none)
      mesh.boundary_facets[f] = face_of(mesh, boundary_face[f] / nf, boundary_face[f] % nf);
  for (std::size_t f = 0; f < mesh.interface_facets.size(); ++f)
    if (interface_face[f] != none)
      mesh.interface_facets[f] = face_of(mesh, interface_face[f] / nf, interface_face[f] % nf);
  return added;
}

template PinchCount count_pinches<2>(const CubeMesh<2>&);
template PinchCount count_pinches<3>(const CubeMesh<3>&);
template std::size_t split_pinched_vertices<2>(CubeMesh<2>&);
template std::size_t split_pinched_vertices<3>(CubeMesh<3>&);

} // namespace labelmesh
