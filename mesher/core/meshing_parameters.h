// Everything that steers the mesher, with the defaults a user gets from the CLI.
// parameters/*.prm files set the same fields through the CLI (mesher/parameters/).
#pragma once

#include "mesher/core/types.h"

#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace labelmesh {

// A box of world coordinates (z ignored in 2D) in which leaves are at most `size` wide.
struct SizeBox {
  std::array<double, 3> lower{}, upper{};
  double size = 0;
};

// The adaptive octree (mesher/octree/adaptive_octree.h): leaves are as coarse as max_size allows
// and as fine as the smallest of the criteria asks for, each leaf's width the power of two of
// the finest width closest to it. All sizes are world units; 0 means the default.
struct AdaptivityParameters {
  bool enabled = false;
  double min_size = 0; // finest leaves; default the voxel size (smaller: below a voxel)
  // The leaf lattice, when finer than min_size: leaves the size criteria never ask for, which
  // callers refining the tree themselves (a solution-adaptive loop) may split down to. 0: min_size.
  double lattice_size = 0;
  double max_size = 0;       // coarsest leaves; default 16 voxels, capped by the image
  double interface_size = 0; // leaves holding two labels; default min_size
  // Leaves holding two labels whose interface is this flat (voxels: the largest distance of
  // the voxel faces between them from a plane) may be coarser than interface_size; 0: never.
  // Half a voxel is the staircase's own distance from the surface it samples.
  double interface_flatness = 0.5;
  // Interfaces moved along their normals, by offsets that scale with the square of the local
  // element size, until every material's volume is its voxel volume
  // (elements/match_label_volumes.h): coarse leaves on curved interfaces would otherwise bias
  // volumes. Label maps only.
  bool match_volumes = true;

  std::map<Label, double> size_per_label; // leaves holding the label
  std::vector<SizeBox> boxes;
  // The same rule for many boxes: the cells of an earlier mesh, each with its target size (from
  // --size-field, or from a solution-adaptive loop's error estimates).
  std::vector<SizeBox> size_field;
  std::string size_field_file; // where the CLI read size_field from (an input: never written)
  // A size h(x) at world points (z = 0 in 2D), evaluated at the corners and the centre of a
  // leaf; called concurrently. The CLI makes it from an expression (parse_size_function).
  std::function<double(const std::array<double, 3>&)> size_function;

  // Beyond 2:1 across faces, edges and corners: every leaf within `grading` of its own widths
  // of a finer leaf is at most one level coarser than it (1: plain 2:1 balance).
  unsigned int grading = 1;

  // Every face-connected piece of every label with at least this many voxels keeps a grid point
  // (so elements with its label): leaves around a piece no grid point samples are split until
  // one does, down to min_size. 0: no such refinement.
  std::size_t min_component_voxels = 1;
};

struct MeshingParameters {
  // Target edge length in world units; 0 means the voxel size. The octree leaf level is the
  // power of two of voxels closest to it.
  double size = 0;

  // Which labels become elements. Empty means all labels present, less the background unless
  // mesh_background is set. Labels not meshed still define interfaces: the mesh stops on them.
  std::set<Label> meshed_labels;
  bool mesh_background = false;
  Label background_label = 0;

  // Hermite normals (and, with smoothed_interface_positions, points) come from per-material
  // indicators smoothed with a binomial kernel of this many passes (each pass is [1 2 1]/4 per
  // axis, variance 1/2 voxel^2). For fractions the given channels are used as they are.
  unsigned int indicator_smoothing_passes = 1;
  // Where the interface crosses a material change edge of a label map: at the zero of the
  // smoothed indicator difference, or (default) at the edge midpoint. Smoothing moves interfaces
  // into thin and convex regions (a one-voxel sheet loses a third of its volume), while midpoints
  // keep each material's voxel volume; the smoothed normals make the surface smooth either way.
  // Soft segmentations always use the crossing of their two leading fractions.
  bool smoothed_interface_positions = false;

  // QEF: singular values below this fraction of the largest are truncated (Lindstrom).
  double qef_truncation = 0.1;
  // Minimizers stay this fraction of a cell width away from the cell faces.
  double cell_margin = 0.02;

  // A tetrahedron (triangle) must keep at least this fraction of the volume (area) it has when
  // all its minimizers sit at cell centres; minimizers of smaller ones are pulled back.
  double min_relative_volume = 0.02;

  // Hexahedra (quads): grid points are relabelled so that in every leaf block holding three or
  // more labels each material is one face-connected piece, not only a manifold boundary
  // (make_point_labels_manifold). A material touching itself at such a junction leaves convex
  // corners whose sheet cells stay below a scaled Jacobian of 0.58. False keeps those touches.
  bool one_piece_blocks = true;

  AdaptivityParameters adaptivity;

  unsigned int threads = 1;
  bool verbose = false;
};

} // namespace labelmesh
