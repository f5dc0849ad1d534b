// A segmented image on a regular grid: one label per voxel, optionally per-material fractions.
//
// Grid points are voxel centres. Index (i,j,k) sits at physical position
//   origin + direction * diag(spacing) * (i,j,k),
// which is ITK's convention (for NIfTI that means LPS coordinates in mm). The image box, whose
// faces the mesh boundary lies on, reaches half a voxel beyond the outermost centres.
#pragma once

#include "mesher/core/parallel.h"
#include "mesher/core/types.h"

#include <cstddef>
#include <map>
#include <vector>

namespace labelmesh {

template <int dim>
struct LabelVolume {
  std::array<std::size_t, dim> size{};             // grid points per axis
  std::array<double, dim> spacing{};               // voxel size per axis (world units)
  Point<dim> origin = Point<dim>::Zero();          // world position of grid point 0
  Matrix<dim> direction = Matrix<dim>::Identity(); // columns: world direction of each index axis

  std::vector<Label> labels; // x fastest, then y, then z

  // Soft segmentation (optional): fractions[m][p] is the volume fraction (or probability) of
  // material fraction_labels[m] at grid point p. When present, labels[p] is the argmax.
  std::vector<Label> fraction_labels;
  std::vector<std::vector<float>> fractions;

  std::size_t n_points() const {
    std::size_t n = 1;
    for (int d = 0; d < dim; ++d)
      n *= size[d];
    return n;
  }

  std::size_t linear_index(const std::array<std::ptrdiff_t, dim>& i) const {
    std::size_t index = 0;
    for (int d = dim - 1; d >= 0; --d)
      index = index * size[d] + static_cast<std::size_t>(i[d]);
    return index;
  }

  Label operator()(const std::array<std::ptrdiff_t, dim>& i) const {
    return labels[linear_index(i)];
  }

  bool has_fractions() const { return !fractions.empty(); }

  // World position of a point given in (fractional) index coordinates.
  Point<dim> to_world(const Point<dim>& index_coordinates) const {
    Point<dim> scaled;
    for (int d = 0; d < dim; ++d)
      scaled[d] = index_coordinates[d] * spacing[d];
    return origin + direction * scaled;
  }
};

// Voxel count of every label in the volume, on fixed blocks of voxels merged in block order.
template <int dim>
std::map<Label, std::size_t> count_voxels(const LabelVolume<dim>& volume,
                                          const unsigned int threads = 1) {
  constexpr std::size_t voxels_per_block = std::size_t(1) << 20;
  const std::size_t n = volume.labels.size();
  std::vector<std::map<Label, std::size_t>> per_block(number_of_blocks(n, voxels_per_block));
  parallel_for_blocks(
      n, voxels_per_block, threads,
      [&](const std::size_t b, const std::size_t begin, const std::size_t end, unsigned int) {
        // Neighbouring voxels mostly share a label: the map is consulted only
        // where it changes.
        auto& counts = per_block[b];
        Label last = 0;
        std::size_t* slot = nullptr;
        for (std::size_t v = begin; v < end; ++v) {
          const Label l = volume.labels[v];
          if (!slot || l != last) {
            slot = &counts[l];
            last = l;
          }
          ++*slot;
        }
      });
  std::map<Label, std::size_t> counts;
  for (const auto& block : per_block)
    for (const auto& [label, count] : block)
      counts[label] += count;
  return counts;
}

} // namespace labelmesh
