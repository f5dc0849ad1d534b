// How much memory a run may still take, and what a meshing run will need, so that a run which
// cannot fit is refused with one line before it allocates (instead of the kernel's OOM killer, or
// a bad_alloc deep inside a phase, minutes later).
#pragma once

#include <cstdint>
#include <string>

namespace labelmesh {

// Bytes this process may still allocate: the least of the kernel's MemAvailable, the cgroup's
// memory.max less its memory.current, and the address-space limit (RLIMIT_AS, RLIMIT_DATA) less
// what is mapped now. The environment variable LABELMESH_MEMORY_LIMIT (bytes, or with a K, M or
// G suffix) lowers it further, for tests and shared machines.
std::uint64_t available_memory_bytes();

// "1.4 GiB", "230 MiB".
std::string memory_text(std::uint64_t bytes);

// Throws Error("<what> needs about A, but only B are available<advice>") if bytes exceeds the
// available memory.
void require_memory(std::uint64_t bytes, const std::string& what, const std::string& advice = "");

} // namespace labelmesh
