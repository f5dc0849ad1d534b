#include "mesher/elements/lattice_slab.h"

#include "mesher/elements/simplex_builder.h"
#include "mesher/octree/octree.h"

#include <algorithm>
#include <string>

namespace labelmesh {

template <int dim>
std::vector<LatticeSlab>
partition_into_slabs(const LabelVolume<dim>& volume, const MeshingParameters& parameters,
                     const std::size_t n_slabs, const std::size_t min_layers,
                     const std::size_t margin) {
  if (parameters.adaptivity.enabled)
    throw Error("meshing in slabs needs uniform leaves (no adaptive octree yet)");
  const Octree<dim> octree(volume.size, leaf_level_for_size(volume, parameters.size));
  const std::size_t n_layers = octree.n_points()[dim - 1];
  const std::size_t least = std::max<std::size_t>(1, min_layers);
  if (n_slabs == 0 || n_slabs * least > n_layers)
    throw Error("cannot cut " + std::to_string(n_layers) + " grid-point layers into " +
                std::to_string(n_slabs) + " slabs of at least " + std::to_string(least) +
                " layers; use a smaller size, or fewer slabs or ranks");
  const std::vector<Label> meshed = select_meshed_labels(volume, parameters);

  // Meshed voxels per slice of the last axis; a layer has the slices nearest to it.
  const std::size_t n_slices = volume.size[dim - 1];
  const std::size_t slice = volume.n_points() / n_slices;
  std::vector<double> per_slice(n_slices, 0);
  for (std::size_t k = 0; k < n_slices; ++k)
    for (std::size_t v = k * slice; v < (k + 1) * slice; ++v)
      per_slice[k] += std::binary_search(meshed.begin(), meshed.end(), volume.labels[v]);
  std::vector<double> per_layer(n_layers, 0);
  const std::ptrdiff_t half = octree.stride() / 2;
  for (std::size_t k = 0; k < n_slices; ++k) {
    const std::ptrdiff_t nearest = (std::ptrdiff_t(k) - octree.offset()[dim - 1] + half) /
                                   std::max<std::ptrdiff_t>(1, octree.stride());
    per_layer[std::size_t(std::clamp<std::ptrdiff_t>(nearest, 0, std::ptrdiff_t(n_layers) - 1))] +=
        per_slice[k];
  }
  double total = 0;
  for (const double w : per_layer)
    total += w + 1; // + 1: layers without meshed voxels still cost a little
  std::vector<LatticeSlab> slabs(n_slabs);
  std::size_t layer = 0;
  double sum = 0;
  for (std::size_t s = 0; s < n_slabs; ++s) {
    slabs[s].begin = layer;
    slabs[s].n_layers = n_layers;
    slabs[s].margin = margin;
    const double goal = total * double(s + 1) / double(n_slabs);
    // At least `least` layers each, and as many left for every later slab.
    const std::size_t first = layer;
    do
      sum += per_layer[layer++] + 1;
    while (layer + least * (n_slabs - s - 1) < n_layers && (layer - first < least || sum < goal));
    if (s + 1 == n_slabs)
      layer = n_layers;
    slabs[s].end = layer;
  }
  return slabs;
}

std::vector<std::uint32_t> slab_of_cells(const std::vector<LatticeSlab>& slabs,
                                         const std::vector<std::size_t>& cells_before_layer) {
  if (slabs.empty() || cells_before_layer.size() != slabs.front().n_layers + 1)
    throw Error("slab_of_cells: the cells before each layer of the slabs' lattice are needed");
  std::vector<std::uint32_t> slab_of(cells_before_layer.back());
  for (std::size_t s = 0; s < slabs.size(); ++s)
    std::fill(slab_of.begin() + std::ptrdiff_t(cells_before_layer[slabs[s].begin]),
              slab_of.begin() + std::ptrdiff_t(cells_before_layer[slabs[s].end]), std::uint32_t(s));
  return slab_of;
}

template std::vector<LatticeSlab> partition_into_slabs<2>(const LabelVolume<2>&,
                                                          const MeshingParameters&, std::size_t,
                                                          std::size_t, std::size_t);
template std::vector<LatticeSlab> partition_into_slabs<3>(const LabelVolume<3>&,
                                                          const MeshingParameters&, std::size_t,
                                                          std::size_t, std::size_t);

} // namespace labelmesh
