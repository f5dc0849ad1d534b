// The deterministic parallel loops, the threads they run on, and the first touch of new memory on
// threads.
#include "mesher/core/parallel.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <numeric>
#include <random>
#include <stdexcept>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>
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

// Every executor of a loop runs at once, each on a thread of its own: a barrier that needs all of
// them would not open otherwise (a pool that ran two executors on one thread gives up on it here
// after 10 s).
TEST(RunExecutors, RunsAllExecutorsAtOnceOnDistinctThreads) {
  for (const unsigned int n : {2u, 3u, 2u, 5u}) {
    std::atomic<unsigned int> arrived{0};
    std::vector<std::thread::id> ids(n);
    std::vector<char> saw_everyone(n, 0);
    run_executors(n, [&](const unsigned int t) {
      ids[t] = std::this_thread::get_id();
      ++arrived;
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      while (arrived.load() < n && std::chrono::steady_clock::now() < until)
        std::this_thread::yield();
      saw_everyone[t] = arrived.load() == n;
    });
    EXPECT_EQ(std::count(saw_everyone.begin(), saw_everyone.end(), 1), std::ptrdiff_t(n))
        << n << " executors";
    EXPECT_EQ(ids[0], std::this_thread::get_id()); // the caller is executor 0
    std::sort(ids.begin(), ids.end());
    EXPECT_EQ(std::unique(ids.begin(), ids.end()), ids.end()) << n << " executors";
  }
}

// A loop inside a loop, and loops on two threads at once, find the kept workers busy and start
// threads of their own: every index is still visited once.
TEST(RunExecutors, LoopsInsideLoopsAndOnTwoThreadsAtOnce) {
  const std::size_t n = 64, m = 1000;
  std::vector<std::vector<int>> visits(n, std::vector<int>(m, 0));
  parallel_for_chunks(n, 2, [&](std::size_t begin, std::size_t end, unsigned int) {
    for (std::size_t i = begin; i < end; ++i)
      parallel_for_chunks(m, 2, [&](std::size_t b, std::size_t e, unsigned int) {
        for (std::size_t j = b; j < e; ++j)
          ++visits[i][j];
      });
  });
  for (const auto& row : visits)
    ASSERT_EQ(std::count(row.begin(), row.end(), 1), std::ptrdiff_t(m));

  std::vector<std::size_t> sums(2, 0);
  std::vector<std::thread> callers;
  for (int c = 0; c < 2; ++c)
    callers.emplace_back([&, c] {
      for (int repeat = 0; repeat < 200; ++repeat) {
        std::vector<PerThread<std::size_t>> part(3);
        parallel_for_tasks(100, 3,
                           [&](std::size_t task, unsigned int t) { part[t].value += task; });
        sums[c] += total_of(part);
      }
    });
  for (auto& caller : callers)
    caller.join();
  EXPECT_EQ(sums[0], 200u * 4950u);
  EXPECT_EQ(sums[1], 200u * 4950u);
}

// An exception on the caller's own range reaches the caller once the other ranges are done, and
// the workers take the next loop.
TEST(RunExecutors, PassesOnTheCallersExceptionAfterTheWorkersFinish) {
  std::atomic<int> finished{0};
  EXPECT_THROW(parallel_for_chunks(2, 2,
                                   [&](std::size_t begin, std::size_t, unsigned int) {
                                     if (begin == 0)
                                       throw std::runtime_error("range 0");
                                     std::this_thread::sleep_for(std::chrono::milliseconds(20));
                                     ++finished;
                                   }),
               std::runtime_error);
  EXPECT_EQ(finished.load(), 1);
  std::vector<int> visits(100, 0);
  parallel_for_chunks(visits.size(), 2, [&](std::size_t begin, std::size_t end, unsigned int) {
    for (std::size_t i = begin; i < end; ++i)
      ++visits[i];
  });
  EXPECT_EQ(std::count(visits.begin(), visits.end(), 1), 100);
}

// A child of fork() has none of its parent's workers: its loops start workers of their own.
TEST(RunExecutors, ChildOfForkRunsLoops) {
  std::vector<int> visits(1000, 0);
  parallel_for_chunks(visits.size(), 2, [&](std::size_t, std::size_t, unsigned int) {});
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    alarm(20); // a loop that waits for the parent's workers would hang: end by SIGALRM instead
    parallel_for_chunks(visits.size(), 2, [&](std::size_t begin, std::size_t end, unsigned int) {
      for (std::size_t i = begin; i < end; ++i)
        ++visits[i];
    });
    _exit(std::count(visits.begin(), visits.end(), 1) == 1000 ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status)) << "signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST(SortOnThreads, IsStdSortOnAnyNumberOfThreads) {
  std::mt19937 random(7);
  for (const std::size_t n : {0, 1, 5000, 100003}) {
    std::vector<std::array<double, 3>> values(n);
    for (auto& v : values)
      v = {double(random() % 50), double(random() % 7), double(random() % 3)}; // many equal
    auto expected = values;
    std::sort(expected.begin(), expected.end());
    for (const unsigned int threads : {1u, 2u, 3u, 5u}) {
      auto sorted = values;
      sort_on_threads(sorted, threads);
      EXPECT_EQ(sorted, expected) << n << " values on " << threads << " threads";
    }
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
