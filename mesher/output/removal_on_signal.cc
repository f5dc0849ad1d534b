#include "mesher/output/removal_on_signal.h"

#include <atomic>
#include <csignal>
#include <cstring>
#include <mutex>

#include <unistd.h>

namespace labelmesh {
namespace {

// Fixed storage, so the handler touches no allocator: a slot is published by its flag.
constexpr int n_slots = 512;
constexpr std::size_t max_path = 4096;
char paths[n_slots][max_path];
std::atomic<bool> in_use[n_slots];
std::mutex registration;

void remove_all() {
  for (int i = 0; i < n_slots; ++i)
    if (in_use[i].load(std::memory_order_acquire))
      ::unlink(paths[i]);
}

void write_line(const char* message) {
  const std::size_t n = std::strlen(message);
  if (::write(STDERR_FILENO, message, n) < 0 || ::write(STDERR_FILENO, "\n", 1) < 0)
    return;
}

extern "C" void on_signal(int signal) {
  remove_all();
  write_line(signal == SIGINT    ? "labelmesh: error: interrupted (SIGINT); no output written"
             : signal == SIGTERM ? "labelmesh: error: terminated (SIGTERM); no output written"
                                 : "labelmesh: error: hung up (SIGHUP); no output written");
  // End with the signal itself, so that the caller (a shell, a job system) sees what happened.
  std::signal(signal, SIG_DFL);
  std::raise(signal);
}

void install_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    struct sigaction action {};
    action.sa_handler = on_signal;
    sigemptyset(&action.sa_mask);
    for (const int s : {SIGINT, SIGTERM, SIGHUP}) {
      struct sigaction old {};
      // A signal the caller ignores (nohup) stays ignored.
      if (sigaction(s, nullptr, &old) == 0 && old.sa_handler == SIG_IGN)
        continue;
      sigaction(s, &action, nullptr);
    }
  });
}

} // namespace

int remove_on_signal(const std::string& path) {
  install_handlers();
  if (path.size() + 1 > max_path)
    return -1;
  std::lock_guard<std::mutex> lock(registration);
  for (int i = 0; i < n_slots; ++i)
    if (!in_use[i].load(std::memory_order_relaxed)) {
      std::memcpy(paths[i], path.c_str(), path.size() + 1);
      in_use[i].store(true, std::memory_order_release);
      return i;
    }
  return -1;
}

void forget_file(int handle) {
  if (handle >= 0 && handle < n_slots)
    in_use[handle].store(false, std::memory_order_release);
}

void remove_registered_files_and_exit(const char* message, int status) {
  remove_all();
  write_line(message);
  ::_exit(status);
}

} // namespace labelmesh
