// Copy placement of pillowing: each boundary vertex of a shrink set gets a copy per connected group
// of the region's cells around it, started along the most inward direction of the boundary faces
// there, and the copies of cells left invalid are moved by a compass search. Kept apart from the
// region search (pillow_regions.cc): this part decides where a sheet's vertices lie.
#include "mesher/improvement/hex/pillowing_internal.h"

#include "mesher/core/union_find.h"

#include "mesher/core/parallel.h"

#include <algorithm>
#include <limits>

namespace labelmesh::hex {

namespace {

// The unit direction d (in the box planes of mask) that maximizes min_i -n_i . d, the worst
// corner Jacobian of the new cells at a copy v + eps d: the centre of the smallest cap holding
// all -n_i. The optimum is equidistant to one, two or three of them (dim of them in 2D), so
// those candidates, plus the way to the region's centroid, contain it.
template <int dim>
Point<dim> most_inward_direction(const PillowState<dim>& state, const Point<dim>& to_centroid,
                                 const std::vector<Point<dim>>& normals, std::uint8_t mask) {
  const std::size_t n = normals.size();
  std::vector<Point<dim>> candidates = {to_centroid};
  Point<dim> sum = Point<dim>::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    sum -= normals[i];
    candidates.push_back(-normals[i]);
    for (std::size_t j = 0; j < i; ++j) {
      candidates.push_back(-(normals[i] + normals[j]));
      if constexpr (dim == 3)
        for (std::size_t k = 0; k < j; ++k) {
          const Point<dim> c = (normals[i] - normals[j]).cross(normals[i] - normals[k]);
          candidates.push_back(c);
          candidates.push_back(-c);
        }
    }
  }
  candidates.push_back(sum);
  Point<dim> direction = Point<dim>::Zero();
  double best = -2;
  for (auto d : candidates) {
    d = project_to_planes<dim>(d, mask, state.plane_normal);
    if (!(d.norm() > 1e-12))
      continue;
    d.normalize();
    double score = 2;
    for (const auto& nn : normals)
      score = std::min(score, -nn.dot(d));
    // Ties (several directions equally inward): prefer the one closer to the centroid.
    if (score > best + 1e-12) {
      best = score;
      direction = d;
    }
  }
  return direction;
}

// The copies of vertex v for the cells group[i, j) of one region around it.
template <int dim>
void make_copies(const PillowState<dim>& state, std::uint32_t v,
                 const std::vector<std::pair<std::uint32_t, int>>& group, std::size_t i,
                 std::size_t j, std::vector<std::uint32_t>& replacement,
                 std::vector<PillowCopy<dim>>& copies) {
  constexpr int nv = PillowState<dim>::nv, nf = PillowState<dim>::nf;
  const CubeMesh<dim>& mesh = state.mesh;
  bool on_boundary = false;
  for (std::size_t g = i; g < j && !on_boundary; ++g)
    for (int f = 0; f < nf; ++f)
      if (state.sheet_face(group[g].first, f) && face_has_slot<dim>(f, group[g].second))
        on_boundary = true;
  if (!on_boundary)
    return;
  // Groups connected through faces containing v.
  const std::size_t n = j - i;
  UnionFind components(n);
  for (std::size_t a = i; a < j; ++a)
    for (int f = 0; f < nf; ++f) {
      if (!face_has_slot<dim>(f, group[a].second))
        continue;
      const auto other = state.topology.across(group[a].first, f);
      for (std::size_t b = i; b < j; ++b)
        if (group[b].first == other)
          components.join(static_cast<std::uint32_t>(a - i), static_cast<std::uint32_t>(b - i));
    }
  const Point<dim>& x = mesh.vertices[v];
  for (std::size_t root = 0; root < n; ++root) {
    if (components.find(static_cast<std::uint32_t>(root)) != root)
      continue;
    // The corner normals at v of the region's boundary faces in this group: a copy a' makes
    // the new cells valid for small offsets iff (a' - v) . n < 0 for all of them.
    Point<dim> centroid = Point<dim>::Zero();
    std::vector<Point<dim>> corner_normals;
    int count = 0;
    for (std::size_t a = 0; a < n; ++a) {
      if (components.find(static_cast<std::uint32_t>(a)) != root)
        continue;
      const auto c = group[i + a].first;
      Point<dim> cc = Point<dim>::Zero();
      for (const auto w : mesh.cells[c])
        cc += mesh.vertices[w] / nv;
      centroid += cc;
      ++count;
      for (int f = 0; f < nf; ++f) {
        if (!state.sheet_face(c, f) || !face_has_slot<dim>(f, group[i + a].second))
          continue;
        const auto& face = cube_faces<dim>()[f];
        const int m = static_cast<int>(face.size());
        int at = 0;
        while (face[at] != group[i + a].second)
          ++at;
        Point<dim> normal;
        if constexpr (dim == 2) {
          // Outward normal of the segment, turned clockwise from its direction.
          const Point<2> t =
              mesh.vertices[mesh.cells[c][face[1]]] - mesh.vertices[mesh.cells[c][face[0]]];
          normal = Point<2>(t[1], -t[0]);
        } else {
          const Point<3> next = mesh.vertices[mesh.cells[c][face[(at + 1) % m]]] - x;
          const Point<3> prev = mesh.vertices[mesh.cells[c][face[(at + m - 1) % m]]] - x;
          normal = next.cross(prev);
        }
        if (normal.norm() > 0)
          corner_normals.push_back(normal.normalized());
      }
    }
    if (corner_normals.empty())
      continue;
    centroid /= count;
    const double length = (centroid - x).norm();
    const Point<dim> direction =
        most_inward_direction(state, Point<dim>(centroid - x), corner_normals, state.box_mask[v]) *
        length;

    const std::uint32_t id = static_cast<std::uint32_t>(mesh.n_vertices() + copies.size());
    // Where the last attempt placed this copy, if it made one (the search starts there).
    const std::uint64_t key = (std::uint64_t(v) << 32) | group[i + root].first;
    const auto placed = state.placed.find(key);
    copies.push_back({v, key,
                      placed != state.placed.end() ? placed->second
                                                   : state.parameters.pillow_offset * direction});
    for (std::size_t a = 0; a < n; ++a)
      if (components.find(static_cast<std::uint32_t>(a)) == root)
        replacement[group[i + a].first * nv + group[i + a].second] = id;
  }
}

template <int dim>
void place_copy(PillowState<dim>& state, const PillowAttempt<dim>& a, std::uint32_t i) {
  const PillowCopy<dim>& copy = a.copies[i];
  CubeMesh<dim>& mesh = state.mesh;
  Point<dim>& x = mesh.vertices[a.first_copy + i];
  // Fewer unacceptable cells first, then a higher worst score: raising the worst of two bad
  // cells must not make a good one bad.
  const auto worst = [&] {
    double w = std::numeric_limits<double>::infinity();
    int unacceptable = 0;
    for (auto k = a.copy_offsets[i]; k < a.copy_offsets[i + 1]; ++k) {
      const double score = placement_score(mesh, a.copy_cells[k], a.n_cells);
      unacceptable += !(score > 0);
      w = std::min(w, score);
    }
    return w - 4 * unacceptable;
  };
  double best = worst();
  double step = 0.5 * copy.offset.norm();
  for (int iteration = 0; iteration < 12 && step > 0; ++iteration) {
    bool improved = false;
    // The axis moves, and half the way back to the original (the old remedy, which some
    // copies still need: next to a thin part of the region).
    for (int d = 0; d <= 2 * dim && !improved; ++d) {
      Point<dim> move = Point<dim>::Zero();
      if (d < 2 * dim)
        move[d / 2] = d % 2 ? -step : step;
      else if ((x - mesh.vertices[copy.original]).norm() > 0.25 * copy.offset.norm())
        move = 0.5 * (mesh.vertices[copy.original] - x);
      move = project_to_planes<dim>(move, state.box_mask[copy.original], state.plane_normal);
      if (move.norm() > 0)
        improved = keep_if_better(x, move, worst, best);
    }
    if (!improved)
      step *= 0.5;
  }
}

} // namespace

template <int dim>
void copy_boundary_vertices(const PillowState<dim>& state, PillowAttempt<dim>& attempt) {
  constexpr int nv = PillowState<dim>::nv;
  const CubeMesh<dim>& mesh = state.mesh;
  const auto& region = state.region;
  std::vector<std::pair<std::uint32_t, int>> group; // (cell, slot)
  for (std::size_t v = 0; v < mesh.n_vertices(); ++v) {
    group.clear();
    for (auto it = state.topology.cells_begin(v); it != state.topology.cells_end(v); ++it)
      if (state.in_shrink(*it))
        for (int k = 0; k < nv; ++k)
          if (mesh.cells[*it][k] == v)
            group.emplace_back(*it, k);
    std::sort(group.begin(), group.end(), [&](const auto& a, const auto& b) {
      return region[a.first] < region[b.first] ||
             (region[a.first] == region[b.first] && a.first < b.first);
    });
    for (std::size_t i = 0; i < group.size();) {
      std::size_t j = i;
      while (j < group.size() && region[group[j].first] == region[group[i].first])
        ++j;
      make_copies(state, static_cast<std::uint32_t>(v), group, i, j, attempt.replacement,
                  attempt.copies);
      i = j;
    }
  }
}

// Compass search for the copies of the bad cells, one at a time in index order: each moves
// where the worst placement score of its cells is highest (inside its box planes). A copy whose
// straight offset fails often has a valid place off that line; moving it back towards the
// boundary (the old remedy) flattens its new cells instead. Brodmann at 2 voxels: 1,898 -> 785
// cells left with two faces on their material boundary, and a better start for the optimizer
// (worst scaled Jacobian at the end 0.027 -> 0.052, measured).
template <int dim>
void place_copies(PillowState<dim>& state, const PillowAttempt<dim>& a,
                  const std::vector<std::uint32_t>& bad) {
  std::vector<std::uint32_t> todo;
  for (const auto c : bad)
    for (const auto v : state.mesh.cells[c])
      if (v >= a.first_copy)
        todo.push_back(v - a.first_copy);
  // By region, then index: a region's copies are in its cells only, so regions are searched in
  // parallel with the result of a serial search.
  const auto region_of = [&](std::uint32_t i) {
    return state.region[static_cast<std::uint32_t>(a.copies[i].key)];
  };
  std::sort(todo.begin(), todo.end(), [&](std::uint32_t x, std::uint32_t y) {
    return region_of(x) < region_of(y) || (region_of(x) == region_of(y) && x < y);
  });
  todo.erase(std::unique(todo.begin(), todo.end()), todo.end());
  std::vector<std::size_t> spans = {0};
  for (std::size_t k = 1; k <= todo.size(); ++k)
    if (k == todo.size() || region_of(todo[k]) != region_of(todo[k - 1]))
      spans.push_back(k);
  parallel_for_chunks(spans.size() - 1, state.parameters.threads,
                      [&](std::size_t b, std::size_t e, unsigned int) {
                        for (std::size_t k = spans[b]; k < spans[e]; ++k)
                          place_copy(state, a, todo[k]);
                      });
}

template void copy_boundary_vertices<2>(const PillowState<2>&, PillowAttempt<2>&);
template void copy_boundary_vertices<3>(const PillowState<3>&, PillowAttempt<3>&);
template void place_copies<2>(PillowState<2>&, const PillowAttempt<2>&,
                              const std::vector<std::uint32_t>&);
template void place_copies<3>(PillowState<3>&, const PillowAttempt<3>&,
                              const std::vector<std::uint32_t>&);

} // namespace labelmesh::hex
