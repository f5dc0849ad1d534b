#include "mesher/improvement/tet/improvement_mesh.h"

#include "mesher/core/parallel.h"
#include "mesher/improvement/tet/measures.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

namespace labelmesh::tet {

ImprovementMesh::ImprovementMesh(TetMesh& m, const double scale, const bool local_feature_scale,
                                 const unsigned int thread_count,
                                 const std::vector<char>* frozen_vertices)
    : mesh(m), threads(std::max(1u, thread_count)) {
  if (frozen_vertices) {
    if (frozen_vertices->size() != mesh.n_vertices())
      throw Error("improvement: " + std::to_string(frozen_vertices->size()) + " frozen flags for " +
                  std::to_string(mesh.n_vertices()) + " vertices");
    frozen = *frozen_vertices;
  }
  // Room for the cells flips add (a few percent), made now, while the mesh is all there is: a
  // reallocation later would hold two copies of the cells beside everything below.
  const std::size_t room = mesh.n_cells() + mesh.n_cells() / 32 + 1024;
  mesh.cells.reserve(room);
  mesh.materials.reserve(room);
  cell_alive.reserve(room);
  cached_liu_joe.reserve(room);
  cached_dihedral.reserve(room);
  const std::size_t n_vertices = mesh.n_vertices();
  cell_alive.assign(mesh.n_cells(), 1);
  cells_of.build(n_vertices, mesh.cells, cell_alive, threads);

  std::map<FeatureKey, std::uint32_t> key_number;
  FeatureKey last_key{};
  std::uint32_t last_number = std::numeric_limits<std::uint32_t>::max();
  const auto intern = [&](const FeatureKey& key) {
    if (last_number != std::numeric_limits<std::uint32_t>::max() && key == last_key)
      return last_number; // facets of one key mostly come in runs
    const auto it = key_number.emplace(key, static_cast<std::uint32_t>(keys.size()));
    if (it.second)
      keys.push_back(key);
    last_key = key;
    return last_number = it.first->second;
  };
  // The material of a boundary facet is that of the one cell it bounds.
  std::vector<Label> boundary_material(mesh.boundary_facets.size(), 0);
  parallel_for_chunks(mesh.boundary_facets.size(), threads,
                      [&](const std::size_t begin, const std::size_t end, unsigned int) {
                        for (std::size_t f = begin; f < end; ++f) {
                          const auto& t = mesh.boundary_facets[f];
                          for (auto c = cells_of.begin(t[0]); c != cells_of.end(t[0]); ++c)
                            if (contains(*c, t[1]) && contains(*c, t[2])) {
                              boundary_material[f] = mesh.materials[*c];
                              break;
                            }
                        }
                      });
  facets.reserve(mesh.boundary_facets.size() + mesh.interface_facets.size());
  facet_key.reserve(facets.capacity());
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f) {
    facets.push_back(mesh.boundary_facets[f]);
    facet_key.push_back(intern({boundary_material[f], -1 - std::int64_t(mesh.boundary_ids[f])}));
  }
  for (std::size_t f = 0; f < mesh.interface_facets.size(); ++f) {
    facets.push_back(mesh.interface_facets[f]);
    facet_key.push_back(intern({mesh.interface_materials[f][0], mesh.interface_materials[f][1]}));
  }
  facet_alive.assign(facets.size(), 1);
  volume_drift.assign(keys.size(), 0);
  facets_per_key.assign(keys.size(), 0);
  for (const auto k : facet_key)
    ++facets_per_key[k];
  // Cells of one material come in runs: one map update per run.
  for (std::size_t c = 0; c < mesh.n_cells();) {
    std::size_t run_end = c + 1;
    while (run_end < mesh.n_cells() && mesh.materials[run_end] == mesh.materials[c])
      ++run_end;
    cells_per_material[mesh.materials[c]] += run_end - c;
    c = run_end;
  }

  // Every cell is alive yet: the vertices in a cell are those with a star.
  vertex_alive.assign(n_vertices, 0);
  if (n_vertices > 0)
    original_origin = mesh.vertices[0];
  original_position.resize(n_vertices);
  parallel_for_chunks(n_vertices, threads,
                      [&](const std::size_t begin, const std::size_t end, unsigned int) {
                        for (std::size_t v = begin; v < end; ++v) {
                          vertex_alive[v] = cells_of.size(v) > 0;
                          original_position[v] = (mesh.vertices[v] - original_origin).cast<float>();
                        }
                      });

  length_scale = scale;
  if (!(length_scale > 0)) {
    double volume = 0;
    for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
      const auto& t = mesh.cells[c];
      volume += signed_volume(mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]],
                              mesh.vertices[t[3]]);
    }
    length_scale = mesh.n_cells() ? std::cbrt(12.0 * volume / double(mesh.n_cells())) : 1.0;
  }
  if (local_feature_scale) {
    std::vector<double> sum(n_vertices, 0);
    std::vector<std::uint32_t> count(n_vertices, 0);
    for (const auto& t : mesh.cells)
      for (int i = 0; i < 4; ++i)
        for (int j = i + 1; j < 4; ++j) {
          const double l = (mesh.vertices[t[i]] - mesh.vertices[t[j]]).norm();
          sum[t[i]] += l;
          sum[t[j]] += l;
          ++count[t[i]];
          ++count[t[j]];
        }
    feature_scale.assign(n_vertices, length_scale);
    for (std::size_t v = 0; v < n_vertices; ++v)
      if (count[v])
        feature_scale[v] = std::max(length_scale, sum[v] / double(count[v]));
  }

  // Box planes from the facets on them; normals that are axis aligned up to round-off are made
  // exactly so, so that moves in the plane leave the fixed coordinate untouched.
  for (int i = 0; i < 6; ++i) {
    box_normal[i] = Point<3>::Zero();
    box_offset[i] = 0;
  }
  std::array<double, 6> offset_sum{};
  std::array<std::size_t, 6> offset_count{};
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f) {
    const BoundaryId id = mesh.boundary_ids[f];
    if (id >= 6)
      continue;
    const auto& t = mesh.boundary_facets[f];
    const auto& x = mesh.vertices;
    box_normal[id] += (x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]);
  }
  for (int i = 0; i < 6; ++i) {
    const double norm = box_normal[i].norm();
    if (norm > 0) {
      box_normal[i] /= norm;
      for (int d = 0; d < 3; ++d)
        if (std::abs(box_normal[i][d]) < 1e-9)
          box_normal[i][d] = 0;
      box_normal[i].normalize();
    }
  }
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f) {
    const BoundaryId id = mesh.boundary_ids[f];
    if (id >= 6)
      continue;
    for (const auto v : mesh.boundary_facets[f]) {
      offset_sum[id] += box_normal[id].dot(mesh.vertices[v]);
      ++offset_count[id];
    }
  }
  for (int i = 0; i < 6; ++i)
    if (offset_count[i])
      box_offset[i] = offset_sum[i] / double(offset_count[i]);

  // The facet lists live here until compact() writes them back: no second copy meanwhile.
  mesh.boundary_facets = {};
  mesh.boundary_ids = {};
  mesh.interface_facets = {};
  mesh.interface_materials = {};
  // The cell stars are current already.
  facets_of.build(mesh.n_vertices(), facets, facet_alive, threads);
  classify();
  dirty.assign(mesh.n_vertices(), 0);
}

void ImprovementMesh::rebuild() {
  cells_of.build(mesh.n_vertices(), mesh.cells, cell_alive, threads);
  facets_of.build(mesh.n_vertices(), facets, facet_alive, threads);
  classify();
  dirty.assign(mesh.n_vertices(), 0);
}

void ImprovementMesh::rebuild_cell_stars() {
  cells_of.build(mesh.n_vertices(), mesh.cells, cell_alive, threads);
  dirty.assign(mesh.n_vertices(), 0);
}

void ImprovementMesh::classify() {
  const std::size_t n = mesh.n_vertices();
  dimension.assign(n, interior);
  box_faces.assign(n, 0);
  surface_key.assign(n, std::numeric_limits<std::uint32_t>::max());
  curve_offsets.assign(n + 1, 0);
  curve_neighbours.clear();
  // Fixed blocks of vertices on threads, taken as threads become free (the vertices with facets
  // crowd into parts of the numbering); each block lists its curve neighbours, then the lists
  // are joined in block order.
  constexpr std::size_t vertices_per_block = 1 << 14;
  std::vector<std::vector<std::uint32_t>> neighbours(number_of_blocks(n, vertices_per_block));
  parallel_for_blocks(n, vertices_per_block, threads,
                      [&](const std::size_t b, const std::size_t begin, const std::size_t end,
                          unsigned int) { classify_range(begin, end, neighbours[b]); });
  std::size_t start = 0;
  for (std::size_t b = 0; b < neighbours.size(); ++b) {
    for (std::size_t v = b * vertices_per_block; v < std::min(n, (b + 1) * vertices_per_block); ++v)
      curve_offsets[v] += start;
    start += neighbours[b].size();
  }
  curve_offsets[n] = start;
  curve_neighbours.reserve(start);
  for (const auto& list : neighbours)
    curve_neighbours.insert(curve_neighbours.end(), list.begin(), list.end());
  for (std::size_t v = 0; v < frozen.size(); ++v)
    if (frozen[v])
      dimension[v] = corner;
}

void ImprovementMesh::classify_range(const std::size_t first, const std::size_t last,
                                     std::vector<std::uint32_t>& curve_list) {
  struct Incidence {
    std::uint32_t neighbour, key, facet;
    bool operator<(const Incidence& o) const {
      return neighbour < o.neighbour || (neighbour == o.neighbour && key < o.key);
    }
  };
  std::vector<Incidence> around;
  std::vector<std::uint32_t> local_keys, parent;
  std::vector<std::pair<std::size_t, std::size_t>> curve_groups; // ranges in `around`

  for (std::uint32_t v = static_cast<std::uint32_t>(first); v < last; ++v) {
    curve_offsets[v] = curve_list.size(); // in the range's list; classify adds the range's start
    if (facets_of.size(v) == 0 || !vertex_alive[v])
      continue;
    around.clear();
    local_keys.clear();
    for (auto f = facets_of.begin(v); f != facets_of.end(v); ++f) {
      const auto& t = facets[*f];
      const std::uint32_t k = facet_key[*f];
      local_keys.push_back(k);
      if (key_is_boundary(k) && boundary_id(k) < 6)
        box_faces[v] |= std::uint8_t(1u << boundary_id(k));
      for (const auto w : t)
        if (w != v)
          around.push_back({w, k, *f});
    }
    std::sort(local_keys.begin(), local_keys.end());
    local_keys.erase(std::unique(local_keys.begin(), local_keys.end()), local_keys.end());
    std::sort(around.begin(), around.end());

    // Group by neighbour: two facets of one key make a surface edge, anything else a curve edge.
    curve_groups.clear();
    bool surface_edges_only = true;
    for (std::size_t i = 0; i < around.size();) {
      std::size_t j = i + 1;
      while (j < around.size() && around[j].neighbour == around[i].neighbour)
        ++j;
      const bool surface_edge = j - i == 2 && around[i].key == around[i + 1].key;
      if (!surface_edge) {
        surface_edges_only = false;
        curve_groups.emplace_back(i, j);
        curve_list.push_back(around[i].neighbour);
      }
      i = j;
    }

    if (surface_edges_only) {
      // One key, and the facets form one fan around v (a disk), else v is a pinch point.
      bool one_disk = local_keys.size() == 1;
      if (one_disk) {
        const std::size_t m = facets_of.size(v);
        parent.resize(m);
        std::iota(parent.begin(), parent.end(), 0u);
        const auto root = [&](std::uint32_t a) {
          while (parent[a] != a)
            a = parent[a] = parent[parent[a]];
          return a;
        };
        const auto local = [&](const std::uint32_t f) {
          return static_cast<std::uint32_t>(std::find(facets_of.begin(v), facets_of.end(v), f) -
                                            facets_of.begin(v));
        };
        std::size_t components = m;
        for (std::size_t i = 0; i + 1 < around.size(); i += 2) {
          const auto a = root(local(around[i].facet)), b = root(local(around[i + 1].facet));
          if (a != b) {
            parent[a] = b;
            --components;
          }
        }
        one_disk = components == 1;
      }
      if (one_disk) {
        dimension[v] = surface;
        surface_key[v] = local_keys.front();
      } else
        dimension[v] = corner;
      continue;
    }

    // A curve vertex: two curve edges with the same facet keys around them, and no other keys.
    bool on_one_curve = curve_groups.size() == 2;
    if (on_one_curve) {
      const auto [a0, a1] = curve_groups[0];
      const auto [b0, b1] = curve_groups[1];
      on_one_curve = a1 - a0 == b1 - b0;
      for (std::size_t i = 0; on_one_curve && i < a1 - a0; ++i)
        on_one_curve = around[a0 + i].key == around[b0 + i].key;
      if (on_one_curve) {
        std::vector<std::uint32_t> curve_keys;
        for (std::size_t i = a0; i < a1; ++i)
          curve_keys.push_back(around[i].key);
        curve_keys.erase(std::unique(curve_keys.begin(), curve_keys.end()), curve_keys.end());
        on_one_curve = curve_keys == local_keys;
      }
    }
    dimension[v] = on_one_curve ? curve : corner;
  }
}

void ImprovementMesh::compact(std::vector<std::uint32_t>* input_vertex) {
  const std::uint32_t none = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> number(mesh.n_vertices(), none);
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    if (cell_alive[c])
      for (const auto v : mesh.cells[c])
        number[v] = 0;
  // In place, front to back (each item moves to a lower or equal index): no second copy of a
  // mesh of tens of millions of cells.
  std::uint32_t next = 0;
  if (input_vertex)
    input_vertex->clear();
  for (std::size_t v = 0; v < number.size(); ++v)
    if (number[v] == 0) {
      if (input_vertex)
        input_vertex->push_back(static_cast<std::uint32_t>(v));
      number[v] = next;
      mesh.vertices[next++] = mesh.vertices[v];
    }
  mesh.vertices.resize(next);
  std::size_t kept = 0;
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    if (cell_alive[c]) {
      auto t = mesh.cells[c];
      for (auto& v : t)
        v = number[v];
      mesh.cells[kept] = t;
      mesh.materials[kept++] = mesh.materials[c];
    }
  mesh.cells.resize(kept);
  mesh.materials.resize(kept);
  mesh.boundary_facets.clear();
  mesh.boundary_ids.clear();
  mesh.interface_facets.clear();
  mesh.interface_materials.clear();
  std::size_t n_boundary = 0, n_interface = 0;
  for (std::size_t f = 0; f < facets.size(); ++f)
    if (facet_alive[f])
      ++(key_is_boundary(facet_key[f]) ? n_boundary : n_interface);
  mesh.boundary_facets.reserve(n_boundary);
  mesh.boundary_ids.reserve(n_boundary);
  mesh.interface_facets.reserve(n_interface);
  mesh.interface_materials.reserve(n_interface);
  for (std::size_t f = 0; f < facets.size(); ++f) {
    if (!facet_alive[f])
      continue;
    auto t = facets[f];
    for (auto& v : t)
      v = number[v];
    const std::uint32_t k = facet_key[f];
    if (key_is_boundary(k)) {
      mesh.boundary_facets.push_back(t);
      mesh.boundary_ids.push_back(boundary_id(k));
    } else {
      mesh.interface_facets.push_back(t);
      mesh.interface_materials.push_back({keys[k].first, static_cast<Label>(keys[k].second)});
    }
  }
}

Point<3> ImprovementMesh::surface_normal(const std::uint32_t v) const {
  Point<3> n = Point<3>::Zero();
  const auto& x = mesh.vertices;
  for (auto f = facets_of.begin(v); f != facets_of.end(v); ++f) {
    const auto& t = facets[*f];
    n += (x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]);
  }
  const double norm = n.norm();
  return norm > 0 ? Point<3>(n / norm) : Point<3>::Zero();
}

Point<3> ImprovementMesh::curve_tangent(const std::uint32_t v) const {
  if (curve_end(v) - curve_begin(v) != 2)
    return Point<3>::Zero();
  const Point<3> t = mesh.vertices[curve_begin(v)[1]] - mesh.vertices[curve_begin(v)[0]];
  const double norm = t.norm();
  return norm > 0 ? Point<3>(t / norm) : Point<3>::Zero();
}

Point<3> ImprovementMesh::keep_on_box_faces(const std::uint32_t v, Point<3> d) const {
  for (int i = 0; i < 6; ++i)
    if (box_faces[v] & (1u << i))
      d -= d.dot(box_normal[i]) * box_normal[i];
  return d;
}

Point<3> ImprovementMesh::allowed_displacement(const std::uint32_t v, const Point<3>& d,
                                               const bool free_corners) const {
  switch (dimension[v]) {
  case interior:
    return d;
  case surface: {
    const Point<3> n = surface_normal(v);
    return keep_on_box_faces(v, d - d.dot(n) * n);
  }
  case curve: {
    const Point<3> t = curve_tangent(v);
    return keep_on_box_faces(v, d.dot(t) * t);
  }
  default:
    return free_corners ? keep_on_box_faces(v, d) : Point<3>::Zero();
  }
}

bool ImprovementMesh::within_feature_cap(const std::uint32_t v, const Point<3>& x,
                                         const double cap) const {
  if (dimension[v] == interior)
    return true;
  return (x - original_origin - original_position[v].cast<double>()).norm() <=
         cap * (feature_scale.empty() ? length_scale : feature_scale[v]);
}

double ImprovementMesh::cell_quality(const std::uint32_t c) const {
  const auto& t = mesh.cells[c];
  const auto& x = mesh.vertices;
  return mean_ratio(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
}

double ImprovementMesh::cell_min_dihedral(const std::uint32_t c) const {
  const auto& t = mesh.cells[c];
  const auto& x = mesh.vertices;
  return min_dihedral(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
}

ImprovementMesh::StarShape ImprovementMesh::star_shape(const std::uint32_t v,
                                                       const Point<3>& at) const {
  StarShape s{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  const auto& x = mesh.vertices;
  for (auto c = cells_of.begin(v); c != cells_of.end(v); ++c) {
    if (!cell_alive[*c])
      continue;
    const auto& t = mesh.cells[*c];
    const Point<3>& p0 = t[0] == v ? at : x[t[0]];
    const Point<3>& p1 = t[1] == v ? at : x[t[1]];
    const Point<3>& p2 = t[2] == v ? at : x[t[2]];
    const Point<3>& p3 = t[3] == v ? at : x[t[3]];
    const TetShape shape = tet_shape(p0, p1, p2, p3);
    if (!(shape.liu_joe > 0))
      return {-1, -1};
    s.min_liu_joe = std::min(s.min_liu_joe, shape.liu_joe);
    s.min_dihedral = std::min(s.min_dihedral, shape.min_dihedral);
  }
  return s;
}

void ImprovementMesh::record_move(const std::uint32_t v, const Point<3>& d, DriftLog* log) {
  const auto& x = mesh.vertices;
  for (auto f = facets_of.begin(v); f != facets_of.end(v); ++f)
    if (facet_alive[*f]) {
      const auto& t = facets[*f];
      // The volume swept by moving one corner of a triangle is d . (area normal) / 3.
      const double volume = d.dot((x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]])) / 6.0;
      if (!log)
        volume_drift[facet_key[*f]] += volume;
      else {
        // A block's moves touch few keys: one sum per key.
        const auto entry = std::find_if(log->begin(), log->end(),
                                        [&](const auto& e) { return e.first == facet_key[*f]; });
        if (entry != log->end())
          entry->second += volume;
        else
          log->emplace_back(facet_key[*f], volume);
      }
    }
}

bool ImprovementMesh::star_within(const std::uint32_t v, const Point<3>& at,
                                  const ShapeBounds& bounds, std::uint32_t first) const {
  const auto& x = mesh.vertices;
  const auto within = [&](const std::uint32_t c) {
    const auto& t = mesh.cells[c];
    return tet_within(t[0] == v ? at : x[t[0]], t[1] == v ? at : x[t[1]], t[2] == v ? at : x[t[2]],
                      t[3] == v ? at : x[t[3]], bounds);
  };
  // The cell that was worst is the likeliest to fail: test it first.
  if (first == no_cell && cached_dihedral.size() == mesh.n_cells()) {
    float lowest = std::numeric_limits<float>::infinity();
    for (auto c = cells_of.begin(v); c != cells_of.end(v); ++c)
      if (cell_alive[*c] && cached_dihedral[*c] < lowest) {
        lowest = cached_dihedral[*c];
        first = *c;
      }
  }
  if (first != no_cell && !within(first))
    return false;
  for (auto c = cells_of.begin(v); c != cells_of.end(v); ++c)
    if (cell_alive[*c] && *c != first && !within(*c))
      return false;
  return true;
}

ImprovementMesh::StarSummary ImprovementMesh::star_summary(const std::uint32_t v) const {
  constexpr double infinity = std::numeric_limits<double>::infinity();
  StarSummary s{infinity, infinity, 1, infinity, no_cell};
  const auto& x = mesh.vertices;
  const bool cached = cached_dihedral.size() == mesh.n_cells();
  double shortest2 = infinity, ratio2 = 1;
  for (auto c = cells_of.begin(v); c != cells_of.end(v); ++c) {
    if (!cell_alive[*c])
      continue;
    const auto& t = mesh.cells[*c];
    if (cached) {
      s.min_liu_joe = std::min<double>(s.min_liu_joe, cached_liu_joe[*c]);
      if (cached_dihedral[*c] < s.min_dihedral) {
        s.min_dihedral = cached_dihedral[*c];
        s.worst_cell = *c;
      }
    }
    double lo = infinity, hi = 0;
    for (int i = 0; i < 4; ++i)
      for (int j = i + 1; j < 4; ++j) {
        const double l2 = (x[t[i]] - x[t[j]]).squaredNorm();
        lo = std::min(lo, l2);
        hi = std::max(hi, l2);
        if (t[i] == v || t[j] == v)
          shortest2 = std::min(shortest2, l2);
      }
    ratio2 = std::max(ratio2, lo > 0 ? hi / lo : infinity);
  }
  s.max_edge_ratio = std::sqrt(ratio2);
  s.shortest_edge = std::sqrt(shortest2);
  return s;
}

void ImprovementMesh::refresh_cell(const std::uint32_t c) {
  if (cached_liu_joe.size() < mesh.n_cells()) {
    cached_liu_joe.resize(mesh.n_cells(), -1);
    cached_dihedral.resize(mesh.n_cells(), -1);
  }
  const auto& t = mesh.cells[c];
  const auto& x = mesh.vertices;
  const TetShape shape = tet_shape(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
  cached_liu_joe[c] = static_cast<float>(shape.liu_joe);
  cached_dihedral[c] = static_cast<float>(shape.min_dihedral);
}

std::uint32_t ImprovementMesh::add_cell(const std::array<std::uint32_t, 4>& cell,
                                        const Label material) {
  const std::size_t n = mesh.cells.size();
  const auto grow = [n](auto& items) {
    if (items.capacity() <= n)
      items.reserve(n + n / 32 + 1024);
  };
  grow(mesh.cells);
  grow(mesh.materials);
  grow(cell_alive);
  grow(cached_liu_joe);
  grow(cached_dihedral);
  mesh.cells.push_back(cell);
  mesh.materials.push_back(material);
  cell_alive.push_back(1);
  cached_liu_joe.resize(n + 1, -1);
  cached_dihedral.resize(n + 1, -1);
  refresh_cell(static_cast<std::uint32_t>(n));
  return static_cast<std::uint32_t>(n);
}

std::uint32_t ImprovementMesh::replace_cell(const std::uint32_t c,
                                            const std::array<std::uint32_t, 4>& cell,
                                            const Label material) {
  mesh.cells[c] = cell;
  mesh.materials[c] = material;
  cell_alive[c] = 1;
  refresh_cell(c);
  return c;
}

void ImprovementMesh::refresh_star(const std::uint32_t v) {
  for (auto c = cells_of.begin(v); c != cells_of.end(v); ++c)
    if (cell_alive[*c])
      refresh_cell(*c);
}

ImprovementMesh::StarShape ImprovementMesh::cached_star_shape(const std::uint32_t v) const {
  StarShape s{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  for (auto c = cells_of.begin(v); c != cells_of.end(v); ++c)
    if (cell_alive[*c]) {
      s.min_liu_joe = std::min<double>(s.min_liu_joe, cached_liu_joe[*c]);
      s.min_dihedral = std::min<double>(s.min_dihedral, cached_dihedral[*c]);
    }
  return s;
}

double ImprovementMesh::star_min_quality(const std::uint32_t v, const Point<3>& at) const {
  double worst = std::numeric_limits<double>::infinity();
  const auto& x = mesh.vertices;
  for (auto c = cells_of.begin(v); c != cells_of.end(v); ++c) {
    if (!cell_alive[*c])
      continue;
    const auto& t = mesh.cells[*c];
    const Point<3>& p0 = t[0] == v ? at : x[t[0]];
    const Point<3>& p1 = t[1] == v ? at : x[t[1]];
    const Point<3>& p2 = t[2] == v ? at : x[t[2]];
    const Point<3>& p3 = t[3] == v ? at : x[t[3]];
    worst = std::min(worst, mean_ratio(p0, p1, p2, p3));
  }
  return worst;
}

std::size_t ImprovementMesh::n_alive_cells() const {
  return static_cast<std::size_t>(std::count(cell_alive.begin(), cell_alive.end(), 1));
}

} // namespace labelmesh::tet
