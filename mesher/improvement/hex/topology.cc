#include "mesher/improvement/hex/topology.h"

#include "mesher/elements/hex_conformity.h"

#include <algorithm>
#include <map>

namespace labelmesh::hex {

namespace {

template <int dim>
struct FaceEntry {
  typename CubeMesh<dim>::Facet key;
  std::uint32_t cell;
  std::uint8_t face;
  bool operator<(const FaceEntry& o) const {
    return key < o.key || (key == o.key && (cell < o.cell || (cell == o.cell && face < o.face)));
  }
};

template <int dim>
typename CubeMesh<dim>::Facet cell_face(const CubeMesh<dim>& mesh, std::size_t c, int f) {
  constexpr auto faces = cube_faces<dim>();
  typename CubeMesh<dim>::Facet facet;
  for (int v = 0; v < CubeMesh<dim>::vertices_per_facet; ++v)
    facet[v] = mesh.cells[c][faces[f][v]];
  return facet;
}

template <int dim>
std::vector<FaceEntry<dim>> sorted_faces(const CubeMesh<dim>& mesh) {
  constexpr int n_faces = 2 * dim;
  std::vector<FaceEntry<dim>> entries(mesh.n_cells() * n_faces);
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    for (int f = 0; f < n_faces; ++f) {
      auto& e = entries[c * n_faces + f];
      e.key = canonical_facet(cell_face(mesh, c, f));
      e.cell = static_cast<std::uint32_t>(c);
      e.face = static_cast<std::uint8_t>(f);
    }
  std::sort(entries.begin(), entries.end());
  return entries;
}

template <int dim>
struct ListedFacet {
  typename CubeMesh<dim>::Facet key;
  std::uint32_t index;
  bool operator<(const ListedFacet& o) const { return key < o.key; }
};

template <int dim>
std::vector<ListedFacet<dim>> sorted_listed(const std::vector<typename CubeMesh<dim>::Facet>& l) {
  std::vector<ListedFacet<dim>> s(l.size());
  for (std::size_t f = 0; f < l.size(); ++f)
    s[f] = {canonical_facet(l[f]), static_cast<std::uint32_t>(f)};
  std::sort(s.begin(), s.end());
  return s;
}

template <int dim>
const ListedFacet<dim>* find_listed(const std::vector<ListedFacet<dim>>& s,
                                    const typename CubeMesh<dim>::Facet& key) {
  const auto it = std::lower_bound(s.begin(), s.end(), ListedFacet<dim>{key, 0});
  return it != s.end() && it->key == key ? &*it : nullptr;
}

} // namespace

template <int dim>
CubeTopology<dim>::CubeTopology(const CubeMesh<dim>& mesh) {
  neighbour.assign(mesh.n_cells() * n_faces, no_cell);
  const auto entries = sorted_faces(mesh);
  for (std::size_t i = 0; i + 1 < entries.size(); ++i)
    if (entries[i].key == entries[i + 1].key) {
      const auto& a = entries[i];
      const auto& b = entries[i + 1];
      neighbour[a.cell * n_faces + a.face] = b.cell;
      neighbour[b.cell * n_faces + b.face] = a.cell;
      ++i;
    }
  cell_offsets.assign(mesh.n_vertices() + 1, 0);
  for (const auto& cell : mesh.cells)
    for (const auto v : cell)
      ++cell_offsets[v + 1];
  for (std::size_t v = 0; v < mesh.n_vertices(); ++v)
    cell_offsets[v + 1] += cell_offsets[v];
  vertex_cells.resize(cell_offsets.back());
  std::vector<std::uint32_t> fill(cell_offsets.begin(), cell_offsets.end() - 1);
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    for (const auto v : mesh.cells[c])
      vertex_cells[fill[v]++] = static_cast<std::uint32_t>(c);
}

template <int dim>
std::vector<std::uint8_t> box_face_masks(const CubeMesh<dim>& mesh) {
  std::vector<std::uint8_t> mask(mesh.n_vertices(), 0);
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f)
    if (mesh.boundary_ids[f] < 2 * dim)
      for (const auto v : mesh.boundary_facets[f])
        mask[v] |= std::uint8_t(1u << mesh.boundary_ids[f]);
  return mask;
}

template <int dim>
void rebuild_facets(CubeMesh<dim>& mesh, const std::vector<std::uint8_t>& box_mask) {
  const auto old_boundary = sorted_listed<dim>(mesh.boundary_facets);
  const std::vector<BoundaryId> old_ids = mesh.boundary_ids;
  const auto entries = sorted_faces(mesh);
  mesh.boundary_facets.clear();
  mesh.boundary_ids.clear();
  mesh.interface_facets.clear();
  mesh.interface_materials.clear();
  for (std::size_t i = 0; i < entries.size();) {
    std::size_t j = i + 1;
    while (j < entries.size() && entries[j].key == entries[i].key)
      ++j;
    const auto& e = entries[i];
    if (j - i == 1) {
      const auto facet = cell_face(mesh, e.cell, e.face);
      BoundaryId id = label_surface_boundary_id;
      if (const auto* listed = find_listed<dim>(old_boundary, e.key))
        id = old_ids[listed->index];
      else {
        std::uint8_t common = 0xff;
        for (const auto v : facet)
          common &= box_mask[v];
        for (int k = 0; k < 2 * dim; ++k)
          if (common & (1u << k)) {
            id = static_cast<BoundaryId>(k);
            break;
          }
      }
      mesh.boundary_facets.push_back(facet);
      mesh.boundary_ids.push_back(id);
    } else if (j - i == 2) {
      const auto& o = entries[i + 1];
      const Label a = mesh.materials[e.cell], b = mesh.materials[o.cell];
      if (a != b) {
        const auto& from = a < b ? e : o;
        mesh.interface_facets.push_back(cell_face(mesh, from.cell, from.face));
        mesh.interface_materials.push_back({std::min(a, b), std::max(a, b)});
      }
    }
    i = j;
  }
}

template <int dim>
void feature_facets(const CubeMesh<dim>& mesh, std::vector<typename CubeMesh<dim>::Facet>& facets,
                    std::vector<std::uint32_t>& keys, std::size_t& n_keys) {
  // The cell of each boundary facet, for its material.
  const auto entries = sorted_faces(mesh);
  std::map<std::pair<Label, std::int64_t>, std::uint32_t> key_number;
  const auto number = [&](Label a, std::int64_t b) {
    return key_number.emplace(std::make_pair(a, b), static_cast<std::uint32_t>(key_number.size()))
        .first->second;
  };
  facets.clear();
  keys.clear();
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f) {
    const auto key = canonical_facet(mesh.boundary_facets[f]);
    const auto it = std::lower_bound(entries.begin(), entries.end(), FaceEntry<dim>{key, 0, 0});
    const Label material = it != entries.end() && it->key == key ? mesh.materials[it->cell] : 0;
    facets.push_back(mesh.boundary_facets[f]);
    keys.push_back(number(material, -1 - std::int64_t(mesh.boundary_ids[f])));
  }
  for (std::size_t f = 0; f < mesh.interface_facets.size(); ++f) {
    facets.push_back(mesh.interface_facets[f]);
    keys.push_back(number(mesh.interface_materials[f][0], mesh.interface_materials[f][1]));
  }
  n_keys = key_number.size();
}

template <int dim>
Point<dim> facet_vector_area(const CubeMesh<dim>& mesh,
                             const typename CubeMesh<dim>::Facet& facet) {
  if constexpr (dim == 2) {
    const Point<2> t = mesh.vertices[facet[1]] - mesh.vertices[facet[0]];
    return Point<2>(t[1], -t[0]);
  } else
    return 0.5 * (mesh.vertices[facet[2]] - mesh.vertices[facet[0]])
                     .cross(mesh.vertices[facet[3]] - mesh.vertices[facet[1]]);
}

template <int dim>
VertexFeatures<dim> classify_vertices(const CubeMesh<dim>& mesh) {
  VertexFeatures<dim> out;
  const std::size_t n = mesh.n_vertices();
  out.box_mask = box_face_masks(mesh);
  out.feature.assign(n, Feature::interior);
  out.curve_neighbours.assign(n, {no_cell, no_cell});
  out.surface_key.assign(n, no_cell);
  std::vector<typename CubeMesh<dim>::Facet> facets;
  std::vector<std::uint32_t> keys;
  feature_facets(mesh, facets, keys, out.n_keys);

  // Per vertex: the keys of its feature facets (first key, and whether another one occurs).
  constexpr std::uint32_t none = no_cell, several = no_cell - 1;
  std::vector<std::uint32_t> key_of(n, none);
  for (std::size_t f = 0; f < facets.size(); ++f)
    for (const auto v : facets[f])
      key_of[v] = key_of[v] == none || key_of[v] == keys[f] ? keys[f] : several;

  // Edges of the feature facets (3D: quad sides; 2D: the facets themselves are the "edges" whose
  // end points are checked), with their keys.
  struct EdgeKey {
    std::uint32_t a, b, key;
    bool operator<(const EdgeKey& o) const {
      return a < o.a || (a == o.a && (b < o.b || (b == o.b && key < o.key)));
    }
  };
  std::vector<EdgeKey> edges;
  std::vector<std::vector<std::uint32_t>> ring(n);
  for (std::size_t f = 0; f < facets.size(); ++f) {
    const auto& facet = facets[f];
    const int m = static_cast<int>(facet.size());
    for (int i = 0; i < (m == 2 ? 1 : m); ++i) {
      const std::uint32_t a = facet[i], b = facet[(i + 1) % m];
      edges.push_back({std::min(a, b), std::max(a, b), keys[f]});
      ring[a].push_back(b);
      ring[b].push_back(a);
    }
  }
  std::sort(edges.begin(), edges.end());
  std::vector<std::vector<std::uint32_t>> feature_edges(n);
  std::vector<std::uint32_t> incident(n, 0); // 2D: feature segments per vertex
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i + 1;
    while (j < edges.size() && edges[j].a == edges[i].a && edges[j].b == edges[i].b)
      ++j;
    if constexpr (dim == 3) {
      const bool smooth = j - i == 2 && edges[i].key == edges[i + 1].key;
      if (!smooth) {
        feature_edges[edges[i].a].push_back(edges[i].b);
        feature_edges[edges[i].b].push_back(edges[i].a);
      }
    } else {
      incident[edges[i].a] += static_cast<std::uint32_t>(j - i);
      incident[edges[i].b] += static_cast<std::uint32_t>(j - i);
    }
    i = j;
  }
  out.ring_offsets.assign(n + 1, 0);
  for (std::size_t v = 0; v < n; ++v) {
    if (key_of[v] == none)
      continue;
    auto& r = ring[v];
    std::sort(r.begin(), r.end());
    r.erase(std::unique(r.begin(), r.end()), r.end());
    if constexpr (dim == 3) {
      const auto& fe = feature_edges[v];
      if (fe.empty() && key_of[v] != several) {
        out.feature[v] = Feature::surface;
        out.surface_key[v] = key_of[v];
      } else if (fe.size() == 2 && fe[0] != fe[1]) {
        out.feature[v] = Feature::curve;
        out.curve_neighbours[v] = {fe[0], fe[1]};
      } else
        out.feature[v] = Feature::corner;
    } else {
      if (incident[v] == 2 && key_of[v] != several && r.size() == 2) {
        out.feature[v] = Feature::surface;
        out.surface_key[v] = key_of[v];
      } else
        out.feature[v] = Feature::corner;
    }
  }
  for (std::size_t v = 0; v < n; ++v)
    out.ring_offsets[v + 1] =
        out.ring_offsets[v] +
        static_cast<std::uint32_t>(out.feature[v] == Feature::surface ? ring[v].size() : 0);
  out.ring.reserve(out.ring_offsets.back());
  for (std::size_t v = 0; v < n; ++v)
    if (out.feature[v] == Feature::surface)
      out.ring.insert(out.ring.end(), ring[v].begin(), ring[v].end());
  return out;
}

template <int dim>
std::array<Point<dim>, 2 * dim> box_plane_normals(const CubeMesh<dim>& mesh) {
  std::array<Point<dim>, 2 * dim> normals;
  for (auto& n : normals)
    n = Point<dim>::Zero();
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f)
    if (mesh.boundary_ids[f] < 2 * dim)
      normals[mesh.boundary_ids[f]] += facet_vector_area(mesh, mesh.boundary_facets[f]);
  for (auto& n : normals)
    if (n.norm() > 0)
      n.normalize();
  return normals;
}

template std::array<Point<2>, 4> box_plane_normals<2>(const CubeMesh<2>&);
template std::array<Point<3>, 6> box_plane_normals<3>(const CubeMesh<3>&);
template struct CubeTopology<2>;
template struct CubeTopology<3>;
template std::vector<std::uint8_t> box_face_masks<2>(const CubeMesh<2>&);
template std::vector<std::uint8_t> box_face_masks<3>(const CubeMesh<3>&);
template void rebuild_facets<2>(CubeMesh<2>&, const std::vector<std::uint8_t>&);
template void rebuild_facets<3>(CubeMesh<3>&, const std::vector<std::uint8_t>&);
template VertexFeatures<2> classify_vertices<2>(const CubeMesh<2>&);
template VertexFeatures<3> classify_vertices<3>(const CubeMesh<3>&);
template void feature_facets<2>(const CubeMesh<2>&, std::vector<CubeMesh<2>::Facet>&,
                                std::vector<std::uint32_t>&, std::size_t&);
template void feature_facets<3>(const CubeMesh<3>&, std::vector<CubeMesh<3>::Facet>&,
                                std::vector<std::uint32_t>&, std::size_t&);
template Point<2> facet_vector_area<2>(const CubeMesh<2>&, const CubeMesh<2>::Facet&);
template Point<3> facet_vector_area<3>(const CubeMesh<3>&, const CubeMesh<3>::Facet&);

} // namespace labelmesh::hex
