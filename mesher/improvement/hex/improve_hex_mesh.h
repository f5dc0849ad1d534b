// The improvement pipeline of quad / hex meshes: pillowing, geometric flow, Jacobian optimization
// (each optional), with the quality before and after every step and its time (the benchmark note
// the CLI prints and the report keeps).
#pragma once

#include "mesher/elements/cube_mesh.h"
#include "mesher/improvement/hex/geometric_flow.h"
#include "mesher/improvement/hex/hex_improvement_parameters.h"
#include "mesher/improvement/hex/jacobian_optimization.h"
#include "mesher/improvement/hex/pillowing.h"

#include <array>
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

  // One line: step, time, cells, min / p01 scaled Jacobian, max condition, defects, volume change.
  std::string to_text() const;
};

template <int dim>
StepQuality measure_step(const CubeMesh<dim>& mesh, const std::string& step);

// A cell of the finished mesh that misses a target: where it is and why it stays.
struct CellNote {
  std::size_t cell = 0;
  std::array<double, 3> centroid{}; // world coordinates (z = 0 in 2D)
  Label material = 0;
  double scaled_jacobian = 0;
  bool two_boundary_faces = false;
  // "left out of the shrink set" (at a saddle vertex), "region not pillowed", "two faces on the
  // material boundary", else where the cell's worst corner is ("worst corner on a triple line",
  // "... at a point where triple lines meet" (2D: "... at a triple point"), "... on a material
  // interface", "... on the image box", "... inside its material"): the constraint that bounds
  // it.
  std::string why;
};

} // namespace labelmesh::hex

namespace labelmesh {

// What improve_hex_mesh did, step by step, and where the cells that miss a target are.
struct HexImprovementReport {
  std::vector<hex::StepQuality> steps;
  // After the last step: the worst cells (up to 20, scaled Jacobian below 0.2) and cells still
  // having two faces on their material boundary (up to 20), and how many of each there are per
  // reason / material.
  std::vector<hex::CellNote> worst_cells, defect_cells;
  std::size_t cells_below_0_2 = 0, cells_below_0_5 = 0;
  std::vector<std::pair<std::string, std::size_t>> below_0_2_by_reason, below_0_5_by_reason;
  std::vector<std::pair<Label, std::size_t>> defects_by_material;
  hex::PillowStatistics pillowing;
  hex::FlowStatistics flow;
  hex::OptimizationStatistics optimization;
  // What the mesh was improved with (progress is not kept).
  HexImprovementParameters parameters;

  // The goals of issue 4 for the finished mesh; the report says whether they are met.
  static constexpr double min_goal = 0.2, p01_goal = 0.5;
  struct Goals {
    bool min_scaled_jacobian = false, p01_scaled_jacobian = false, no_two_boundary_faces = false;
  };
  // Whether the last step meets them (none without steps).
  Goals goals() const;

  std::string to_json() const;
  // One line per step: time, cells, min / p01 scaled Jacobian, max condition, defects.
  std::string to_text() const;
};

template <int dim>
HexImprovementReport improve_hex_mesh(CubeMesh<dim>& mesh,
                                      const HexImprovementParameters& parameters);

} // namespace labelmesh
