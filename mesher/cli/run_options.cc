#include "mesher/cli/run_options.h"

#include "mesher/cli/parameter_file_check.h"
#include "mesher/core/text_lists.h"
#include "mesher/output/write_mesh.h"
#include "mesher/parameters/declare_parameters.h"

#include <cmath>
#include <iostream>
#include <thread>

namespace labelmesh {

namespace {

std::function<std::string(const std::string&)> set_text(std::string& field) {
  return [&field](const std::string& text) {
    field = text;
    return std::string();
  };
}

} // namespace

void declare_run_parameters(ParameterTable& table, RunOptions& o) {
  static const ParameterPattern seconds = ParameterPattern::real(0, 1e7);
  o.mesh.threads = std::max(1u, std::thread::hardware_concurrency());
  table.enter_subsection("Input");
  table.add_parsed("Image", "",
                   "Label map: NIfTI, NRRD, MetaImage, MRC, TIFF, VTK, GIPL, MINC, MGH", "input",
                   set_text(o.input));
  table.add_parsed("Fraction files", "",
                   "Soft segmentation instead of a label map: one fraction image per material "
                   "(or one 4D image), F1,F2,...",
                   "fractions", [&o](const std::string& text) {
                     o.fraction_files = split_list(text);
                     return std::string();
                   });
  table.add_parsed(
      "Fraction labels", "", "The label of each fraction channel, L1,L2,...", "fraction-labels",
      [&o](const std::string& text) { return parse_label_list(text, o.fraction_labels); });
  declare_parameters(table, o.read);
  table.leave_subsection();

  table.enter_subsection("Mesh");
  table.add_parsed("Elements", o.elements,
                   "tet or tri (auto: by the image's dimension), or hex / quad: one hexahedron "
                   "per grid point, pillowed and optimized",
                   "elements", set_text(o.elements),
                   ParameterPattern::selection("auto|tet|tri|hex|quad"));
  declare_parameters(table, o.mesh);
  table.add("Time limit", o.time_limit,
            "Stop cleanly after this many seconds, leaving no output (exit status 124; 0: none)",
            "time-limit", &seconds);
  table.leave_subsection();

  table.enter_subsection("Output");
  table.add_parsed("Mesh file", "",
                   "The mesh: .vtu (VTK), .msh (Gmsh 4.1), .mesh (Medit), .inp "
                   "(Abaqus)",
                   "output", set_text(o.output));
  table.add_parsed("Report", "",
                   "Statistics and quality report R.json; also writes R.svg (quality histograms) "
                   "and, for simplices, R-section.svg (a cut coloured by material)",
                   "report", set_text(o.report));
  table.add_parsed("Interfaces", "",
                   "One surface per material pair, P_A_B.EXT from P.EXT (.stl, .ply, .obj; 2D: "
                   ".vtu, .obj)",
                   "interfaces", set_text(o.interfaces));
  table.add("Check conformity", o.check, "Check the conformity of the finished mesh", "check");
  table.add("Quiet", o.quiet, "No progress output", "quiet");
  table.leave_subsection();

  table.enter_subsection("Improvement");
  table.add("Improve", o.improve,
            "Improve the mesh: the steps below for tets, \"Hex improvement\" for hexes and quads "
            "(false keeps the raw elements)",
            "improve");
  declare_parameters(table, o.improvement);
  table.leave_subsection();

  table.enter_subsection("Hex improvement", "hex-");
  declare_parameters(table, o.hex);
  table.leave_subsection();
}

RunOptions parse_command_line(int argc, char** argv) {
  RunOptions o;
  ParameterTable table;
  declare_run_parameters(table, o);
  std::vector<std::pair<std::string, std::string>> flags;
  std::string parameter_file;
  for (int i = 2; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "-o")
      arg = "--output";
    if (arg.rfind("--", 0) != 0) {
      if (!o.input.empty() && i > 2 && table.find_flag(argv[i - 1]) &&
          table.find_flag(argv[i - 1])->is_bool())
        throw Error(std::string(argv[i - 1]) + " expects true or false, got '" + arg + "'");
      if (!o.input.empty())
        throw Error("more than one input image given ('" + o.input + "', '" + arg + "')");
      o.input = arg;
      continue;
    }
    std::string value;
    const auto eq = arg.find('=');
    if (eq != std::string::npos) {
      value = arg.substr(eq + 1);
      arg = arg.substr(0, eq);
    } else if (arg != "--parameters" && !table.find_flag(arg))
      throw Error("unknown option '" + arg + "' (see labelmesh --help)");
    else if (const auto* flag = table.find_flag(arg); flag && flag->is_bool()) {
      // A Boolean flag takes true / false if one follows, else stands alone.
      const bool next_is_value =
          flag->flag == arg && i + 1 < argc &&
          (std::string(argv[i + 1]) == "true" || std::string(argv[i + 1]) == "false");
      value = next_is_value ? argv[++i] : "true";
    } else {
      if (i + 1 >= argc)
        throw Error("option " + arg + " needs a value");
      value = argv[++i];
    }
    if (arg == "--parameters")
      parameter_file = value;
    else
      flags.emplace_back(arg, value);
  }
  const std::string positional_input = o.input;
  if (!parameter_file.empty()) {
    o.parameter_files = check_parameter_file(parameter_file);
    table.parse_file(parameter_file);
    if (!positional_input.empty() && o.input != positional_input) {
      if (!o.input.empty())
        throw Error("more than one input image given ('" + o.input + "', '" + positional_input +
                    "')");
      o.input = positional_input;
    }
  }
  for (const auto& [key, value] : flags)
    table.set_flag(key, value);

  if (o.output.empty())
    throw Error("no output file given (-o MESH)");
  if (o.input.empty() && o.fraction_files.empty())
    throw Error("no input image given");
  if (!o.input.empty() && !o.fraction_files.empty())
    throw Error("give either an input image or --fractions, not both");
  if (!o.fraction_files.empty() || !o.fraction_labels.empty()) {
    const std::size_t files = o.fraction_files.empty() ? 1 : o.fraction_files.size();
    if (o.fraction_labels.empty())
      throw Error("--fractions needs --fraction-labels");
    if (files > 1 && files != o.fraction_labels.size())
      throw Error("--fractions gives " + std::to_string(files) + " files but --fraction-labels " +
                  std::to_string(o.fraction_labels.size()) + " labels");
    if (!table.was_set("Mesh/Indicator smoothing passes"))
      o.mesh.indicator_smoothing_passes = 0; // fractions are already smooth
  }
  if (!is_supported_mesh_extension(o.output))
    throw Error("unknown output format '" + file_extension(o.output) +
                "' (use .vtu, .msh, .mesh or .inp)");
  return o;
}

void print_default_parameters(std::ostream& out) {
  RunOptions o;
  ParameterTable table;
  declare_run_parameters(table, o);
  out << "# labelmesh: every parameter of `labelmesh mesh`, at its default (this file is the\n"
         "# output of `labelmesh --print-parameters`). Use with\n"
         "#   labelmesh mesh --parameters FILE.prm\n"
         "# Each entry has a flag (labelmesh --help); flags override the file.\n";
  table.print_parameters(out);
}

std::string option_help() {
  RunOptions o;
  ParameterTable table;
  declare_run_parameters(table, o);
  return table.flag_help();
}

} // namespace labelmesh
