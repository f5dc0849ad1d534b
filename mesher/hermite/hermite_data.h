// Hermite data of all material change edges of the leaf lattice (seed paper, section 4.1).
#pragma once

#include "mesher/hermite/material_change_edge.h"
#include "mesher/hermite/material_field.h"
#include "mesher/octree/octree.h"

#include <functional>
#include <vector>

namespace labelmesh {

template <int dim>
class HermiteData {
public:
  // Labels of the leaf grid points, x fastest; they are the voxel labels there, or what
  // adjust_point_labels (if given) makes of them before the material change edges are found.
  using PointLabelAdjustment =
      std::function<void(std::vector<Label>&, const std::array<std::size_t, dim>&)>;
  HermiteData(const LabelVolume<dim>& volume, const Octree<dim>& octree,
              unsigned int smoothing_passes, bool midpoints, unsigned int threads,
              const PointLabelAdjustment& adjust_point_labels = {});

  const std::vector<Label>& point_labels() const { return point_labels_; }
  // Hands the point labels over (leaving none), for a caller that frees the rest.
  std::vector<Label> take_point_labels() { return std::move(point_labels_); }
  const std::vector<MaterialChangeEdge<dim>>& edges() const { return edges_; }

  // The material change edge from `point` along `axis`, or nullptr for an interior edge.
  const MaterialChangeEdge<dim>* find(std::size_t point, int axis) const;

  // Aligned world coordinates of a leaf grid point.
  Point<dim> point_position(const std::array<std::ptrdiff_t, dim>& index) const;

private:
  const LabelVolume<dim>& volume_;
  const Octree<dim>& octree_;
  std::vector<Label> point_labels_;
  std::vector<MaterialChangeEdge<dim>> edges_; // sorted by key()
};

} // namespace labelmesh
