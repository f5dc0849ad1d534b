// Per-material volume and surface area, per-interface area (seed paper, section 6).
#pragma once

#include "mesher/elements/simplex_mesh.h"

#include <map>

namespace labelmesh {

struct MaterialStatistics {
  std::size_t cells = 0;
  double volume = 0;       // area in 2D
  double surface_area = 0; // boundary length in 2D: interfaces plus outer boundary
};

struct MeshStatistics {
  std::map<Label, MaterialStatistics> materials;
  std::map<std::pair<Label, Label>, double> interface_areas; // (smaller, larger label)
  double total_volume = 0;
  double boundary_area = 0;
};

// The same figures on any number of threads.
template <int dim>
MeshStatistics compute_statistics(const SimplexMesh<dim>& mesh, unsigned int threads = 1);

// Area (length in 2D) of a facet.
template <int dim>
double facet_measure(const SimplexMesh<dim>& mesh, const std::array<std::uint32_t, dim>& facet);

} // namespace labelmesh
