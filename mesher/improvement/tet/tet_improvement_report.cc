#include "mesher/improvement/tet/tet_improvement_report.h"

#include "mesher/report/json_text.h"
#include <cmath>
#include <iomanip>
#include <sstream>

namespace labelmesh {

namespace {

std::string quoted(const std::string& s) {
  return json_string(s);
}

std::string number(double x) {
  return json_number(x, 8);
}

std::string to_json(const QualitySnapshot& s) {
  std::ostringstream o;
  o << "{\"cells\": " << s.cells << ", \"inverted\": " << s.inverted
    << ", \"min_dihedral\": " << number(s.min_dihedral)
    << ", \"p01_dihedral\": " << number(s.p01_dihedral)
    << ", \"min_liu_joe\": " << number(s.min_liu_joe)
    << ", \"p01_liu_joe\": " << number(s.p01_liu_joe)
    << ", \"max_edge_ratio\": " << number(s.max_edge_ratio)
    << ", \"below_dihedral_target\": " << s.below_dihedral_target
    << ", \"below_liu_joe_target\": " << s.below_liu_joe_target
    << ", \"above_edge_ratio_threshold\": " << s.above_edge_ratio_threshold
    << ", \"max_material_volume_change\": " << number(s.max_volume_change) << "}";
  return o.str();
}

std::string to_json(const Counts& counts) {
  std::ostringstream o;
  o << "{";
  for (std::size_t i = 0; i < counts.size(); ++i)
    o << (i ? ", " : "") << quoted(counts[i].first) << ": " << counts[i].second;
  o << "}";
  return o.str();
}

} // namespace

std::string to_json(const TetImprovementReport& r) {
  std::ostringstream o;
  o.imbue(std::locale::classic());
  const auto& p = r.parameters;
  o << "{\n    \"parameters\": {\"edge_contraction\": " << (p.edge_contraction ? "true" : "false")
    << ", \"edge_ratio_threshold\": " << number(p.edge_ratio_threshold)
    << ", \"geometric_flow\": " << (p.geometric_flow ? "true" : "false")
    << ", \"flow_steps\": " << p.flow_steps
    << ", \"flow_step_length\": " << number(p.flow_step_length)
    << ", \"tangential_weight\": " << number(p.tangential_weight)
    << ", \"interior_smoothing\": " << (p.interior_smoothing ? "true" : "false")
    << ", \"sliver_optimization\": " << (p.sliver_optimization ? "true" : "false")
    << ", \"flips\": " << (p.flips ? "true" : "false")
    << ", \"max_feature_displacement\": " << number(p.max_feature_displacement)
    << ", \"max_rounds\": " << p.max_rounds << ", \"slabs\": " << p.slabs
    << "},\n    \"length_scale\": " << number(r.length_scale)
    << ",\n    \"vertex_classes\": {\"corner\": " << r.vertex_classes[0]
    << ", \"curve\": " << r.vertex_classes[1] << ", \"surface\": " << r.vertex_classes[2]
    << ", \"interior\": " << r.vertex_classes[3]
    << "},\n    \"vertices_before\": " << r.vertices_before
    << ", \"vertices_after\": " << r.vertices_after << ",\n    \"before\": " << to_json(r.before)
    << ",\n    \"after\": " << to_json(r.after) << ",\n    \"rounds\": " << r.rounds
    << ",\n    \"steps\": [";
  for (std::size_t i = 0; i < r.steps.size(); ++i) {
    const auto& s = r.steps[i];
    o << (i ? ",\n" : "\n") << "      {\"name\": " << quoted(s.name) << ", \"round\": " << s.round
      << ", \"seconds\": " << number(s.seconds) << ", \"cpu_seconds\": " << number(s.cpu_seconds)
      << ", \"counts\": " << to_json(s.counts) << ",\n       \"before\": " << to_json(s.before)
      << ",\n       \"after\": " << to_json(s.after) << "}";
  }
  o << "\n    ],\n    \"targets_met\": " << (r.targets_met ? "true" : "false")
    << ",\n    \"misses\": [";
  for (std::size_t i = 0; i < r.misses.size(); ++i) {
    const auto& m = r.misses[i];
    o << (i ? ",\n" : "\n") << "      {\"target\": " << quoted(m.target)
      << ", \"achieved\": " << number(m.achieved) << ", \"elements\": " << m.elements
      << ",\n       \"reasons\": " << to_json(m.reasons)
      << ",\n       \"vertex_classes\": " << to_json(m.vertex_classes) << ",\n       \"worst\": [";
    for (std::size_t k = 0; k < m.worst.size(); ++k) {
      const auto& e = m.worst[k];
      o << (k ? ", " : "") << "{\"centroid\": [" << number(e.centroid[0]) << ", "
        << number(e.centroid[1]) << ", " << number(e.centroid[2])
        << "], \"material\": " << e.material << ", \"figure\": " << number(e.figure)
        << ", \"reason\": " << quoted(e.reason) << "}";
    }
    o << "]}";
  }
  o << "\n    ],\n    \"seconds\": " << number(r.seconds)
    << ",\n    \"cpu_seconds\": " << number(r.cpu_seconds) << "\n  }";
  return o.str();
}

std::string to_text(const TetImprovementReport& r) {
  std::ostringstream o;
  o.imbue(std::locale::classic());
  o << std::setprecision(4);
  const auto line = [&](const char* name, const QualitySnapshot& s) {
    o << "  " << name << ": min dihedral " << s.min_dihedral << ", 1st percentile "
      << s.p01_dihedral << ", min Liu-Joe " << s.min_liu_joe << ", max edge ratio "
      << s.max_edge_ratio << "\n";
  };
  o << "improvement (" << r.rounds << " rounds, " << r.seconds << " s, " << r.cpu_seconds
    << " s cpu):\n";
  line("before", r.before);
  line("after", r.after);
  for (const auto& m : r.misses) {
    o << "  missed: " << m.target << " (" << m.achieved << ", " << m.elements << " elements";
    if (!m.reasons.empty())
      o << "; mostly: " << m.reasons.front().first;
    o << ")\n";
  }
  return o.str();
}

} // namespace labelmesh
