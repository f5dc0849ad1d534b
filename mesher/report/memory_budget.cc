#include "mesher/report/memory_budget.h"

#include "mesher/core/types.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include <sys/resource.h>

namespace labelmesh {
namespace {

constexpr std::uint64_t unlimited = std::numeric_limits<std::uint64_t>::max();

// A "key: N kB" line of a /proc file, in bytes.
std::uint64_t proc_kib(const char* file, const std::string& key) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key + ":", 0) == 0) {
      std::istringstream fields(line.substr(key.size() + 1));
      std::uint64_t kib = 0;
      if (fields >> kib)
        return kib * 1024;
    }
  return unlimited;
}

std::uint64_t file_number(const char* file) {
  std::ifstream in(file);
  std::string text;
  if (!(in >> text) || text == "max")
    return unlimited;
  char* end = nullptr;
  const unsigned long long x = std::strtoull(text.c_str(), &end, 10);
  return end && *end == 0 ? x : unlimited;
}

std::uint64_t environment_limit() {
  const char* text = std::getenv("LABELMESH_MEMORY_LIMIT");
  if (!text || !*text)
    return unlimited;
  char* end = nullptr;
  const double x = std::strtod(text, &end);
  if (!(x > 0) || !end)
    return unlimited;
  const char unit = static_cast<char>(*end | 0x20);
  const double scale = unit == 'k'   ? 1024.0
                       : unit == 'm' ? 1048576.0
                       : unit == 'g' ? 1073741824.0
                                     : 1;
  return static_cast<std::uint64_t>(x * scale);
}

std::uint64_t rlimit_left(int resource, std::uint64_t used) {
  rlimit limit{};
  if (getrlimit(resource, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY)
    return unlimited;
  const auto cap = static_cast<std::uint64_t>(limit.rlim_cur);
  return cap > used ? cap - used : 0;
}

} // namespace

std::uint64_t available_memory_bytes() {
  std::uint64_t available = proc_kib("/proc/meminfo", "MemAvailable");
  const std::uint64_t cgroup_max = file_number("/sys/fs/cgroup/memory.max");
  const std::uint64_t cgroup_now = file_number("/sys/fs/cgroup/memory.current");
  if (cgroup_max != unlimited && cgroup_now != unlimited)
    available = std::min(available, cgroup_max > cgroup_now ? cgroup_max - cgroup_now : 0);
  const std::uint64_t mapped = proc_kib("/proc/self/status", "VmSize");
  const std::uint64_t data = proc_kib("/proc/self/status", "VmData");
  if (mapped != unlimited)
    available = std::min(available, rlimit_left(RLIMIT_AS, mapped));
  if (data != unlimited)
    available = std::min(available, rlimit_left(RLIMIT_DATA, data));
  const std::uint64_t resident = proc_kib("/proc/self/status", "VmRSS");
  const std::uint64_t forced = environment_limit();
  if (forced != unlimited)
    available = std::min(available, forced > resident ? forced - resident : 0);
  return available;
}

std::string memory_text(std::uint64_t bytes) {
  char text[32];
  if (bytes >= (std::uint64_t(1) << 30))
    std::snprintf(text, sizeof(text), "%.1f GiB", double(bytes) / double(1 << 30));
  else
    std::snprintf(text, sizeof(text), "%.0f MiB", double(bytes) / double(1 << 20));
  return text;
}

void require_memory(std::uint64_t bytes, const std::string& what, const std::string& advice) {
  const std::uint64_t available = available_memory_bytes();
  if (bytes > available)
    throw Error(what + " needs about " + memory_text(bytes) + ", but only " +
                memory_text(available) + " are available" + advice);
}

} // namespace labelmesh
