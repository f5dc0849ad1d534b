#include "mesher/improvement/tet/move_schedule.h"

#include <array>
#include <cmath>
#include <limits>

namespace labelmesh::tet {

MoveSchedule::MoveSchedule(const ImprovementMesh& m, const std::vector<std::uint32_t>& vertices,
                           const LateTest late_test) {
  const auto& x = m.mesh.vertices;
  // The passes over the list run on the mesh's threads; each writes only its own entries (the
  // bounding box: minima and maxima, the same in any order).
  const unsigned int threads = m.threads;
  std::vector<Point<3>> range_lo(threads,
                                 Point<3>::Constant(std::numeric_limits<double>::infinity())),
      range_hi(threads, -range_lo[0]);
  parallel_for_chunks(vertices.size(), threads,
                      [&](const std::size_t begin, const std::size_t end, const unsigned int t) {
                        Point<3> l = range_lo[t], h = range_hi[t]; // no false sharing
                        for (std::size_t i = begin; i < end; ++i) {
                          l = l.cwiseMin(x[vertices[i]]);
                          h = h.cwiseMax(x[vertices[i]]);
                        }
                        range_lo[t] = l;
                        range_hi[t] = h;
                      });
  Point<3> lo = range_lo[0], hi = range_hi[0];
  for (unsigned int t = 1; t < threads; ++t) {
    lo = lo.cwiseMin(range_lo[t]);
    hi = hi.cwiseMax(range_hi[t]);
  }
  // Blocks of about 256 listed vertices where the list fills its box. A surface's list fills
  // few of them, so larger blocks left a colour with a handful, and threads idle at its end
  // (2048 a block: 1.5 threads busy in the flow at Brodmann 2 mm, 1.7 with 256). A block is
  // still several edges wide, so that few vertices wait for the end.
  const double blocks = std::clamp(std::cbrt(double(vertices.size()) / 256), 1.0, 64.0);
  const double width = std::max((hi - lo).maxCoeff() / blocks, 1e-300);
  std::array<std::size_t, 3> n{};
  for (int d = 0; d < 3; ++d)
    n[d] = vertices.empty() ? 1 : std::size_t((hi[d] - lo[d]) / width) + 1;
  const auto block_of_point = [&](const Point<3>& p) {
    std::array<std::size_t, 3> i;
    for (int d = 0; d < 3; ++d)
      i[d] = std::min(n[d] - 1, std::size_t(std::max(0.0, (p[d] - lo[d]) / width)));
    return i;
  };
  // Blocks numbered colour by colour, inside a colour lexicographically.
  std::array<std::array<std::size_t, 2>, 3> per_parity; // blocks of each parity along each axis
  for (int d = 0; d < 3; ++d)
    per_parity[d] = {(n[d] + 1) / 2, n[d] / 2};
  std::vector<std::size_t> colour_start(9, 0);
  for (int c = 0; c < 8; ++c)
    colour_start[c + 1] = colour_start[c] + per_parity[0][c & 1] * per_parity[1][(c >> 1) & 1] *
                                                per_parity[2][(c >> 2) & 1];
  const auto number = [&](const std::array<std::size_t, 3>& i) {
    const int c = int(i[0] % 2) | int(i[1] % 2) << 1 | int(i[2] % 2) << 2;
    const std::size_t a = i[0] / 2, b = i[1] / 2, k = i[2] / 2;
    return colour_start[c] + (k * per_parity[1][(c >> 1) & 1] + b) * per_parity[0][c & 1] + a;
  };
  constexpr std::uint32_t none = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> block_of(m.mesh.n_vertices(), none);
  parallel_for_chunks(vertices.size(), threads,
                      [&](const std::size_t begin, const std::size_t end, unsigned int) {
                        for (std::size_t i = begin; i < end; ++i)
                          block_of[vertices[i]] =
                              static_cast<std::uint32_t>(number(block_of_point(x[vertices[i]])));
                      });
  // The colour of each block, looked up (a search of colour_start per neighbour cost more than
  // the rest of the test).
  std::vector<std::uint8_t> colour_of_block(colour_start.back());
  for (std::size_t c = 0; c < 8; ++c)
    std::fill(colour_of_block.begin() + colour_start[c],
              colour_of_block.begin() + colour_start[c + 1], std::uint8_t(c));
  const std::uint8_t* const colour_of = colour_of_block.data();
  // A vertex is late if a listed neighbour (one sharing a cell) is in another block of its
  // colour. Lists of more than a hundredth of the cells or so are tested cell by cell: one pass
  // in memory order over all cells, the block numbers in cache, took a third of the time of
  // reading every listed star's cells at random (Brodmann 2 mm). Short lists star by star. Both
  // find the same late vertices.
  std::vector<char> late(vertices.size(), 0);
  const auto& cells = m.mesh.cells;
  const auto& alive = m.cell_alive;
  const std::uint32_t* const block_numbers = block_of.data();
  if (late_test == LateTest::by_cells ||
      (late_test == LateTest::automatic && vertices.size() * 128 > cells.size())) {
    std::vector<char> late_vertex(m.mesh.n_vertices(), 0);
    parallel_for_chunks(
        cells.size(), threads, [&](const std::size_t begin, const std::size_t end, unsigned int) {
          char* const marks = late_vertex.data(); // (a local: a char store may alias anything)
          for (std::size_t c = begin; c < end; ++c) {
            if (!alive[c])
              continue;
            const auto& t = cells[c];
            const std::array<std::uint32_t, 4> b = {block_numbers[t[0]], block_numbers[t[1]],
                                                    block_numbers[t[2]], block_numbers[t[3]]};
            for (int i = 0; i < 4; ++i)
              for (int j = i + 1; j < 4; ++j)
                if (b[i] != none && b[j] != none && b[i] != b[j] &&
                    colour_of[b[i]] == colour_of[b[j]]) {
                  // Threads may mark one vertex at once, with the same value.
                  __atomic_store_n(&marks[t[i]], char(1), __ATOMIC_RELAXED);
                  __atomic_store_n(&marks[t[j]], char(1), __ATOMIC_RELAXED);
                }
          }
        });
    parallel_for_chunks(vertices.size(), threads,
                        [&](const std::size_t begin, const std::size_t end, unsigned int) {
                          for (std::size_t i = begin; i < end; ++i)
                            late[i] = late_vertex[vertices[i]];
                        });
  } else {
    parallel_for_chunks(
        vertices.size(), threads,
        [&](const std::size_t begin, const std::size_t end, unsigned int) {
          // (Locals: a store to a char may alias anything, and would reload every pointer.)
          for (std::size_t i = begin; i < end; ++i) {
            const auto v = vertices[i];
            const std::uint32_t b = block_numbers[v];
            const std::uint8_t colour = colour_of[b];
            bool is_late = false;
            for (auto c = m.cells_of.begin(v); c != m.cells_of.end(v) && !is_late; ++c)
              if (alive[*c])
                for (const auto w : cells[*c]) {
                  const std::uint32_t bw = block_numbers[w];
                  is_late = is_late || (bw != none && bw != b && colour_of[bw] == colour);
                }
            late[i] = is_late;
          }
        });
  }
  std::vector<std::size_t> sizes(colour_start.back(), 0);
  for (std::size_t i = 0; i < vertices.size(); ++i)
    if (late[i])
      last_.push_back(static_cast<std::uint32_t>(i));
    else
      ++sizes[block_of[vertices[i]]];
  block_offsets_.assign(sizes.size() + 1, 0);
  for (std::size_t b = 0; b < sizes.size(); ++b)
    block_offsets_[b + 1] = block_offsets_[b] + sizes[b];
  positions_.resize(block_offsets_.back());
  std::vector<std::size_t> fill(block_offsets_.begin(), block_offsets_.end() - 1);
  for (std::size_t i = 0; i < vertices.size(); ++i)
    if (!late[i])
      positions_[fill[block_of[vertices[i]]]++] = static_cast<std::uint32_t>(i);
  colour_offsets_.assign(colour_start.begin(), colour_start.end());
}

} // namespace labelmesh::tet
