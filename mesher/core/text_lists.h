// The list texts of options and .prm entries: "1,2,5", "a.nii,b.nii", "A:B". Shared by the CLI's
// commands and the parameter table.
#pragma once

#include "mesher/core/types.h"

#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace labelmesh {

// text without the blanks (spaces, tabs, line ends) at its ends.
inline std::string trim_blanks(const std::string& text) {
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos)
    return "";
  return text.substr(first, text.find_last_not_of(" \t\r\n") - first + 1);
}

// text split at separator, each piece trimmed of blanks; empty pieces are dropped.
inline std::vector<std::string> split_list(const std::string& text, const char separator = ',') {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(text);
  while (std::getline(in, part, separator)) {
    part = trim_blanks(part);
    if (!part.empty())
      parts.push_back(part);
  }
  return parts;
}

// One label value: "" if text is an integer within Label's range (then label holds it), else
// what is wrong with it.
inline std::string parse_label(const std::string& text, Label& label) {
  try {
    std::size_t used = 0;
    const long long x = std::stoll(text, &used);
    if (used != text.size())
      return "'" + text + "' is not a label (an integer)";
    if (x < std::numeric_limits<Label>::min() || x > std::numeric_limits<Label>::max())
      return "label " + text + " is out of range";
    label = static_cast<Label>(x);
    return "";
  } catch (const std::exception&) {
    return "'" + text + "' is not a label (an integer)";
  }
}

} // namespace labelmesh
