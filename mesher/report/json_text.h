// Hand-written JSON pieces for the commands' --json output: strings and numbers, locale-free.
#pragma once

#include <cmath>
#include <iomanip>
#include <locale>
#include <sstream>
#include <string>

namespace labelmesh {

// A JSON string literal; control characters are dropped.
inline std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\')
      out += '\\';
    if (static_cast<unsigned char>(c) < 0x20)
      continue;
    out += c;
  }
  return out + "\"";
}

// `digits` significant digits; null if not finite.
inline std::string json_number(double x, int digits = 10) {
  if (!std::isfinite(x))
    return "null";
  std::ostringstream s;
  s.imbue(std::locale::classic());
  s << std::setprecision(digits) << x;
  return s.str();
}

} // namespace labelmesh
