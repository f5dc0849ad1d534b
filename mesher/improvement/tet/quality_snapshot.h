// The few quality figures the improvement steers by and reports before and after each step.
#pragma once

#include "mesher/elements/simplex_mesh.h"

#include <map>
#include <vector>

namespace labelmesh {

struct TetImprovementParameters;

struct QualitySnapshot {
  std::size_t cells = 0;
  std::size_t inverted = 0;                  // volume <= 0
  double min_dihedral = 0, p01_dihedral = 0; // degrees
  double min_liu_joe = 0, p01_liu_joe = 0;
  double max_edge_ratio = 0;
  // Cells that miss a target: smallest dihedral angle, Liu-Joe ratio, edge ratio threshold.
  std::size_t below_dihedral_target = 0, below_liu_joe_target = 0, above_edge_ratio_threshold = 0;
  // Largest relative change of one material's volume against the input mesh, over materials
  // holding at least 1000 length_scale^3 (zero for the input itself).
  double max_volume_change = 0;
};

// Per-material volume of the cells (alive ones only, if alive is given); the same sums on any
// number of threads.
std::map<Label, double> material_volumes(const TetMesh& mesh, const std::vector<char>* alive,
                                         unsigned int threads = 1);

// The figures over the alive cells; on request also every cell's mean ratio and smallest
// dihedral angle (both -1 for inverted or flat cells and for dead ones).
QualitySnapshot measure_quality(const TetMesh& mesh, const std::vector<char>* alive,
                                const TetImprovementParameters& parameters,
                                const std::map<Label, double>& input_volumes, double length_scale,
                                std::vector<float>* cell_liu_joe = nullptr,
                                std::vector<float>* cell_dihedral = nullptr);

// The same figures from per-cell mean ratios and smallest dihedral angles kept current by the
// caller (as the improvement steps keep ImprovementMesh's caches): no angles computed again.
QualitySnapshot measure_cached_quality(const TetMesh& mesh, const std::vector<char>* alive,
                                       const TetImprovementParameters& parameters,
                                       const std::map<Label, double>& input_volumes,
                                       double length_scale, const std::vector<float>& cell_liu_joe,
                                       const std::vector<float>& cell_dihedral);

} // namespace labelmesh
