#include "mesher/improvement/hex/improve_hex_mesh.h"

#include "mesher/elements/hex_conformity.h"
#include "mesher/improvement/hex/topology.h"
#include "mesher/quality/hex_quality.h"
#include "mesher/report/json_text.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <map>
#include <numeric>
#include <sstream>

namespace labelmesh::hex {

namespace {

std::string number(double x) {
  return json_number(x, 6);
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

template <int dim>
CellNote note_of(const CubeMesh<dim>& mesh, std::size_t c, double sj,
                 const std::vector<char>& defect, const std::vector<PillowCell>& status,
                 const VertexFeatures<dim>& features) {
  CellNote n;
  n.cell = c;
  for (const auto v : mesh.cells[c])
    for (int d = 0; d < dim; ++d)
      n.centroid[d] += mesh.vertices[v][d] / mesh.cells[c].size();
  n.material = mesh.materials[c];
  n.scaled_jacobian = sj;
  n.two_boundary_faces = defect[c];
  const PillowCell s = c < status.size() ? status[c] : PillowCell::shrink_set;
  // A cell left out of its shrink set that got a sheet of its own later is judged by its shape.
  if (defect[c] && s == PillowCell::left_out)
    n.why = "left out of the shrink set";
  else if (defect[c] && s == PillowCell::skipped)
    n.why = "region not pillowed";
  else if (defect[c])
    n.why = "two faces on the material boundary";
  else {
    // Where the worst corner is, and what holds its vertex: the optimizer keeps surface
    // vertices on their interface, curve and corner vertices near their triple line or point,
    // and box vertices on the box, so a cell worst there is bounded by that constraint.
    const auto q = cube_quality<dim>(cell_points(mesh, c));
    int worst = 0;
    for (int k = 1; k < static_cast<int>(mesh.cells[c].size()); ++k)
      if (q.at[k].scaled_jacobian < q.at[worst].scaled_jacobian)
        worst = k;
    const auto v = mesh.cells[c][worst];
    if (features.box_mask[v])
      n.why = "worst corner on the image box";
    else if (features.feature[v] == Feature::corner)
      n.why = dim == 3 ? "worst corner at a point where triple lines meet"
                       : "worst corner at a triple point";
    else if (features.feature[v] == Feature::curve)
      n.why = "worst corner on a triple line";
    else if (features.feature[v] == Feature::surface)
      n.why = "worst corner on a material interface";
    else
      n.why = "worst corner inside its material";
  }
  return n;
}

template <int dim>
void note_cells(const CubeMesh<dim>& mesh, const std::vector<PillowCell>& status,
                HexImprovementReport& report) {
  const std::vector<char> defect = boundary_defect_cells(mesh);
  const VertexFeatures<dim> features = classify_vertices(mesh);
  std::vector<double> sj(mesh.n_cells());
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    sj[c] = cube_min_scaled_jacobian<dim>(cell_points(mesh, c));
  std::vector<std::size_t> order(mesh.n_cells());
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) { return sj[a] < sj[b]; });
  std::map<std::string, std::size_t> reasons, reasons_0_5;
  for (const auto c : order) {
    if (!(sj[c] < 0.5))
      break;
    ++report.cells_below_0_5;
    CellNote n = note_of(mesh, c, sj[c], defect, status, features);
    ++reasons_0_5[n.why];
    if (!(sj[c] < 0.2))
      continue;
    ++report.cells_below_0_2;
    ++reasons[n.why];
    if (report.worst_cells.size() < 20)
      report.worst_cells.push_back(std::move(n));
  }
  report.below_0_2_by_reason.assign(reasons.begin(), reasons.end());
  report.below_0_5_by_reason.assign(reasons_0_5.begin(), reasons_0_5.end());
  std::map<Label, std::size_t> by_material;
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    if (defect[c]) {
      ++by_material[mesh.materials[c]];
      if (report.defect_cells.size() < 20)
        report.defect_cells.push_back(note_of(mesh, c, sj[c], defect, status, features));
    }
  report.defects_by_material.assign(by_material.begin(), by_material.end());
}

std::string note_json(const CellNote& n) {
  std::ostringstream o;
  o << "{\"cell\": " << n.cell << ", \"centroid\": [" << number(n.centroid[0]) << ", "
    << number(n.centroid[1]) << ", " << number(n.centroid[2]) << "], \"material\": " << n.material
    << ", \"scaled_jacobian\": " << number(n.scaled_jacobian)
    << ", \"two_boundary_faces\": " << (n.two_boundary_faces ? "true" : "false") << ", \"why\": \""
    << n.why << "\"}";
  return o.str();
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

} // namespace labelmesh::hex

namespace labelmesh {

using namespace hex;

template <int dim>
HexImprovementReport improve_hex_mesh(CubeMesh<dim>& mesh,
                                      const HexImprovementParameters& parameters) {
  HexImprovementReport report;
  report.parameters = parameters;
  report.parameters.progress = nullptr;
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
    if (parameters.progress)
      parameters.progress(q.to_text());
  };
  using Clock = std::chrono::steady_clock;
  const auto seconds_since = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  const auto begin = [&](const std::string& step) {
    if (parameters.progress)
      parameters.progress(step + " ...");
    return Clock::now();
  };
  finish("input", 0);
  if (parameters.pillowing) {
    const auto t = begin("pillowing");
    report.pillowing = pillow(mesh, parameters);
    finish("pillowing", seconds_since(t));
  }
  if (parameters.flow_iterations > 0) {
    const auto t = begin("geometric flow");
    report.flow = smooth_by_geometric_flow(mesh, parameters);
    finish("geometric flow", seconds_since(t));
  }
  if (parameters.optimization) {
    const auto t = begin("optimization");
    report.optimization = optimize_jacobians(mesh, parameters);
    finish("optimization", seconds_since(t));
  }
  // Cells pillow() could not give a sheet of their own (their raw shape allowed none) get one
  // now, from their optimized shape, and local passes polish the new cells.
  const auto& left = report.steps.back().defects; // as the optimization left them
  if (parameters.pillowing && parameters.optimization &&
      left.cells_with_two_boundary_faces + left.doublets > 0) {
    const auto t = begin("late pillowing");
    report.pillowing.cells_pillowed_after_optimization = pillow_remaining_defects(mesh);
    if (report.pillowing.cells_pillowed_after_optimization > 0) {
      HexImprovementParameters local = parameters;
      local.optimization_rounds = 0;
      local.optimization_cycles = 1;
      if (parameters.progress)
        local.progress = [&](const std::string& line) {
          parameters.progress("late pillowing: " + line);
        };
      const auto s = optimize_jacobians(mesh, local);
      report.optimization.local_sweeps += s.local_sweeps;
      report.optimization.local_moves += s.local_moves;
    }
    finish("late pillowing", seconds_since(t));
  }
  note_cells(mesh, report.pillowing.cell_status, report);
  return report;
}

HexImprovementReport::Goals HexImprovementReport::goals() const {
  Goals met;
  if (steps.empty())
    return met;
  const auto& last = steps.back();
  met.min_scaled_jacobian = last.min_scaled_jacobian >= min_goal;
  met.p01_scaled_jacobian = last.p01_scaled_jacobian >= p01_goal;
  met.no_two_boundary_faces =
      last.defects.cells_with_two_boundary_faces == 0 && last.defects.doublets == 0;
  return met;
}

std::string HexImprovementReport::to_json() const {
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
    << ", \"patches_reverted\": " << optimization.patches_reverted
    << ", \"local_sweeps\": " << optimization.local_sweeps
    << ", \"local_moves\": " << optimization.local_moves << ", \"cycles\": " << optimization.cycles
    << "}";
  const auto& p = parameters;
  const auto flag = [](bool b) { return b ? "true" : "false"; };
  o << ", \"parameters\": {\"pillowing\": " << flag(p.pillowing)
    << ", \"pillow_offset\": " << number(p.pillow_offset)
    << ", \"pillow_adjustments\": " << p.pillow_adjustments
    << ", \"flow_iterations\": " << p.flow_iterations
    << ", \"flow_quality_floor\": " << number(p.flow_quality_floor)
    << ", \"optimization\": " << flag(p.optimization)
    << ", \"target_scaled_jacobian\": " << number(p.target_scaled_jacobian)
    << ", \"optimization_rounds\": " << p.optimization_rounds
    << ", \"max_solver_iterations\": " << p.max_solver_iterations
    << ", \"local_sweeps\": " << p.local_sweeps
    << ", \"optimization_cycles\": " << p.optimization_cycles
    << ", \"local_threshold\": " << number(p.local_threshold)
    << ", \"shortfall_moves\": " << flag(p.shortfall_moves)
    << ", \"max_feature_displacement\": " << number(p.max_feature_displacement) << "}";
  // The quality goals of a hex mesh for FE use (worst scaled Jacobian, 1st percentile, no cell
  // with two faces on one material boundary), whether this mesh meets them, and (below) where and
  // why not: the worst cells and the reasons for those below 0.2.
  if (!steps.empty()) {
    const auto& last = steps.back();
    const Goals met = goals();
    const auto goal = [&](const char* name, double target, double value, bool ok) {
      o << "\"" << name << "\": {\"goal\": " << number(target) << ", \"value\": " << number(value)
        << ", \"met\": " << (ok ? "true" : "false") << "}";
    };
    o << ", \"goals\": {";
    goal("min_scaled_jacobian", min_goal, last.min_scaled_jacobian, met.min_scaled_jacobian);
    o << ", ";
    goal("p01_scaled_jacobian", p01_goal, last.p01_scaled_jacobian, met.p01_scaled_jacobian);
    o << ", ";
    goal("cells_with_two_boundary_faces", 0,
         static_cast<double>(last.defects.cells_with_two_boundary_faces),
         met.no_two_boundary_faces);
    o << "}";
  }
  o << ", \"cells_below_0_2\": " << cells_below_0_2 << ", \"cells_below_0_5\": " << cells_below_0_5
    << ", \"below_0_2_by_reason\": {";
  for (std::size_t i = 0; i < below_0_2_by_reason.size(); ++i)
    o << (i ? ", " : "") << "\"" << below_0_2_by_reason[i].first
      << "\": " << below_0_2_by_reason[i].second;
  o << "}, \"below_0_5_by_reason\": {";
  for (std::size_t i = 0; i < below_0_5_by_reason.size(); ++i)
    o << (i ? ", " : "") << "\"" << below_0_5_by_reason[i].first
      << "\": " << below_0_5_by_reason[i].second;
  o << "}, \"cells_with_two_boundary_faces_by_material\": {";
  for (std::size_t i = 0; i < defects_by_material.size(); ++i)
    o << (i ? ", " : "") << "\"" << defects_by_material[i].first
      << "\": " << defects_by_material[i].second;
  o << "}, \"worst_cells\": [";
  for (std::size_t i = 0; i < worst_cells.size(); ++i)
    o << (i ? ", " : "") << note_json(worst_cells[i]);
  o << "], \"defect_cells\": [";
  for (std::size_t i = 0; i < defect_cells.size(); ++i)
    o << (i ? ", " : "") << note_json(defect_cells[i]);
  o << "]}";
  return o.str();
}

std::string StepQuality::to_text() const {
  std::ostringstream o;
  o.imbue(std::locale::classic());
  o << std::left << std::setw(15) << step << std::right << std::setw(7) << std::fixed
    << std::setprecision(2) << seconds << " s" << std::defaultfloat << std::setprecision(3)
    << "  cells " << cells << "  scaled Jacobian min " << min_scaled_jacobian << " p01 "
    << p01_scaled_jacobian << "  condition max " << max_condition
    << "  cells with 2 boundary faces " << defects.cells_with_two_boundary_faces
    << "  volume change " << 100 * max_volume_change << "%";
  return o.str();
}

std::string HexImprovementReport::to_text() const {
  std::ostringstream o;
  o.imbue(std::locale::classic());
  o << std::setprecision(3);
  for (const auto& s : steps)
    o << "  " << s.to_text() << "\n";
  if (!steps.empty()) {
    const Goals met = goals();
    const auto said = [](bool ok) { return ok ? " met" : " NOT met"; };
    o << "  goals: worst scaled Jacobian >= " << min_goal << said(met.min_scaled_jacobian)
      << ", 1st percentile >= " << p01_goal << said(met.p01_scaled_jacobian)
      << ", no cell with two faces on one material boundary" << said(met.no_two_boundary_faces)
      << "\n";
  }
  o << "  " << cells_below_0_2 << " cells below scaled Jacobian 0.2";
  for (const auto& [why, n] : below_0_2_by_reason)
    o << ", " << n << " " << why;
  o << "; " << cells_below_0_5 << " below 0.5";
  for (const auto& [why, n] : below_0_5_by_reason)
    o << ", " << n << " " << why;
  o << "\n";
  for (std::size_t i = 0; i < std::min<std::size_t>(3, worst_cells.size()); ++i) {
    const auto& n = worst_cells[i];
    o << "    worst: material " << n.material << " at (" << n.centroid[0] << ", " << n.centroid[1]
      << ", " << n.centroid[2] << "), scaled Jacobian " << n.scaled_jacobian << ": " << n.why
      << "\n";
  }
  if (!defect_cells.empty()) {
    // The ten materials with the most (all of them in the JSON report).
    auto most = defects_by_material;
    std::stable_sort(most.begin(), most.end(),
                     [](const auto& a, const auto& b) { return a.second > b.second; });
    o << "  cells with two faces on their material boundary, by material:";
    for (std::size_t i = 0; i < std::min<std::size_t>(10, most.size()); ++i)
      o << " " << most[i].first << ":" << most[i].second;
    if (most.size() > 10)
      o << " ...";
    o << "\n";
  }
  return o.str();
}

template StepQuality measure_step<2>(const CubeMesh<2>&, const std::string&);
template StepQuality measure_step<3>(const CubeMesh<3>&, const std::string&);
template HexImprovementReport improve_hex_mesh<2>(CubeMesh<2>&, const HexImprovementParameters&);
template HexImprovementReport improve_hex_mesh<3>(CubeMesh<3>&, const HexImprovementParameters&);

} // namespace labelmesh
