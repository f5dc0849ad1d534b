#include "mesher/parameters/size_function.h"

#include "mesher/core/types.h"

#include <muParser.h>

#include <cmath>
#include <memory>
#include <mutex>
#include <vector>

namespace labelmesh {

namespace {

// deal.II's rounding of conditions (mu_parser_internal.cc).
int round_half_away(double x) {
  return static_cast<int>(x + (x >= 0.0 ? 0.5 : -0.5));
}
double if_then_else(double c, double a, double b) {
  return round_half_away(c) != 0 ? a : b;
}
double logical_or(double a, double b) {
  return double(round_half_away(a) != 0 || round_half_away(b) != 0);
}
double logical_and(double a, double b) {
  return double(round_half_away(a) != 0 && round_half_away(b) != 0);
}
double integer_part(double x) {
  return double(round_half_away(x));
}
double ceiling(double x) {
  return std::ceil(x);
}
double floor_of(double x) {
  return std::floor(x);
}
double cotangent(double x) {
  return 1.0 / std::tan(x);
}
double cosecant(double x) {
  return 1.0 / std::sin(x);
}
double secant(double x) {
  return 1.0 / std::cos(x);
}
double natural_log(double x) {
  return std::log(x);
}
double power(double a, double b) {
  return std::pow(a, b);
}
double complementary_error(double x) {
  return std::erfc(x);
}

// One parser with its own variables (muparser binds them by address).
struct BoundParser {
  mu::Parser parser;
  double x = 0, y = 0, z = 0;

  explicit BoundParser(const std::string& expression) {
    parser.DefineConst("pi", M_PI);
    parser.DefineVar("x", &x);
    parser.DefineVar("y", &y);
    parser.DefineVar("z", &z);
    parser.DefineFun("if", if_then_else, true);
    parser.DefineOprt("|", logical_or, 1);
    parser.DefineOprt("&", logical_and, 2);
    parser.DefineFun("int", integer_part, true);
    parser.DefineFun("ceil", ceiling, true);
    parser.DefineFun("cot", cotangent, true);
    parser.DefineFun("csc", cosecant, true);
    parser.DefineFun("floor", floor_of, true);
    parser.DefineFun("sec", secant, true);
    parser.DefineFun("log", natural_log, true);
    parser.DefineFun("pow", power, true);
    parser.DefineFun("erfc", complementary_error, true);
    parser.SetExpr(expression);
  }
};

// deal.II lets a blank stand between a function's name and its '(': muparser does not.
std::string without_blanks_after_names(std::string text) {
  static const char* const names[] = {"if",    "int",  "ceil",  "cot",  "csc",  "floor", "sec",
                                      "log",   "pow",  "erfc",  "sin",  "cos",  "tan",   "asin",
                                      "acos",  "atan", "sinh",  "cosh", "tanh", "asinh", "acosh",
                                      "atanh", "log2", "log10", "ln",   "exp",  "sqrt",  "sign",
                                      "rint",  "abs",  "min",   "max",  "sum",  "avg"};
  for (const std::string name : names)
    for (std::size_t at = text.find(name); at != std::string::npos;
         at = text.find(name, at + name.size()))
      while (at + name.size() < text.size() &&
             (text[at + name.size()] == ' ' || text[at + name.size()] == '\t'))
        text.erase(at + name.size(), 1);
  return text;
}

// Parsers for the threads that evaluate at once: one is taken for each call and given back.
class ParserPool {
public:
  explicit ParserPool(std::string expression) : expression_(std::move(expression)) {
    free_.push_back(std::make_unique<BoundParser>(expression_));
  }

  double value(const std::array<double, 3>& x) {
    std::unique_ptr<BoundParser> p;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!free_.empty()) {
        p = std::move(free_.back());
        free_.pop_back();
      }
    }
    if (!p)
      p = std::make_unique<BoundParser>(expression_);
    p->x = x[0];
    p->y = x[1];
    p->z = x[2];
    const double h = p->parser.Eval();
    std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back(std::move(p));
    return h;
  }

private:
  std::string expression_;
  std::mutex mutex_;
  std::vector<std::unique_ptr<BoundParser>> free_;
};

} // namespace

SizeFunction parse_size_function(const std::string& text) {
  std::shared_ptr<ParserPool> pool;
  try {
    pool = std::make_shared<ParserPool>(without_blanks_after_names(text));
    pool->value({0, 0, 0}); // muparser compiles on the first evaluation: a typo fails here
  } catch (const mu::Parser::exception_type& e) {
    throw Error("cannot parse '" + text + "' (" + e.GetMsg() + ")");
  }
  return [pool](const std::array<double, 3>& x) { return pool->value(x); };
}

} // namespace labelmesh
