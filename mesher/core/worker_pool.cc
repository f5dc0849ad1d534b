#include "mesher/core/worker_pool.h"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <pthread.h>
#include <thread>
#include <vector>

namespace labelmesh::internal {

namespace {

// Loops come in quick succession (a step of the improvement runs dozens): workers and the caller
// poll for a while before they sleep, since waking a sleeping thread takes about 60
// microseconds on a virtual machine here. They poll by yielding, so that on a machine with more
// threads than cores (tests side by side, MPI ranks with threads) the poll gives its core away.
constexpr std::chrono::microseconds poll_time(200);

template <typename Ready>
bool poll(const Ready& ready) {
  const auto until = std::chrono::steady_clock::now() + poll_time;
  do {
    if (ready())
      return true;
    std::this_thread::yield();
  } while (std::chrono::steady_clock::now() < until);
  return ready();
}

class WorkerPool {
public:
  bool run(const unsigned int n, void (*job)(void*, unsigned int), void* context) {
    // (Not a mutex: the caller of a loop inside a loop already holds it.)
    bool expected = false;
    if (!in_use_.compare_exchange_strong(expected, true, std::memory_order_acquire))
      return false;
    struct Release {
      std::atomic<bool>& flag;
      ~Release() { flag.store(false, std::memory_order_release); }
    } release{in_use_};
    while (workers_.size() + 1 < n) {
      const unsigned int index = static_cast<unsigned int>(workers_.size()) + 1;
      workers_.emplace_back([this, index] { work(index); });
      workers_.back().detach(); // kept for the process's life; exit does not wait for them
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      job_ = job;
      context_ = context;
      executors_ = n;
      unfinished_.store(n - 1, std::memory_order_relaxed);
      generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    try {
      job(context, 0);
    } catch (...) {
      wait_for_workers();
      throw;
    }
    wait_for_workers();
    return true;
  }

private:
  void wait_for_workers() {
    if (poll([this] { return unfinished_.load(std::memory_order_acquire) == 0; }))
      return;
    std::unique_lock<std::mutex> lock(mutex_);
    finished_.wait(lock, [this] { return unfinished_.load(std::memory_order_acquire) == 0; });
  }

  void work(const unsigned int index) {
    std::uint64_t seen = 0;
    for (;;) {
      poll([&] { return generation_.load(std::memory_order_acquire) != seen; });
      void (*job)(void*, unsigned int);
      void* context;
      unsigned int executors;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [&] { return generation_.load(std::memory_order_relaxed) != seen; });
        seen = generation_.load(std::memory_order_relaxed);
        job = job_;
        context = context_;
        executors = executors_;
      }
      if (index >= executors)
        continue; // a job for fewer threads than there are workers
      job(context, index);
      if (unfinished_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
        std::lock_guard<std::mutex> lock(mutex_);
        finished_.notify_one();
      }
    }
  }

  std::atomic<bool> in_use_{false}; // taken by the caller of a job
  std::mutex mutex_;                // guards the job's description and the sleeps
  std::condition_variable wake_, finished_;
  std::vector<std::thread> workers_;
  std::atomic<std::uint64_t> generation_{0};
  std::atomic<unsigned int> unfinished_{0};
  void (*job_)(void*, unsigned int) = nullptr;
  void* context_ = nullptr;
  unsigned int executors_ = 0;
};

// Never destroyed: detached workers may still wait on it while the process exits. A child of
// fork() has none of the workers: it starts a pool of its own.
std::atomic<WorkerPool*> the_pool{nullptr};

} // namespace

bool run_on_workers(const unsigned int n, void (*job)(void*, unsigned int), void* context) {
  static const bool made = [] {
    the_pool.store(new WorkerPool);
    pthread_atfork(nullptr, nullptr, [] { the_pool.store(new WorkerPool); });
    return true;
  }();
  (void)made;
  return the_pool.load()->run(n, job, context);
}

} // namespace labelmesh::internal
