#include "mesher/cli/meshing_memory.h"

#include "mesher/elements/simplex_builder.h"
#include "mesher/octree/build_octree.h"
#include "mesher/report/memory_budget.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace labelmesh {

namespace {

// Peak memory of meshing and improving, from the leaf lattice and the share of meshed voxels.
// Measured on Brodmann (16 M tets at 1 mm, 2.0 M at 2 mm): about 12 tets per meshed leaf grid
// point and 70 bytes per tet through improvement, quality and writing besides the libraries
// (90 here, for margin); hexes: about 1.5
// cells per meshed point after pillowing and 520 bytes each (MNI152 at the voxel size: 8.1 M
// hexes in 4.1 GiB). The labels are already in memory when this is asked.
template <int dim>
std::uint64_t meshing_bytes(const LabelVolume<dim>& volume, double meshed_share, unsigned int level,
                            bool cubes) {
  double points = 1;
  for (int d = 0; d < dim; ++d)
    points *= double((volume.size[d] + (std::size_t(1) << level) - 1) >> level) + 1;
  const double per_point = dim == 3 ? (cubes ? 1.5 * 520 : 12 * 90) : (cubes ? 1.5 * 200 : 4 * 120);
  return static_cast<std::uint64_t>(points * meshed_share * per_point + 64.0 * (1 << 20));
}

// Refuses a run that cannot fit, naming the size that would. share is the meshed part of the
// box (a lower bound when the labels are not read yet).
template <int dim>
std::uint64_t require_meshing_memory(const LabelVolume<dim>& volume, double share,
                                     const MeshingParameters& parameters, bool cubes,
                                     bool lower_bound) {
  const unsigned int level = leaf_level_for_size(volume, parameters.size);
  const std::uint64_t need = meshing_bytes(volume, share, level, cubes);
  const std::uint64_t available = available_memory_bytes();
  if (need <= available)
    return need;
  std::string advice = "; no --size fits: use a machine with more memory";
  double voxel = 1;
  for (int d = 0; d < dim; ++d)
    voxel *= volume.spacing[d];
  voxel = std::pow(voxel, 1.0 / dim);
  for (unsigned int l = level + 1; l < 20 && (std::size_t(1) << l) < volume.size[0] * 2; ++l) {
    const std::uint64_t smaller = meshing_bytes(volume, share, l, cubes);
    if (smaller <= available) {
      std::ostringstream text;
      text << "; --size " << voxel * double(1 << l) << " needs about " << memory_text(smaller)
           << (lower_bound ? " or more" : "");
      advice = text.str();
      break;
    }
  }
  std::ostringstream what;
  what << "meshing at leaf size " << voxel * double(1 << level) << " ("
       << (cubes ? "hexahedra" : "tetrahedra")
       << (lower_bound ? ", if only a tenth of the image is meshed" : "") << ")";
  require_memory(need, what.str(), advice);
  return need;
}

// The adaptive octree gathers its elements at the interfaces. Measured at the voxel size
// (Brodmann, MNI152, frog, 2026-12-23): about 9.6 tets per finest leaf, two finest leaves per
// voxel with a face neighbour of another label (the leaves the interfaces cross and their
// siblings), and 160 to 250 bytes per tet at the peak (300 here, to err on the safe side). Finer
// leaves (a min size below the voxel, thick slices refined) multiply the leaves along the
// interfaces.
template <int dim>
std::uint64_t require_adaptive_meshing_memory(const LabelVolume<dim>& volume,
                                              const MeshingParameters& parameters) {
  std::array<std::size_t, dim> stride;
  stride[0] = 1;
  for (int d = 1; d < dim; ++d)
    stride[d] = stride[d - 1] * volume.size[d - 1];
  std::size_t n_interface = 0;
  std::array<std::size_t, dim> i{};
  for (std::size_t p = 0; p < volume.n_points(); ++p) {
    bool differs = false;
    for (int d = 0; d < dim && !differs; ++d)
      differs = i[d] + 1 < volume.size[d] && volume.labels[p + stride[d]] != volume.labels[p];
    n_interface += differs;
    for (int d = 0; d < dim && ++i[d] == volume.size[d]; ++d)
      if (d + 1 < dim)
        i[d] = 0;
  }
  double finer = 1; // finest leaves per voxel face along an interface
  const double unit = leaf_unit_size(volume);
  if (parameters.adaptivity.min_size > 0)
    finer = std::pow(unit / parameters.adaptivity.min_size, dim - 1);
  for (const int r : anisotropy_refinement(volume))
    finer *= std::ldexp(1.0, r);
  const double tets_per_leaf = dim == 3 ? 9.6 : 4;
  const double bytes = 2 * tets_per_leaf * double(n_interface) * finer * 300 + 64.0 * (1 << 20);
  require_memory(static_cast<std::uint64_t>(bytes), "adaptive meshing (tetrahedra)",
                 "; a larger --min-size or --interface-size needs less");
  return static_cast<std::uint64_t>(bytes);
}

// Interfaces need elements on both sides: the share never counts less than a tenth of the box.
constexpr double min_meshed_share = 0.1;

} // namespace

template <int dim>
std::uint64_t check_meshing_memory(const LabelVolume<dim>& volume,
                                   const MeshingParameters& parameters, bool cubes) {
  if (parameters.adaptivity.enabled && !cubes)
    return require_adaptive_meshing_memory(volume, parameters);
  if (volume.n_points() == 0 || volume.labels.size() != volume.n_points())
    throw Error("the label volume is empty");
  // One pass over the image for both.
  const auto counts = count_voxels(volume, parameters.threads);
  const std::vector<Label> meshed = select_meshed_labels(counts, parameters);
  std::size_t n_meshed = 0;
  for (const auto& [label, count] : counts)
    if (std::binary_search(meshed.begin(), meshed.end(), label))
      n_meshed += count;
  const double share = std::max(min_meshed_share, double(n_meshed) / double(volume.n_points()));
  return require_meshing_memory(volume, share, parameters, cubes, false);
}

template <int dim>
ReadOptions with_early_memory_check(const ReadOptions& options, const MeshingParameters& parameters,
                                    bool cubes) {
  ReadOptions read = options;
  // An adaptive mesh depends on the interfaces: nothing to say before the labels are read.
  if (parameters.adaptivity.enabled && !cubes)
    return read;
  read.before_reading_voxels = [parameters, cubes](const std::vector<std::size_t>& size,
                                                   const std::vector<double>& spacing) {
    LabelVolume<dim> geometry;
    for (int d = 0; d < dim; ++d) {
      geometry.size[d] = size[d];
      geometry.spacing[d] = spacing[d];
    }
    require_meshing_memory(geometry, min_meshed_share, parameters, cubes, true);
  };
  return read;
}

template std::uint64_t check_meshing_memory<2>(const LabelVolume<2>&, const MeshingParameters&,
                                               bool);
template std::uint64_t check_meshing_memory<3>(const LabelVolume<3>&, const MeshingParameters&,
                                               bool);
template ReadOptions with_early_memory_check<2>(const ReadOptions&, const MeshingParameters&, bool);
template ReadOptions with_early_memory_check<3>(const ReadOptions&, const MeshingParameters&, bool);

} // namespace labelmesh
