// A size function h(x,y,z) given as text ("1 + 0.05*abs(x)"), evaluated with muparser in the
// dialect of deal.II's FunctionParser: the constant pi, and deal.II's functions if, int, ceil,
// floor, cot, csc, sec, log (natural), pow, erfc and operators | and &, next to muparser's own
// (sin, exp, sqrt, abs, min, max, ...). Safe to call from several threads at once.
#pragma once

#include <array>
#include <functional>
#include <string>

namespace labelmesh {

using SizeFunction = std::function<double(const std::array<double, 3>&)>;

// The function of text; throws Error "cannot parse 'TEXT' (muparser's reason)" if it does not
// parse or evaluate.
SizeFunction parse_size_function(const std::string& text);

} // namespace labelmesh
