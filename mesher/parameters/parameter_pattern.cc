#include "mesher/parameters/parameter_pattern.h"

#include <sstream>

namespace labelmesh {

namespace {

// deal.II's rule: the stream reads a number and nothing but blanks follows.
template <class T>
bool read_number(const std::string& text, T& value) {
  std::istringstream in(text);
  if (!(in >> value))
    return false;
  std::string rest;
  in >> rest;
  return rest.empty();
}

} // namespace

ParameterPattern ParameterPattern::integer(int lower, int upper) {
  ParameterPattern p(Kind::integer);
  p.lower_ = lower;
  p.upper_ = upper;
  return p;
}

ParameterPattern ParameterPattern::real(double lower, double upper) {
  ParameterPattern p(Kind::real);
  p.lower_ = lower;
  p.upper_ = upper;
  return p;
}

ParameterPattern ParameterPattern::selection(const std::string& choices) {
  ParameterPattern p(Kind::selection);
  p.choices_ = choices;
  return p;
}

bool ParameterPattern::match(const std::string& text) const {
  switch (kind_) {
  case Kind::anything:
    return true;
  case Kind::boolean:
    return text == "true" || text == "false";
  case Kind::integer: {
    int value = 0;
    return read_number(text, value) && (lower_ > upper_ || (lower_ <= value && value <= upper_));
  }
  case Kind::real: {
    double value = 0;
    return read_number(text, value) && (lower_ > upper_ || (lower_ <= value && value <= upper_));
  }
  case Kind::selection: {
    std::istringstream choices(choices_);
    for (std::string choice; std::getline(choices, choice, '|');)
      if (choice == text)
        return true;
    return false;
  }
  }
  return false;
}

std::string ParameterPattern::description() const {
  std::ostringstream out;
  switch (kind_) {
  case Kind::anything:
    return "Anything";
  case Kind::boolean:
    return "Bool";
  case Kind::integer:
    if (lower_ > upper_)
      return "Integer";
    out << "Integer range " << int(lower_) << "..." << int(upper_) << " (inclusive)";
    return out.str();
  case Kind::real: {
    if (lower_ > upper_)
      return "Double";
    const auto bound = [](double x) {
      if (x == std::numeric_limits<double>::max())
        return std::string("MAX_DOUBLE");
      if (x == std::numeric_limits<double>::lowest())
        return std::string("-MAX_DOUBLE");
      return parameter_text::write(x);
    };
    return "Double " + bound(lower_) + "..." + bound(upper_) + " (inclusive)";
  }
  case Kind::selection:
    return "Selection " + choices_ + " ";
  }
  return "";
}

namespace parameter_text {

std::string write(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

std::string write(long long value) {
  return std::to_string(value);
}

double read_double(const std::string& text) {
  double value = 0;
  std::istringstream(text) >> value;
  return value;
}

long long read_integer(const std::string& text) {
  long long value = 0;
  std::istringstream(text) >> value;
  return value;
}

} // namespace parameter_text

} // namespace labelmesh
