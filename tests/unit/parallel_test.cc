// The deterministic parallel loops and the first touch of new memory on threads.
#include "mesher/core/parallel.h"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <numeric>
#include <vector>

namespace labelmesh {
namespace {

TEST(ParallelForBlocks, VisitsEveryIndexOnceInFixedBlocks) {
  const std::size_t n = 10007, size = 64;
  for (const unsigned int threads : {1u, 3u}) {
    std::vector<int> visits(n, 0);
    std::vector<std::size_t> block_begin(number_of_blocks(n, size), n);
    parallel_for_blocks(n, size, threads,
                        [&](std::size_t block, std::size_t begin, std::size_t end, unsigned int) {
                          block_begin[block] = begin;
                          for (std::size_t i = begin; i < end; ++i)
                            ++visits[i];
                        });
    for (std::size_t i = 0; i < n; ++i)
      ASSERT_EQ(visits[i], 1) << i << " on " << threads << " threads";
    for (std::size_t b = 0; b < block_begin.size(); ++b)
      EXPECT_EQ(block_begin[b], b * size); // the blocks do not depend on the threads
  }
}

TEST(ReserveOnThreads, KeepsTheContentsAndMakesRoom) {
  for (const unsigned int threads : {1u, 2u}) {
    std::vector<std::array<std::uint32_t, 4>> cells(1000);
    for (std::size_t c = 0; c < cells.size(); ++c)
      cells[c] = {std::uint32_t(c), std::uint32_t(c + 1), std::uint32_t(c + 2),
                  std::uint32_t(c + 3)};
    const std::size_t n = 3'000'000; // several huge pages
    reserve_on_threads(cells, n, threads);
    ASSERT_GE(cells.capacity(), n);
    ASSERT_EQ(cells.size(), 1000u);
    for (std::size_t c = 0; c < cells.size(); ++c)
      ASSERT_EQ(cells[c][3], c + 3);
    // The resize that follows needs no second allocation.
    const auto* storage = cells.data();
    cells.resize(n);
    EXPECT_EQ(cells.data(), storage);
    // Less than the capacity: nothing changes.
    reserve_on_threads(cells, 10, threads);
    EXPECT_EQ(cells.data(), storage);
  }
}

} // namespace
} // namespace labelmesh
