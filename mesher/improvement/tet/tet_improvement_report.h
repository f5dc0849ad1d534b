// What improve_tet_mesh did: per step its time and the quality before and after, and for every
// target that is missed, how many elements miss it and why.
#pragma once

#include "mesher/improvement/tet/quality_snapshot.h"
#include "mesher/improvement/tet/tet_improvement_parameters.h"

#include <string>
#include <utility>
#include <vector>

namespace labelmesh {

using Counts = std::vector<std::pair<std::string, std::size_t>>;

struct TetImprovementStep {
  std::string name; // "edge contraction", "geometric flow", "sliver optimization"
  unsigned int round = 0;
  double seconds = 0;     // wall clock
  double cpu_seconds = 0; // processor time of all threads (on a loaded machine the better gauge)
  QualitySnapshot before, after;
  Counts counts; // what the step did (contractions, moves, flips, ...)
};

struct TetImprovementMiss {
  std::string target; // e.g. "min dihedral >= 10"
  double achieved = 0;
  std::size_t elements = 0; // elements that miss it (for the percentile: those below it)
  Counts reasons;           // elements by the reason the improvement could not help them
  Counts vertex_classes;    // the same elements by the classes of their four vertices
  // The worst few, to find them: centroid (world coordinates), material, figure, reason.
  struct Element {
    Point<3> centroid;
    Label material;
    double figure;
    std::string reason;
  };
  std::vector<Element> worst;
};

struct TetImprovementReport {
  TetImprovementParameters parameters;
  double length_scale = 0;
  QualitySnapshot before, after;
  std::vector<TetImprovementStep> steps;
  unsigned int rounds = 0;
  std::size_t vertices_before = 0, vertices_after = 0;
  // Vertices by feature dimension in the input mesh: corner, curve, surface, interior.
  std::array<std::size_t, 4> vertex_classes{};
  bool targets_met = false;
  std::vector<TetImprovementMiss> misses;
  double seconds = 0, cpu_seconds = 0; // everything, measurements and classification included
};

// A JSON object (no trailing newline).
std::string to_json(const TetImprovementReport& report);

// A few lines for the terminal.
std::string to_text(const TetImprovementReport& report);

} // namespace labelmesh
