#include "mesher/improvement/tet/quality_snapshot.h"

#include "mesher/core/label_sums.h"
#include "mesher/core/parallel.h"
#include "mesher/improvement/tet/measures.h"
#include "mesher/improvement/tet/tet_improvement_parameters.h"
#include "mesher/quality/order_statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace labelmesh {

std::map<Label, double> material_volumes(const TetMesh& mesh, const std::vector<char>* alive,
                                         const unsigned int threads) {
  // Per block of cells, the volume of each material in it; merged in block order, so the sums
  // are the same on any number of threads.
  constexpr std::size_t cells_per_block = 1 << 16;
  std::vector<std::vector<std::pair<Label, double>>> blocks(
      number_of_blocks(mesh.n_cells(), cells_per_block));
  const auto& x = mesh.vertices;
  parallel_for_blocks(
      mesh.n_cells(), cells_per_block, threads,
      [&](const std::size_t b, const std::size_t begin, const std::size_t end, unsigned int) {
        for (std::size_t c = begin; c < end; ++c) {
          if (alive && !(*alive)[c])
            continue;
          const auto& t = mesh.cells[c];
          label_sum(blocks[b], mesh.materials[c]) +=
              tet::signed_volume(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
        }
      });
  std::map<Label, double> volumes;
  for (const auto& sums : blocks)
    for (const auto& [label, volume] : sums)
      volumes[label] += volume;
  return volumes;
}

QualitySnapshot measure_quality(const TetMesh& mesh, const std::vector<char>* alive,
                                const TetImprovementParameters& parameters,
                                const std::map<Label, double>& input_volumes,
                                const double length_scale, std::vector<float>* cell_liu_joe,
                                std::vector<float>* cell_dihedral) {
  std::vector<float> own_liu_joe, own_dihedral;
  std::vector<float>& liu_joe = cell_liu_joe ? *cell_liu_joe : own_liu_joe;
  std::vector<float>& dihedral = cell_dihedral ? *cell_dihedral : own_dihedral;
  liu_joe.assign(mesh.n_cells(), -1);
  dihedral.assign(mesh.n_cells(), -1);
  const auto& x = mesh.vertices;
  parallel_for_chunks(mesh.n_cells(), std::max(1u, parameters.threads),
                      [&](std::size_t begin, std::size_t end, unsigned int) {
                        for (std::size_t c = begin; c < end; ++c)
                          if (!alive || (*alive)[c]) {
                            const auto& t = mesh.cells[c];
                            // Inverted and flat cells count with both figures -1.
                            const auto q = tet::tet_shape(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
                            liu_joe[c] = static_cast<float>(q.liu_joe);
                            dihedral[c] = static_cast<float>(q.min_dihedral);
                          }
                      });
  return measure_cached_quality(mesh, alive, parameters, input_volumes, length_scale, liu_joe,
                                dihedral);
}

QualitySnapshot measure_cached_quality(const TetMesh& mesh, const std::vector<char>* alive,
                                       const TetImprovementParameters& parameters,
                                       const std::map<Label, double>& input_volumes,
                                       const double length_scale,
                                       const std::vector<float>& cell_liu_joe,
                                       const std::vector<float>& cell_dihedral) {
  const unsigned int threads = std::max(1u, parameters.threads);
  const auto is_alive = [&](const std::size_t c) { return !alive || (*alive)[c]; };
  struct Extremes {
    std::size_t cells = 0, inverted = 0, low_dihedral = 0, low_liu_joe = 0, high_edge_ratio = 0;
    double min_dihedral = std::numeric_limits<double>::infinity();
    double min_liu_joe = std::numeric_limits<double>::infinity();
    double max_edge_ratio = 0;
  };
  std::vector<Extremes> partial(threads);
  parallel_for_chunks(mesh.n_cells(), threads,
                      [&](std::size_t begin, std::size_t end, unsigned int thread) {
                        Extremes e; // here, not in `partial`: no false sharing
                        const auto& x = mesh.vertices;
                        for (std::size_t c = begin; c < end; ++c) {
                          if (!is_alive(c))
                            continue;
                          const auto& t = mesh.cells[c];
                          const double dihedral = cell_dihedral[c], liu_joe = cell_liu_joe[c];
                          const double ratio = tet::edge_ratio(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
                          ++e.cells;
                          e.inverted += !(liu_joe > 0);
                          e.low_dihedral += dihedral < parameters.target_min_dihedral;
                          e.low_liu_joe += liu_joe < parameters.target_min_liu_joe;
                          e.high_edge_ratio += ratio > parameters.edge_ratio_threshold;
                          e.min_dihedral = std::min(e.min_dihedral, dihedral);
                          e.min_liu_joe = std::min(e.min_liu_joe, liu_joe);
                          e.max_edge_ratio = std::max(e.max_edge_ratio, ratio);
                        }
                        partial[thread] = e;
                      });
  QualitySnapshot s;
  s.min_dihedral = s.min_liu_joe = std::numeric_limits<double>::infinity();
  for (const auto& e : partial) {
    s.cells += e.cells;
    s.inverted += e.inverted;
    s.below_dihedral_target += e.low_dihedral;
    s.below_liu_joe_target += e.low_liu_joe;
    s.above_edge_ratio_threshold += e.high_edge_ratio;
    s.min_dihedral = std::min(s.min_dihedral, e.min_dihedral);
    s.min_liu_joe = std::min(s.min_liu_joe, e.min_liu_joe);
    s.max_edge_ratio = std::max(s.max_edge_ratio, e.max_edge_ratio);
  }
  if (s.cells == 0)
    s.min_dihedral = s.min_liu_joe = 0;
  else {
    // Linear between the order statistics around 0.01 (n - 1), as the quality summary does.
    const double position = 0.01 * double(s.cells - 1);
    const auto k = static_cast<std::size_t>(position);
    const double fraction = position - double(k);
    const auto percentile = [&](const std::vector<float>& values) {
      const auto [lo, hi] = order_statistics(
          mesh.n_cells(), k, is_alive, [&](const std::size_t c) { return values[c]; }, threads);
      return double(lo) + fraction * (double(hi) - double(lo));
    };
    s.p01_dihedral = std::clamp(percentile(cell_dihedral), s.min_dihedral, 180.0);
    s.p01_liu_joe = std::clamp(percentile(cell_liu_joe), s.min_liu_joe, 1.0);
  }

  const double large = 1000 * length_scale * length_scale * length_scale;
  const auto volumes = material_volumes(mesh, alive, threads);
  for (const auto& [label, input] : input_volumes) {
    if (!(input >= large))
      continue;
    const auto it = volumes.find(label);
    const double volume = it == volumes.end() ? 0.0 : it->second;
    s.max_volume_change = std::max(s.max_volume_change, std::abs(volume / input - 1));
  }
  return s;
}

} // namespace labelmesh
