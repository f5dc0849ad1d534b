// The improvement pipeline of quad / hex meshes: pillowing, geometric flow, Jacobian optimization
// (each optional), with the quality before and after every step and its time (the benchmark note
// the CLI prints and the report keeps).
#pragma once

#include "mesher/elements/cube_mesh.h"
#include "mesher/improvement/hex_flow.h"
#include "mesher/improvement/hex_improvement_parameters.h"
#include "mesher/improvement/hex_optimization.h"
#include "mesher/improvement/hex_pillowing.h"

#include <string>
#include <vector>

namespace labelmesh::hex {

struct StepQuality {
  std::string step; // "input", "pillowing", "geometric flow", "optimization"
  double seconds = 0;
  std::size_t cells = 0, vertices = 0, inverted = 0;
  double min_scaled_jacobian = 0, p01_scaled_jacobian = 0, mean_scaled_jacobian = 0;
  double max_condition = 0, p99_condition = 0, max_oddy = 0;
  // Largest relative volume change of a material against the input (materials of 100+ cells).
  double max_volume_change = 0;
  BoundaryDefects defects;
};

template <int dim>
StepQuality measure_step(const CubeMesh<dim>& mesh, const std::string& step);

struct ImprovementReport {
  std::vector<StepQuality> steps;
  PillowStatistics pillowing;
  FlowStatistics flow;
  OptimizationStatistics optimization;

  std::string to_json() const;
  // One line per step: time, cells, min / p01 scaled Jacobian, max condition, defects.
  std::string to_text() const;
};

template <int dim>
ImprovementReport improve_cubes(CubeMesh<dim>& mesh, const HexImprovementParameters& parameters);

} // namespace labelmesh::hex
