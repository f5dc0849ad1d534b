// Deterministic data parallelism: work is split into fixed index ranges and each range writes only
// its own results, so the output does not depend on the number of threads.
#pragma once

#include "mesher/core/worker_pool.h"

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <thread>
#include <type_traits>
#include <vector>

namespace labelmesh {

// One thread's accumulator on a cache line of its own. Threads that update neighbouring entries
// of one vector in a loop would pass the line back and forth (false sharing) and run no faster,
// or slower, than one thread.
template <typename T>
struct alignas(64) PerThread {
  T value{};
};

// The sum of per-thread counts.
template <typename T>
T total_of(const std::vector<PerThread<T>>& per_thread) {
  T sum{};
  for (const auto& t : per_thread)
    sum += t.value;
  return sum;
}

// Calls executor(t) for every t in [0, n) at once, each on its own thread (the caller is 0): on
// the kept workers (worker_pool.h), or on threads started for it where those are busy.
template <typename Executor>
void run_executors(const unsigned int n, const Executor& executor) {
  const auto job = [](void* context, const unsigned int t) {
    (*static_cast<const Executor*>(context))(t);
  };
  if (internal::run_on_workers(n, job, const_cast<Executor*>(&executor)))
    return;
  std::vector<std::thread> started;
  for (unsigned int t = 1; t < n; ++t)
    started.emplace_back([&, t] { executor(t); });
  try {
    executor(0);
  } catch (...) {
    for (auto& thread : started)
      thread.join();
    throw;
  }
  for (auto& thread : started)
    thread.join();
}

// Calls body(begin, end, thread) on `threads` contiguous ranges covering [0, n).
template <typename Body>
void parallel_for_chunks(std::size_t n, unsigned int threads, const Body& body) {
  threads = std::max(
      1u, std::min<unsigned int>(threads, static_cast<unsigned int>(std::max<std::size_t>(n, 1))));
  if (threads == 1) {
    body(std::size_t(0), n, 0u);
    return;
  }
  run_executors(threads,
                [&](const unsigned int t) { body(n * t / threads, n * (t + 1) / threads, t); });
}

// Calls body(task, thread) for every task in [0, n), `threads` threads taking the next task as
// they become free. Deterministic as long as each task writes only its own results.
template <typename Body>
void parallel_for_tasks(std::size_t n, unsigned int threads, const Body& body) {
  threads = std::max(
      1u, std::min<unsigned int>(threads, static_cast<unsigned int>(std::max<std::size_t>(n, 1))));
  if (threads == 1) {
    for (std::size_t task = 0; task < n; ++task)
      body(task, 0u);
    return;
  }
  std::atomic<std::size_t> next{0};
  run_executors(threads, [&](const unsigned int t) {
    for (std::size_t task = next++; task < n; task = next++)
      body(task, t);
  });
}

// The number of blocks parallel_for_blocks makes of [0, n).
inline std::size_t number_of_blocks(std::size_t n, std::size_t size) {
  return (n + size - 1) / size;
}

// Calls body(block, begin, end, thread) for the fixed blocks [block * size, (block + 1) * size)
// of [0, n), `threads` threads taking the next block as they become free. The blocks do not
// depend on the number of threads, so partial sums kept per block and merged in block order are
// the same bits on any number of threads.
template <typename Body>
void parallel_for_blocks(std::size_t n, std::size_t size, unsigned int threads, const Body& body) {
  parallel_for_tasks(number_of_blocks(n, size), threads,
                     [&](const std::size_t block, const unsigned int thread) {
                       body(block, block * size, std::min(n, (block + 1) * size), thread);
                     });
}

// Sorts v ascending on `threads` threads: each sorts a contiguous chunk, then neighbouring runs
// are merged in pairs. The same sequence as std::sort for any number of threads wherever `<` is
// a total order on the values (equal values are the same bits).
template <typename T>
void sort_on_threads(std::vector<T>& v, const unsigned int threads) {
  const std::size_t n = v.size();
  const unsigned int runs = std::max(1u, std::min<unsigned int>(threads, unsigned(n / 4096 + 1)));
  const auto bound = [&](const std::size_t r) { return n * r / runs; };
  parallel_for_tasks(runs, runs, [&](const std::size_t r, unsigned int) {
    std::sort(v.begin() + std::ptrdiff_t(bound(r)), v.begin() + std::ptrdiff_t(bound(r + 1)));
  });
  for (std::size_t width = 1; width < runs; width *= 2) {
    const std::size_t pairs = (runs + 2 * width - 1) / (2 * width);
    parallel_for_tasks(pairs, threads, [&](const std::size_t p, unsigned int) {
      const std::size_t lo = bound(2 * width * p),
                        mid = bound(std::min<std::size_t>(runs, 2 * width * p + width)),
                        hi = bound(std::min<std::size_t>(runs, 2 * width * (p + 1)));
      std::inplace_merge(v.begin() + std::ptrdiff_t(lo), v.begin() + std::ptrdiff_t(mid),
                         v.begin() + std::ptrdiff_t(hi));
    });
  }
}

// Stores a mark that other threads may store at the same place at once (the same value): a
// relaxed atomic store, so that the race is well defined and costs nothing.
template <typename T>
void store_mark(T& place, const T mark) {
  __atomic_store_n(&place, mark, __ATOMIC_RELAXED);
}

// Grows v's capacity to n and writes once to each new page on all threads before anything is
// stored there. Memory a process has never touched costs a page fault at its first write; on
// virtual machines the host serves it, about 2.8 s per GiB on one thread and 1.5 s on two
// (tests/benchmarks/README.md). A resize in serial code pays all of that on one thread; after
// this it only writes pages that are there. For vectors of plain values (their new storage holds
// no objects yet, so what the touch writes is overwritten by the resize).
template <typename T>
void reserve_on_threads(std::vector<T>& v, const std::size_t n, const unsigned int threads) {
  static_assert(std::is_trivially_destructible_v<T>);
  if (n <= v.capacity())
    return;
  v.reserve(n);
  if (threads <= 1)
    return;
  unsigned char* const fresh = reinterpret_cast<unsigned char*>(v.data() + v.size());
  const std::size_t bytes = (v.capacity() - v.size()) * sizeof(T);
  constexpr std::size_t page = 4096;
  parallel_for_chunks((bytes + page - 1) / page, threads,
                      [&](const std::size_t begin, const std::size_t end, unsigned int) {
                        for (std::size_t p = begin; p < end; ++p)
                          static_cast<volatile unsigned char*>(fresh)[p * page] = 0;
                      });
}

} // namespace labelmesh
