#include "mesher/report/watchdog.h"

#include "mesher/output/removal_on_signal.h"

#include <cmath>
#include <sstream>

namespace labelmesh {

Watchdog::Watchdog(const PhaseLog& log, double time_limit, double heartbeat)
    : log_(log), time_limit_(time_limit), heartbeat_(heartbeat),
      start_(std::chrono::steady_clock::now()) {
  if (time_limit_ > 0 || log_.verbose())
    thread_ = std::thread([this] { watch(); });
}

Watchdog::~Watchdog() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable())
    thread_.join();
}

void Watchdog::watch() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_) {
    wake_.wait_for(lock, std::chrono::milliseconds(250));
    if (stop_)
      return;
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const PhaseLog::State state = log_.state();
    if (time_limit_ > 0 && elapsed > time_limit_) {
      std::ostringstream line;
      line << "labelmesh: error: the time limit of " << time_limit_ << " s was reached"
           << (state.phase.empty() ? std::string() : " in phase '" + state.phase + "'")
           << "; no output written (raise --time-limit, or use a larger --size)";
      // The string outlives nothing: the process ends inside the call.
      remove_registered_files_and_exit(line.str().c_str(), exit_status);
    }
    if (log_.verbose() && !state.phase.empty() && state.seconds_since_line >= heartbeat_) {
      std::ostringstream line;
      line << "... still in " << state.phase << " (" << std::lround(state.seconds_in_phase)
           << " s)";
      log_.heartbeat(line.str());
    }
  }
}

} // namespace labelmesh
