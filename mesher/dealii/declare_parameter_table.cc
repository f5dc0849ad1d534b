#include "mesher/dealii/declare_parameter_table.h"

#include <memory>

namespace labelmesh {

namespace {

void declare_section(ParameterTable& table, const ParameterTable::Section& section,
                     dealii::ParameterHandler& prm) {
  for (const std::size_t i : section.entries) {
    const ParameterTable::Entry& e = table.entries()[i];
    prm.declare_entry(e.name, e.default_text, *to_dealii_pattern(e.pattern), e.documentation);
    // deal.II runs an action once on the default when it is added: that is no setting.
    auto declaring = std::make_shared<bool>(true);
    prm.add_action(e.name, [&table, i, declaring](const std::string& value) {
      table.apply(i, value, !*declaring);
    });
    *declaring = false;
  }
  for (const auto& sub : section.subsections) {
    prm.enter_subsection(sub->name);
    declare_section(table, *sub, prm);
    prm.leave_subsection();
  }
}

} // namespace

std::unique_ptr<dealii::Patterns::PatternBase> to_dealii_pattern(const ParameterPattern& pattern) {
  using Kind = ParameterPattern::Kind;
  switch (pattern.kind()) {
  case Kind::anything:
    return std::make_unique<dealii::Patterns::Anything>();
  case Kind::boolean:
    return std::make_unique<dealii::Patterns::Bool>();
  case Kind::integer:
    return std::make_unique<dealii::Patterns::Integer>(int(pattern.lower()), int(pattern.upper()));
  case Kind::real:
    return std::make_unique<dealii::Patterns::Double>(pattern.lower(), pattern.upper());
  case Kind::selection:
    return std::make_unique<dealii::Patterns::Selection>(pattern.choices());
  }
  return std::make_unique<dealii::Patterns::Anything>();
}

void declare_parameter_table(ParameterTable& table, dealii::ParameterHandler& prm) {
  declare_section(table, table.root(), prm);
}

} // namespace labelmesh
