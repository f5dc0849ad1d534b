// Hand a labelmesh simplex mesh to deal.II and back. The only mesher header that includes
// deal.II: keep it out of the core library.
#pragma once

#include "mesher/elements/cube_mesh.h"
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

// Builds tria (cleared first) from a quad (dim 2) or hex (dim 3) mesh: vertex i of the mesh is
// vertex i of tria; the cells, in deal.II's lexicographic order already, go through
// GridTools::consistently_order_cells (which turns cells so that every line has one orientation
// in all its cells, as deal.II's 2D and p4est need), so coarse cell c is mesh cell c but its local
// vertices may be rotated. material_id = the label value, boundary ids as for simplices. Works for
// parallel::distributed::Triangulation too (every rank passes the whole mesh); there, vertices
// where cells touch only at a point or along an edge (pinches, which p4est's 2:1 balance cannot
// handle) are split first: their copies are appended after the mesh's vertices
// (split_pinched_vertices in mesher/elements/hex_pinches.h). With
// check_for_distorted_cells set in tria, deal.II itself checks every corner Jacobian. Throws Error
// for a label that is no material id, a cell that is not cube_is_valid (det J <= 0 at a corner,
// edge midpoint, face centre or the centre, so one global refinement keeps every child valid), an
// open mesh,
// inconsistent sizes, or anything deal.II rejects.
template <int dim>
void to_dealii(const CubeMesh<dim>& mesh, dealii::Triangulation<dim>& tria);

// The active cells of tria (quads or hexes) as a CubeMesh, as from_dealii does for simplices:
// used vertices in index order, cells in deal.II's vertex order, material ids as labels, every
// boundary face as an outward facet with its boundary id. Throws Error for other cell kinds.
template <int dim>
CubeMesh<dim> cube_mesh_from_dealii(const dealii::Triangulation<dim>& tria);

} // namespace labelmesh
