#include "mesher/volume/crop_volume.h"

#include "mesher/core/types.h"

#include <string>

namespace labelmesh {

template <int dim>
LabelVolume<dim> crop_volume(const LabelVolume<dim>& volume, const std::array<std::size_t, dim>& lo,
                             const std::array<std::size_t, dim>& hi) {
  LabelVolume<dim> out;
  Point<dim> lo_index;
  for (int d = 0; d < dim; ++d) {
    if (lo[d] >= hi[d] || hi[d] > volume.size[d])
      throw Error("crop box [" + std::to_string(lo[d]) + ", " + std::to_string(hi[d]) +
                  ") is empty or leaves the image (axis " + std::to_string(d) + " has " +
                  std::to_string(volume.size[d]) + " voxels)");
    out.size[d] = hi[d] - lo[d];
    lo_index[d] = double(lo[d]);
  }
  out.spacing = volume.spacing;
  out.direction = volume.direction;
  out.origin = volume.to_world(lo_index);
  out.fraction_labels = volume.fraction_labels;
  out.labels.resize(out.n_points());
  out.fractions.assign(volume.fractions.size(), std::vector<float>(out.n_points()));
  for (std::size_t p = 0; p < out.n_points(); ++p) {
    std::array<std::ptrdiff_t, dim> i;
    std::size_t rest = p;
    for (int d = 0; d < dim; ++d) {
      i[d] = std::ptrdiff_t(rest % out.size[d] + lo[d]);
      rest /= out.size[d];
    }
    const std::size_t q = volume.linear_index(i);
    out.labels[p] = volume.labels[q];
    for (std::size_t m = 0; m < volume.fractions.size(); ++m)
      out.fractions[m][p] = volume.fractions[m][q];
  }
  return out;
}

template LabelVolume<2> crop_volume<2>(const LabelVolume<2>&, const std::array<std::size_t, 2>&,
                                       const std::array<std::size_t, 2>&);
template LabelVolume<3> crop_volume<3>(const LabelVolume<3>&, const std::array<std::size_t, 3>&,
                                       const std::array<std::size_t, 3>&);

} // namespace labelmesh
