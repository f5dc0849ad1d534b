#include "mesher/pipeline/vanished_labels.h"

#include <map>
#include <set>
#include <sstream>

namespace labelmesh {

template <int dim>
std::vector<std::pair<Label, std::size_t>> vanished_labels(const LabelVolume<dim>& volume,
                                                           const std::vector<Label>& meshed,
                                                           const std::vector<Label>& materials) {
  const std::set<Label> present(materials.begin(), materials.end());
  std::map<Label, std::size_t> voxels;
  for (const Label l : meshed)
    if (!present.count(l))
      voxels[l] = 0;
  if (voxels.empty())
    return {};
  for (const Label l : volume.labels)
    if (const auto it = voxels.find(l); it != voxels.end())
      ++it->second;
  return {voxels.begin(), voxels.end()};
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

void check_labels_kept(const std::vector<std::pair<Label, std::size_t>>& vanished,
                       const bool mesh_is_empty, const double leaf_size, const PhaseLog* log) {
  std::ostringstream size;
  size << leaf_size;
  if (mesh_is_empty)
    throw Error("the mesh is empty: every meshed label vanished at leaf size " + size.str() + " (" +
                label_list(vanished) + "); use a smaller --size");
  if (!vanished.empty() && log)
    log->note("labels with no cell at leaf size " + size.str() + ": " + label_list(vanished) +
              " (a smaller --size keeps them)");
}

template std::vector<std::pair<Label, std::size_t>>
vanished_labels<2>(const LabelVolume<2>&, const std::vector<Label>&, const std::vector<Label>&);
template std::vector<std::pair<Label, std::size_t>>
vanished_labels<3>(const LabelVolume<3>&, const std::vector<Label>&, const std::vector<Label>&);

} // namespace labelmesh
