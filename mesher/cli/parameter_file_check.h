// A parameter file is checked before the parameter table reads it, so that a wrong file is
// refused in one line that names it: binary garbage is not echoed back, an INCLUDE of the file
// itself is named as such, and a directory is not read as an empty file.
#pragma once

#include <string>
#include <vector>

namespace labelmesh {

// Throws Error with one line if filename (or a file it INCLUDEs, followed as deal.II does,
// relative to the working directory) is missing, a directory, not text, larger than a parameter
// file can be, or includes itself. Returns every file read, filename first.
std::vector<std::string> check_parameter_file(const std::string& filename);

} // namespace labelmesh
