#include "mesher/improvement/hex_improvement.h"

#include "mesher/elements/hex_conformity.h"
#include "mesher/quality/hex_quality.h"

#include <chrono>
#include <cmath>
#include <iomanip>
#include <map>
#include <sstream>

namespace labelmesh::hex {

namespace {

std::string number(double x) {
  if (!std::isfinite(x))
    return "null";
  std::ostringstream s;
  s.imbue(std::locale::classic());
  s << std::setprecision(6) << x;
  return s.str();
}

template <int dim>
std::map<Label, std::pair<double, std::size_t>> material_volumes(const CubeMesh<dim>& mesh) {
  std::map<Label, std::pair<double, std::size_t>> v;
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    auto& m = v[mesh.materials[c]];
    m.first += cell_measure(mesh, c);
    ++m.second;
  }
  return v;
}

} // namespace

template <int dim>
StepQuality measure_step(const CubeMesh<dim>& mesh, const std::string& step) {
  StepQuality q;
  q.step = step;
  q.cells = mesh.n_cells();
  q.vertices = mesh.n_vertices();
  const QualitySummary summary = summarize_quality(mesh);
  q.inverted = summary.n_inverted;
  const auto& sj = summary.figure("scaled_jacobian");
  q.min_scaled_jacobian = sj.min;
  q.p01_scaled_jacobian = sj.p01;
  q.mean_scaled_jacobian = sj.mean;
  q.max_condition = summary.figure("condition").max;
  q.p99_condition = summary.figure("condition").p99;
  q.max_oddy = summary.figure("oddy").max;
  q.defects = count_boundary_defects(mesh);
  return q;
}

template <int dim>
ImprovementReport improve_cubes(CubeMesh<dim>& mesh, const HexImprovementParameters& parameters) {
  ImprovementReport report;
  const auto input_volumes = material_volumes(mesh);
  const auto finish = [&](const std::string& step, double seconds) {
    StepQuality q = measure_step(mesh, step);
    q.seconds = seconds;
    for (const auto& [label, v] : material_volumes(mesh)) {
      const auto it = input_volumes.find(label);
      if (it != input_volumes.end() && it->second.second >= 100)
        q.max_volume_change =
            std::max(q.max_volume_change, std::abs(v.first / it->second.first - 1));
    }
    report.steps.push_back(q);
  };
  using Clock = std::chrono::steady_clock;
  const auto seconds_since = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  finish("input", 0);
  if (parameters.pillowing) {
    const auto t = Clock::now();
    report.pillowing = pillow(mesh, parameters);
    finish("pillowing", seconds_since(t));
  }
  if (parameters.flow_iterations > 0) {
    const auto t = Clock::now();
    report.flow = smooth_by_geometric_flow(mesh, parameters);
    finish("geometric flow", seconds_since(t));
  }
  if (parameters.optimization) {
    const auto t = Clock::now();
    report.optimization = optimize_jacobians(mesh, parameters);
    finish("optimization", seconds_since(t));
  }
  return report;
}

std::string ImprovementReport::to_json() const {
  std::ostringstream o;
  o << "{\"steps\": [";
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const auto& s = steps[i];
    o << (i ? ", " : "") << "{\"step\": \"" << s.step << "\", \"seconds\": " << number(s.seconds)
      << ", \"cells\": " << s.cells << ", \"vertices\": " << s.vertices
      << ", \"inverted\": " << s.inverted
      << ", \"min_scaled_jacobian\": " << number(s.min_scaled_jacobian)
      << ", \"p01_scaled_jacobian\": " << number(s.p01_scaled_jacobian)
      << ", \"mean_scaled_jacobian\": " << number(s.mean_scaled_jacobian)
      << ", \"max_condition\": " << number(s.max_condition)
      << ", \"p99_condition\": " << number(s.p99_condition)
      << ", \"max_oddy\": " << number(s.max_oddy)
      << ", \"max_volume_change\": " << number(s.max_volume_change)
      << ", \"cells_with_two_boundary_faces\": " << s.defects.cells_with_two_boundary_faces
      << ", \"doublets\": " << s.defects.doublets << "}";
  }
  o << "], \"pillowing\": " << pillowing.to_json()
    << ", \"flow\": {\"surface_moves\": " << flow.surface_moves
    << ", \"curve_moves\": " << flow.curve_moves << ", \"interior_moves\": " << flow.interior_moves
    << ", \"refused_moves\": " << flow.refused_moves << "}"
    << ", \"optimization\": {\"rounds\": " << optimization.rounds
    << ", \"free_vertices\": " << optimization.free_vertices
    << ", \"residual_cells\": " << optimization.residual_cells
    << ", \"patches_kept\": " << optimization.patches_kept
    << ", \"patches_reduced\": " << optimization.patches_reduced
    << ", \"patches_reverted\": " << optimization.patches_reverted << "}}";
  return o.str();
}

std::string ImprovementReport::to_text() const {
  std::ostringstream o;
  o.imbue(std::locale::classic());
  o << std::setprecision(3);
  for (const auto& s : steps)
    o << "  " << std::left << std::setw(15) << s.step << std::right << std::setw(7) << std::fixed
      << std::setprecision(2) << s.seconds << " s" << std::defaultfloat << std::setprecision(3)
      << "  cells " << s.cells << "  scaled Jacobian min " << s.min_scaled_jacobian << " p01 "
      << s.p01_scaled_jacobian << "  condition max " << s.max_condition
      << "  cells with 2 boundary faces " << s.defects.cells_with_two_boundary_faces
      << "  volume change " << 100 * s.max_volume_change << "%\n";
  return o.str();
}

template StepQuality measure_step<2>(const CubeMesh<2>&, const std::string&);
template StepQuality measure_step<3>(const CubeMesh<3>&, const std::string&);
template ImprovementReport improve_cubes<2>(CubeMesh<2>&, const HexImprovementParameters&);
template ImprovementReport improve_cubes<3>(CubeMesh<3>&, const HexImprovementParameters&);

} // namespace labelmesh::hex
