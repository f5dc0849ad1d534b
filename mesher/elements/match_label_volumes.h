// Each material's measure brought to a target (its voxel volume) by small moves of the vertices
// on its interfaces, along their normals.
//
// Coarse leaves put flat facets through a curved interface: chords that cut off a sagitta of
// about h^2 / (8 R), always on the same side of a convex region, so the adaptive mesh of a
// cortex-like map loses or gains a fraction of a percent per region where the uniform mesh does
// not. The bias is removed where it arises: every vertex between exactly two materials (or one
// material and the unmeshed outside) moves along the gradient of its material's measure by
// s_p * h_v^2, with h_v its mean edge length and one scale s_p per pair of materials; the scales
// are the smallest (least squares in the moves) that make every material's measure its target,
// to first order. Junctions of three or more materials, the image box and grid points do not
// move. A move that would shrink an element below a quarter of its measure is halved, then
// dropped. A few rounds settle the linearisation.
#pragma once

#include "mesher/core/types.h"
#include "mesher/elements/simplex_mesh.h"

#include <map>

namespace labelmesh {

struct LabelVolumeMatching {
  unsigned int rounds = 0;
  std::size_t moved_vertices = 0; // in the last round
  // Largest |measure / target - 1| over the targeted materials, before and after.
  double largest_error_before = 0, largest_error_after = 0;
  // Largest move of a vertex relative to its mean edge length, over all rounds.
  double largest_relative_move = 0;
};

// targets: the measure each material should have (materials not in it keep theirs, and their
// interfaces with others do not move).
template <int dim>
LabelVolumeMatching match_label_volumes(SimplexMesh<dim>& mesh,
                                        const std::map<Label, double>& targets,
                                        unsigned int threads);

} // namespace labelmesh
