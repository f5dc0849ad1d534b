// Edge-based triangles (2D) and tetrahedra (3D) on the adaptive octree: what mesh_simplices
// does when parameters.adaptivity.enabled is set.
#pragma once

#include "mesher/elements/simplex_builder.h"
#include "mesher/octree/build_octree.h"

namespace labelmesh {

template <int dim>
SimplexMesh<dim> mesh_simplices_adaptive(const LabelVolume<dim>& volume,
                                         const MeshingParameters& parameters, PhaseLog& log,
                                         SimplexBuildStatistics& statistics);

// The same on a tree given by the caller: one of build_label_octree, refined further by marks
// (AdaptiveOctree::refine_marked, then balance), as a solution-adaptive loop does between two
// meshes of the same image. The tree must be 2:1 balanced (Error otherwise).
template <int dim>
SimplexMesh<dim> mesh_simplices_on_octree(const LabelVolume<dim>& volume,
                                          const MeshingParameters& parameters,
                                          const LabelOctree<dim>& octree, PhaseLog& log,
                                          SimplexBuildStatistics& statistics);

} // namespace labelmesh
