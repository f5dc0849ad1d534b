// Which face-connected pieces of the image's labels a mesh keeps: a piece is kept if a cell of
// its label has its centroid nearest to one of the piece's voxels. What the adaptive octree's
// piece guarantee (--min-component-voxels) promises, checked after the fact, per label.
#pragma once

#include "mesher/elements/simplex_mesh.h"
#include "mesher/volume/label_volume.h"

#include <map>
#include <vector>

namespace labelmesh {

struct LabelPieces {
  std::size_t in_image = 0; // pieces of at least min_voxels voxels
  std::size_t in_mesh = 0;  // ... of those, the ones the mesh keeps
};

// Per label of `labels` (those meant to be meshed: SimplexBuildStatistics::meshed_labels). The
// cells are looked up on `threads` threads.
template <int dim>
std::map<Label, LabelPieces>
count_label_pieces(const LabelVolume<dim>& volume, const SimplexMesh<dim>& mesh,
                   const std::vector<Label>& labels, std::size_t min_voxels = 1,
                   unsigned int threads = 1);

} // namespace labelmesh
