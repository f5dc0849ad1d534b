// What values a parameter entry takes: the few kinds of deal.II's Patterns the mesher's entries
// use (Anything, Bool, Integer, Double, Selection), with the same matching rules and the same
// descriptions, so that a .prm file means the same to labelmesh as to deal.II's ParameterHandler
// (mesher/dealii/declare_parameter_table.h hands them on) without labelmesh loading deal.II.
#pragma once

#include <algorithm>
#include <limits>
#include <string>
#include <type_traits>

namespace labelmesh {

class ParameterPattern {
public:
  enum class Kind { anything, boolean, integer, real, selection };

  static ParameterPattern anything() { return ParameterPattern(Kind::anything); }
  // "true" or "false".
  static ParameterPattern boolean() { return ParameterPattern(Kind::boolean); }
  // An int in [lower, upper]; lower > upper: any int.
  static ParameterPattern integer(int lower = std::numeric_limits<int>::min(),
                                  int upper = std::numeric_limits<int>::max());
  // A double in [lower, upper]; lower > upper: any double.
  static ParameterPattern real(double lower = std::numeric_limits<double>::lowest(),
                               double upper = std::numeric_limits<double>::max());
  // One of the '|'-separated choices ("auto|tet|hex").
  static ParameterPattern selection(const std::string& choices);

  Kind kind() const { return kind_; }
  double lower() const { return lower_; }
  double upper() const { return upper_; }
  const std::string& choices() const { return choices_; }

  bool match(const std::string& text) const;
  // deal.II's text description without its brackets: "Double 0...MAX_DOUBLE (inclusive)".
  std::string description() const;

private:
  explicit ParameterPattern(Kind kind) : kind_(kind) {}

  Kind kind_;
  double lower_ = 0, upper_ = 0;
  std::string choices_;
};

// The pattern, text and value of a field type, as deal.II's Patterns::Tools::Convert: numbers
// written with the stream defaults, Booleans as true / false.
template <class T, class Enable = void>
struct ParameterValue;

template <>
struct ParameterValue<bool> {
  static ParameterPattern pattern() { return ParameterPattern::boolean(); }
  static std::string to_string(bool value) { return value ? "true" : "false"; }
  static bool to_value(const std::string& text) { return text == "true"; }
};

template <>
struct ParameterValue<std::string> {
  static ParameterPattern pattern() { return ParameterPattern::anything(); }
  static std::string to_string(const std::string& value) { return value; }
  static std::string to_value(const std::string& text) { return text; }
};

// Numbers to and from .prm text, with the stream defaults (as deal.II).
namespace parameter_text {
std::string write(double value);
std::string write(long long value);
double read_double(const std::string& text);
long long read_integer(const std::string& text);
} // namespace parameter_text

template <class T>
struct ParameterValue<T, std::enable_if_t<std::is_integral_v<T> && !std::is_same_v<T, bool>>> {
  static ParameterPattern pattern() {
    // Integer patterns hold ints: an unsigned field takes 0 .. INT_MAX.
    return ParameterPattern::integer(
        std::is_signed_v<T> ? int(std::max<long long>(std::numeric_limits<T>::lowest(),
                                                      std::numeric_limits<int>::min()))
                            : 0,
        int(std::min<long long>(std::numeric_limits<T>::max(), std::numeric_limits<int>::max())));
  }
  static std::string to_string(T value) {
    return parameter_text::write(static_cast<long long>(value));
  }
  static T to_value(const std::string& text) {
    return static_cast<T>(parameter_text::read_integer(text));
  }
};

template <class T>
struct ParameterValue<T, std::enable_if_t<std::is_floating_point_v<T>>> {
  static ParameterPattern pattern() {
    return ParameterPattern::real(std::numeric_limits<T>::lowest(), std::numeric_limits<T>::max());
  }
  static std::string to_string(T value) {
    return parameter_text::write(static_cast<double>(value));
  }
  static T to_value(const std::string& text) {
    return static_cast<T>(parameter_text::read_double(text));
  }
};

} // namespace labelmesh
