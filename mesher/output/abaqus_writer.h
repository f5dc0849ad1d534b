// Abaqus input file (.inp) output: the mesh part of a model, for Abaqus, CalculiX and meshio.
#pragma once

#include "mesher/elements/cube_mesh.h"
#include "mesher/elements/simplex_mesh.h"

#include <string>

namespace labelmesh {

// *NODE, then one *ELEMENT block per material (TYPE=C3D4 in 3D, CPS3 in 2D) whose ELSET=MAT_<label>
// holds that material's cells (a negative label -n is spelled MAT_Mn, as set names cannot hold
// '-'), an *ELSET ALL_CELLS of all of them, and per boundary id an element-based
// *SURFACE BOUNDARY_<id> listing (element, face) pairs. Node and element numbers are 1-based:
// vertex v is node v + 1 and cell c is element c + 1.
template <int dim>
void write_abaqus(const SimplexMesh<dim>& mesh, const std::string& filename);

// The same for CPS4 quads and C3D8 hexes, vertices in Abaqus' order, faces S1 .. S4 / S6.
template <int dim>
void write_abaqus(const CubeMesh<dim>& mesh, const std::string& filename);

} // namespace labelmesh
