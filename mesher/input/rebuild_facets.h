// The facets a mesh file does not store, derived from its cells: interface facets (no format
// stores them) and, for .vtu, the boundary facets. What a mesh read back needs before
// check_conformity() and compute_statistics() can be applied to it.
#pragma once

#include "mesher/elements/cube_mesh.h"
#include "mesher/elements/simplex_mesh.h"

namespace labelmesh {

// Replaces the interface facets by the faces shared by cells of two materials, each once, outward
// of the smaller label's cell. With boundary, also replaces the boundary facets by the faces of
// one cell (outward, boundary id label_surface_boundary_id: the file does not tell which are box
// faces); without, the listed boundary facets stay as they are, to be checked against the cells.
template <int dim>
void rebuild_facets(SimplexMesh<dim>& mesh, bool boundary);
template <int dim>
void rebuild_facets(CubeMesh<dim>& mesh, bool boundary);

} // namespace labelmesh
