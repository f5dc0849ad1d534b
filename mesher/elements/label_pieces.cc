#include "mesher/elements/label_pieces.h"

#include "mesher/core/parallel.h"
#include "mesher/volume/label_components.h"

#include <algorithm>
#include <cmath>
#include <set>

namespace labelmesh {

template <int dim>
std::map<Label, LabelPieces>
count_label_pieces(const LabelVolume<dim>& volume, const SimplexMesh<dim>& mesh,
                   const std::vector<Label>& labels, std::size_t min_voxels, unsigned int threads) {
  const VoxelComponents pieces = voxel_components(volume, threads);
  std::vector<char> kept(pieces.label.size(), 0);
  const Matrix<dim> to_index = volume.direction.inverse();
  parallel_for_chunks(mesh.n_cells(), threads, [&](std::size_t begin, std::size_t end, unsigned) {
    for (std::size_t c = begin; c < end; ++c) {
      Point<dim> centroid = Point<dim>::Zero();
      for (const auto v : mesh.cells[c])
        centroid += mesh.vertices[v];
      centroid /= double(dim + 1);
      const Point<dim> index = to_index * (centroid - volume.origin);
      std::array<std::ptrdiff_t, dim> voxel;
      for (int d = 0; d < dim; ++d)
        voxel[d] = std::clamp<std::ptrdiff_t>(std::llround(index[d] / volume.spacing[d]), 0,
                                              std::ptrdiff_t(volume.size[d]) - 1);
      const std::uint32_t piece = pieces.of_voxel[volume.linear_index(voxel)];
      if (pieces.label[piece] == mesh.materials[c])
        store_mark(kept[piece], char(1));
    }
  });
  const std::set<Label> meshed(labels.begin(), labels.end());
  std::map<Label, LabelPieces> result;
  for (const Label l : meshed)
    result[l];
  for (std::size_t p = 0; p < pieces.label.size(); ++p)
    if (pieces.n_voxels[p] >= min_voxels && meshed.count(pieces.label[p])) {
      LabelPieces& r = result[pieces.label[p]];
      ++r.in_image;
      r.in_mesh += kept[p];
    }
  return result;
}

template std::map<Label, LabelPieces> count_label_pieces(const LabelVolume<2>&,
                                                         const SimplexMesh<2>&,
                                                         const std::vector<Label>&, std::size_t,
                                                         unsigned int);
template std::map<Label, LabelPieces> count_label_pieces(const LabelVolume<3>&,
                                                         const SimplexMesh<3>&,
                                                         const std::vector<Label>&, std::size_t,
                                                         unsigned int);

} // namespace labelmesh
