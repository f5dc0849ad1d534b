#include "mesher/improvement/tet/mesh_part.h"

#include "mesher/elements/facet_buckets.h"
#include "mesher/elements/vertex_star.h"

#include <algorithm>
#include <limits>
#include <optional>

namespace labelmesh {

namespace {

constexpr std::uint32_t none = std::numeric_limits<std::uint32_t>::max();

using Facet = std::array<std::uint32_t, 3>;

Facet sorted(Facet f) {
  std::sort(f.begin(), f.end());
  return f;
}

// Cells of `cells` at facet f, from the vertex stars (4 numbers a cell, where a list of all
// facets would take 64 bytes a cell); counting stops at `most`.
std::size_t cells_at(const VertexStar& cells_of,
                     const std::vector<std::array<std::uint32_t, 4>>& cells, const Facet& f,
                     const std::size_t most = 2) {
  std::size_t n = 0;
  for (auto c = cells_of.begin(f[0]); c != cells_of.end(f[0]) && n < most; ++c) {
    const auto& t = cells[*c];
    const auto has = [&](const std::uint32_t v) {
      return t[0] == v || t[1] == v || t[2] == v || t[3] == v;
    };
    n += has(f[1]) && has(f[2]);
  }
  return n;
}

void add_rim_facets(TetMesh& mesh, const VertexStar& cells_of) {
  std::vector<Facet> listed;
  for (const auto& f : mesh.boundary_facets)
    listed.push_back(sorted(f));
  std::sort(listed.begin(), listed.end());
  const std::size_t n_cells = mesh.n_cells();
  for (std::size_t c = 0; c < n_cells; ++c)
    for (int k = 0; k < 4; ++k) {
      const Facet f = outward_simplex_facet<3>(mesh.cells[c], k);
      if (cells_at(cells_of, mesh.cells, f) == 1 &&
          !std::binary_search(listed.begin(), listed.end(), sorted(f))) {
        mesh.boundary_facets.push_back(f);
        mesh.boundary_ids.push_back(part_rim_boundary_id);
      }
    }
}

} // namespace

TetMeshPart extract_part(const TetMesh& whole, const std::vector<char>& in_part) {
  if (in_part.size() != whole.n_cells())
    throw Error("extract_part: one flag per cell is needed");
  TetMeshPart part;
  std::vector<std::uint32_t> local(whole.n_vertices(), none);
  std::vector<char> outside(whole.n_vertices(), 0);
  for (std::size_t c = 0; c < whole.n_cells(); ++c)
    for (const auto v : whole.cells[c])
      if (in_part[c])
        local[v] = 0;
      else
        outside[v] = 1;
  for (std::size_t v = 0; v < whole.n_vertices(); ++v)
    if (local[v] != none) {
      local[v] = std::uint32_t(part.whole_vertex.size());
      part.whole_vertex.push_back(std::uint32_t(v));
      part.mesh.vertices.push_back(whole.vertices[v]);
      part.frozen.push_back(outside[v]);
    }
  for (std::size_t c = 0; c < whole.n_cells(); ++c)
    if (in_part[c]) {
      auto t = whole.cells[c];
      for (auto& v : t)
        v = local[v];
      part.mesh.cells.push_back(t);
      part.mesh.materials.push_back(whole.materials[c]);
    }
  auto& mesh = part.mesh;
  VertexStar cells_of;
  cells_of.build(mesh.n_vertices(), mesh.cells, {});
  const auto to_local = [&](Facet f) {
    for (auto& v : f) {
      v = local[v];
      if (v == none)
        return std::optional<Facet>();
    }
    return std::optional<Facet>(f);
  };

  // The whole mesh's boundary facets on the part's cells, and its interfaces inside the part.
  for (std::size_t f = 0; f < whole.boundary_facets.size(); ++f)
    if (const auto t = to_local(whole.boundary_facets[f]);
        t && cells_at(cells_of, mesh.cells, *t) == 1) {
      mesh.boundary_facets.push_back(*t);
      mesh.boundary_ids.push_back(whole.boundary_ids[f]);
      part.whole_boundary.push_back(f);
    }
  for (std::size_t f = 0; f < whole.interface_facets.size(); ++f)
    if (const auto t = to_local(whole.interface_facets[f]);
        t && cells_at(cells_of, mesh.cells, *t) == 2) {
      mesh.interface_facets.push_back(*t);
      mesh.interface_materials.push_back(whole.interface_materials[f]);
      part.whole_interfaces.push_back(f);
    }
  add_rim_facets(mesh, cells_of);
  return part;
}

void add_rim_facets(TetMesh& mesh) {
  VertexStar cells_of;
  cells_of.build(mesh.n_vertices(), mesh.cells, {});
  add_rim_facets(mesh, cells_of);
}

void remove_rim_facets(TetMesh& mesh) {
  std::size_t n = 0;
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f)
    if (mesh.boundary_ids[f] != part_rim_boundary_id) {
      mesh.boundary_facets[n] = mesh.boundary_facets[f];
      mesh.boundary_ids[n++] = mesh.boundary_ids[f];
    }
  mesh.boundary_facets.resize(n);
  mesh.boundary_ids.resize(n);
}

void put_back(TetMesh& whole, const std::vector<char>& in_part, const TetMeshPart& part,
              const TetMesh& improved, const std::vector<std::uint32_t>& input_vertex,
              std::vector<std::uint32_t>& cell_tag, const std::uint32_t new_tag) {
  if (input_vertex.size() != improved.n_vertices() || cell_tag.size() != whole.n_cells() ||
      in_part.size() != whole.n_cells())
    throw Error("put_back: inconsistent sizes");
  std::vector<std::uint32_t> to_whole(improved.n_vertices());
  for (std::size_t v = 0; v < improved.n_vertices(); ++v) {
    to_whole[v] = part.whole_vertex[input_vertex[v]];
    whole.vertices[to_whole[v]] = improved.vertices[v];
  }
  const auto mapped = [&](auto t) {
    for (auto& v : t)
      v = to_whole[v];
    return t;
  };
  std::size_t kept = 0;
  for (std::size_t c = 0; c < whole.n_cells(); ++c)
    if (!in_part[c]) {
      whole.cells[kept] = whole.cells[c];
      whole.materials[kept] = whole.materials[c];
      cell_tag[kept++] = cell_tag[c];
    }
  whole.cells.resize(kept);
  whole.materials.resize(kept);
  cell_tag.resize(kept);
  for (std::size_t c = 0; c < improved.n_cells(); ++c) {
    whole.cells.push_back(mapped(improved.cells[c]));
    whole.materials.push_back(improved.materials[c]);
    cell_tag.push_back(new_tag);
  }

  const auto drop = [](auto& list, const std::vector<std::size_t>& indices) {
    std::vector<char> gone(list.size(), 0);
    for (const auto i : indices)
      gone[i] = 1;
    std::size_t n = 0;
    for (std::size_t i = 0; i < list.size(); ++i)
      if (!gone[i])
        list[n++] = list[i];
    list.resize(n);
  };
  drop(whole.boundary_facets, part.whole_boundary);
  drop(whole.boundary_ids, part.whole_boundary);
  drop(whole.interface_facets, part.whole_interfaces);
  drop(whole.interface_materials, part.whole_interfaces);
  for (std::size_t f = 0; f < improved.boundary_facets.size(); ++f)
    if (improved.boundary_ids[f] != part_rim_boundary_id) {
      whole.boundary_facets.push_back(mapped(improved.boundary_facets[f]));
      whole.boundary_ids.push_back(improved.boundary_ids[f]);
    }
  for (std::size_t f = 0; f < improved.interface_facets.size(); ++f) {
    whole.interface_facets.push_back(mapped(improved.interface_facets[f]));
    whole.interface_materials.push_back(improved.interface_materials[f]);
  }
}

std::vector<std::uint32_t> remove_unused_vertices(TetMesh& mesh) {
  std::vector<std::uint32_t> number(mesh.n_vertices(), none), before;
  for (const auto& t : mesh.cells)
    for (const auto v : t)
      number[v] = 0;
  for (std::size_t v = 0; v < number.size(); ++v)
    if (number[v] == 0) {
      number[v] = std::uint32_t(before.size());
      mesh.vertices[before.size()] = mesh.vertices[v];
      before.push_back(std::uint32_t(v));
    }
  mesh.vertices.resize(before.size());
  const auto renumber = [&](auto& list) {
    for (auto& t : list)
      for (auto& v : t)
        v = number[v];
  };
  renumber(mesh.cells);
  renumber(mesh.boundary_facets);
  renumber(mesh.interface_facets);
  return before;
}

} // namespace labelmesh
