#include "mesher/improvement/tet/quality_snapshot.h"

#include "mesher/core/parallel.h"
#include "mesher/improvement/tet/measures.h"
#include "mesher/improvement/tet/tet_improvement_parameters.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace labelmesh {

namespace {

// Linear between the order statistics around p (n - 1), as the quality summary does.
double percentile(std::vector<float>& values, const double p) {
  if (values.empty())
    return 0;
  const double pos = p * double(values.size() - 1);
  const std::size_t k = static_cast<std::size_t>(pos);
  const double frac = pos - double(k);
  std::nth_element(values.begin(), values.begin() + k, values.end());
  const double lo = values[k];
  if (frac == 0 || k + 1 >= values.size())
    return lo;
  const double hi = *std::min_element(values.begin() + k + 1, values.end());
  return lo + frac * (hi - lo);
}

} // namespace

std::map<Label, double> material_volumes(const TetMesh& mesh, const std::vector<char>* alive) {
  std::map<Label, double> volumes;
  const auto& x = mesh.vertices;
  Label last = 0;
  double* slot = nullptr;
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    if (alive && !(*alive)[c])
      continue;
    if (!slot || mesh.materials[c] != last) {
      last = mesh.materials[c];
      slot = &volumes[last];
    }
    const auto& t = mesh.cells[c];
    *slot += tet::signed_volume(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
  }
  return volumes;
}

namespace {

// The snapshot over the alive cells; shape(c) gives a cell's mean ratio and smallest dihedral
// angle (both -1 for inverted or flat cells).
template <typename Shape>
QualitySnapshot snapshot(const TetMesh& mesh, const std::vector<char>* alive,
                         const TetImprovementParameters& parameters,
                         const std::map<Label, double>& input_volumes, const double length_scale,
                         const Shape& shape) {
  std::vector<std::uint32_t> cells;
  cells.reserve(mesh.n_cells());
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    if (!alive || (*alive)[c])
      cells.push_back(static_cast<std::uint32_t>(c));
  const std::size_t n = cells.size();
  std::vector<float> dihedral(n), liu_joe(n);
  const unsigned int threads = std::max(1u, parameters.threads);

  struct Extremes {
    std::size_t inverted = 0, low_dihedral = 0, low_liu_joe = 0, high_edge_ratio = 0;
    double min_dihedral = std::numeric_limits<double>::infinity();
    double min_liu_joe = std::numeric_limits<double>::infinity();
    double max_edge_ratio = 0;
  };
  std::vector<Extremes> partial(threads);
  parallel_for_chunks(n, threads, [&](std::size_t begin, std::size_t end, unsigned int thread) {
    Extremes& e = partial[thread];
    const auto& x = mesh.vertices;
    for (std::size_t i = begin; i < end; ++i) {
      const auto& t = mesh.cells[cells[i]];
      const tet::TetShape q = shape(cells[i]);
      const double ratio = tet::edge_ratio(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
      dihedral[i] = static_cast<float>(q.min_dihedral);
      liu_joe[i] = static_cast<float>(q.liu_joe);
      e.inverted += !(q.liu_joe > 0);
      e.low_dihedral += q.min_dihedral < parameters.target_min_dihedral;
      e.low_liu_joe += q.liu_joe < parameters.target_min_liu_joe;
      e.high_edge_ratio += ratio > parameters.edge_ratio_threshold;
      e.min_dihedral = std::min(e.min_dihedral, q.min_dihedral);
      e.min_liu_joe = std::min(e.min_liu_joe, q.liu_joe);
      e.max_edge_ratio = std::max(e.max_edge_ratio, ratio);
    }
  });
  QualitySnapshot s;
  s.cells = n;
  s.min_dihedral = s.min_liu_joe = std::numeric_limits<double>::infinity();
  for (const auto& e : partial) {
    s.inverted += e.inverted;
    s.below_dihedral_target += e.low_dihedral;
    s.below_liu_joe_target += e.low_liu_joe;
    s.above_edge_ratio_threshold += e.high_edge_ratio;
    s.min_dihedral = std::min(s.min_dihedral, e.min_dihedral);
    s.min_liu_joe = std::min(s.min_liu_joe, e.min_liu_joe);
    s.max_edge_ratio = std::max(s.max_edge_ratio, e.max_edge_ratio);
  }
  if (n == 0)
    s.min_dihedral = s.min_liu_joe = 0;
  s.p01_dihedral = std::clamp(percentile(dihedral, 0.01), s.min_dihedral, 180.0);
  s.p01_liu_joe = std::clamp(percentile(liu_joe, 0.01), s.min_liu_joe, 1.0);

  const double large = 1000 * length_scale * length_scale * length_scale;
  const auto volumes = material_volumes(mesh, alive);
  for (const auto& [label, input] : input_volumes) {
    if (!(input >= large))
      continue;
    const auto it = volumes.find(label);
    const double volume = it == volumes.end() ? 0.0 : it->second;
    s.max_volume_change = std::max(s.max_volume_change, std::abs(volume / input - 1));
  }
  return s;
}

} // namespace

QualitySnapshot measure_quality(const TetMesh& mesh, const std::vector<char>* alive,
                                const TetImprovementParameters& parameters,
                                const std::map<Label, double>& input_volumes,
                                const double length_scale, std::vector<float>* cell_liu_joe,
                                std::vector<float>* cell_dihedral) {
  if (cell_liu_joe)
    cell_liu_joe->assign(mesh.n_cells(), -1);
  if (cell_dihedral)
    cell_dihedral->assign(mesh.n_cells(), -1);
  const auto& x = mesh.vertices;
  return snapshot(mesh, alive, parameters, input_volumes, length_scale, [&](const std::size_t c) {
    const auto& t = mesh.cells[c];
    // Inverted and flat cells count with both figures -1.
    const auto q = tet::tet_shape(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
    if (cell_liu_joe)
      (*cell_liu_joe)[c] = static_cast<float>(q.liu_joe);
    if (cell_dihedral)
      (*cell_dihedral)[c] = static_cast<float>(q.min_dihedral);
    return q;
  });
}

QualitySnapshot measure_cached_quality(const TetMesh& mesh, const std::vector<char>* alive,
                                       const TetImprovementParameters& parameters,
                                       const std::map<Label, double>& input_volumes,
                                       const double length_scale,
                                       const std::vector<float>& cell_liu_joe,
                                       const std::vector<float>& cell_dihedral) {
  return snapshot(mesh, alive, parameters, input_volumes, length_scale, [&](const std::size_t c) {
    return tet::TetShape{cell_liu_joe[c], cell_dihedral[c]};
  });
}

} // namespace labelmesh
