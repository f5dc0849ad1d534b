#include "mesher/improvement/tet/flips.h"

#include "mesher/core/parallel.h"

#include "mesher/improvement/tet/measures.h"
#include "mesher/improvement/tet/vertex_optimization.h"

#include <algorithm>
#include <limits>

namespace labelmesh::tet {

namespace {

constexpr double infinity = std::numeric_limits<double>::infinity();
constexpr int max_ring = 7;

struct FlipPlan {
  double old_min = infinity, new_min = -infinity;
  // A flip may not make needles: the new tets' largest edge ratio stays below
  // max(old one, edge ratio threshold).
  double old_max_ratio = 0, new_max_ratio = 0;
  std::vector<std::uint32_t> removed;
  std::vector<std::array<std::uint32_t, 4>> added;
  Label material = 0;
};

enum class PlanResult { made, blocked, impossible };

double edge_ratio_of(const ImprovementMesh& m, const std::array<std::uint32_t, 4>& t) {
  const auto& x = m.mesh.vertices;
  return edge_ratio(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
}

// The largest edge ratios of the replaced and the new tets.
void measure_edge_ratios(const ImprovementMesh& m, FlipPlan& plan) {
  plan.old_max_ratio = plan.new_max_ratio = 0;
  for (const auto c : plan.removed)
    plan.old_max_ratio = std::max(plan.old_max_ratio, edge_ratio_of(m, m.mesh.cells[c]));
  for (const auto& t : plan.added)
    plan.new_max_ratio = std::max(plan.new_max_ratio, edge_ratio_of(m, t));
}

// Flips are judged by the smallest dihedral angle (degrees, negative if inverted).
double quality_of(const ImprovementMesh& m, const std::array<std::uint32_t, 4>& t) {
  const auto& x = m.mesh.vertices;
  return min_dihedral(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
}

bool is_even(const std::array<int, 4>& p) {
  int inversions = 0;
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j)
      inversions += p[i] > p[j];
  return inversions % 2 == 0;
}

// The smallest new quality a flip must beat to be taken: a margin above the replaced cells'
// worst, above 0 (valid) and above the best plan found so far.
double quality_to_beat(const double old_min, const double best_so_far) {
  return std::max({old_min + 1e-3, 0.0, best_so_far});
}

// Edge removal of the edge uw: the ring of the cells around it and its best triangulation. A
// triangulation whose worst tet is no better than quality_to_beat(old_min, beat) is of no use, so
// the search skips what cannot beat it; the plan's new_min is then at most that (no plan).
PlanResult plan_edge_removal(const ImprovementMesh& m, const std::uint32_t u, const std::uint32_t w,
                             const double beat, FlipPlan& plan) {
  std::array<std::uint32_t, max_ring> around;
  int n = 0;
  Label material = 0;
  bool mixed = false;
  for (auto c = m.cells_of.begin(u); c != m.cells_of.end(u); ++c)
    if (m.cell_alive[*c] && m.contains(*c, w)) {
      if (n == 0)
        material = m.mesh.materials[*c];
      else if (m.mesh.materials[*c] != material)
        mixed = true;
      if (n < max_ring)
        around[n] = *c;
      ++n;
    }
  if (n < 3)
    return PlanResult::impossible;
  if (mixed)
    return PlanResult::blocked;
  if (n > max_ring)
    return PlanResult::impossible;
  // (u, w, p, q) positively oriented for each cell; the q of one is the p of the next.
  std::array<std::uint32_t, max_ring> from, to;
  for (int i = 0; i < n; ++i) {
    const auto& t = m.mesh.cells[around[i]];
    std::array<int, 4> order;
    int j = 2;
    for (int k = 0; k < 4; ++k) {
      if (t[k] == u)
        order[0] = k;
      else if (t[k] == w)
        order[1] = k;
      else
        order[j++] = k;
    }
    if (!is_even(order))
      std::swap(order[2], order[3]);
    from[i] = t[order[2]];
    to[i] = t[order[3]];
  }
  std::array<std::uint32_t, max_ring> ring;
  ring[0] = from[0];
  std::uint32_t next = to[0];
  for (int k = 1; k <= n; ++k) {
    if (k == n) {
      if (next != ring[0])
        return PlanResult::blocked; // open: the edge is on the boundary
      break;
    }
    ring[k] = next;
    int i = 0;
    while (i < n && from[i] != next)
      ++i;
    if (i == n)
      return PlanResult::blocked;
    next = to[i];
  }
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      if (ring[i] == ring[j])
        return PlanResult::impossible;

  plan.removed.assign(around.begin(), around.begin() + n);
  plan.material = material;
  plan.old_min = infinity;
  for (int i = 0; i < n; ++i)
    plan.old_min = std::min(plan.old_min, m.cell_min_dihedral(around[i]));
  const double floor = quality_to_beat(plan.old_min, beat);

  // Triangle (i, j, k) of the ring gives the tets (ring i, j, k, w) and (ring k, j, i, u). The
  // best triangulation of the ring's polygon from i to k maximizes its worst tet (dynamic
  // programming over the middle vertex j). Every sub-polygon starts at floor rather than
  // -infinity: values at or below it never count, and on the path of a triangulation above it
  // the choices are the same.
  double best[max_ring][max_ring];
  int choice[max_ring][max_ring];
  for (int i = 0; i + 1 < n; ++i)
    best[i][i + 1] = infinity;
  for (int length = 2; length < n; ++length)
    for (int i = 0; i + length < n; ++i) {
      const int k = i + length;
      best[i][k] = floor;
      choice[i][k] = -1;
      for (int j = i + 1; j < k; ++j) {
        // min(best[i][j], best[j][k], the two tets), with the tets measured only while they
        // can still raise best[i][k].
        double q = std::min(best[i][j], best[j][k]);
        if (!(q > best[i][k]))
          continue;
        q = std::min(q, quality_of(m, {ring[i], ring[j], ring[k], w}));
        if (!(q > best[i][k]))
          continue;
        q = std::min(q, quality_of(m, {ring[k], ring[j], ring[i], u}));
        if (q > best[i][k]) {
          best[i][k] = q;
          choice[i][k] = j;
        }
      }
    }
  plan.added.clear();
  if (choice[0][n - 1] < 0) {
    plan.new_min = -infinity; // nothing beats floor
    return PlanResult::made;
  }
  plan.new_min = best[0][n - 1];
  std::array<std::pair<int, int>, 2 * max_ring> stack;
  int top = 0;
  stack[top++] = {0, n - 1};
  while (top > 0) {
    const auto [i, k] = stack[--top];
    if (k - i < 2)
      continue;
    const int j = choice[i][k];
    plan.added.push_back({ring[i], ring[j], ring[k], w});
    plan.added.push_back({ring[k], ring[j], ring[i], u});
    stack[top++] = {i, j};
    stack[top++] = {j, k};
  }
  return PlanResult::made;
}

// 2-3 flip of the face of cell c opposite its vertex k. Its new tets are measured while they
// can still beat quality_to_beat(old_min, beat).
PlanResult plan_face_flip(const ImprovementMesh& m, const std::uint32_t c, const int k,
                          const double beat, FlipPlan& plan) {
  const auto t = m.mesh.cells[c];
  const auto o = with_vertex_first(k);
  const std::uint32_t d = t[o[0]], a = t[o[1]], b = t[o[2]], f = t[o[3]];
  std::uint32_t other = std::numeric_limits<std::uint32_t>::max();
  for (auto n = m.cells_of.begin(a); n != m.cells_of.end(a); ++n)
    if (*n != c && m.cell_alive[*n] && m.contains(*n, b) && m.contains(*n, f)) {
      other = *n;
      break;
    }
  if (other == std::numeric_limits<std::uint32_t>::max())
    return PlanResult::blocked; // a boundary facet
  if (m.mesh.materials[other] != m.mesh.materials[c])
    return PlanResult::blocked; // an interface facet
  std::uint32_t e = 0;
  for (const auto v : m.mesh.cells[other])
    if (v != a && v != b && v != f)
      e = v;
  plan.removed = {c, other};
  plan.material = m.mesh.materials[c];
  plan.old_min = std::min(m.cell_min_dihedral(c), m.cell_min_dihedral(other));
  // (d, a, b, f) is positive, so the face (a, b, f) turns counter-clockwise seen from e.
  plan.added = {{d, e, a, b}, {d, e, b, f}, {d, e, f, a}};
  const double floor = quality_to_beat(plan.old_min, beat);
  plan.new_min = infinity;
  for (const auto& tet : plan.added)
    if (!((plan.new_min = std::min(plan.new_min, quality_of(m, tet))) > floor))
      break;
  return PlanResult::made;
}

// The best improving flip of a cell's faces and edges.
bool best_flip(const ImprovementMesh& m, const std::uint32_t c, const double ratio_threshold,
               FlipPlan& best, bool* all_blocked = nullptr) {
  bool found = false, blocked_only = true;
  FlipPlan plan;
  const auto consider = [&](const PlanResult r) {
    if (r != PlanResult::blocked)
      blocked_only = false;
    if (r != PlanResult::made)
      return;
    if (!(plan.new_min > plan.old_min + 1e-3 && plan.new_min > 0 &&
          (!found || plan.new_min > best.new_min)))
      return;
    measure_edge_ratios(m, plan);
    if (plan.new_max_ratio <= std::max(plan.old_max_ratio, ratio_threshold)) {
      best = plan;
      found = true;
    }
  };
  // A plan must beat the best one found so far.
  const auto beat = [&] { return found ? best.new_min : -infinity; };
  const auto t = m.mesh.cells[c];
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j)
      consider(plan_edge_removal(m, t[i], t[j], beat(), plan));
  for (int k = 0; k < 4; ++k)
    consider(plan_face_flip(m, c, k, beat(), plan));
  if (all_blocked)
    *all_blocked = blocked_only;
  return found;
}

bool clean_cell(const ImprovementMesh& m, const std::uint32_t c) {
  for (const auto v : m.mesh.cells[c])
    if (m.dirty[v])
      return false;
  return true;
}

} // namespace

FlipRefusal check_flips(const ImprovementMesh& m, const std::uint32_t c,
                        const double edge_ratio_threshold) {
  FlipPlan plan;
  bool blocked = false;
  if (best_flip(m, c, edge_ratio_threshold, plan, &blocked))
    return FlipRefusal::none;
  return blocked ? FlipRefusal::interface : FlipRefusal::no_improvement;
}

FlipStatistics flip_slivers(ImprovementMesh& m, const TetImprovementParameters& parameters) {
  FlipStatistics statistics;
  const unsigned int threads = std::max(1u, parameters.threads);
  // (Sorted below: the order they are found in does not matter.)
  std::vector<PerThread<std::vector<std::pair<double, std::uint32_t>>>> found_on(threads);
  parallel_for_chunks(m.mesh.n_cells(), threads,
                      [&](const std::size_t begin, const std::size_t end, const unsigned int t) {
                        for (auto c = std::uint32_t(begin); c < end; ++c)
                          if (m.cell_alive[c] && is_sliver_candidate(m, c, parameters))
                            found_on[t].value.emplace_back(m.cached_dihedral[c], c);
                      });
  std::vector<std::pair<double, std::uint32_t>> candidates;
  for (const auto& f : found_on)
    candidates.insert(candidates.end(), f.value.begin(), f.value.end());
  std::vector<FlipPlan> plans;
  std::vector<char> found;
  for (unsigned int round = 0; round < parameters.max_flip_rounds && !candidates.empty(); ++round) {
    // (A cell number may come twice: flips give removed cells' numbers to new cells.)
    std::sort(candidates.begin(), candidates.end());
    candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
    ++statistics.rounds;
    // The candidates in windows: first every best flip of a window's candidates that are still
    // clean, on all threads, then the flips one after the other. A flip changes only cells
    // around the vertices it marks dirty, so the plan of a candidate still clean at its turn is
    // the one it would make then: the same flips as one candidate at a time.
    constexpr std::size_t window = 1024;
    plans.resize(window);
    found.resize(window);
    std::vector<std::pair<double, std::uint32_t>> next, failed;
    std::size_t flips = 0;
    for (std::size_t i = 0; i < candidates.size(); ++i) {
      if (i % window == 0)
        parallel_for_chunks(std::min(window, candidates.size() - i), threads,
                            [&](const std::size_t begin, const std::size_t end, unsigned int) {
                              for (std::size_t j = begin; j < end; ++j) {
                                const auto c = candidates[i + j].second;
                                found[j] =
                                    m.cell_alive[c] && clean_cell(m, c) &&
                                    best_flip(m, c, parameters.edge_ratio_threshold, plans[j]);
                              }
                            });
      const auto [quality, c] = candidates[i];
      if (!m.cell_alive[c])
        continue;
      if (!clean_cell(m, c)) {
        next.emplace_back(quality, c); // its neighbourhood changed this round: try again
        continue;
      }
      if (!found[i % window]) {
        failed.emplace_back(quality, c);
        continue;
      }
      const FlipPlan& plan = plans[i % window];
      for (const auto r : plan.removed) {
        m.cell_alive[r] = 0;
        for (const auto v : m.mesh.cells[r])
          m.dirty[v] = 1;
      }
      // The new cells take the removed ones' numbers first: an edge removal of n cells makes
      // 2 (n - 2), so the cell arrays grow by far less than the flips make.
      std::size_t reused = 0;
      for (const auto& tet : plan.added) {
        const auto added = reused < plan.removed.size()
                               ? m.replace_cell(plan.removed[reused++], tet, plan.material)
                               : m.add_cell(tet, plan.material);
        if (is_sliver_candidate(m, added, parameters))
          next.emplace_back(m.cached_dihedral[added], added);
      }
      ++flips;
      ++(plan.removed.size() == 2 ? statistics.face_flips : statistics.edge_removals);
    }
    if (flips == 0)
      break;
    // A cell without an improving flip is tried again only if a flip changed its surroundings.
    for (const auto& [quality, c] : failed)
      if (!clean_cell(m, c))
        next.emplace_back(quality, c);
    m.rebuild_cell_stars();
    candidates.clear();
    for (const auto& [quality, c] : next)
      if (m.cell_alive[c] && is_sliver_candidate(m, c, parameters))
        candidates.emplace_back(m.cached_dihedral[c], c);
  }
  return statistics;
}

} // namespace labelmesh::tet
