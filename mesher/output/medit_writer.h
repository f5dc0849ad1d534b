// Medit .mesh output (MeshVersionFormatted 2), read by MMG, TetGen, FreeFem and meshio.
#pragma once

#include "mesher/elements/cube_mesh.h"
#include "mesher/elements/simplex_mesh.h"

#include <string>

namespace labelmesh {

// Vertices carry ref 0; cells (Triangles in 2D, Tetrahedra in 3D) carry ref = label value; boundary
// facets (Edges in 2D, Triangles in 3D) carry ref = boundary id. Indices are 1-based.
template <int dim>
void write_medit(const SimplexMesh<dim>& mesh, const std::string& filename);

// The same for Quadrilaterals (boundary Edges) and Hexahedra (boundary Quadrilaterals), vertices
// in Medit's order.
template <int dim>
void write_medit(const CubeMesh<dim>& mesh, const std::string& filename);

} // namespace labelmesh
