// Point-based quadrilaterals (2D) and hexahedra (3D) from the leaf lattice (seed paper, 3.3,
// 4.3.2, 4.4.2).
//
// Every grid point of a meshed material is surrounded by 2^dim leaf cells; their minimizers, in
// the lexicographic order of the cells, are the vertices of one quad / hex tagged with the
// material of the grid point. The face between the elements of two neighbouring grid points is
// the quad (segment) of the 2^(dim-1) minimizers around the edge joining them, so elements of
// neighbouring points share it exactly: an interface where the materials differ, a boundary
// facet (label_surface_boundary_id) where one of them is not meshed. Grid points on the outside
// of the lattice use the ghost cells, whose minimizers are pinned to the box faces: their outer
// faces lie on the box (boundary ids 0 .. 2*dim-1).
//
// Validity: with every minimizer at its cell centre each element is an axis-aligned box. An
// element one of whose Jacobians at the corners, edge midpoints, face centres and centre (the
// points of cube_is_valid) falls below min_relative_volume times the Jacobian it has with all its
// minimizers at their centres pulls the minimizers that enter that Jacobian halfway back to their
// centres, repeatedly (LeafMinimizers). This terminates: at the
// centres the ratio is 1.
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/elements/cube_mesh.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/report/phase_log.h"
#include "mesher/volume/label_volume.h"

namespace labelmesh {

// Statistics as for simplices (the same struct, so that the report handles both).
template <int dim>
CubeMesh<dim> mesh_cubes(const LabelVolume<dim>& volume, const MeshingParameters& parameters,
                         PhaseLog* log = nullptr, SimplexBuildStatistics* statistics = nullptr);

inline HexMesh mesh_hexahedra(const LabelVolume<3>& volume, const MeshingParameters& parameters,
                              PhaseLog* log = nullptr,
                              SimplexBuildStatistics* statistics = nullptr) {
  return mesh_cubes<3>(volume, parameters, log, statistics);
}

inline QuadMesh mesh_quadrilaterals(const LabelVolume<2>& volume,
                                    const MeshingParameters& parameters, PhaseLog* log = nullptr,
                                    SimplexBuildStatistics* statistics = nullptr) {
  return mesh_cubes<2>(volume, parameters, log, statistics);
}

} // namespace labelmesh
