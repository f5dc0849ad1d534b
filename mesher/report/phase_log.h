// Time, processor time and peak memory of each pipeline phase, and progress lines for long runs.
// A phase's processor seconds over its seconds is how many threads it kept busy on average,
// whatever else the machine is running; its speed-up falls short of that where the threads slow
// each other (a shared core, cache or memory bus).
#pragma once

#include <chrono>
#include <iostream>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include <sys/resource.h>

namespace labelmesh {

// Peak resident set size of this process so far, in MiB.
inline double peak_memory_mib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return double(usage.ru_maxrss) / 1024.0; // Linux reports KiB
}

// Processor time of this process so far (all threads), in seconds.
inline double process_cpu_seconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return double(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-6 * double(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

class PhaseLog {
public:
  struct Phase {
    std::string name;
    double seconds;
    double peak_memory_mib;
    double cpu_seconds; // all threads of the process
  };

  explicit PhaseLog(bool verbose = false) : verbose_(verbose) {}

  void begin(const std::string& name) {
    end();
    std::lock_guard<std::mutex> lock(mutex_);
    current_ = name;
    start_ = std::chrono::steady_clock::now();
    start_cpu_ = process_cpu_seconds();
    print("labelmesh: " + name + " ...");
  }

  void end() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (current_.empty())
      return;
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    phases_.push_back({current_, seconds, peak_memory_mib(), process_cpu_seconds() - start_cpu_});
    std::ostringstream line;
    line << "labelmesh: " << current_ << " done in " << seconds << " s (cpu "
         << phases_.back().cpu_seconds << " s, peak " << phases_.back().peak_memory_mib << " MiB)";
    print(line.str());
    current_.clear();
  }

  void note(const std::string& message) const {
    std::lock_guard<std::mutex> lock(mutex_);
    print("labelmesh:   " + message);
  }

  // For the watchdog (another thread): the running phase ("" between phases), the seconds since
  // it began and since the last progress line.
  struct State {
    std::string phase;
    double seconds_in_phase = 0;
    double seconds_since_line = 0;
  };
  State state() const {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto now = std::chrono::steady_clock::now();
    return {current_, std::chrono::duration<double>(now - start_).count(),
            std::chrono::duration<double>(now - last_line_).count()};
  }

  // A line from the watchdog, printed like the others.
  void heartbeat(const std::string& message) const {
    std::lock_guard<std::mutex> lock(mutex_);
    print("labelmesh:   " + message);
  }

  bool verbose() const { return verbose_; }

  const std::vector<Phase>& phases() const { return phases_; }

private:
  // Called with mutex_ held.
  void print(const std::string& line) const {
    last_line_ = std::chrono::steady_clock::now();
    if (verbose_)
      std::cerr << line << std::endl;
  }

  bool verbose_;
  std::string current_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  double start_cpu_ = 0;
  mutable std::chrono::steady_clock::time_point last_line_ = start_;
  std::vector<Phase> phases_;
  mutable std::mutex mutex_; // progress lines come from worker threads and the watchdog
};

} // namespace labelmesh
