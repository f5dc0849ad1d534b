// A slab of the uniform leaf lattice: the grid-point layers along the last axis (z in 3D, y in
// 2D) whose elements one rank (or one part of a serial run) makes. Meshing per rank cuts the
// lattice into slabs; each is meshed from its own layers plus a margin of layers on each side,
// so that the elements it owns are those of the whole lattice, vertex for vertex.
//
// Why a margin suffices: every element belongs to the edge unit of one grid point (its owner's
// layer), and what decides it (Hermite data, minimizers, the diagonal of its unit) reaches one
// leaf around that unit. Only the validity repair reaches further: a pulled minimizer can make
// its neighbours' elements too small, one leaf per repair round. A slab's margin is therefore
// large enough when the repair ends in fewer rounds than the margin has layers, less the two
// layers next to the slab's artificial ends (whose ghost cells are not the whole lattice's);
// margin_suffices says so, and a caller meshes again with a wider margin otherwise.
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/elements/simplex_mesh.h"
#include "mesher/volume/label_volume.h"

#include <cstdint>
#include <vector>

namespace labelmesh {

struct LatticeSlab {
  // Owned grid-point layers [begin, end) along the last axis, of n_layers in the whole lattice.
  std::size_t begin = 0, end = 0, n_layers = 0;
  // Layers meshed on each side beyond the owned ones (fewer at the lattice's ends).
  std::size_t margin = 4;
  // Layers on each side, within the margin, whose elements come along as well: the ghost
  // elements of a distributed mesh.
  std::size_t ghost_layers = 0;
};

// Whether the owned and ghost layers are exact: after r repair rounds, the r + 2 layers next to
// each artificial end of the margin may differ from the whole lattice's.
inline bool margin_suffices(const LatticeSlab& slab, unsigned int repair_rounds) {
  return std::size_t(repair_rounds) + 3 + slab.ghost_layers <= slab.margin;
}

// Index ranges of a list: [begin, end).
struct IndexRange {
  std::size_t begin = 0, end = 0;
  std::size_t size() const { return end - begin; }
};

// The elements of one slab and of its ghost layers. Vertices are numbered as in a mesh of their
// own, in the order of the whole lattice's mesh; vertex_ids gives each its number in the whole
// lattice (grid point p: p, leaf cell s: n_points + s, counting the ghost cells), the same in
// every slab that has it. Cells, boundary and interface facets appear in the order of the whole
// lattice's mesh: those of the lower ghost layers, the owned ones (the *_owned ranges), those of
// the upper ghost layers. Concatenating the owned ranges of the slabs in order gives the whole
// mesh's lists.
template <int dim>
struct SimplexSlabMesh {
  SimplexMesh<dim> mesh;
  std::vector<std::uint64_t> vertex_ids;
  IndexRange cells_owned, boundary_owned, interfaces_owned;
  unsigned int repair_rounds = 0;
};

// n_slabs slabs covering the leaf lattice of the parameters' size, balanced by the meshed
// voxels (labels the parameters select) between their layers; each slab has at least
// min_layers layers (two keep a slab's ghosts within its neighbours). The partition depends on
// the image and parameters only, never on who meshes it.
template <int dim>
std::vector<LatticeSlab>
partition_into_slabs(const LabelVolume<dim>& volume, const MeshingParameters& parameters,
                     std::size_t n_slabs, std::size_t min_layers = 1, std::size_t margin = 4);

// Per cell of the whole lattice's mesh, the slab that owns it, from the cells before each layer
// (SimplexBuildStatistics::cells_before_layer); slabs as partition_into_slabs gives them.
std::vector<std::uint32_t> slab_of_cells(const std::vector<LatticeSlab>& slabs,
                                         const std::vector<std::size_t>& cells_before_layer);

} // namespace labelmesh
