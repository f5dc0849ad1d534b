#include "mesher/improvement/tet/geometric_flow.h"

#include "mesher/improvement/tet/measures.h"
#include "mesher/improvement/tet/move_schedule.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

namespace labelmesh::tet {

bool try_move(ImprovementMesh& m, const std::uint32_t v, const Point<3>& d, const ShapeFloor& floor,
              const double feature_cap, const ImprovementMesh::StarSummary* summary,
              DriftLog* log) {
  if (!(d.squaredNorm() > 0) || !d.allFinite() || m.is_frozen(v))
    return false;
  const Point<3> x = m.mesh.vertices[v];
  const auto before = summary ? *summary : m.star_summary(v);
  // A tiny margin below the cached (float) values keeps round-off from refusing good moves.
  const ShapeBounds bounds(std::min(before.min_liu_joe, floor.liu_joe) - 1e-6,
                           std::min(before.min_dihedral, floor.dihedral) - 1e-4,
                           std::max(before.max_edge_ratio, floor.edge_ratio));
  double t = 1;
  for (int attempt = 0; attempt < 3; ++attempt, t *= 0.5) {
    const Point<3> y = x + t * d;
    if (!m.within_feature_cap(v, y, feature_cap))
      continue;
    if (m.star_within(v, y, bounds, before.worst_cell)) {
      m.record_move(v, y - x, log);
      m.mesh.vertices[v] = y;
      m.refresh_star(v);
      return true;
    }
  }
  return false;
}

namespace {

// A surface vertex's neighbours on its surface.
struct SurfaceStencil {
  std::vector<std::uint32_t> neighbours;
};

void surface_stencil(const ImprovementMesh& m, const std::uint32_t v, SurfaceStencil& s) {
  s.neighbours.clear();
  for (auto f = m.facets_of.begin(v); f != m.facets_of.end(v); ++f)
    if (m.facet_alive[*f])
      for (const auto w : m.facets[*f])
        if (w != v)
          s.neighbours.push_back(w);
  std::sort(s.neighbours.begin(), s.neighbours.end());
  s.neighbours.erase(std::unique(s.neighbours.begin(), s.neighbours.end()), s.neighbours.end());
}

// Limits a displacement to a fraction of the vertex's shortest incident edge length.
Point<3> clamp_to(const Point<3>& d, const double length) {
  const double norm = d.norm();
  return norm > length ? Point<3>(d * (length / norm)) : d;
}

} // namespace

GeometricFlowStatistics smooth_by_geometric_flow(ImprovementMesh& m,
                                                 const TetImprovementParameters& parameters,
                                                 const std::vector<char>* active) {
  GeometricFlowStatistics statistics;
  const std::size_t n = m.mesh.n_vertices();
  const ShapeFloor floor{parameters.smoothing_quality_threshold,
                         parameters.smoothing_dihedral_threshold, parameters.edge_ratio_threshold};
  const double cap = parameters.max_feature_displacement;
  const double lambda = parameters.flow_step_length, mu = parameters.tangential_weight;
  auto& x = m.mesh.vertices;

  // The vertices that move; surface vertices next to moving ones take part in the curvature.
  const auto moves = [&](const std::uint32_t v) { return !active || (*active)[v]; };
  std::vector<std::uint32_t> surfaces, curves, interiors;
  for (std::uint32_t v = 0; v < n; ++v) {
    if (!m.vertex_alive[v] || !moves(v))
      continue;
    if (m.dimension[v] == surface)
      surfaces.push_back(v);
    else if (m.dimension[v] == curve)
      curves.push_back(v);
    else if (m.dimension[v] == interior)
      interiors.push_back(v);
  }
  const std::size_t n_moving = surfaces.size();
  // Surface neighbours (the topology does not change during the flow), by surface index.
  constexpr std::uint32_t none = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> index_of(n, none);
  for (std::size_t i = 0; i < surfaces.size(); ++i)
    index_of[surfaces[i]] = static_cast<std::uint32_t>(i);
  // The stencils of surfaces[first, last) on all threads: their sizes, then each written in its
  // place (made twice, so that no second copy of them is held).
  std::vector<std::size_t> stencil_offsets(1, 0);
  std::vector<std::uint32_t> stencil;
  const unsigned int threads = std::max(1u, parameters.threads);
  const auto add_stencils = [&](const std::size_t first, const std::size_t last) {
    const std::size_t before = stencil_offsets.size() - 1;
    stencil_offsets.resize(before + 1 + (last - first));
    parallel_for_chunks(last - first, threads,
                        [&](const std::size_t begin, const std::size_t end, unsigned int) {
                          SurfaceStencil local;
                          for (std::size_t i = begin; i < end; ++i) {
                            surface_stencil(m, surfaces[first + i], local);
                            stencil_offsets[before + 1 + i] = local.neighbours.size();
                          }
                        });
    for (std::size_t i = before; i < stencil_offsets.size() - 1; ++i)
      stencil_offsets[i + 1] += stencil_offsets[i];
    stencil.resize(stencil_offsets.back());
    parallel_for_chunks(last - first, threads,
                        [&](const std::size_t begin, const std::size_t end, unsigned int) {
                          SurfaceStencil local;
                          for (std::size_t i = begin; i < end; ++i) {
                            surface_stencil(m, surfaces[first + i], local);
                            std::copy(local.neighbours.begin(), local.neighbours.end(),
                                      stencil.begin() + stencil_offsets[before + i]);
                          }
                        });
  };
  add_stencils(0, n_moving);
  // Then the still surface neighbours of moving vertices, in the order their stencils name them.
  for (std::size_t j = 0; j < stencil.size(); ++j) {
    const auto w = stencil[j];
    if (m.dimension[w] == surface && index_of[w] == none) {
      index_of[w] = static_cast<std::uint32_t>(surfaces.size());
      surfaces.push_back(w);
    }
  }
  add_stencils(n_moving, surfaces.size());
  const std::size_t ns = surfaces.size();
  std::vector<double> h(ns, 0), speed(ns, 0);
  std::vector<Point<3>> volume_gradient(ns), offset(ns);
  // A vertex's displacement is made from its own offset only, after every h: it takes the
  // offset's place.
  std::vector<Point<3>>& displacement = offset;
  // The unit normal is the volume gradient's direction (not stored: meshes of millions).
  const auto normal = [&](const std::size_t i) {
    const double norm = volume_gradient[i].norm();
    return norm > 0 ? Point<3>(volume_gradient[i] / norm) : Point<3>::Zero();
  };

  // The moving vertices of each kind, scheduled for moves on all threads.
  const MoveSchedule surface_schedule(
      m, std::vector<std::uint32_t>(surfaces.begin(), surfaces.begin() + n_moving));
  const MoveSchedule curve_schedule(m, curves);
  // Interior vertices move only while their star is not all good: those, found at each step.
  const auto is_good = [&](const std::uint32_t v) {
    const auto shape = m.cached_star_shape(v);
    return shape.min_liu_joe >= floor.liu_joe && shape.min_dihedral >= floor.dihedral;
  };
  // A vertex is not good if a cell of its star is not: the cells are read in order, the stars
  // would be read at random. One bit per vertex (threads may mark the same word at once: relaxed
  // atomic ors).
  std::vector<std::uint64_t> in_rough_cell(parameters.interior_smoothing ? n / 64 + 1 : 0);
  const auto rough_interiors = [&] {
    std::fill(in_rough_cell.begin(), in_rough_cell.end(), 0);
    parallel_for_chunks(
        m.mesh.n_cells(), threads, [&](std::size_t begin, std::size_t end, unsigned) {
          for (std::size_t c = begin; c < end; ++c)
            if (m.cell_alive[c] &&
                (m.cached_liu_joe[c] < floor.liu_joe || m.cached_dihedral[c] < floor.dihedral))
              for (const auto v : m.mesh.cells[c])
                __atomic_fetch_or(&in_rough_cell[v / 64], std::uint64_t(1) << (v % 64),
                                  __ATOMIC_RELAXED);
        });
    std::vector<PerThread<std::vector<std::uint32_t>>> found(threads);
    parallel_for_chunks(interiors.size(), threads,
                        [&](std::size_t begin, std::size_t end, unsigned int t) {
                          for (std::size_t i = begin; i < end; ++i)
                            if (in_rough_cell[interiors[i] / 64] >> (interiors[i] % 64) & 1)
                              found[t].value.push_back(interiors[i]);
                        });
    std::vector<std::uint32_t> rough;
    for (const auto& f : found)
      rough.insert(rough.end(), f.value.begin(), f.value.end());
    return rough;
  };
  // Curve and interior moves depend on their vertex's star alone (surface moves on each
  // interface's volume balance too): one refused, or not needed, is tried again only once the
  // star changed.
  StarChanges changes(n);
  std::vector<PerThread<GeometricFlowStatistics>> counts(threads);
  const auto count_move = [&](const bool moved, std::size_t GeometricFlowStatistics::*kind,
                              const unsigned int t) {
    ++(counts[t].value.*(moved ? kind : &GeometricFlowStatistics::refused_moves));
  };

  for (unsigned int step = 0; step < parameters.flow_steps; ++step) {
    // Umbrella offsets, normals and the curvature stand-in h.
    parallel_for_chunks(ns, threads, [&](const std::size_t begin, const std::size_t end, unsigned) {
      for (std::size_t i = begin; i < end; ++i) {
        const auto v = surfaces[i];
        Point<3> centroid = Point<3>::Zero();
        for (std::size_t j = stencil_offsets[i]; j < stencil_offsets[i + 1]; ++j)
          centroid += x[stencil[j]];
        centroid /= double(std::max<std::size_t>(stencil_offsets[i + 1] - stencil_offsets[i], 1));
        offset[i] = centroid - x[v];
        Point<3> n_sum = Point<3>::Zero();
        for (auto f = m.facets_of.begin(v); f != m.facets_of.end(v); ++f)
          if (m.facet_alive[*f]) {
            const auto& t = m.facets[*f];
            n_sum += (x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]);
          }
        // The gradient of the volume behind the surface with respect to the vertex.
        volume_gradient[i] = n_sum / 6.0;
        const double norm = n_sum.norm();
        h[i] = norm > 0 ? offset[i].dot(n_sum) / norm : 0.0;
      }
    });
    // Normal speed -step * umbrella(h), zero flux to neighbours that cannot move normally.
    parallel_for_chunks(n_moving, threads, [&](std::size_t begin, std::size_t end, unsigned) {
      for (std::size_t i = begin; i < end; ++i) {
        speed[i] = 0;
        if (!m.has_normal_freedom(surfaces[i]))
          continue;
        double laplacian = 0;
        for (std::size_t j = stencil_offsets[i]; j < stencil_offsets[i + 1]; ++j) {
          const auto k = index_of[stencil[j]];
          if (k != none && m.has_normal_freedom(stencil[j]))
            laplacian += h[k] - h[i];
        }
        laplacian /= double(std::max<std::size_t>(stencil_offsets[i + 1] - stencil_offsets[i], 1));
        speed[i] = -lambda * laplacian;
      }
    });
    // Normal plus tangential displacement; then, per interface, the normal offset that makes the
    // first-order volume change of all displacements together vanish.
    std::vector<double> key_flux(m.keys.size(), 0), key_weight(m.keys.size(), 0);
    for (std::size_t i = 0; i < n_moving; ++i) {
      const auto v = surfaces[i];
      const Point<3> n_i = normal(i);
      Point<3> d = mu * (offset[i] - offset[i].dot(n_i) * n_i);
      if (m.has_normal_freedom(v))
        d += speed[i] * n_i;
      displacement[i] = m.keep_on_box_faces(v, d);
      key_flux[m.surface_key[v]] += displacement[i].dot(volume_gradient[i]);
      if (m.has_normal_freedom(v))
        key_weight[m.surface_key[v]] += volume_gradient[i].norm();
    }
    // The volume that earlier moves (refused or shortened ones, curve moves, contractions,
    // vertex optimization) left displaced is given back as well.
    for (std::size_t k = 0; k < m.keys.size(); ++k)
      key_flux[k] += m.volume_drift[k];
    for (std::size_t i = 0; i < n_moving; ++i) {
      const auto k = m.surface_key[surfaces[i]];
      if (m.has_normal_freedom(surfaces[i]) && key_weight[k] > 0)
        displacement[i] -= key_flux[k] / key_weight[k] * normal(i);
    }
    // Moves, each checked against the current positions of its neighbours; what they really
    // displace is recorded in the drift.
    move_independently(m, surface_schedule, threads,
                       [&](const std::uint32_t i, DriftLog& log, const unsigned int t) {
                         const auto v = surfaces[i];
                         const auto summary = m.star_summary(v);
                         if (!(displacement[i].norm() > 1e-3 * summary.shortest_edge))
                           return;
                         const Point<3> d = clamp_to(displacement[i], 0.25 * summary.shortest_edge);
                         const bool moved = try_move(m, v, d, floor, cap, &summary, &log);
                         if (moved)
                           changes.count_move(v);
                         count_move(moved, &GeometricFlowStatistics::surface_moves, t);
                       });
    move_independently(
        m, curve_schedule, threads,
        [&](const std::uint32_t i, DriftLog& log, const unsigned int t) {
          const auto v = curves[i];
          const auto* p = m.curve_begin(v);
          if (m.curve_end(v) - p != 2 || !changes.changed_since_last_try(m, v))
            return;
          const Point<3> tangent = m.curve_tangent(v);
          const Point<3> mid = 0.5 * (x[p[0]] + x[p[1]]);
          const Point<3> d = m.keep_on_box_faces(v, mu * (mid - x[v]).dot(tangent) * tangent);
          const auto summary = m.star_summary(v);
          const bool moved =
              try_move(m, v, clamp_to(d, 0.25 * summary.shortest_edge), floor, cap, &summary, &log);
          if (moved)
            changes.count_move(v);
          count_move(moved, &GeometricFlowStatistics::curve_moves, t);
        });
    if (!parameters.interior_smoothing)
      continue;
    const std::vector<std::uint32_t> rough = rough_interiors();
    move_independently(m, MoveSchedule(m, rough), threads,
                       [&](const std::uint32_t i, DriftLog& log, const unsigned int t) {
                         const auto v = rough[i];
                         // (good: its neighbours' moves made it so)
                         if (!changes.changed_since_last_try(m, v) || is_good(v))
                           return;
                         Point<3> weighted = Point<3>::Zero();
                         double total = 0;
                         for (auto c = m.cells_of.begin(v); c != m.cells_of.end(v); ++c) {
                           if (!m.cell_alive[*c])
                             continue;
                           const auto& t = m.mesh.cells[*c];
                           const double volume = signed_volume(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
                           weighted += volume * 0.25 * (x[t[0]] + x[t[1]] + x[t[2]] + x[t[3]]);
                           total += volume;
                         }
                         if (!(total > 0))
                           return;
                         const bool moved =
                             try_move(m, v, weighted / total - x[v], floor, cap, nullptr, &log);
                         if (moved)
                           changes.count_move(v);
                         count_move(moved, &GeometricFlowStatistics::interior_moves, t);
                       });
  }
  for (const auto& [c] : counts) {
    statistics.surface_moves += c.surface_moves;
    statistics.curve_moves += c.curve_moves;
    statistics.interior_moves += c.interior_moves;
    statistics.refused_moves += c.refused_moves;
  }
  restore_volumes(m, parameters);
  return statistics;
}

void restore_volumes(ImprovementMesh& m, const TetImprovementParameters& parameters) {
  const ShapeFloor floor{parameters.smoothing_quality_threshold,
                         parameters.smoothing_dihedral_threshold, parameters.edge_ratio_threshold};
  auto& x = m.mesh.vertices;
  std::vector<std::uint32_t> movable;
  for (std::uint32_t v = 0; v < m.mesh.n_vertices(); ++v)
    if (m.vertex_alive[v] && m.has_normal_freedom(v))
      movable.push_back(v);
  std::vector<Point<3>> gradient(movable.size());
  const unsigned int threads = std::max(1u, parameters.threads);
  std::optional<MoveSchedule> schedule; // made when the first pass has something to give back
  for (int pass = 0; pass < 3; ++pass) {
    parallel_for_chunks(movable.size(), threads, [&](std::size_t begin, std::size_t end, unsigned) {
      for (std::size_t i = begin; i < end; ++i) {
        Point<3> n_sum = Point<3>::Zero();
        for (auto f = m.facets_of.begin(movable[i]); f != m.facets_of.end(movable[i]); ++f)
          if (m.facet_alive[*f]) {
            const auto& t = m.facets[*f];
            n_sum += (x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]);
          }
        gradient[i] = n_sum / 6.0;
      }
    });
    std::vector<double> weight(m.keys.size(), 0);
    for (std::size_t i = 0; i < movable.size(); ++i)
      weight[m.surface_key[movable[i]]] += gradient[i].norm();
    // Uniform normal offsets per key that undo the drift to first order.
    std::vector<double> offset(m.keys.size(), 0);
    bool any = false;
    for (std::size_t k = 0; k < m.keys.size(); ++k)
      // Offsets below a thousandth of the length scale are not worth a pass.
      if (weight[k] > 0 && std::abs(m.volume_drift[k]) > 1e-3 * weight[k] * m.length_scale) {
        offset[k] = -m.volume_drift[k] / weight[k];
        any = true;
      }
    if (!any)
      break;
    if (!schedule)
      schedule.emplace(m, movable);
    move_independently(m, *schedule, threads, [&](const std::uint32_t i, DriftLog& log, unsigned) {
      const double o = offset[m.surface_key[movable[i]]];
      const double norm = gradient[i].norm();
      if (o != 0 && norm > 0)
        try_move(m, movable[i], o / norm * gradient[i], floor, parameters.max_feature_displacement,
                 nullptr, &log);
    });
  }
}

} // namespace labelmesh::tet
