// labelmesh: the command-line tool. `labelmesh mesh IMAGE -o MESH` reads a label map (or a soft
// segmentation), meshes all its materials at once and writes the mesh, a report and, on request,
// the interface surfaces. Run `labelmesh --help` for the options; a deal.II ParameterHandler file
// (--parameters, see parameters/*.prm) sets the same options, and flags override it.
#include "mesher/cli/distinct_files.h"
#include "mesher/cli/parameter_file_check.h"
#include "mesher/elements/conformity.h"
#include "mesher/elements/hex_builder.h"
#include "mesher/elements/hex_conformity.h"
#include "mesher/elements/mesh_statistics.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/improvement/hex/improve_hex_mesh.h"
#include "mesher/improvement/tet/improve_tet_mesh.h"

#include "mesher/output/atomic_file.h"
#include "mesher/output/removal_on_signal.h"
#include "mesher/output/surface_writer.h"
#include "mesher/output/write_mesh.h"
#include "mesher/quality/hex_quality.h"
#include "mesher/quality/quality_summary.h"
#include "mesher/report/cross_section.h"
#include "mesher/report/memory_budget.h"
#include "mesher/report/mesh_report.h"
#include "mesher/report/watchdog.h"
#include "mesher/volume/read_label_volume.h"

#include <deal.II/base/parameter_handler.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

namespace labelmesh {
namespace {

const char* usage = R"(usage: labelmesh mesh IMAGE -o MESH [options]
       labelmesh mesh --fractions F1,F2,... --fraction-labels L1,L2,... -o MESH [options]

Meshes every material of a segmented image at once (octree dual contouring for multiple
materials) into one conforming mesh whose cell material ids are the image's label values.

  IMAGE                 label map: NIfTI, NRRD, MetaImage, MRC, TIFF, VTK, GIPL, MINC, MGH/MGZ
  -o, --output MESH     .vtu (VTK), .msh (Gmsh 4.1), .mesh (Medit), .inp (Abaqus)
  --elements TYPE       tet (3D) or tri (2D); default: by the image's dimension; hex (3D) or
                        quad (2D): one hexahedron per grid point, pillowed and optimized
  --size S              target edge length in world units (default: the voxel size)
  --labels L1,L2,...    mesh only these labels (others still bound the mesh)
  --merge A:B,...       relabel A as B before meshing
  --mesh-background     also mesh the background label
  --background L        the background label (default 0)
  --spacing SX,SY[,SZ]  override the image's voxel size
  --fractions F1,...    soft segmentation: one fraction image per material (or one 4D image)
  --fraction-labels L,..  the label of each fraction channel
  --smoothing N         indicator smoothing passes for Hermite data (default 1; 0 for fractions)
  --smoothed-positions  place label-map interfaces at the smoothed indicators' crossing
                        instead of edge midpoints (smoother, but thin regions shrink)
  --threads N           worker threads (default: all cores; the mesh does not depend on it)
  --report R.json       statistics and quality report; also writes R.svg (quality histograms)
                        and R-section.svg (a cut through the middle, coloured by material)
  --interfaces P.EXT    one surface per material pair: P_A_B.EXT (.stl, .ply, .obj; 2D: .vtu, .obj)
    --no-check            skip the conformity check of the finished mesh
  --no-improve          keep the raw tets (skip edge contraction, geometric flow and sliver
                        optimization); --no-contraction, --no-flow, --no-sliver-optimization
                        skip one step; --edge-ratio R (8.5), --flow-steps N (3) and
                        --improvement-rounds N (4) tune them; hex / quad: --no-improve skips
                        pillowing, flow and Ceres optimization, the .prm file's "Hex
                        improvement" section (or --hex-pillowing false, --hex-flow-iterations N,
                        --hex-optimization false, --hex-target-scaled-jacobian X, ...) tunes them;
                        --hex-one-piece-blocks false keeps grid points where a material touches
                        itself at a junction of three labels (default: relabelled, as folds are)

  --fraction-tolerance T  fractions must lie in [0, 1] and sum to 1 within T per voxel (0.01)
  --time-limit S        stop cleanly after S seconds (no output is left; exit status 124)
  --parameters F.prm    read options from a deal.II parameter file (flags override it)
  --quiet               no progress output
  --help, --version
)";

struct Options {
  std::string input;
  std::vector<std::string> fraction_files;
  std::vector<Label> fraction_labels;
  std::string output;
  std::string elements = "auto";
  std::string report;
  std::string interfaces;
  bool check = true;
  bool quiet = false;
  double time_limit = 0;                    // seconds, 0: none
  std::vector<std::string> parameter_files; // read, so never written
  ReadOptions read;
  MeshingParameters mesh;
  bool smoothing_given = false;
  bool improve = true;
  TetImprovementParameters improvement;
  HexImprovementParameters hex; // --elements hex / quad
};

[[noreturn]] void bad_option(const std::string& message) {
  throw Error(message);
}

double parse_number(const std::string& option, const std::string& text) {
  try {
    std::size_t used = 0;
    const double x = std::stod(text, &used);
    if (used == text.size() && std::isfinite(x))
      return x;
  } catch (const std::exception&) {
  }
  bad_option(option + " expects a number, got '" + text + "'");
}

long parse_integer(const std::string& option, const std::string& text) {
  try {
    std::size_t used = 0;
    const long x = std::stol(text, &used);
    if (used == text.size())
      return x;
  } catch (const std::exception&) {
  }
  bad_option(option + " expects an integer, got '" + text + "'");
}

bool parse_bool(const std::string& option, const std::string& text) {
  if (text != "true" && text != "false")
    bad_option(option + " expects true or false, got '" + text + "'");
  return text == "true";
}

Label parse_label(const std::string& option, const std::string& text) {
  const long x = parse_integer(option, text);
  if (x < std::numeric_limits<Label>::min() || x > std::numeric_limits<Label>::max())
    bad_option(option + ": label " + text + " is out of range");
  return static_cast<Label>(x);
}

std::vector<std::string> split(const std::string& text, char separator = ',') {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(text);
  while (std::getline(in, part, separator)) {
    part.erase(0, part.find_first_not_of(" \t"));
    part.erase(part.find_last_not_of(" \t") + 1);
    if (!part.empty())
      parts.push_back(part);
  }
  return parts;
}

// Applies one option (from the command line or the parameter file) to the options.
void apply(Options& o, const std::string& key, const std::string& value) {
  if (key == "--output")
    o.output = value;
  else if (key == "--elements") {
    if (value != "auto" && value != "tet" && value != "tri" && value != "hex" && value != "quad")
      bad_option("--elements must be tet, tri, hex or quad, got '" + value + "'");
    o.elements = value;
  } else if (key == "--size") {
    o.mesh.size = parse_number(key, value);
    if (!(o.mesh.size >= 0))
      bad_option("--size must be positive, got '" + value + "'");
  } else if (key == "--labels") {
    o.mesh.meshed_labels.clear();
    for (const auto& l : split(value))
      o.mesh.meshed_labels.insert(parse_label(key, l));
  } else if (key == "--merge") {
    o.read.merge.clear();
    for (const auto& pair : split(value)) {
      const auto ab = split(pair, ':');
      if (ab.size() != 2)
        bad_option("--merge expects A:B pairs, got '" + pair + "'");
      o.read.merge[parse_label(key, ab[0])] = parse_label(key, ab[1]);
    }
  } else if (key == "--background")
    o.mesh.background_label = parse_label(key, value);
  else if (key == "--mesh-background")
    o.mesh.mesh_background = parse_bool(key, value);
  else if (key == "--spacing") {
    std::vector<double> spacing;
    for (const auto& s : split(value)) {
      spacing.push_back(parse_number(key, s));
      if (!(spacing.back() > 0))
        bad_option("--spacing values must be positive, got '" + s + "'");
    }
    if (spacing.empty())
      bad_option("--spacing expects SX,SY[,SZ]");
    o.read.spacing = spacing;
  } else if (key == "--fractions")
    o.fraction_files = split(value);
  else if (key == "--fraction-labels") {
    o.fraction_labels.clear();
    for (const auto& l : split(value))
      o.fraction_labels.push_back(parse_label(key, l));
  } else if (key == "--smoothing") {
    const long n = parse_integer(key, value);
    if (n < 0 || n > 4)
      bad_option("--smoothing must be between 0 and 4, got '" + value + "'");
    o.mesh.indicator_smoothing_passes = static_cast<unsigned int>(n);
    o.smoothing_given = true;
  } else if (key == "--smoothed-positions")
    o.mesh.smoothed_interface_positions = parse_bool(key, value);
  else if (key == "--threads") {
    const long n = parse_integer(key, value);
    if (n < 1 || n > 1024)
      bad_option("--threads must be between 1 and 1024, got '" + value + "'");
    o.mesh.threads = static_cast<unsigned int>(n);
  } else if (key == "--time-limit") {
    o.time_limit = parse_number(key, value);
    if (!(o.time_limit >= 0 && o.time_limit <= 1e7))
      bad_option("--time-limit must be a number of seconds (0: none), got '" + value + "'");
  } else if (key == "--fraction-tolerance") {
    o.read.fraction_sum_tolerance = parse_number(key, value);
    if (!(o.read.fraction_sum_tolerance >= 0 && o.read.fraction_sum_tolerance <= 1))
      bad_option("--fraction-tolerance must lie in [0, 1], got '" + value + "'");
  } else if (key == "--report")
    o.report = value;
  else if (key == "--interfaces")
    o.interfaces = value;
  else if (key == "--qef-truncation") {
    o.mesh.qef_truncation = parse_number(key, value);
    if (!(o.mesh.qef_truncation > 0 && o.mesh.qef_truncation < 1))
      bad_option("QEF truncation must lie in (0, 1)");
  } else if (key == "--cell-margin") {
    o.mesh.cell_margin = parse_number(key, value);
    if (!(o.mesh.cell_margin >= 0 && o.mesh.cell_margin < 0.25))
      bad_option("cell margin must lie in [0, 0.25)");
  } else if (key == "--min-relative-volume") {
    o.mesh.min_relative_volume = parse_number(key, value);
    if (!(o.mesh.min_relative_volume > 0 && o.mesh.min_relative_volume <= 0.5))
      bad_option("minimum relative volume must lie in (0, 0.5]");
  } else if (key == "--hex-one-piece-blocks")
    o.mesh.one_piece_blocks = parse_bool(key, value);
  else if (key == "--check")
    o.check = parse_bool(key, value);
  else if (key == "--improve")
    o.improve = parse_bool(key, value);
  else if (key == "--edge-contraction")
    o.improvement.edge_contraction = parse_bool(key, value);
  else if (key == "--geometric-flow")
    o.improvement.geometric_flow = parse_bool(key, value);
  else if (key == "--sliver-optimization")
    o.improvement.sliver_optimization = parse_bool(key, value);
  else if (key == "--edge-ratio") {
    o.improvement.edge_ratio_threshold = parse_number(key, value);
    if (!(o.improvement.edge_ratio_threshold > 1))
      bad_option("--edge-ratio must be larger than 1, got '" + value + "'");
  } else if (key == "--flow-steps" || key == "--improvement-rounds") {
    const long n = parse_integer(key, value);
    if (n < 0 || n > 1000)
      bad_option(key + " must be between 0 and 1000, got '" + value + "'");
    (key == "--flow-steps" ? o.improvement.flow_steps : o.improvement.max_rounds) =
        static_cast<unsigned int>(n);
  } else if (key == "--flow-step-length" || key == "--max-feature-displacement" ||
             key == "--hex-max-feature-displacement") {
    const double x = parse_number(key, value);
    if (!(x >= 0 && x <= 1))
      bad_option(key + " must lie in [0, 1], got '" + value + "'");
    (key == "--flow-step-length"           ? o.improvement.flow_step_length
     : key == "--max-feature-displacement" ? o.improvement.max_feature_displacement
                                           : o.hex.max_feature_displacement) = x;
  } else if (key == "--hex-pillowing")
    o.hex.pillowing = parse_bool(key, value);
  else if (key == "--hex-optimization")
    o.hex.optimization = parse_bool(key, value);
  else if (key == "--hex-shortfall-moves")
    o.hex.shortfall_moves = parse_bool(key, value);
  else if (key == "--hex-pillow-adjustments" || key == "--hex-flow-iterations" ||
           key == "--hex-optimization-rounds" || key == "--hex-solver-iterations" ||
           key == "--hex-local-sweeps" || key == "--hex-optimization-cycles") {
    const long n = parse_integer(key, value);
    if (n < 0 || n > 1000)
      bad_option(key + " must be between 0 and 1000, got '" + value + "'");
    const auto u = static_cast<unsigned int>(n);
    if (key == "--hex-pillow-adjustments")
      o.hex.pillow_adjustments = u;
    else if (key == "--hex-flow-iterations")
      o.hex.flow_iterations = u;
    else if (key == "--hex-optimization-rounds")
      o.hex.optimization_rounds = u;
    else if (key == "--hex-local-sweeps")
      o.hex.local_sweeps = u;
    else if (key == "--hex-optimization-cycles")
      o.hex.optimization_cycles = u;
    else
      o.hex.max_solver_iterations = u;
  } else if (key == "--hex-pillow-offset" || key == "--hex-target-scaled-jacobian" ||
             key == "--hex-flow-quality-floor" || key == "--hex-local-threshold") {
    const double x = parse_number(key, value);
    if (!(x > 0 && x <= 1))
      bad_option(key + " must lie in (0, 1], got '" + value + "'");
    (key == "--hex-pillow-offset"            ? o.hex.pillow_offset
     : key == "--hex-target-scaled-jacobian" ? o.hex.target_scaled_jacobian
     : key == "--hex-local-threshold"        ? o.hex.local_threshold
                                             : o.hex.flow_quality_floor) = x;
  } else
    bad_option("unknown option '" + key + "' (see labelmesh --help)");
}

// The parameter file mirrors the flags; see parameters/default.prm.
void declare(dealii::ParameterHandler& prm) {
  using dealii::Patterns::Anything;
  using dealii::Patterns::Bool;
  prm.enter_subsection("Input");
  prm.declare_entry("Spacing", "", Anything(), "Override of the voxel size: SX,SY[,SZ]");
  prm.declare_entry("Labels", "", Anything(), "Labels to mesh (empty: all but the background)");
  prm.declare_entry("Merge", "", Anything(), "Relabelling before meshing: A:B,C:D");
  prm.declare_entry("Mesh background", "false", Bool(), "Also mesh the background label");
  prm.declare_entry("Background label", "0", Anything(), "The background label");
  prm.declare_entry("Fraction files", "", Anything(), "Soft segmentation: one file per material");
  prm.declare_entry("Fraction labels", "", Anything(), "The label of each fraction channel");
  prm.declare_entry("Fraction sum tolerance", "0.01", Anything(),
                    "Fractions must lie in [0, 1] and sum to 1 within this, per voxel");
  prm.leave_subsection();
  prm.enter_subsection("Mesh");
  prm.declare_entry("Elements", "auto", Anything(),
                    "tet, tri, hex, quad (or auto: tet / tri by image dimension)");
  prm.declare_entry("Size", "0", Anything(), "Target edge length in world units (0: voxel size)");
  prm.declare_entry("Indicator smoothing passes", "1", Anything(),
                    "Binomial smoothing passes of the material indicators for Hermite data");
  prm.declare_entry("Smoothed interface positions", "false", Bool(),
                    "Interface points at the smoothed indicators' crossing, not edge midpoints");
  prm.declare_entry("QEF truncation", "0.1", Anything(),
                    "Relative eigenvalue threshold of the QEF pseudo-inverse");
  prm.declare_entry("Cell margin", "0.02", Anything(),
                    "Fraction of a cell kept free between a minimizer and the cell faces");
  prm.declare_entry("Minimum relative volume", "0.02", Anything(),
                    "Smallest element volume, relative to its volume at cell centres");
  prm.declare_entry("One piece blocks", "true", Bool(),
                    "Hex / quad: relabel grid points so each material is one piece at junctions");
  prm.declare_entry("Threads", "0", Anything(), "Worker threads (0: all cores)");
  prm.declare_entry("Time limit", "0", Anything(),
                    "Stop cleanly after this many seconds, leaving no output (0: no limit)");
  prm.leave_subsection();
  prm.enter_subsection("Output");
  prm.declare_entry("Report", "", Anything(), "JSON report file (and its .svg histograms)");
  prm.declare_entry("Interfaces", "", Anything(), "Interface surfaces: PREFIX.EXT");
  prm.declare_entry("Check conformity", "true", Bool(), "Check conformity of the final mesh");
  prm.leave_subsection();
  prm.enter_subsection("Improvement");
  prm.declare_entry("Improve", "true", Bool(), "Improve the tets (3D); false keeps the raw mesh");
  prm.declare_entry("Edge contraction", "true", Bool(), "Contract the worst elements' edges");
  prm.declare_entry("Edge ratio threshold", "8.5", Anything(),
                    "Contract until no edge ratio exceeds this");
  prm.declare_entry("Geometric flow", "true", Bool(), "Surface diffusion and interior smoothing");
  prm.declare_entry("Flow steps", "3", Anything(), "Geometric flow steps per round");
  prm.declare_entry("Flow step length", "0.2", Anything(), "Normal flow step (dimensionless)");
  prm.declare_entry("Sliver optimization", "true", Bool(), "Flips and vertex optimization");
  prm.declare_entry("Rounds", "4", Anything(), "Rounds of the three steps at most");
  prm.declare_entry("Max feature displacement", "0.5", Anything(),
                    "How far interface vertices may move, in leaf widths");
  prm.leave_subsection();
  const HexImprovementParameters h;
  const auto text = [](auto x) {
    std::ostringstream s;
    s.imbue(std::locale::classic());
    s << x;
    return s.str();
  };
  prm.enter_subsection("Hex improvement");
  prm.declare_entry("Pillowing", "true", Bool(), "Pillow regions with cells on two boundary faces");
  prm.declare_entry("Pillow offset", text(h.pillow_offset), Anything(),
                    "New sheet vertices start this fraction of the way inward");
  prm.declare_entry("Pillow adjustments", text(h.pillow_adjustments), Anything(),
                    "Times a region leaves cells at saddle vertices out of its shrink set");
  prm.declare_entry("Flow iterations", text(h.flow_iterations), Anything(),
                    "Geometric flow iterations (0: no flow)");
  prm.declare_entry("Flow quality floor", text(h.flow_quality_floor), Anything(),
                    "A flow move may not take a scaled Jacobian below min(before, this)");
  prm.declare_entry("Optimization", "true", Bool(), "Ceres Jacobian optimization");
  prm.declare_entry("Target scaled Jacobian", text(h.target_scaled_jacobian), Anything(),
                    "Cells below this free their vertices");
  prm.declare_entry("Optimization rounds", text(h.optimization_rounds), Anything(),
                    "Rounds of the optimization at most");
  prm.declare_entry("Solver iterations", text(h.max_solver_iterations), Anything(),
                    "Ceres iterations per round");
  prm.declare_entry("Local sweeps", text(h.local_sweeps), Anything(),
                    "Passes optimizing single vertices of bad cells after the rounds (0: none)");
  prm.declare_entry("Optimization cycles", text(h.optimization_cycles), Anything(),
                    "Cycles of global rounds and local passes");
  prm.declare_entry("Local threshold", text(h.local_threshold), Anything(),
                    "Cell corners below this scaled Jacobian get local passes");
  prm.declare_entry("Shortfall moves", h.shortfall_moves ? "true" : "false", Bool(),
                    "Where a vertex cannot raise its star's worst cell, raise the others "
                    "towards the target (the worst kept)");
  prm.declare_entry("Max feature displacement", text(h.max_feature_displacement), Anything(),
                    "How far curve and corner vertices may leave their curve in the local "
                    "passes, in mean edge lengths (0: along the curve only)");
  prm.leave_subsection();
}

// deal.II exceptions carry a page of context (source line, stack trace); the user needs the
// "Additional information" part, on one line.
std::string dealii_message(const std::string& what) {
  std::string text = what;
  const auto info = text.find("Additional information:");
  if (info != std::string::npos)
    text = text.substr(info + std::string("Additional information:").size());
  else if (const auto line = text.find("Line <"); line != std::string::npos)
    text = text.substr(line);
  else
    return "cannot be parsed (is every subsection closed with 'end'?)";
  for (const char* stop : {"Stacktrace:", "#0 "})
    if (const auto end = text.find(stop); end != std::string::npos)
      text = text.substr(0, end);
  std::string out;
  for (const char c : text)
    if (std::isspace(static_cast<unsigned char>(c))) {
      if (!out.empty() && out.back() != ' ')
        out += ' ';
    } else
      out += c;
  while (!out.empty() && out.back() == ' ')
    out.pop_back();
  return out.empty() ? "cannot be parsed" : out;
}

void read_parameter_file(Options& o, const std::string& filename) {
  o.parameter_files = check_parameter_file(filename);
  dealii::ParameterHandler prm;
  declare(prm);
  std::ifstream in(filename);
  if (!in)
    bad_option("cannot read parameter file '" + filename + "'");
  try {
    prm.parse_input(in, filename);
  } catch (const std::exception& e) {
    bad_option("parameter file '" + filename + "': " + dealii_message(e.what()));
  }
  const auto set = [&](const std::string& key, const std::string& value, bool always = false) {
    if (always || !value.empty())
      apply(o, key, value);
  };
  prm.enter_subsection("Input");
  set("--spacing", prm.get("Spacing"));
  set("--labels", prm.get("Labels"));
  set("--merge", prm.get("Merge"));
  set("--mesh-background", prm.get("Mesh background"), true);
  set("--background", prm.get("Background label"));
  set("--fractions", prm.get("Fraction files"));
  set("--fraction-labels", prm.get("Fraction labels"));
  set("--fraction-tolerance", prm.get("Fraction sum tolerance"));
  prm.leave_subsection();
  prm.enter_subsection("Mesh");
  set("--elements", prm.get("Elements"));
  set("--size", prm.get("Size"));
  if (prm.get("Indicator smoothing passes") != "1")
    set("--smoothing", prm.get("Indicator smoothing passes"));
  set("--smoothed-positions", prm.get("Smoothed interface positions"), true);
  set("--qef-truncation", prm.get("QEF truncation"));
  set("--cell-margin", prm.get("Cell margin"));
  set("--min-relative-volume", prm.get("Minimum relative volume"));
  set("--hex-one-piece-blocks", prm.get("One piece blocks"), true);
  if (prm.get("Threads") != "0")
    set("--threads", prm.get("Threads"));
  set("--time-limit", prm.get("Time limit"));
  prm.leave_subsection();
  prm.enter_subsection("Output");
  set("--report", prm.get("Report"));
  set("--interfaces", prm.get("Interfaces"));
  set("--check", prm.get("Check conformity"), true);
  prm.leave_subsection();
  prm.enter_subsection("Improvement");
  set("--improve", prm.get("Improve"), true);
  set("--edge-contraction", prm.get("Edge contraction"), true);
  set("--edge-ratio", prm.get("Edge ratio threshold"));
  set("--geometric-flow", prm.get("Geometric flow"), true);
  set("--flow-steps", prm.get("Flow steps"));
  set("--flow-step-length", prm.get("Flow step length"));
  set("--sliver-optimization", prm.get("Sliver optimization"), true);
  set("--improvement-rounds", prm.get("Rounds"));
  set("--max-feature-displacement", prm.get("Max feature displacement"));
  prm.leave_subsection();
  prm.enter_subsection("Hex improvement");
  set("--hex-pillowing", prm.get("Pillowing"), true);
  set("--hex-pillow-offset", prm.get("Pillow offset"));
  set("--hex-pillow-adjustments", prm.get("Pillow adjustments"));
  set("--hex-flow-iterations", prm.get("Flow iterations"));
  set("--hex-flow-quality-floor", prm.get("Flow quality floor"));
  set("--hex-optimization", prm.get("Optimization"), true);
  set("--hex-target-scaled-jacobian", prm.get("Target scaled Jacobian"));
  set("--hex-optimization-rounds", prm.get("Optimization rounds"));
  set("--hex-solver-iterations", prm.get("Solver iterations"));
  set("--hex-local-sweeps", prm.get("Local sweeps"));
  set("--hex-local-threshold", prm.get("Local threshold"));
  set("--hex-shortfall-moves", prm.get("Shortfall moves"), true);
  set("--hex-optimization-cycles", prm.get("Optimization cycles"));
  set("--hex-max-feature-displacement", prm.get("Max feature displacement"));
  prm.leave_subsection();
}

Options parse_command_line(int argc, char** argv) {
  Options o;
  o.mesh.threads = std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::pair<std::string, std::string>> flags;
  std::string parameter_file;
  static const std::set<std::string> switches = {
      "--mesh-background", "--no-check",       "--quiet",   "--smoothed-positions",
      "--no-improve",      "--no-contraction", "--no-flow", "--no-sliver-optimization"};
  static const std::map<std::string, std::string> negations = {
      {"--no-improve", "--improve"},
      {"--no-contraction", "--edge-contraction"},
      {"--no-flow", "--geometric-flow"},
      {"--no-sliver-optimization", "--sliver-optimization"}};
  for (int i = 2; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "-o")
      arg = "--output";
    if (arg.rfind("--", 0) != 0) {
      if (!o.input.empty())
        bad_option("more than one input image given ('" + o.input + "', '" + arg + "')");
      o.input = arg;
      continue;
    }
    std::string value;
    const auto eq = arg.find('=');
    if (eq != std::string::npos) {
      value = arg.substr(eq + 1);
      arg = arg.substr(0, eq);
    } else if (switches.count(arg))
      value = "true";
    else {
      if (i + 1 >= argc)
        bad_option("option " + arg + " needs a value");
      value = argv[++i];
    }
    if (arg == "--parameters")
      parameter_file = value;
    else if (arg == "--quiet")
      o.quiet = true;
    else if (arg == "--no-check")
      flags.emplace_back("--check", "false");
    else if (negations.count(arg))
      flags.emplace_back(negations.at(arg), "false");
    else
      flags.emplace_back(arg, value);
  }
  if (!parameter_file.empty())
    read_parameter_file(o, parameter_file);
  for (const auto& [key, value] : flags)
    apply(o, key, value);

  if (o.output.empty())
    bad_option("no output file given (-o MESH)");
  if (o.input.empty() && o.fraction_files.empty())
    bad_option("no input image given");
  if (!o.input.empty() && !o.fraction_files.empty())
    bad_option("give either an input image or --fractions, not both");
  if (!o.fraction_files.empty() || !o.fraction_labels.empty()) {
    const std::size_t files = o.fraction_files.empty() ? 1 : o.fraction_files.size();
    if (o.fraction_labels.empty())
      bad_option("--fractions needs --fraction-labels");
    if (files > 1 && files != o.fraction_labels.size())
      bad_option("--fractions gives " + std::to_string(files) + " files but --fraction-labels " +
                 std::to_string(o.fraction_labels.size()) + " labels");
    if (!o.smoothing_given)
      o.mesh.indicator_smoothing_passes = 0; // fractions are already smooth
  }
  if (!is_supported_mesh_extension(o.output))
    bad_option("unknown output format '" + file_extension(o.output) +
               "' (use .vtu, .msh, .mesh or .inp)");
  return o;
}

// Fails before any work is done if a file cannot be created where the user asked for it.
void check_writable(const std::string& filename) {
  if (filename.empty())
    return;
  std::error_code ec;
  if (std::filesystem::is_directory(filename, ec))
    throw Error("cannot write " + filename + ": it is a directory");
  AtomicFile probe(filename); // removed again when it goes out of scope
}

// The files of one run: either all of them are written, or none is left behind (also when the
// run is interrupted or stopped by its time limit between two files).
class OutputFiles {
public:
  void written(const std::string& filename) {
    files_.push_back(filename);
    handles_.push_back(remove_on_signal(filename));
  }
  void keep() {
    for (const int h : handles_)
      forget_file(h);
    files_.clear();
    handles_.clear();
  }
  ~OutputFiles() {
    for (const auto& f : files_)
      std::remove(f.c_str());
    for (const int h : handles_)
      forget_file(h);
  }

private:
  std::vector<std::string> files_;
  std::vector<int> handles_;
};

template <int dim>
void write_interfaces(const SimplexMesh<dim>& mesh, const std::string& pattern,
                      OutputFiles& outputs) {
  const std::string extension = file_extension(pattern);
  const std::string stem = pattern.substr(0, pattern.size() - extension.size());
  std::map<std::pair<Label, Label>, std::vector<std::size_t>> by_pair;
  for (std::size_t f = 0; f < mesh.interface_facets.size(); ++f)
    by_pair[{mesh.interface_materials[f][0], mesh.interface_materials[f][1]}].push_back(f);
  for (const auto& [pair, facets] : by_pair) {
    std::map<std::uint32_t, std::uint32_t> local;
    std::vector<Point<dim>> vertices;
    std::vector<std::array<std::uint32_t, dim>> elements;
    for (const auto f : facets) {
      std::array<std::uint32_t, dim> e;
      for (int k = 0; k < dim; ++k) {
        const auto v = mesh.interface_facets[f][k];
        const auto it = local.emplace(v, static_cast<std::uint32_t>(vertices.size()));
        if (it.second)
          vertices.push_back(mesh.vertices[v]);
        e[k] = it.first->second;
      }
      elements.push_back(e);
    }
    const std::string name =
        stem + "_" + std::to_string(pair.first) + "_" + std::to_string(pair.second) + extension;
    if constexpr (dim == 3)
      write_surface(vertices, elements, name);
    else {
      std::vector<std::vector<std::uint32_t>> lines;
      for (const auto& e : elements)
        lines.push_back({e[0], e[1]});
      write_polylines(vertices, lines, name);
    }
    outputs.written(name);
  }
}

// Peak memory of meshing and improving, from the leaf lattice and the share of meshed voxels.
// Measured on Brodmann at 2 and 4 mm (2.0 M and 0.25 M tets): about 12 tets per meshed leaf
// grid point and 190 bytes per tet through improvement, quality and writing; hexes: about 1.5
// cells per meshed point after pillowing and 520 bytes each (MNI152 at the voxel size: 8.1 M
// hexes in 4.1 GiB). The labels are already in memory when this is asked.
template <int dim>
std::uint64_t meshing_bytes(const LabelVolume<dim>& volume, double meshed_share, unsigned int level,
                            bool cubes) {
  double points = 1;
  for (int d = 0; d < dim; ++d)
    points *= double((volume.size[d] + (std::size_t(1) << level) - 1) >> level) + 1;
  const double per_point =
      dim == 3 ? (cubes ? 1.5 * 520 : 12 * 190) : (cubes ? 1.5 * 200 : 4 * 120);
  return static_cast<std::uint64_t>(points * meshed_share * per_point + 64.0 * (1 << 20));
}

// Refuses a run that cannot fit, naming the size that would. share is the meshed part of the
// box (a lower bound when the labels are not read yet).
template <int dim>
void require_meshing_memory(const LabelVolume<dim>& volume, double share,
                            const MeshingParameters& parameters, bool cubes, bool lower_bound) {
  const unsigned int level = leaf_level_for_size(volume, parameters.size);
  const std::uint64_t need = meshing_bytes(volume, share, level, cubes);
  const std::uint64_t available = available_memory_bytes();
  if (need <= available)
    return;
  std::string advice = "; no --size fits: use a machine with more memory";
  double voxel = 1;
  for (int d = 0; d < dim; ++d)
    voxel *= volume.spacing[d];
  voxel = std::pow(voxel, 1.0 / dim);
  for (unsigned int l = level + 1; l < 20 && (std::size_t(1) << l) < volume.size[0] * 2; ++l) {
    const std::uint64_t smaller = meshing_bytes(volume, share, l, cubes);
    if (smaller <= available) {
      std::ostringstream text;
      text << "; --size " << voxel * double(1 << l) << " needs about " << memory_text(smaller)
           << (lower_bound ? " or more" : "");
      advice = text.str();
      break;
    }
  }
  std::ostringstream what;
  what << "meshing at leaf size " << voxel * double(1 << level) << " ("
       << (cubes ? "hexahedra" : "tetrahedra")
       << (lower_bound ? ", if only a tenth of the image is meshed" : "") << ")";
  require_memory(need, what.str(), advice);
}

// Interfaces need elements on both sides: the share never counts less than a tenth of the box.
constexpr double min_meshed_share = 0.1;

// With the labels read: the share of meshed voxels decides.
template <int dim>
void check_meshing_memory(const LabelVolume<dim>& volume, const MeshingParameters& parameters,
                          bool cubes) {
  const std::vector<Label> meshed = select_meshed_labels(volume, parameters);
  std::size_t n_meshed = 0;
  Label last = volume.labels.front();
  bool last_meshed = std::binary_search(meshed.begin(), meshed.end(), last);
  for (const Label l : volume.labels) {
    if (l != last) {
      last = l;
      last_meshed = std::binary_search(meshed.begin(), meshed.end(), l);
    }
    n_meshed += last_meshed;
  }
  const double share = std::max(min_meshed_share, double(n_meshed) / double(volume.n_points()));
  require_meshing_memory(volume, share, parameters, cubes, false);
}

// From the header alone, before gigabytes of voxels are read: a run that cannot fit even if
// only a tenth of the box is meshed is refused at once.
template <int dim>
ReadOptions with_early_memory_check(const Options& o, bool cubes) {
  ReadOptions read = o.read;
  const MeshingParameters parameters = o.mesh;
  read.before_reading_voxels = [parameters, cubes](const std::vector<std::size_t>& size,
                                                   const std::vector<double>& spacing) {
    LabelVolume<dim> geometry;
    for (int d = 0; d < dim; ++d) {
      geometry.size[d] = size[d];
      geometry.spacing[d] = spacing[d];
    }
    require_meshing_memory(geometry, min_meshed_share, parameters, cubes, true);
  };
  return read;
}

// The meshed labels that have no cell in materials, with their voxel counts.
template <int dim>
std::string vanished_labels(const LabelVolume<dim>& volume, const std::vector<Label>& meshed,
                            const std::vector<Label>& materials) {
  std::set<Label> present(materials.begin(), materials.end());
  std::map<Label, std::size_t> voxels;
  for (const Label l : meshed)
    if (!present.count(l))
      voxels[l] = 0;
  if (voxels.empty())
    return "";
  for (const Label l : volume.labels)
    if (const auto it = voxels.find(l); it != voxels.end())
      ++it->second;
  std::string text;
  std::size_t n = 0;
  for (const auto& [label, count] : voxels) {
    if (++n > 8) {
      text += ", and " + std::to_string(voxels.size() - 8) + " more";
      break;
    }
    text += (text.empty() ? "" : ", ") + std::to_string(label) + " (" + std::to_string(count) +
            " voxel" + (count == 1 ? "" : "s") + ")";
  }
  return text;
}

// An empty mesh is no result; labels lost at this size are named (an error if all are lost).
template <int dim>
void check_labels_kept(const LabelVolume<dim>& volume, const std::vector<Label>& meshed,
                       const std::vector<Label>& materials, double leaf_size, const PhaseLog& log) {
  const std::string lost = vanished_labels(volume, meshed, materials);
  std::ostringstream size;
  size << leaf_size;
  if (materials.empty())
    throw Error("the mesh is empty: every meshed label vanished at leaf size " + size.str() + " (" +
                lost + "); use a smaller --size");
  if (!lost.empty())
    log.note("labels with no cell at leaf size " + size.str() + ": " + lost +
             " (a smaller --size keeps them)");
}

std::string section_name(const std::string& report) {
  const std::string extension = file_extension(report);
  return report.substr(0, report.size() - extension.size()) + "-section.svg";
}

std::string svg_name(const std::string& report) {
  const std::string extension = file_extension(report);
  return report.substr(0, report.size() - extension.size()) + ".svg";
}

template <int dim>
int run(const Options& o) {
  PhaseLog log(!o.quiet);
  const Watchdog watchdog(log, o.time_limit);
  log.begin("read");
  const ReadOptions read = with_early_memory_check<dim>(o, false);
  const LabelVolume<dim> volume =
      o.fraction_files.empty() && o.fraction_labels.empty()
          ? read_label_volume<dim>(o.input, read)
          : read_fraction_volume<dim>(o.fraction_files.empty() ? std::vector<std::string>{o.input}
                                                               : o.fraction_files,
                                      o.fraction_labels, read);
  std::ostringstream size;
  for (int d = 0; d < dim; ++d)
    size << (d ? " x " : "") << volume.size[d];
  log.note("image " + size.str() + " voxels");

  check_meshing_memory(volume, o.mesh, false);
  MeshReport<dim> report;
  report.input = o.input.empty() ? o.fraction_files.front() : o.input;
  report.output = o.output;
  report.volume = &volume;
  report.parameters = &o.mesh;
  SimplexMesh<dim> mesh = mesh_simplices<dim>(volume, o.mesh, &log, &report.build);
  check_labels_kept(volume, report.build.meshed_labels, mesh.materials, report.build.leaf_size,
                    log);
  if constexpr (dim == 3)
    if (o.improve) {
      TetImprovementParameters improvement = o.improvement;
      improvement.threads = o.mesh.threads;
      improvement.length_scale = report.build.leaf_size;
      report.improvement = improve_tet_mesh(mesh, improvement, &log);
    }
  report.mesh = &mesh;
  log.note(std::to_string(mesh.n_cells()) + " cells, " + std::to_string(mesh.n_vertices()) +
           " vertices");

  log.begin("statistics and quality");
  report.statistics = compute_statistics(mesh);
  report.quality = summarize_quality(mesh);
  if (o.check) {
    log.begin("conformity check");
    report.conformity = check_conformity(mesh);
    if (!report.conformity->ok())
      throw Error("internal error: the mesh is not conforming (" + report.conformity->summary() +
                  "); please report this input");
  }
  log.begin("write");
  OutputFiles outputs;
  write_mesh(mesh, o.output);
  outputs.written(o.output);
  if (!o.interfaces.empty())
    write_interfaces(mesh, o.interfaces, outputs);
  log.end();
  report.phases = &log;
  if (!o.report.empty()) {
    write_histogram_svg(report.quality, svg_name(o.report));
    outputs.written(svg_name(o.report));
    write_cross_section_svg(mesh, section_name(o.report));
    outputs.written(section_name(o.report));
    AtomicFile file(o.report);
    file.stream() << to_json(report);
    file.commit();
  }
  outputs.keep();
  if (!o.quiet) {
    std::cout << to_text(report);
    if (report.improvement)
      std::cout << to_text(*report.improvement);
  }
  return 0;
}

// Hexahedra (quadrilaterals): one per meshed grid point, then pillowing, geometric flow and the
// Ceres Jacobian optimization unless --no-improve.
template <int dim>
int run_cubes(const Options& o) {
  PhaseLog log(!o.quiet);
  const Watchdog watchdog(log, o.time_limit);
  log.begin("read");
  const ReadOptions read = with_early_memory_check<dim>(o, true);
  const LabelVolume<dim> volume =
      o.fraction_files.empty() && o.fraction_labels.empty()
          ? read_label_volume<dim>(o.input, read)
          : read_fraction_volume<dim>(o.fraction_files.empty() ? std::vector<std::string>{o.input}
                                                               : o.fraction_files,
                                      o.fraction_labels, read);
  check_meshing_memory(volume, o.mesh, true);
  MeshReport<dim> report;
  report.input = o.input.empty() ? o.fraction_files.front() : o.input;
  report.output = o.output;
  report.volume = &volume;
  report.parameters = &o.mesh;
  CubeMesh<dim> mesh = mesh_cubes<dim>(volume, o.mesh, &log, &report.build);
  check_labels_kept(volume, report.build.meshed_labels, mesh.materials, report.build.leaf_size,
                    log);
  std::optional<HexImprovementReport> improvement;
  if (o.improve) {
    log.begin("hex improvement");
    HexImprovementParameters parameters = o.hex;
    parameters.threads = o.mesh.threads;
    parameters.progress = [&log](const std::string& line) { log.note(line); };
    improvement = improve_hex_mesh(mesh, parameters);
    report.sections.emplace_back("hex_improvement", improvement->to_json());
  }
  report.cube_mesh = &mesh;
  log.begin("statistics and quality");
  report.statistics = compute_statistics(mesh);
  report.quality = summarize_quality(mesh);
  if (o.check) {
    log.begin("conformity check");
    report.conformity = check_conformity(mesh);
    if (!report.conformity->ok())
      throw Error("internal error: the mesh is not conforming (" + report.conformity->summary() +
                  "); please report this input");
  }
  log.begin("write");
  OutputFiles outputs;
  write_mesh(mesh, o.output);
  outputs.written(o.output);
  if (!o.interfaces.empty()) {
    // The interface quads as triangles (segments in 2D).
    SimplexMesh<dim> surfaces;
    surfaces.vertices = mesh.vertices;
    for (std::size_t f = 0; f < mesh.interface_facets.size(); ++f) {
      const auto& q = mesh.interface_facets[f];
      if constexpr (dim == 3) {
        surfaces.interface_facets.push_back({q[0], q[1], q[2]});
        surfaces.interface_facets.push_back({q[0], q[2], q[3]});
        surfaces.interface_materials.push_back(mesh.interface_materials[f]);
        surfaces.interface_materials.push_back(mesh.interface_materials[f]);
      } else {
        surfaces.interface_facets.push_back({q[0], q[1]});
        surfaces.interface_materials.push_back(mesh.interface_materials[f]);
      }
    }
    write_interfaces(surfaces, o.interfaces, outputs);
  }
  log.end();
  report.phases = &log;
  if (!o.report.empty()) {
    write_cube_histogram_svg(report.quality, svg_name(o.report));
    outputs.written(svg_name(o.report));
    AtomicFile file(o.report);
    file.stream() << to_json(report);
    file.commit();
  }
  outputs.keep();
  if (!o.quiet) {
    std::cout << to_text(report);
    if (improvement)
      std::cout << "hex improvement (time, quality after each step):\n" << improvement->to_text();
  }
  return 0;
}

bool image_dimension_hint_2d(const Options& o) {
  return (o.fraction_files.empty() ? image_dimension(o.input)
                                   : image_dimension(o.fraction_files.front())) == 2;
}

// Inputs, outputs and their pictures: no output may destroy an input or another output.
void check_run_files(const Options& o) {
  RunFiles files;
  for (const std::string& image :
       o.fraction_files.empty() ? std::vector<std::string>{o.input} : o.fraction_files)
    for (const std::string& f : image_file_set(image))
      files.inputs.push_back(f);
  files.inputs.insert(files.inputs.end(), o.parameter_files.begin(), o.parameter_files.end());
  files.outputs.push_back(o.output);
  if (!o.report.empty()) {
    files.outputs.push_back(o.report);
    files.outputs.push_back(svg_name(o.report));
    files.outputs.push_back(section_name(o.report));
  }
  files.interface_pattern = o.interfaces;
  check_distinct_files(files);
}

int main_mesh(int argc, char** argv) {
  const Options o = parse_command_line(argc, argv);
  check_run_files(o);
  check_writable(o.output);
  check_writable(o.report);
  if (!o.report.empty()) {
    check_writable(svg_name(o.report));
    check_writable(section_name(o.report));
  }
  if (!o.interfaces.empty()) {
    const std::string extension = file_extension(o.interfaces);
    const bool known = image_dimension_hint_2d(o) ? extension == ".vtu" || extension == ".obj"
                                                  : is_supported_surface_extension(o.interfaces);
    if (!known)
      bad_option("unknown interface format '" + extension +
                 "' (use .stl, .ply or .obj; in 2D .vtu or .obj)");
    check_writable(o.interfaces);
  }
  const int dim = o.fraction_files.empty() ? image_dimension(o.input)
                                           : image_dimension(o.fraction_files.front());
  const int mesh_dim = dim;
  std::string elements = o.elements;
  if (elements == "auto")
    elements = mesh_dim == 2 ? "tri" : "tet";
  if (elements == "tri" && mesh_dim != 2)
    bad_option("--elements tri needs a 2D image (or a 3D image with one slice)");
  if (elements == "tet" && mesh_dim != 3)
    bad_option("--elements tet needs a 3D image; this one is 2D (use --elements tri)");
  if (elements == "hex" || elements == "quad") {
    if (elements == "quad" && mesh_dim != 2)
      bad_option("--elements quad needs a 2D image (use --elements hex)");
    if (elements == "hex" && mesh_dim != 3)
      bad_option("--elements hex needs a 3D image; this one is 2D (use --elements quad)");
    return elements == "quad" ? run_cubes<2>(o) : run_cubes<3>(o);
  }
  return elements == "tri" ? run<2>(o) : run<3>(o);
}

} // namespace
} // namespace labelmesh

int main(int argc, char** argv) {
  using namespace labelmesh;
  const std::string command = argc > 1 ? argv[1] : "";
  if (command == "--help" || command == "-h" || command == "help") {
    std::cout << usage;
    return 0;
  }
  if (command == "--version") {
    std::cout << "labelmesh 0.1.0\n";
    return 0;
  }
  if (command != "mesh") {
    std::cerr << "labelmesh: error: "
              << (command.empty() ? "no command given" : "unknown command '" + command + "'")
              << " (usage: labelmesh mesh IMAGE -o MESH [options]; see labelmesh --help)\n";
    return 2;
  }
  try {
    return main_mesh(argc, argv);
  } catch (const Error& e) {
    std::cerr << "labelmesh: error: " << e.what() << "\n";
    return 1;
  } catch (const std::bad_alloc&) {
    std::cerr << "labelmesh: error: out of memory (try a larger --size)\n";
    return 1;
  } catch (const std::exception& e) {
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    std::cerr << "labelmesh: error: " << what << "\n";
    return 1;
  }
}
