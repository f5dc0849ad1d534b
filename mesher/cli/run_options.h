// What one `labelmesh mesh` run is asked to do, and the table that fills it: the .prm file and
// the command-line flags set the same entries (mesher/parameters/parameter_table.h).
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/improvement/hex/hex_improvement_parameters.h"
#include "mesher/improvement/tet/tet_improvement_parameters.h"
#include "mesher/parameters/parameter_table.h"
#include "mesher/volume/read_label_volume.h"

#include <string>
#include <vector>

namespace labelmesh {

struct RunOptions {
  // Input
  std::string input;
  std::vector<std::string> fraction_files;
  std::vector<Label> fraction_labels;
  ReadOptions read;
  // Mesh
  std::string elements = "auto";
  MeshingParameters mesh;
  double time_limit = 0; // seconds, 0: none
  // Output
  std::string output;
  std::string report;
  std::string interfaces;
  bool check = true;
  bool quiet = false;
  // Improvement
  bool improve = true;
  TetImprovementParameters improvement;
  HexImprovementParameters hex;

  std::vector<std::string> parameter_files; // read, so never written
};

// Declares every entry of a run, bound to options: subsections Input, Mesh, Output, Improvement
// and Hex improvement.
void declare_run_parameters(ParameterTable& table, RunOptions& options);

// `labelmesh mesh ARGS`: the parameter file (--parameters) first, then the flags over it; throws
// Error with one line for anything that does not fit.
RunOptions parse_command_line(int argc, char** argv);

// The full default .prm file (`labelmesh --print-parameters`; parameters/default.prm).
void print_default_parameters(std::ostream& out);

// The options part of `labelmesh --help`, one line or block per entry of the table.
std::string option_help();

} // namespace labelmesh
