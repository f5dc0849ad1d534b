// Whether a run fits in memory, from an estimate of meshing and improving: refused at once,
// with the --size that would fit, rather than killed by the kernel an hour later.
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/volume/label_volume.h"
#include "mesher/volume/read_label_volume.h"

namespace labelmesh {

// With the labels read: the share of meshed voxels decides. Throws Error if the run cannot fit;
// returns the bytes it is expected to take.
template <int dim>
std::uint64_t check_meshing_memory(const LabelVolume<dim>& volume,
                                   const MeshingParameters& parameters, bool cubes);

// options with a check that runs from the header alone, before gigabytes of voxels are read: a
// run that cannot fit even if only a tenth of the box is meshed is refused at once.
template <int dim>
ReadOptions with_early_memory_check(const ReadOptions& options, const MeshingParameters& parameters,
                                    bool cubes);

} // namespace labelmesh
