// A thread beside a long run: it prints a progress line when a phase has been silent for a few
// seconds (some phases, such as a Ceres solve, report nothing for minutes on hostile input), and
// stops the run cleanly when its time limit passes: every registered output and temporary file is
// removed, one error line names the phase, and the process exits with status 124 (as timeout(1)).
#pragma once

#include "mesher/report/phase_log.h"

#include <condition_variable>
#include <mutex>
#include <thread>

namespace labelmesh {

class Watchdog {
public:
  // time_limit: seconds from construction, 0 for none; heartbeat: seconds of silence before a
  // progress line (only if the log is verbose).
  Watchdog(const PhaseLog& log, double time_limit, double heartbeat = 5.0);
  ~Watchdog();

  Watchdog(const Watchdog&) = delete;
  Watchdog& operator=(const Watchdog&) = delete;

  static constexpr int exit_status = 124;

private:
  void watch();

  const PhaseLog& log_;
  const double time_limit_;
  const double heartbeat_;
  const std::chrono::steady_clock::time_point start_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  std::thread thread_;
};

} // namespace labelmesh
