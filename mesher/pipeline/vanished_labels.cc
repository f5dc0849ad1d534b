#include "mesher/pipeline/vanished_labels.h"

#include <map>
#include <set>
#include <sstream>

namespace labelmesh {

template <int dim>
std::vector<std::pair<Label, std::size_t>>
vanished_labels(const LabelVolume<dim>& volume, const std::vector<Label>& meshed,
                const std::vector<Label>& materials, const unsigned int threads) {
  // Cells of one material mostly come in runs: the set is consulted only where it changes.
  std::set<Label> present;
  for (std::size_t c = 0; c < materials.size(); ++c)
    if (c == 0 || materials[c] != materials[c - 1])
      present.insert(materials[c]);
  std::vector<Label> lost;
  for (const Label l : meshed)
    if (!present.count(l))
      lost.push_back(l);
  if (lost.empty())
    return {};
  const auto counts = count_voxels(volume, threads);
  std::vector<std::pair<Label, std::size_t>> vanished;
  for (const Label l : lost) {
    const auto it = counts.find(l);
    vanished.emplace_back(l, it == counts.end() ? 0 : it->second);
  }
  return vanished;
}

namespace {

std::string label_list(const std::vector<std::pair<Label, std::size_t>>& vanished) {
  std::string text;
  std::size_t n = 0;
  for (const auto& [label, count] : vanished) {
    if (++n > 8) {
      text += ", and " + std::to_string(vanished.size() - 8) + " more";
      break;
    }
    text += (text.empty() ? "" : ", ") + std::to_string(label) + " (" + std::to_string(count) +
            " voxel" + (count == 1 ? "" : "s") + ")";
  }
  return text;
}

} // namespace

template <int dim>
std::vector<std::pair<Label, std::size_t>>
check_labels_kept(const LabelVolume<dim>& volume, const SimplexBuildStatistics& build,
                  const std::vector<Label>& materials, const PhaseLog* log,
                  const unsigned int threads) {
  auto vanished = vanished_labels(volume, build.meshed_labels, materials, threads);
  std::ostringstream size;
  size << build.leaf_size;
  if (materials.empty())
    throw Error("the mesh is empty: every meshed label vanished at leaf size " + size.str() + " (" +
                label_list(vanished) + "); use a smaller --size");
  if (!vanished.empty() && log)
    log->note("labels with no cell at leaf size " + size.str() + ": " + label_list(vanished) +
              " (a smaller --size keeps them)");
  return vanished;
}

template std::vector<std::pair<Label, std::size_t>> vanished_labels<2>(const LabelVolume<2>&,
                                                                       const std::vector<Label>&,
                                                                       const std::vector<Label>&,
                                                                       unsigned int);
template std::vector<std::pair<Label, std::size_t>> vanished_labels<3>(const LabelVolume<3>&,
                                                                       const std::vector<Label>&,
                                                                       const std::vector<Label>&,
                                                                       unsigned int);

template std::vector<std::pair<Label, std::size_t>>
check_labels_kept<2>(const LabelVolume<2>&, const SimplexBuildStatistics&,
                     const std::vector<Label>&, const PhaseLog*, unsigned int);
template std::vector<std::pair<Label, std::size_t>>
check_labels_kept<3>(const LabelVolume<3>&, const SimplexBuildStatistics&,
                     const std::vector<Label>&, const PhaseLog*, unsigned int);

} // namespace labelmesh
