// The entries of a ParameterTable (mesher/parameters/parameter_table.h) declared in a deal.II
// ParameterHandler, in its current subsection: the same subsections, names, defaults,
// documentation and patterns, and an action that sets the table's fields. A deal.II program reads
// the mesher's entries next to its own from one .prm file this way. The table must outlive prm.
#pragma once

#include "mesher/parameters/parameter_table.h"

#include <deal.II/base/parameter_handler.h>

namespace labelmesh {

void declare_parameter_table(ParameterTable& table, dealii::ParameterHandler& prm);

// deal.II's pattern of the same values.
std::unique_ptr<dealii::Patterns::PatternBase> to_dealii_pattern(const ParameterPattern& pattern);

} // namespace labelmesh
