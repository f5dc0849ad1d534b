// Time and peak memory of each pipeline phase, and progress lines for long runs.
#pragma once

#include <chrono>
#include <iostream>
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

class PhaseLog {
public:
  struct Phase {
    std::string name;
    double seconds;
    double peak_memory_mib;
  };

  explicit PhaseLog(bool verbose = false) : verbose_(verbose) {}

  void begin(const std::string& name) {
    end();
    current_ = name;
    start_ = std::chrono::steady_clock::now();
    if (verbose_)
      std::cerr << "labelmesh: " << name << " ..." << std::endl;
  }

  void end() {
    if (current_.empty())
      return;
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    phases_.push_back({current_, seconds, peak_memory_mib()});
    if (verbose_)
      std::cerr << "labelmesh: " << current_ << " done in " << seconds << " s (peak "
                << phases_.back().peak_memory_mib << " MiB)" << std::endl;
    current_.clear();
  }

  void note(const std::string& message) const {
    if (verbose_)
      std::cerr << "labelmesh:   " << message << std::endl;
  }

  const std::vector<Phase>& phases() const { return phases_; }

private:
  bool verbose_;
  std::string current_;
  std::chrono::steady_clock::time_point start_;
  std::vector<Phase> phases_;
};

} // namespace labelmesh
