// Vertex moves on many threads with the result of one.
//
// A move of v reads the positions of v's star and writes only v's position and the cached figures
// of v's star cells. Two listed vertices that share no cell therefore never see each other's
// moves. The schedule cuts space into a grid of blocks and colours the blocks by the parities of
// their three grid indices: two blocks of one colour are at least a block apart. The colours
// take turns; within a colour the blocks move concurrently, each block's vertices in list order.
// A vertex with a listed neighbour in another block of its own colour (an edge longer than a
// block: rare) waits for the end and moves then, on one thread, in list order. The blocks are
// fixed by the vertices' positions, not by the number of threads. What a move adds to the shared
// volume drift is summed per block (in the block's order) and the blocks' sums are added in
// schedule order, so the drift too is the same on any number of threads.
#pragma once

#include "mesher/core/parallel.h"
#include "mesher/improvement/tet/improvement_mesh.h"

#include <cstdint>
#include <vector>

namespace labelmesh::tet {

class MoveSchedule {
public:
  // How the vertices that wait for the end are found: the same ones either way, at different
  // costs (by_cells for lists of more than about a hundredth of the cells).
  enum class LateTest { automatic, by_cells, by_stars };

  // The positions 0..vertices.size()-1 of a list of distinct vertices.
  MoveSchedule(const ImprovementMesh& mesh, const std::vector<std::uint32_t>& vertices,
               LateTest late_test = LateTest::automatic);

  // Colours in turn; blocks of one colour at once.
  std::size_t n_colours() const { return colour_offsets_.size() - 1; }
  std::size_t first_block(const std::size_t colour) const { return colour_offsets_[colour]; }
  std::size_t n_blocks(const std::size_t colour) const {
    return colour_offsets_[colour + 1] - colour_offsets_[colour];
  }
  std::size_t n_blocks() const { return colour_offsets_.back(); }
  // The positions of block b (over all colours), increasing.
  const std::uint32_t* begin(const std::size_t b) const {
    return positions_.data() + block_offsets_[b];
  }
  const std::uint32_t* end(const std::size_t b) const {
    return positions_.data() + block_offsets_[b + 1];
  }
  // The positions that move last, on one thread, increasing.
  const std::vector<std::uint32_t>& last() const { return last_; }

private:
  std::vector<std::size_t> colour_offsets_, block_offsets_;
  std::vector<std::uint32_t> positions_, last_;
};

// Which stars changed since a vertex's last try. A move whose outcome depends on its vertex's
// star alone (its positions and cached figures) and that was refused, or not needed, would be
// refused again until a vertex of the star moves: each vertex counts its moves, and a try
// remembers its star's sum of counts. Read and written inside move_independently: no vertex of
// the star moves while its vertex is tried, so there are no races. Counts and sums are 16-bit
// (5 bytes a vertex beside meshes of tens of millions of cells): equal sums could hide a change
// only if the star moved a multiple of 65536 times between two tries, and it moves a few hundred
// times per pass over the schedules at most.
class StarChanges {
public:
  explicit StarChanges(const std::size_t n_vertices)
      : moves_(n_vertices, 0), at_try_(n_vertices, 0), tried_(n_vertices, 0) {}

  // Whether v's star changed since v was last tried (true at the first try); records this try.
  bool changed_since_last_try(const ImprovementMesh& mesh, const std::uint32_t v) {
    std::uint16_t sum = 0;
    for (auto c = mesh.cells_of.begin(v); c != mesh.cells_of.end(v); ++c)
      if (mesh.cell_alive[*c])
        for (const auto w : mesh.mesh.cells[*c])
          sum = static_cast<std::uint16_t>(sum + moves_[w]);
    const bool changed = !tried_[v] || sum != at_try_[v];
    at_try_[v] = sum;
    tried_[v] = 1;
    return changed;
  }
  void count_move(const std::uint32_t v) { moves_[v] = static_cast<std::uint16_t>(moves_[v] + 1); }

private:
  std::vector<std::uint16_t> moves_, at_try_;
  std::vector<char> tried_;
};

// Calls move(position, log, thread) for every listed position; log is the DriftLog of the
// position's block, for ImprovementMesh::record_move.
template <typename Move>
void move_independently(ImprovementMesh& mesh, const MoveSchedule& schedule, unsigned int threads,
                        const Move& move) {
  mesh.cached_liu_joe.resize(std::max(mesh.cached_liu_joe.size(), mesh.mesh.n_cells()), -1);
  mesh.cached_dihedral.resize(std::max(mesh.cached_dihedral.size(), mesh.mesh.n_cells()), -1);
  std::vector<DriftLog> logs(schedule.n_blocks() + 1);
  for (std::size_t colour = 0; colour < schedule.n_colours(); ++colour)
    parallel_for_tasks(schedule.n_blocks(colour), threads,
                       [&](const std::size_t task, const unsigned int t) {
                         const std::size_t b = schedule.first_block(colour) + task;
                         for (auto i = schedule.begin(b); i != schedule.end(b); ++i)
                           move(*i, logs[b], t);
                       });
  for (const auto i : schedule.last())
    move(i, logs.back(), 0u);
  for (const auto& log : logs)
    for (const auto& [key, volume] : log)
      mesh.volume_drift[key] += volume;
}

} // namespace labelmesh::tet
