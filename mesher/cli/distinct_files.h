// The files one run reads and writes, checked against each other before anything is read or
// written. ITK reads TIFF and MRC files whatever their extension (img.vtu can be an image), and a
// report or interface name can land on any file: without this check `-o` or `--report` naming
// the input destroys it.
#pragma once

#include <string>
#include <vector>

namespace labelmesh {

struct RunFiles {
  std::vector<std::string> inputs;  // images, their data files, parameter files
  std::vector<std::string> outputs; // the mesh, the report and its pictures
  // "P.EXT" if interface surfaces are written: P_A_B.EXT for label pairs A, B not known yet.
  std::string interface_pattern;
};

// Throws Error with one line naming both roles if an output is an input (same path after
// resolving links, or the same inode: hard links) or two outputs are one file, or if a file that
// the interface pattern could generate is an input or another output.
void check_distinct_files(const RunFiles& files);

} // namespace labelmesh
