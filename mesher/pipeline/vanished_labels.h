// Labels that were asked for but have no cell in the mesh: a label region thinner than a leaf
// disappears at a coarse size. An empty mesh is no result; a partial one is named.
#pragma once

#include "mesher/core/types.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/report/phase_log.h"
#include "mesher/volume/label_volume.h"

#include <string>
#include <utility>
#include <vector>

namespace labelmesh {

// The labels of meshed (sorted) that are not among materials, with their voxel counts.
template <int dim>
std::vector<std::pair<Label, std::size_t>>
vanished_labels(const LabelVolume<dim>& volume, const std::vector<Label>& meshed,
                const std::vector<Label>& materials, unsigned int threads = 1);

// The vanished labels of a freshly built mesh (build.meshed_labels against materials). Throws
// Error if no meshed label is left ("use a smaller --size"); otherwise notes the lost ones in
// the log.
template <int dim>
std::vector<std::pair<Label, std::size_t>>
check_labels_kept(const LabelVolume<dim>& volume, const SimplexBuildStatistics& build,
                  const std::vector<Label>& materials, const PhaseLog* log,
                  unsigned int threads = 1);

} // namespace labelmesh
