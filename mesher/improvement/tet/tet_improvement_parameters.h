// Everything that steers the tetrahedral mesh improvement (seed paper, section 5.1), with the
// defaults the CLI uses. Every step is on by default and can be switched off or tuned here.
#pragma once

namespace labelmesh {

struct TetImprovementParameters {
  // Edge contraction: the element with the worst edge ratio loses its shortest edge, until no
  // element's edge ratio exceeds the threshold or no contraction is allowed any more.
  bool edge_contraction = true;
  double edge_ratio_threshold = 8.5;
  unsigned int max_contraction_rounds = 30;

  // Geometric flow: surface diffusion (volume preserving) for interface and boundary vertices,
  // along their curve for vertices on non-manifold curves, volume-weighted averaging inside. The
  // first round smooths every vertex, later rounds only the neighbourhood of bad tets.
  bool geometric_flow = true;
  unsigned int flow_steps = 3;
  double flow_step_length = 0.2;  // normal bi-Laplacian step, dimensionless (umbrella weights)
  double tangential_weight = 0.5; // fraction of the step to the neighbours' centroid in the plane
  bool interior_smoothing = true;
  // Smoothing moves may not bring the worst incident tet below min(before, these): Liu-Joe
  // ratio and smallest dihedral angle (degrees). Interior vertices whose tets are all at least
  // this good are left where they are.
  double smoothing_quality_threshold = 0.4;
  double smoothing_dihedral_threshold = 30;

  // Sliver removal: local optimization of vertex positions (maximizing the smallest Liu-Joe
  // mean ratio of the incident tets) and flips inside one material (2-3 face flips and edge
  // removal, which includes 3-2 and 4-4), never across an interface.
  bool sliver_optimization = true;
  bool flips = true;
  double sliver_quality_threshold = 0.35; // tets below this Liu-Joe ratio are worked on
  double sliver_dihedral_threshold = 25;  // ... and tets with a smaller dihedral angle (degrees)
  unsigned int optimization_sweeps = 4;
  unsigned int max_flip_rounds = 6;

  // No vertex on an interface, a boundary or a curve moves farther than this from its input
  // position, in units of the length scale: interfaces stay where the image put them. 0.5 is
  // half a voxel at the voxel size; 0.4 left 2 tets of MNI152 at 2 voxels below 10 degrees
  // (worst 7.8 degrees, measured); 0.5 reaches 11.1 there.
  double max_feature_displacement = 0.5;
  // Corners (points where four or more materials meet, curve ends) stay where they are, except
  // those of elements still below the target floors after the other vertices' moves (below the
  // 1st-percentile target too while the percentile misses it): these may move in any direction
  // (in their box-face planes) by this much at most, in the same units. Where many labels meet,
  // such a tet may have no vertex that is free to move. 0: corners stay.
  double corner_displacement = 0.25;
  // Leaf width (world units) the mesh was made with; 0: estimated from the mean cell volume.
  double length_scale = 0;
  // Graded meshes: each vertex's cap is in units of its own elements (its mean edge length at
  // the start, never below length_scale), so coarse interfaces get the freedom fine ones have.
  bool local_feature_scale = false;

  // Alternate the steps until the targets hold or a round improves nothing.
  unsigned int max_rounds = 4;
  double target_min_dihedral = 10; // degrees
  double target_p01_dihedral = 25; // degrees, 1st percentile
  double target_min_liu_joe = 0.1;

  unsigned int threads = 1; // vertex moves and measurements; the result does not depend on it

  // Slabs of the leaf lattice (uniform leaves) the mesh is improved in: each slab on its own,
  // then a band around each cut (improve_in_slabs.h). The mesh depends on the number of slabs;
  // meshing per MPI rank (mesh_per_rank.h) with the same number gives the same cells on any
  // number of ranks up to it. 0: the whole mesh at once (per rank: one slab per rank). Read by
  // the pipeline and by meshing per rank; improve_tet_mesh itself improves what it is given.
  unsigned int slabs = 0;
};

} // namespace labelmesh
