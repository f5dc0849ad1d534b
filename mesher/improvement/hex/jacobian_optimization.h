// Jacobian optimization of quad / hex meshes with Ceres (seed paper, 5.2: "optimization
// techniques" after pillowing and geometric flow).
//
// Each round takes the cells whose smallest scaled Jacobian is below the target and frees their
// vertices (with grow_patches also those of the cells around them): interior vertices in all
// directions, surface vertices (interfaces, label surface, box faces) in their tangent plane, curve
// vertices along their curve, box face vertices within their face planes; corners stay. Ceres
// (Levenberg-Marquardt, conjugate gradients on the normal equations) minimizes, over every cell
// touching a free vertex and at its 2^dim corners and centre,
//   (target - scaled Jacobian)_+^2 + condition_weight^2 (1 - 1/condition)^2
//     + oddy_weight^2 (oddy / (1 + oddy))^2,
// plus displacement_weight^2 |x - x_start|^2 / h^2 per free vertex (h the mean edge length), which
// raises the worst scaled Jacobians first and improves condition number and Oddy metric around
// them; each round's target lies target_step above the current worst cell. A patch (free
// vertices joined through cells) takes the whole step, or else the largest of its halves down to
// 1/8, if no cell of it becomes invalid (cube_is_valid: det J at the corners, edge midpoints, face
// centres and the centre), worse than before, or (if it was above the target) below the target;
// otherwise every such cell puts its free vertices back, repeatedly, so no cell becomes invalid
// and no patch's worst scaled Jacobian drops. (The residuals use the corners and the centre only.)
// Tangent planes and curve directions are renewed every round.
//
// The sum over many cells leaves single bad cells behind (a boundary quad with an angle near 180
// degrees), so local passes follow (local_sweeps, at most): the vertices that shape a corner or
// centre below local_threshold, worst cells first, each optimized alone over the cells around it
// with the same residuals (Ceres, dim unknowns, target a step above that star's worst cell); a
// move is kept, or halved down to 1/8, only if every cell stays valid and the star's worst scaled
// Jacobian rises. Where it cannot rise (the star is worst at a corner the vertex does not
// shape), a shortfall move may raise the star's other cells: Ceres aims at the target, and the
// move is kept if the star's worst stays and its sum of (target - scaled Jacobian)_+^2 drops
// (shortfall_moves). optimization_cycles repeats the two: one more global round (the cells near the
// worst: small patches moved jointly) and local passes again. In these passes curve and corner
// vertices are not held on their curve: they move in all directions (box planes kept) within
// max_feature_displacement mean edge lengths of their place at the start. The staircase curves of a
// label map are no truer than that, and the worst cells sit at triple lines, where a move along the
// curve cannot open a flat angle of a boundary quad. Vertices sharing no cell move in parallel (a
// fixed colouring: the result does not depend on the thread count); a refused vertex is tried again
// only after its star changed.
#pragma once

#include "mesher/elements/cube_mesh.h"
#include "mesher/improvement/hex/hex_improvement_parameters.h"

namespace labelmesh::hex {

struct OptimizationStatistics {
  unsigned int rounds = 0;
  std::size_t free_vertices = 0;  // summed over rounds
  std::size_t residual_cells = 0; // summed over rounds
  // Patches that kept all of the solution, kept part of it, or put all their vertices back.
  std::size_t patches_kept = 0, patches_reduced = 0, patches_reverted = 0;
  // Local passes: vertices moved alone over their star, and the passes made.
  std::size_t local_moves = 0;
  unsigned int local_sweeps = 0;
  unsigned int cycles = 0; // of global rounds and local passes
};

template <int dim>
OptimizationStatistics optimize_jacobians(CubeMesh<dim>& mesh,
                                          const HexImprovementParameters& parameters);

} // namespace labelmesh::hex
