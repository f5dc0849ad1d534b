// VTK XML UnstructuredGrid (.vtu) output for ParaView and VisIt.
#pragma once

#include "mesher/elements/cube_mesh.h"
#include "mesher/elements/simplex_mesh.h"

#include <string>

namespace labelmesh {

// Writes the cells (VTK_TRIANGLE in 2D with z = 0, VTK_TETRA in 3D) with the cell data array
// MaterialID (Int32, the label values). The data is appended raw binary, about a third of the size
// of ASCII and much faster to read. Boundary facets are not written: VTU has no notion of them,
// and lower-dimensional cells would overlay the cell faces in every view.
template <int dim>
void write_vtu(const SimplexMesh<dim>& mesh, const std::string& filename);

// The same for quads (VTK_QUAD) and hexes (VTK_HEXAHEDRON), vertices in VTK's cyclic order.
template <int dim>
void write_vtu(const CubeMesh<dim>& mesh, const std::string& filename);

} // namespace labelmesh
