// Hand a labelmesh simplex mesh to deal.II and back. The only mesher header that includes
// deal.II: keep it out of the core library.
#pragma once

#include "mesher/elements/simplex_mesh.h"

#include <deal.II/grid/tria.h>

namespace labelmesh {

// Builds tria (cleared first) from mesh: triangles for dim 2, tetrahedra for dim 3, vertex i of
// the mesh is vertex i of tria and cell c is coarse cell c, in deal.II's reference vertex order
// (a positively oriented labelmesh cell maps as it is). material_id = the label value;
// boundary_id of each boundary face = mesh.boundary_ids of the facet with the same vertices.
// Throws Error for a label that is no deal.II material id, a cell with measure <= 0, a deal.II
// boundary face that is not in mesh.boundary_facets (the mesh is not closed) or a listed facet
// that is not a boundary face, and for inconsistent array sizes or vertex indices.
template <int dim>
void to_dealii(const SimplexMesh<dim>& mesh, dealii::Triangulation<dim>& tria);

// The active cells of tria as a SimplexMesh: used vertices (in index order), cells, material ids
// as labels, and every boundary face as an outward oriented facet ((opposite vertex, facet) is
// positively oriented: right-hand normal outward in 3D, the cell left of the edge in 2D) with its
// boundary id. Round trips to_dealii exactly for a mesh without unused vertices. Throws Error
// for a non-simplex cell.
template <int dim>
SimplexMesh<dim> from_dealii(const dealii::Triangulation<dim>& tria);

} // namespace labelmesh
