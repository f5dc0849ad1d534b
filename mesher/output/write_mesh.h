// Mesh output by file name extension: the one entry point the command-line tool uses.
#pragma once

#include "mesher/elements/cube_mesh.h"
#include "mesher/elements/simplex_mesh.h"

#include <string>

namespace labelmesh {

// Lower-case extension of filename including the dot (".vtu"), or "" if it has none. A bare
// extension is its own extension: file_extension(".MSH") is ".msh".
std::string file_extension(const std::string& filename);

// Whether write_mesh() can write this file name (or bare extension such as ".msh"), so an option
// can be checked before meshing rather than after. Extensions are matched case-insensitively.
bool is_supported_mesh_extension(const std::string& filename_or_extension);

// Writes .vtu (write_vtu), .msh (write_msh), .mesh (write_medit) or .inp (write_abaqus),
// atomically. Any other extension throws Error("unknown output format '<ext>' (use .vtu, .msh,
// .mesh or .inp)").
template <int dim>
void write_mesh(const SimplexMesh<dim>& mesh, const std::string& filename);

// The same for quad and hex meshes, in every format's own vertex order.
template <int dim>
void write_mesh(const CubeMesh<dim>& mesh, const std::string& filename);

} // namespace labelmesh
