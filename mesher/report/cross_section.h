// A picture of the mesh a person can check at a glance: the cut of the mesh by a plane through its
// middle (the whole mesh in 2D), every element coloured by its material, as a self-contained SVG.
#pragma once

#include "mesher/elements/simplex_mesh.h"

#include <string>

namespace labelmesh {

// axis: the normal of the cutting plane (3D only), at the middle of the mesh's bounding box. The
// same picture on any number of threads.
template <int dim>
void write_cross_section_svg(const SimplexMesh<dim>& mesh, const std::string& filename,
                             int axis = 2, unsigned int threads = 1);

} // namespace labelmesh
