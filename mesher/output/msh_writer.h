// Gmsh MSH 4.1 ASCII output, readable by gmsh and by deal.II's GridIn::read_msh(std::istream&).
#pragma once

#include "mesher/elements/cube_mesh.h"
#include "mesher/elements/simplex_mesh.h"

#include <string>

namespace labelmesh {

// One volume (3D) / surface (2D) entity per material and one surface (3D) / curve (2D) entity per
// boundary id. An entity's physical tag is its label value or boundary id, which deal.II turns into
// material_id / boundary_id. Gmsh physical tags must be positive, so label 0 and boundary id 0 get
// entities without a physical tag: deal.II gives such cells and faces id 0, which is exactly right,
// and gmsh keeps them when saving only with -save_all (Mesh.SaveAll). Throws Error for a negative
// label, which no physical tag can carry.
template <int dim>
void write_msh(const SimplexMesh<dim>& mesh, const std::string& filename);

// The same for quads (element type 3, boundary lines 1) and hexes (type 5, boundary quads 3),
// vertices in gmsh's order.
template <int dim>
void write_msh(const CubeMesh<dim>& mesh, const std::string& filename);

} // namespace labelmesh
