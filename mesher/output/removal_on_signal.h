// Files that must not outlive an interrupted run: temporaries of AtomicFile and the outputs of a
// run not yet complete. SIGINT, SIGTERM (and SIGHUP) remove every registered file, print one line
// and end the process with the signal; so does a time limit (remove_registered_files_and_exit).
#pragma once

#include <string>

namespace labelmesh {

// Registers path for removal if the process is interrupted; returns a handle for forget_file.
// Installs the signal handlers on first use. At most a few hundred files at a time; beyond that,
// files are not registered (returns -1) rather than failing the write.
int remove_on_signal(const std::string& path);

// The file is complete (or already removed): an interruption leaves it alone.
void forget_file(int handle);

// Removes every registered file, writes message as one line on stderr and calls _exit(status).
// Async-signal-safe, callable from any thread (the time limit's watchdog).
[[noreturn]] void remove_registered_files_and_exit(const char* message, int status);

} // namespace labelmesh
