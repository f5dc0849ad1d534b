#include "mesher/improvement/tet/vertex_optimization.h"

#include "mesher/core/parallel.h"
#include "mesher/improvement/tet/measures.h"
#include "mesher/improvement/tet/move_schedule.h"
#include "mesher/quality/order_statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace labelmesh::tet {

namespace {

// The point of smallest norm in the convex hull of the vectors (Frank-Wolfe with exact line
// search; a handful of vectors converge in a few dozen iterations).
Point<3> min_norm_in_hull(const std::vector<Point<3>>& g) {
  Point<3> z = g.front();
  for (int iteration = 0; iteration < 64; ++iteration) {
    std::size_t best = 0;
    double lowest = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < g.size(); ++i) {
      const double s = g[i].dot(z);
      if (s < lowest) {
        lowest = s;
        best = i;
      }
    }
    const double zz = z.squaredNorm();
    if (lowest >= zz * (1 - 1e-9))
      break;
    const Point<3> e = g[best] - z;
    const double ee = e.squaredNorm();
    if (!(ee > 0))
      break;
    const double t = std::clamp(-z.dot(e) / ee, 0.0, 1.0);
    z += t * e;
  }
  return z;
}

} // namespace

bool is_sliver_candidate(const ImprovementMesh& m, const std::uint32_t c,
                         const TetImprovementParameters& parameters) {
  return m.cached_dihedral[c] < parameters.sliver_dihedral_threshold ||
         m.cached_liu_joe[c] < parameters.sliver_quality_threshold;
}

bool optimize_vertex(ImprovementMesh& m, const std::uint32_t v, const double feature_cap,
                     const double edge_ratio_threshold, const double corner_cap, DriftLog* log) {
  const bool is_corner = m.dimension[v] == corner;
  if ((is_corner && !(corner_cap > 0)) || m.is_frozen(v))
    return false;
  const double cap = is_corner ? corner_cap : feature_cap;
  auto& x = m.mesh.vertices;
  std::vector<std::uint32_t> star;
  for (auto c = m.cells_of.begin(v); c != m.cells_of.end(v); ++c)
    if (m.cell_alive[*c])
      star.push_back(*c);
  if (star.empty())
    return false;
  double shortest = std::numeric_limits<double>::infinity();
  for (const auto c : star)
    for (const auto w : m.mesh.cells[c])
      if (w != v)
        shortest = std::min(shortest, (x[w] - x[v]).norm());

  // Stop once the worst incident angle is this good (radians).
  constexpr double good_enough = 40 * M_PI / 180, active_band = 2 * M_PI / 180;
  struct Angle {
    double cosine; // of the interior dihedral angle: the smaller the angle, the larger
    std::uint32_t cell;
    int edge, slot;
  };
  std::vector<Angle> angles;
  const Point<3> initial = x[v];
  // Moves may not make needles: the largest edge ratio stays below max(before, threshold).
  const double max_ratio = m.star_max_edge_ratio(v);
  std::vector<Point<3>> active;
  bool moved = false;
  for (int iteration = 0; iteration < 12; ++iteration) {
    // Cosines pick the worst angle and the nearly worst ones; only the worst is measured (one
    // atan2 instead of six per cell).
    angles.clear();
    double largest = -2;
    Point<3> worst_m = Point<3>::Zero(), worst_n = Point<3>::Zero(); // its faces' normals
    for (const auto c : star) {
      const auto& t = m.mesh.cells[c];
      std::array<Point<3>, 4> p;
      int slot = 0;
      for (int k = 0; k < 4; ++k) {
        p[k] = x[t[k]];
        if (t[k] == v)
          slot = k;
      }
      const auto n = face_normals(p);
      std::array<double, 4> inverse;
      for (int k = 0; k < 4; ++k)
        inverse[k] = 1 / n[k].norm();
      for (int e = 0; e < 6; ++e) {
        const auto [k, l] = faces_at_edge(e);
        const double cosine = -n[k].dot(n[l]) * inverse[k] * inverse[l];
        angles.push_back({cosine, c, e, slot});
        if (cosine > largest) {
          largest = cosine;
          worst_m = n[k];
          worst_n = n[l];
        }
      }
    }
    const double worst = std::atan2(worst_m.cross(worst_n).norm(), -worst_m.dot(worst_n));
    if (worst >= good_enough)
      break;
    const auto before = m.star_shape(v);
    if (!(before.min_dihedral > 0))
      break;
    const double band_cosine = std::cos(std::min(worst + active_band, M_PI));
    active.clear();
    for (const auto& a : angles)
      if (a.cosine > band_cosine) {
        const auto& t = m.mesh.cells[a.cell];
        const std::array<Point<3>, 4> p = {x[t[0]], x[t[1]], x[t[2]], x[t[3]]};
        const Point<3> g =
            m.allowed_displacement(v, dihedral_gradient(p, a.edge, a.slot), is_corner);
        if (g.allFinite())
          active.push_back(g);
      }
    if (active.empty())
      break;
    const Point<3> direction = min_norm_in_hull(active);
    const double norm = direction.norm();
    if (!(norm * shortest > 1e-9))
      break;
    // The worst angle grows at rate `norm` along the unit direction: aim at 3 degrees more,
    // never farther than a third of the shortest edge.
    double step = std::min(0.05 / norm, shortest / 3);
    const Point<3> unit = m.allowed_displacement(v, direction / norm, is_corner);
    const Point<3> start = x[v];
    bool improved = false;
    const ShapeBounds better(std::min(before.min_liu_joe, 0.2), before.min_dihedral + 1e-4,
                             std::max(max_ratio, edge_ratio_threshold));
    for (int attempt = 0; attempt < 6; ++attempt, step *= 0.5) {
      const Point<3> y = start + step * unit;
      if (!m.within_feature_cap(v, y, cap))
        continue;
      if (m.star_within(v, y, better)) {
        x[v] = y;
        improved = true;
        break;
      }
    }
    if (!improved)
      break;
    moved = true;
  }
  if (moved) {
    m.record_move(v, x[v] - initial, log);
    m.refresh_star(v);
  }
  return moved;
}

VertexOptimizationStatistics optimize_vertices(ImprovementMesh& m,
                                               const TetImprovementParameters& parameters) {
  VertexOptimizationStatistics statistics;
  const unsigned int threads = std::max(1u, parameters.threads);
  // The vertices of the cells that pass test(c), marked on all threads.
  const auto mark_vertices_of_cells = [&](const auto& test) {
    std::vector<char> marked(m.mesh.n_vertices(), 0);
    parallel_for_chunks(m.mesh.n_cells(), threads,
                        [&](const std::size_t begin, const std::size_t end, unsigned int) {
                          for (auto c = std::uint32_t(begin); c < end; ++c)
                            if (m.cell_alive[c] && test(c))
                              for (const auto v : m.mesh.cells[c])
                                store_mark(marked[v], char(1));
                        });
    return marked;
  };
  const std::vector<char> candidate = mark_vertices_of_cells(
      [&](const std::uint32_t c) { return is_sliver_candidate(m, c, parameters); });
  std::vector<std::uint32_t> vertices;
  for (std::uint32_t v = 0; v < candidate.size(); ++v)
    if (candidate[v] && m.vertex_alive[v] && m.dimension[v] != corner)
      vertices.push_back(v);
  statistics.candidates = vertices.size();
  std::vector<PerThread<std::size_t>> moves(threads);
  const MoveSchedule schedule(m, vertices);
  // Between flips a vertex's optimization depends on its star alone: the sweeps after the first
  // try only the vertices whose star changed.
  StarChanges changes(m.mesh.n_vertices());
  for (unsigned int sweep = 0; sweep < parameters.optimization_sweeps; ++sweep) {
    std::fill(moves.begin(), moves.end(), PerThread<std::size_t>{});
    move_independently(m, schedule, threads,
                       [&](const std::uint32_t i, DriftLog& log, const unsigned int t) {
                         const auto v = vertices[i];
                         if (!changes.changed_since_last_try(m, v))
                           return;
                         const auto shape = m.cached_star_shape(v);
                         if (shape.min_dihedral >= parameters.sliver_dihedral_threshold &&
                             shape.min_liu_joe >= parameters.sliver_quality_threshold)
                           return;
                         if (optimize_vertex(m, v, parameters.max_feature_displacement,
                                             parameters.edge_ratio_threshold, 0, &log)) {
                           changes.count_move(v);
                           ++moves[t].value;
                         }
                       });
    const std::size_t sweep_moves = total_of(moves);
    statistics.moves += sweep_moves;
    if (sweep_moves == 0)
      break;
  }
  // Tets still below the floors whose other vertices could not help (all on curves or corners,
  // where many labels meet): their corners, in cell order.
  if (parameters.corner_displacement > 0) {
    // While the 1st percentile is below its target, the corners of the tets below it too.
    const std::size_t n_alive = m.n_alive_cells();
    double floor = parameters.target_min_dihedral;
    if (n_alive > 0 &&
        order_statistics(
            m.mesh.n_cells(), n_alive / 100, [&](const std::size_t c) { return m.cell_alive[c]; },
            [&](const std::size_t c) { return m.cached_dihedral[c]; }, threads)
                .first < parameters.target_p01_dihedral)
      floor = parameters.target_p01_dihedral;
    const std::vector<char> below = mark_vertices_of_cells([&](const std::uint32_t c) {
      return m.cached_dihedral[c] < floor || m.cached_liu_joe[c] < parameters.target_min_liu_joe;
    });
    std::vector<std::uint32_t> corners;
    for (std::uint32_t v = 0; v < below.size(); ++v)
      if (below[v] && m.dimension[v] == corner && m.vertex_alive[v])
        corners.push_back(v);
    std::fill(moves.begin(), moves.end(), PerThread<std::size_t>{});
    move_independently(m, MoveSchedule(m, corners), threads,
                       [&](const std::uint32_t i, DriftLog& log, const unsigned int t) {
                         if (optimize_vertex(m, corners[i], parameters.max_feature_displacement,
                                             parameters.edge_ratio_threshold,
                                             parameters.corner_displacement, &log))
                           ++moves[t].value;
                       });
    statistics.corner_moves = total_of(moves);
  }
  return statistics;
}

} // namespace labelmesh::tet
