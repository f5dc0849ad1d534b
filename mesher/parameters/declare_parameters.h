// The .prm entries (and flags) of each parameter struct of the mesher, declared in the current
// subsection of a ParameterTable and bound to the struct's fields. The defaults are the structs'
// own. The CLI uses subsections "Input" (ReadOptions), "Mesh" (MeshingParameters),
// "Improvement" (TetImprovementParameters) and "Hex improvement" (HexImprovementParameters, flag
// prefix "hex-"); fem/ uses the same ones.
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/improvement/hex/hex_improvement_parameters.h"
#include "mesher/improvement/tet/tet_improvement_parameters.h"
#include "mesher/parameters/parameter_table.h"
#include "mesher/volume/read_label_volume.h"

namespace labelmesh {

// Spacing, Merge, Fraction sum tolerance.
void declare_parameters(ParameterTable& table, ReadOptions& options);
// Size, Labels, Mesh background, Background label, smoothing, QEF, validity, Threads (0: all
// cores).
void declare_parameters(ParameterTable& table, MeshingParameters& parameters);
void declare_parameters(ParameterTable& table, TetImprovementParameters& parameters);
void declare_parameters(ParameterTable& table, HexImprovementParameters& parameters);

// "1,2,5" -> labels; "" if fine, else what is wrong (for ParameterTable::add_parsed).
std::string parse_label_list(const std::string& text, std::vector<Label>& labels);

} // namespace labelmesh
