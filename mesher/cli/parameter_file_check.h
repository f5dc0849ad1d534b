// A parameter file is checked before deal.II's ParameterHandler reads it: the handler echoes
// binary garbage back as a multi-line message, follows an INCLUDE of the file itself until the
// stack overflows, and reads a directory as an empty file.
#pragma once

#include <string>
#include <vector>

namespace labelmesh {

// Throws Error with one line if filename (or a file it INCLUDEs, followed as deal.II does,
// relative to the working directory) is missing, a directory, not text, larger than a parameter
// file can be, or includes itself. Returns every file read, filename first.
std::vector<std::string> check_parameter_file(const std::string& filename);

} // namespace labelmesh
