// Edge-based triangles (2D) and tetrahedra (3D) from the leaf lattice (seed paper, 4.3.1, 4.4.1).
//
// Every leaf edge, whether it changes material or not, is surrounded by 2 (2D) or 4 (3D) leaf
// cells. Their minimizers form a segment or quadrilateral that, with each end point of the edge,
// bounds a triangle or a pyramid (split into two tetrahedra); each belongs to the material of its
// end point. Around the image, edges to the box faces are closed with ghost cells whose
// minimizers are pinned to the faces, so the boundary lies exactly on the box.
//
// Minimizers may make elements flat or inverted. With all minimizers at the cell centres every
// element is a regular piece of the voxel grid's dual, so a minimizer whose element gets too
// small (min_relative_volume) is pulled halfway back to its centre, repeatedly. This terminates:
// at the centre nothing is left to pull.
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/elements/lattice_slab.h"
#include "mesher/elements/match_label_volumes.h"
#include "mesher/elements/simplex_mesh.h"
#include "mesher/report/phase_log.h"
#include "mesher/volume/label_volume.h"

#include <functional>
#include <map>
#include <optional>

namespace labelmesh {

struct SimplexBuildStatistics {
  unsigned int leaf_level = 0;
  double leaf_size = 0; // leaf cell width in world units (geometric mean)
  std::size_t n_leaf_points = 0;
  std::size_t n_material_change_edges = 0;
  std::size_t n_boundary_cells = 0;     // cells with at least one material change edge
  std::size_t n_pulled_minimizers = 0;  // minimizers pulled towards their centres for validity
  std::size_t n_centred_minimizers = 0; // ... pulled all the way back
  unsigned int repair_rounds = 0;
  // Uniform leaves, the whole lattice: the cells come in the order of the grid-point layers
  // along the last axis, and the cells of layers [a, b) are [cells_before_layer[a],
  // cells_before_layer[b]) (n_layers + 1 entries; slab_of_cells in lattice_slab.h).
  std::vector<std::size_t> cells_before_layer;
  // Grid-point cells (hexes): points relabelled so no block folds a material's boundary, and the
  // folded blocks left.
  std::size_t n_relabelled_points = 0, n_folded_blocks = 0;
  std::vector<Label> meshed_labels;
  // Adaptive octree: leaves per level (level 0 the finest, of width leaf_size), the finest
  // level in voxels (negative below a voxel), and the ghost cells closing the box.
  std::vector<std::size_t> leaves_per_level;
  int finest_level = 0;
  std::size_t n_ghost_cells = 0;
  // Elements built on the minimal edges of each level (the edge's length), before improvement.
  std::vector<std::size_t> cells_per_level;
  // Label pieces the octree refined around to keep them, and pieces still lost (min_size).
  std::size_t n_components_refined = 0, n_components_lost = 0;
  // Adaptive label maps with match_volumes: how far interfaces moved to keep volumes.
  std::optional<LabelVolumeMatching> volume_matching;
};

template <int dim>
SimplexMesh<dim> mesh_simplices(const LabelVolume<dim>& volume, const MeshingParameters& parameters,
                                PhaseLog* log = nullptr,
                                SimplexBuildStatistics* statistics = nullptr);

inline TetMesh mesh_tetrahedra(const LabelVolume<3>& volume, const MeshingParameters& parameters,
                               PhaseLog* log = nullptr,
                               SimplexBuildStatistics* statistics = nullptr) {
  return mesh_simplices<3>(volume, parameters, log, statistics);
}

inline TriMesh mesh_triangles(const LabelVolume<2>& volume, const MeshingParameters& parameters,
                              PhaseLog* log = nullptr,
                              SimplexBuildStatistics* statistics = nullptr) {
  return mesh_simplices<2>(volume, parameters, log, statistics);
}

// Called by mesh_simplex_slab once the validity repair has ended, with its rounds, before the
// elements are emitted. false stops there: the result has repair_rounds and no elements (a margin
// too narrow for the rounds: mesh again with a wider one). Emitting reads none of the volume's
// voxels, so a caller that owns the volume may free them here, when the peak of the elements is
// still to come.
using AfterSlabRepair = std::function<bool(unsigned int repair_rounds)>;

// The elements one slab of the uniform leaf lattice owns (lattice_slab.h): those of
// mesh_simplices on the whole image, with their numbers in the whole lattice.
template <int dim>
SimplexSlabMesh<dim> mesh_simplex_slab(const LabelVolume<dim>& volume,
                                       const MeshingParameters& parameters, const LatticeSlab& slab,
                                       PhaseLog* log = nullptr,
                                       SimplexBuildStatistics* statistics = nullptr,
                                       const AfterSlabRepair& after_repair = {});

// The labels the parameters select from those present in the volume (sorted); throws Error if a
// requested label is absent or nothing is left to mesh.
template <int dim>
std::vector<Label> select_meshed_labels(const LabelVolume<dim>& volume,
                                        const MeshingParameters& parameters);
// The same from the volume's voxel counts (count_voxels), for callers that need those too.
std::vector<Label> select_meshed_labels(const std::map<Label, std::size_t>& voxel_counts,
                                        const MeshingParameters& parameters);

// Leaf level for a target size: the power of two of voxels closest to it.
template <int dim>
unsigned int leaf_level_for_size(const LabelVolume<dim>& volume, double size);

} // namespace labelmesh
