// Edge-based triangles (2D) and tetrahedra (3D) on the adaptive octree: what mesh_simplices
// does when parameters.adaptivity.enabled is set.
#pragma once

#include "mesher/elements/simplex_builder.h"

namespace labelmesh {

template <int dim>
SimplexMesh<dim> mesh_simplices_adaptive(const LabelVolume<dim>& volume,
                                         const MeshingParameters& parameters, PhaseLog& log,
                                         SimplexBuildStatistics& statistics);

} // namespace labelmesh
