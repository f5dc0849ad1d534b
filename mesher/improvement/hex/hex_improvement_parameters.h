// Everything that steers the improvement of quad / hex meshes: pillowing, geometric flow and the
// Jacobian optimization with Ceres (parameters/*.prm "Hex improvement" in the CLI).
#pragma once

#include <functional>
#include <string>

namespace labelmesh {

struct HexImprovementParameters {
  // Pillowing (seed paper, 5.2, Fig. 12): a material region with a cell that has two faces on its
  // boundary, or a doublet, gets a sheet of new cells along its whole boundary (interfaces and
  // label surface; the sheet ends on the box faces).
  bool pillowing = true;
  // New sheet vertices start this fraction of the way from the boundary vertex towards the mean
  // of the centroids of the region's cells around it.
  double pillow_offset = 0.5;
  // Where a new cell stays inverted, the region's cells around its boundary vertices leave the
  // shrink set and the region is tried again, at most this many times (0: the region is skipped).
  unsigned int pillow_adjustments = 30;

  // Geometric flow: surface diffusion along the normal and tangential smoothing on interfaces and
  // boundaries, volume-weighted averaging inside. Every move is guarded (no inversion, and the
  // worst scaled Jacobian around the vertex does not drop below min(before, flow_quality_floor)).
  unsigned int flow_iterations = 8;
  double flow_normal_step = 0.25;    // fraction of the surface diffusion velocity per iteration
  double flow_tangential_step = 0.3; // fraction of the way to the surface neighbours' centroid
  double flow_interior_step = 0.5;   // fraction of the way to the volume-weighted average
  double flow_quality_floor = 0.3;

  // Jacobian optimization: cells whose smallest scaled Jacobian is below the target free their
  // vertices (surface vertices in their tangent plane, curve vertices along their curve, box face
  // vertices in their planes, corners fixed); Ceres minimizes per cell corner and centre
  // (target - scaled Jacobian)_+^2 + condition_weight^2 (1 - 1/condition)^2
  //   + oddy_weight^2 (oddy / (1 + oddy))^2, plus a small pull to the start position.
  bool optimization = true;
  double target_scaled_jacobian = 0.6;
  // Each round aims this far above the current worst cell (at most at the target), frees only the
  // cells below that, and keeps a patch's solution only if its worst cell got no worse.
  double target_step = 0.15;
  unsigned int optimization_rounds = 5;
  unsigned int max_solver_iterations = 20;
  double condition_weight = 0.02;
  double oddy_weight = 0.01;
  double displacement_weight = 0.02; // per leaf width of displacement
  // Then local passes: each vertex of a cell below local_threshold, worst cells first, optimized
  // alone over the cells around it (kept if their worst scaled Jacobian rises).
  unsigned int local_sweeps = 3;
  // Cycles of (global rounds, local passes); after the first, one global round per cycle.
  // Brodmann at 2 voxels, measured: 1 cycle 0.100 / 0.390 (min / p01), 2: 0.134 / 0.413, 4:
  // 0.134 / 0.418, cells below 0.5 18,043 / 13,268 / 12,434; each later cycle costs less.
  unsigned int optimization_cycles = 3;
  double local_threshold = 0.5;
  // In the local passes, where no move of a vertex raises its star's worst cell (worst at a
  // corner the vertex does not shape), move it to raise the star's other cells towards
  // target_scaled_jacobian, if the worst stays. Brodmann at 2 voxels, measured (min / p01, cells
  // below 0.5): without 0.143 / 0.426, 11,732; with 0.242 / 0.457, 6,817.
  bool shortfall_moves = true;
  // In the local passes, curve (triple line) and corner vertices may leave their curve, within
  // this many mean edge lengths of where the optimization found them (0: they move along their
  // curve only, corners not at all). Brodmann at 2 voxels: 547 -> 13 cells below 0.2 (measured).
  double max_feature_displacement = 0.3;
  // Free also the vertices of the cells around a bad cell's vertices (a larger patch).
  bool grow_patches = false;

  unsigned int threads = 1;
  // Where progress lines of a long run go (each step's quality, each optimization round and
  // local sweep); empty: nowhere.
  std::function<void(const std::string&)> progress;
};

} // namespace labelmesh
