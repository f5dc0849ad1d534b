#include "mesher/improvement/tet/improve_tet_mesh.h"

#include "mesher/core/parallel.h"
#include "mesher/improvement/tet/edge_contraction.h"
#include "mesher/improvement/tet/flips.h"
#include "mesher/improvement/tet/geometric_flow.h"
#include "mesher/improvement/tet/improvement_mesh.h"
#include "mesher/improvement/tet/measures.h"
#include "mesher/improvement/tet/vertex_optimization.h"
#include "mesher/quality/tet_quality.h"

#include <algorithm>
#include <chrono>
#include <functional>
#include <limits>
#include <map>
#include <sstream>

#include <sys/resource.h>

namespace labelmesh {

namespace {

using namespace tet;

const char* class_name(const std::uint8_t dimension) {
  static const char* names[4] = {"corner", "curve", "surface", "interior"};
  return names[dimension];
}

Counts sorted_counts(const std::map<std::string, std::size_t>& counts) {
  Counts out(counts.begin(), counts.end());
  std::stable_sort(out.begin(), out.end(),
                   [](const auto& a, const auto& b) { return a.second > b.second; });
  return out;
}

// "2 surface, 2 interior": the classes of a cell's vertices.
std::string vertex_classes_of(const ImprovementMesh& m, const std::uint32_t c) {
  std::array<int, 4> n{};
  for (const auto v : m.mesh.cells[c])
    ++n[m.dimension[v]];
  std::string s;
  for (int d = 0; d < 4; ++d)
    if (n[d])
      s += (s.empty() ? "" : ", ") + std::to_string(n[d]) + " " + class_name(std::uint8_t(d));
  return s;
}

// Why the shortest edge of a cell cannot be contracted, from the direction that got furthest.
std::string contraction_reason(const ImprovementMesh& m, const std::uint32_t c,
                               const TetImprovementParameters& p) {
  const auto& t = m.mesh.cells[c];
  const auto& x = m.mesh.vertices;
  std::pair<std::uint32_t, std::uint32_t> shortest(t[0], t[1]);
  double length = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j)
      if ((x[t[i]] - x[t[j]]).squaredNorm() < length) {
        length = (x[t[i]] - x[t[j]]).squaredNorm();
        shortest = {t[i], t[j]};
      }
  const auto [a, b] = shortest;
  const auto ab = check_contraction(m, a, b, ContractionGoal::edge_ratio, p).refusal;
  const auto ba = check_contraction(m, b, a, ContractionGoal::edge_ratio, p).refusal;
  const ContractionRefusal furthest = std::max(ab, ba);
  std::string ends = std::string(class_name(std::min(m.dimension[a], m.dimension[b]))) + "-" +
                     class_name(std::max(m.dimension[a], m.dimension[b]));
  if (furthest == ContractionRefusal::corner)
    return "shortest edge (" + ends + ") from a corner, not along a curve to a corner";
  if (furthest == ContractionRefusal::not_along_feature) {
    if (m.dimension[a] <= curve && m.dimension[b] <= curve)
      return "shortest edge: both ends on feature curves (triple lines, box edges), not along one";
    if (m.dimension[a] == surface && m.dimension[b] == surface)
      return "shortest edge: both ends on surfaces, edge crosses a material";
    return "shortest edge (" + ends + ") not along a feature its ends share";
  }
  return "shortest edge (" + ends + "): " + to_string(furthest);
}

// Why a badly shaped cell stayed bad.
std::string shape_reason(const ImprovementMesh& m, const std::uint32_t c,
                         const double edge_ratio_threshold) {
  int free = 0;
  for (const auto v : m.mesh.cells[c])
    free += m.dimension[v] >= surface;
  if (free == 0)
    return "all vertices on feature curves or corners";
  const FlipRefusal flip = check_flips(m, c, edge_ratio_threshold);
  if (flip == FlipRefusal::none)
    return "an improving flip is left (round limit)";
  std::string moves = free == 1 ? "one vertex free to move" : "vertex moves at a local optimum";
  return flip == FlipRefusal::interface ? "flip blocked by interface, " + moves
                                        : "no improving flip, " + moves;
}

void analyse_misses(const ImprovementMesh& m, const TetImprovementParameters& p,
                    TetImprovementReport& report) {
  const QualitySnapshot& s = report.after;
  const auto& x = m.mesh.vertices;
  // Each target: the figure of a cell, whether larger is better, and the bound.
  struct Target {
    std::string name;
    double achieved, bound;
    bool met, larger_is_better, shape;
    std::function<double(std::uint32_t)> figure;
    float cached_bound; // cells whose cached figures are clearly fine are skipped
    const std::vector<float>* cache;
  };
  const auto dihedral = [&](const std::uint32_t c) {
    const auto& t = m.mesh.cells[c];
    return tet_quality(x[t[0]], x[t[1]], x[t[2]], x[t[3]]).min_dihedral;
  };
  const auto liu_joe = [&](const std::uint32_t c) { return m.cell_quality(c); };
  const auto ratio = [&](const std::uint32_t c) {
    const auto& t = m.mesh.cells[c];
    return edge_ratio(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
  };
  const auto number = [](const double v) {
    std::ostringstream o;
    o << v;
    return o.str();
  };
  const std::vector<Target> targets = {
      {"min dihedral >= " + number(p.target_min_dihedral), s.min_dihedral, p.target_min_dihedral,
       s.min_dihedral >= p.target_min_dihedral, true, true, dihedral,
       float(p.target_min_dihedral + 0.01), &m.cached_dihedral},
      {"1st percentile dihedral >= " + number(p.target_p01_dihedral), s.p01_dihedral,
       p.target_p01_dihedral, s.p01_dihedral >= p.target_p01_dihedral, true, true, dihedral,
       float(p.target_p01_dihedral + 0.01), &m.cached_dihedral},
      {"min Liu-Joe >= " + number(p.target_min_liu_joe), s.min_liu_joe, p.target_min_liu_joe,
       s.min_liu_joe >= p.target_min_liu_joe, true, true, liu_joe,
       float(p.target_min_liu_joe + 1e-4), &m.cached_liu_joe},
      {"max edge ratio <= " + number(p.edge_ratio_threshold), s.max_edge_ratio,
       p.edge_ratio_threshold, s.max_edge_ratio <= p.edge_ratio_threshold, false, false, ratio, 0,
       nullptr}};
  report.targets_met = true;
  for (const auto& target : targets) {
    if (target.met)
      continue;
    report.targets_met = false;
    TetImprovementMiss miss;
    miss.target = target.name;
    miss.achieved = target.achieved;
    std::map<std::string, std::size_t> reasons, classes;
    std::vector<std::pair<double, std::uint32_t>> missing; // (badness, cell)
    for (std::uint32_t c = 0; c < m.mesh.n_cells(); ++c) {
      if (!m.cell_alive[c] || (target.cache && (*target.cache)[c] >= target.cached_bound))
        continue;
      const double f = target.figure(c);
      if (target.larger_is_better ? f >= target.bound : f <= target.bound)
        continue;
      missing.emplace_back(target.larger_is_better ? f : -f, c);
    }
    std::sort(missing.begin(), missing.end());
    for (std::size_t i = 0; i < missing.size(); ++i) {
      const auto c = missing[i].second;
      const std::string reason =
          target.shape ? shape_reason(m, c, p.edge_ratio_threshold) : contraction_reason(m, c, p);
      ++reasons[reason];
      ++classes[vertex_classes_of(m, c)];
      if (i < 5) {
        const auto& t = m.mesh.cells[c];
        miss.worst.push_back({0.25 * (x[t[0]] + x[t[1]] + x[t[2]] + x[t[3]]), m.mesh.materials[c],
                              target.larger_is_better ? missing[i].first : -missing[i].first,
                              reason});
      }
    }
    miss.elements = missing.size();
    miss.reasons = sorted_counts(reasons);
    miss.vertex_classes = sorted_counts(classes);
    report.misses.push_back(std::move(miss));
  }
}

// Whether a round got a missed target noticeably closer.
bool improved(const QualitySnapshot& before, const QualitySnapshot& after,
              const TetImprovementParameters& p) {
  return (before.min_dihedral < p.target_min_dihedral &&
          after.min_dihedral > before.min_dihedral + 0.1) ||
         (before.p01_dihedral < p.target_p01_dihedral &&
          after.p01_dihedral > before.p01_dihedral + 0.05) ||
         (before.min_liu_joe < p.target_min_liu_joe &&
          after.min_liu_joe > before.min_liu_joe + 0.002) ||
         (before.max_edge_ratio > p.edge_ratio_threshold &&
          after.max_edge_ratio < before.max_edge_ratio - 0.05);
}

// The vertices of the cells that miss a target or are sliver candidates, and their neighbours:
// where the later rounds' flow works.
std::vector<char> around_bad_cells(const ImprovementMesh& m, const TetImprovementParameters& p) {
  std::vector<char> bad_vertex(m.mesh.n_vertices(), 0), active(m.mesh.n_vertices(), 0);
  const auto& x = m.mesh.vertices;
  const unsigned int threads = std::max(1u, p.threads);
  parallel_for_chunks(
      m.mesh.n_cells(), threads, [&](const std::size_t begin, const std::size_t end, unsigned int) {
        for (auto c = std::uint32_t(begin); c < end; ++c) {
          if (!m.cell_alive[c])
            continue;
          const auto& t = m.mesh.cells[c];
          if (is_sliver_candidate(m, c, p) ||
              edge_ratio(x[t[0]], x[t[1]], x[t[2]], x[t[3]]) > p.edge_ratio_threshold)
            for (const auto v : t)
              store_mark(bad_vertex[v], char(1));
        }
      });
  parallel_for_chunks(bad_vertex.size(), threads,
                      [&](const std::size_t begin, const std::size_t end, unsigned int) {
                        for (auto v = std::uint32_t(begin); v < end; ++v)
                          if (bad_vertex[v])
                            for (auto c = m.cells_of.begin(v); c != m.cells_of.end(v); ++c)
                              if (m.cell_alive[*c])
                                for (const auto w : m.mesh.cells[*c])
                                  store_mark(active[w], char(1));
                      });
  return active;
}

bool targets_hold(const QualitySnapshot& s, const TetImprovementParameters& p) {
  return s.min_dihedral >= p.target_min_dihedral && s.p01_dihedral >= p.target_p01_dihedral &&
         s.min_liu_joe >= p.target_min_liu_joe && s.max_edge_ratio <= p.edge_ratio_threshold;
}

std::string brief(const QualitySnapshot& s) {
  std::ostringstream o;
  o.imbue(std::locale::classic());
  o.precision(4);
  o << "min dihedral " << s.min_dihedral << ", p01 " << s.p01_dihedral << ", min Liu-Joe "
    << s.min_liu_joe << ", max edge ratio " << s.max_edge_ratio;
  return o.str();
}

} // namespace

TetImprovementReport improve_tet_mesh(TetMesh& mesh, const TetImprovementParameters& p,
                                      PhaseLog* log, const TetImprovementPart* part) {
  using clock = std::chrono::steady_clock;
  const auto start = clock::now();
  const double cpu_start = process_cpu_seconds();
  TetImprovementReport report;
  report.parameters = p;
  report.vertices_before = mesh.n_vertices();
  const auto input_volumes = material_volumes(mesh, nullptr, p.threads);

  if (log)
    log->begin("improvement: classification");
  ImprovementMesh work(mesh, p.length_scale, p.local_feature_scale, p.threads,
                       part ? part->frozen : nullptr);
  report.length_scale = work.length_scale;
  for (std::size_t v = 0; v < mesh.n_vertices(); ++v)
    if (work.vertex_alive[v])
      ++report.vertex_classes[work.dimension[v]];
  // Every step keeps the cells' cached figures current, so only the first snapshot computes
  // them.
  report.before = measure_quality(mesh, &work.cell_alive, p, input_volumes, work.length_scale,
                                  &work.cached_liu_joe, &work.cached_dihedral);
  const auto measure = [&] {
    if (work.cached_liu_joe.size() < mesh.n_cells() || work.cached_dihedral.size() < mesh.n_cells())
      return measure_quality(mesh, &work.cell_alive, p, input_volumes, work.length_scale,
                             &work.cached_liu_joe, &work.cached_dihedral);
    return measure_cached_quality(mesh, &work.cell_alive, p, input_volumes, work.length_scale,
                                  work.cached_liu_joe, work.cached_dihedral);
  };
  if (log)
    log->note("before: " + brief(report.before));

  QualitySnapshot current = report.before;
  const auto run_step = [&](const std::string& name, unsigned int round, const auto& body) {
    if (log)
      log->begin("improvement: " + name);
    TetImprovementStep step;
    step.name = name;
    step.round = round;
    step.before = current;
    const auto step_start = clock::now();
    const double step_cpu = process_cpu_seconds();
    body(step.counts);
    step.seconds = std::chrono::duration<double>(clock::now() - step_start).count();
    step.cpu_seconds = process_cpu_seconds() - step_cpu;
    step.after = current = measure();
    if (log)
      log->note(name + ": " + brief(step.after));
    report.steps.push_back(std::move(step));
  };

  for (unsigned int round = 1; round <= p.max_rounds && !targets_hold(current, p); ++round) {
    const QualitySnapshot round_start = current;
    report.rounds = round;
    if (p.edge_contraction)
      run_step("edge contraction", round, [&](Counts& counts) {
        const auto s = contract_edges(work, p, round > 1);
        counts = {{"contractions", s.contractions},
                  {"embedded vertices removed", s.embedded_vertices_removed},
                  {"rounds", s.rounds}};
      });
    if (p.geometric_flow)
      run_step("geometric flow", round, [&](Counts& counts) {
        // The first round smooths everything; later ones only around what is still bad.
        std::vector<char> active;
        if (round > 1)
          active = around_bad_cells(work, p);
        const auto s = smooth_by_geometric_flow(work, p, round > 1 ? &active : nullptr);
        counts = {{"surface moves", s.surface_moves},
                  {"curve moves", s.curve_moves},
                  {"interior moves", s.interior_moves},
                  {"refused moves", s.refused_moves}};
      });
    if (p.sliver_optimization)
      run_step("sliver optimization", round, [&](Counts& counts) {
        FlipStatistics flips;
        if (p.flips)
          flips = flip_slivers(work, p);
        const auto moves = optimize_vertices(work, p);
        FlipStatistics more;
        if (p.flips)
          more = flip_slivers(work, p);
        counts = {{"2-3 flips", flips.face_flips + more.face_flips},
                  {"edge removals", flips.edge_removals + more.edge_removals},
                  {"vertices optimized", moves.candidates},
                  {"vertex moves", moves.moves},
                  {"corner moves", moves.corner_moves}};
      });
    if (!improved(round_start, current, p))
      break;
  }

  if (p.geometric_flow)
    run_step("volume restoration", report.rounds, [&](Counts&) { restore_volumes(work, p); });

  if (log)
    log->begin("improvement: report");
  report.after = current;
  analyse_misses(work, p, report);
  work.compact(part ? part->input_vertex : nullptr);
  report.vertices_after = mesh.n_vertices();
  report.seconds = std::chrono::duration<double>(clock::now() - start).count();
  report.cpu_seconds = process_cpu_seconds() - cpu_start;
  if (log)
    log->note("after: " + brief(report.after));
  return report;
}

void assess_improved_mesh(TetMesh& mesh, const std::map<Label, double>& input_volumes,
                          TetImprovementReport& report) {
  const TetImprovementParameters& p = report.parameters;
  ImprovementMesh work(mesh, report.length_scale, p.local_feature_scale, p.threads);
  report.after = measure_quality(mesh, &work.cell_alive, p, input_volumes, report.length_scale,
                                 &work.cached_liu_joe, &work.cached_dihedral);
  analyse_misses(work, p, report);
  work.compact(); // nothing died: the cells, facets and vertices as they were
}

} // namespace labelmesh
