#include "fem/parameters.h"

#include <deal.II/base/function_parser.h>
#include <deal.II/base/mpi.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_iterator.h>
#include <deal.II/lac/vector.h>

#include <cctype>
#include <cmath>
#include <fstream>
#include <sstream>

namespace labelmesh::fem {

namespace {

std::string trim(const std::string& s) {
  std::size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a])))
    ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1])))
    --b;
  return s.substr(a, b - a);
}

// "key: rest" at the first top-level ':' (a ':' cannot occur in a muparser expression but in
// the ternary operator "a ? b : c", which stays inside its entry after the first ':').
std::pair<std::string, std::string> split_key(const std::string& entry, const std::string& name) {
  const auto colon = entry.find(':');
  if (colon == std::string::npos)
    throw Error(name + ": entry '" + entry + "' is not of the form 'id: value'");
  return {trim(entry.substr(0, colon)), trim(entry.substr(colon + 1))};
}

unsigned long parse_id(const std::string& key, const std::string& name, unsigned long max) {
  std::size_t used = 0;
  unsigned long value = 0;
  try {
    if (!key.empty() && key[0] != '-')
      value = std::stoul(key, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (key.empty() || used != key.size() || value > max)
    throw Error(name + ": '" + key + "' is no valid id (0.." + std::to_string(max) + ")");
  return value;
}

double parse_double(const std::string& text, const std::string& name) {
  std::size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (text.empty() || used != text.size() || !std::isfinite(value))
    throw Error(name + ": '" + text + "' is not a number");
  return value;
}

// deal.II exceptions carry a page of context; the user needs the "Additional information".
std::string one_line(const std::string& what) {
  std::string text = what;
  const auto info = text.find("Additional information:");
  if (info != std::string::npos)
    text = text.substr(info + std::string("Additional information:").size());
  for (const char* stop : {"Stacktrace:", "#0 "})
    if (const auto end = text.find(stop); end != std::string::npos)
      text = text.substr(0, end);
  std::string out;
  for (const char c : text)
    if (std::isspace(static_cast<unsigned char>(c))) {
      if (!out.empty() && out.back() != ' ')
        out += ' ';
    } else
      out += c;
  return trim(out);
}

std::string join(const std::vector<std::string>& pieces) {
  std::string out;
  for (const auto& p : pieces)
    out += (out.empty() ? "" : ", ") + p;
  return out;
}

} // namespace

std::vector<std::string> split_top_level(const std::string& text, const char separator) {
  std::vector<std::string> pieces;
  std::string current;
  int depth = 0;
  for (const char c : text) {
    if (c == '(')
      ++depth;
    else if (c == ')')
      --depth;
    if (c == separator && depth == 0) {
      pieces.push_back(trim(current));
      current.clear();
    } else
      current += c;
  }
  pieces.push_back(trim(current));
  std::vector<std::string> result;
  for (auto& p : pieces)
    if (!p.empty())
      result.push_back(std::move(p));
  return result;
}

MaterialTable::MaterialTable(std::string name, std::map<dealii::types::material_id, double> values,
                             std::optional<double> fallback)
    : name_(std::move(name)), values_(std::move(values)), fallback_(fallback) {}

MaterialTable MaterialTable::parse(const std::string& name, const std::string& text) {
  MaterialTable table(name, {});
  for (const std::string& entry : split_top_level(text, ',')) {
    const auto [key, value] = split_key(entry, name);
    const double v = parse_double(value, name + " of label " + key);
    if (key == "*") {
      if (table.fallback_)
        throw Error(name + ": '*' is given twice");
      table.fallback_ = v;
    } else {
      const auto id =
          dealii::types::material_id(parse_id(key, name, dealii::numbers::invalid_material_id - 1));
      if (!table.values_.emplace(id, v).second)
        throw Error(name + ": label " + key + " is given twice");
    }
  }
  return table;
}

bool MaterialTable::has(const dealii::types::material_id id) const {
  return fallback_ || values_.count(id) > 0;
}

double MaterialTable::operator()(const dealii::types::material_id id) const {
  const auto it = values_.find(id);
  if (it != values_.end())
    return it->second;
  if (fallback_)
    return *fallback_;
  throw Error("no " + name_ + " for label " + std::to_string(id) + " of the mesh (add '" +
              std::to_string(id) + ": value' or '*: value' to '" + name_ + "')");
}

template <int dim>
void MaterialTable::check_covers(const dealii::Triangulation<dim>& tria) const {
  std::set<dealii::types::material_id> ids;
  for (const auto& cell : tria.active_cell_iterators())
    if (cell->is_locally_owned())
      ids.insert(cell->material_id());
  ids = dealii::Utilities::MPI::compute_set_union(ids, tria.get_communicator());
  for (const auto id : ids)
    (void)(*this)(id);
}

dealii::ComponentMask BoundaryExpression::mask() const {
  std::vector<bool> set(expressions.size());
  for (std::size_t c = 0; c < expressions.size(); ++c)
    set[c] = expressions[c] != "*";
  return dealii::ComponentMask(set);
}

std::map<dealii::types::boundary_id, BoundaryExpression>
parse_boundary_data(const std::string& name, const std::string& text,
                    const unsigned int n_components) {
  std::map<dealii::types::boundary_id, BoundaryExpression> data;
  for (const std::string& entry : split_top_level(text, ';')) {
    const auto [key, value] = split_key(entry, name);
    const auto id = dealii::types::boundary_id(
        parse_id(key, name, dealii::numbers::internal_face_boundary_id - 1));
    BoundaryExpression b;
    b.expressions = split_top_level(value, ',');
    if (b.expressions.size() != n_components)
      throw Error(name + ": boundary id " + key + " has " + std::to_string(b.expressions.size()) +
                  " expressions, expected " + std::to_string(n_components) +
                  (n_components > 1 ? " (one per component, '*' for a free one)" : ""));
    if (!data.emplace(id, b).second)
      throw Error(name + ": boundary id " + key + " is given twice");
    // Compile once here so that a typo fails at parse time, with the entry's name.
    make_function<3>(b.expressions, name + " on boundary id " + key);
  }
  return data;
}

template <int dim>
std::shared_ptr<dealii::Function<dim>> make_function(const std::vector<std::string>& expressions,
                                                     const std::string& name) {
  std::vector<std::string> e = expressions;
  for (auto& x : e)
    if (x == "*")
      x = "0";
  auto f = std::make_shared<dealii::FunctionParser<dim>>(e.size());
  const std::string variables = dim == 1 ? "x" : (dim == 2 ? "x,y" : "x,y,z");
  try {
    f->initialize(variables, e, {{"pi", M_PI}});
    // muparser compiles lazily: evaluate once so that bad syntax fails here.
    dealii::Vector<double> value(e.size());
    f->vector_value(dealii::Point<dim>(), value);
  } catch (const std::exception& ex) {
    throw Error(name + ": cannot parse '" + join(expressions) + "' (" + one_line(ex.what()) + ")");
  }
  return f;
}

template <int dim>
std::shared_ptr<dealii::Function<dim>> make_function(const std::string& comma_separated,
                                                     const unsigned int n_components,
                                                     const std::string& name) {
  const auto e = split_top_level(comma_separated, ',');
  if (e.size() != n_components)
    throw Error(name + ": '" + comma_separated + "' has " + std::to_string(e.size()) +
                " components, expected " + std::to_string(n_components));
  return make_function<dim>(e, name);
}

template <int dim>
void check_boundary_ids(const dealii::Triangulation<dim>& tria,
                        const std::set<dealii::types::boundary_id>& ids, const std::string& name) {
  std::set<dealii::types::boundary_id> present;
  for (const auto& cell : tria.active_cell_iterators())
    if (cell->is_locally_owned())
      for (const auto& face : cell->face_iterators())
        if (face->at_boundary())
          present.insert(face->boundary_id());
  present = dealii::Utilities::MPI::compute_set_union(present, tria.get_communicator());
  for (const auto id : ids)
    if (present.count(id) == 0) {
      std::string list;
      for (const auto p : present)
        list += (list.empty() ? "" : ",") + std::to_string(p);
      throw Error(name + ": boundary id " + std::to_string(id) +
                  " is not on the mesh (its boundary ids: " + list + ")");
    }
}

void SolverSettings::declare_parameters(dealii::ParameterHandler& prm) {
  using dealii::Patterns::Bool;
  using dealii::Patterns::Double;
  using dealii::Patterns::Integer;
  using dealii::Patterns::Selection;
  prm.enter_subsection("Solver");
  prm.declare_entry("Method", "cg-amg", Selection("cg-amg|mumps"),
                    "cg-amg: CG with hypre BoomerAMG; mumps: sparse direct");
  prm.declare_entry("Tolerance", "1e-10", Double(0),
                    "CG stops at ||b - A x|| <= Tolerance * ||b||");
  prm.declare_entry("Maximum iterations", "2000", Integer(1), "CG iteration limit");
  prm.declare_entry("AMG strong threshold", "0.5", Double(0, 1),
                    "BoomerAMG strong threshold (0.25 for 2D, about 0.5 for 3D)");
  prm.declare_entry("Verbose", "false", Bool(), "Print solver details");
  prm.leave_subsection();
}

void SolverSettings::parse_parameters(dealii::ParameterHandler& prm) {
  prm.enter_subsection("Solver");
  kind = prm.get("Method") == "mumps" ? SolverKind::mumps : SolverKind::cg_amg;
  tolerance = prm.get_double("Tolerance");
  max_iterations = prm.get_integer("Maximum iterations");
  amg_strong_threshold = prm.get_double("AMG strong threshold");
  verbose = prm.get_bool("Verbose");
  prm.leave_subsection();
}

void parse_parameter_file(dealii::ParameterHandler& prm, const std::string& filename) {
  std::ifstream in(filename);
  if (!in)
    throw Error("cannot read parameter file '" + filename + "'");
  try {
    prm.parse_input(in, filename);
  } catch (const std::exception& e) {
    throw Error("parameter file '" + filename + "': " + one_line(e.what()));
  }
}

void parse_parameter_string(dealii::ParameterHandler& prm, const std::string& text) {
  try {
    prm.parse_input_from_string(text);
  } catch (const std::exception& e) {
    throw Error("parameters: " + one_line(e.what()));
  }
}

template void MaterialTable::check_covers<2>(const dealii::Triangulation<2>&) const;
template void MaterialTable::check_covers<3>(const dealii::Triangulation<3>&) const;
template std::shared_ptr<dealii::Function<2>> make_function<2>(const std::vector<std::string>&,
                                                               const std::string&);
template std::shared_ptr<dealii::Function<3>> make_function<3>(const std::vector<std::string>&,
                                                               const std::string&);
template std::shared_ptr<dealii::Function<2>> make_function<2>(const std::string&, unsigned int,
                                                               const std::string&);
template std::shared_ptr<dealii::Function<3>> make_function<3>(const std::string&, unsigned int,
                                                               const std::string&);
template void check_boundary_ids<2>(const dealii::Triangulation<2>&,
                                    const std::set<dealii::types::boundary_id>&,
                                    const std::string&);
template void check_boundary_ids<3>(const dealii::Triangulation<3>&,
                                    const std::set<dealii::types::boundary_id>&,
                                    const std::string&);

} // namespace labelmesh::fem
