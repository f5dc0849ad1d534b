#include "mesher/report/huge_page_heap.h"

#include <cstdlib>
#include <fstream>
#include <mutex>
#include <string>

#if defined(__linux__) && defined(__GLIBC__)
#include <malloc.h>
#include <sys/mman.h>
#endif

namespace labelmesh {

bool reserve_huge_page_heap(const std::uint64_t bytes) {
#if defined(__linux__) && defined(__GLIBC__) && defined(MADV_HUGEPAGE)
  static std::mutex mutex;
  static std::uint64_t reserved = 0;
  const std::lock_guard<std::mutex> lock(mutex);
  if (reserved > 0 && bytes <= reserved)
    return true;
  if (const char* off = std::getenv("LABELMESH_HUGE_PAGES"); off && std::string(off) == "0")
    return false;
  // "[always] madvise never" or "always [madvise] never": only then does advice get huge pages.
  std::ifstream thp("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string modes;
  std::getline(thp, modes);
  if (modes.empty() || modes.find("[never]") != std::string::npos)
    return false;
  constexpr std::uint64_t huge_page = 2u << 20;
  if (bytes < 4 * huge_page)
    return false;
  // Large blocks from the heap rather than from mmap, the heap never trimmed (-1: never, as
  // mallopt(3) says; the largest int would be 2 GiB), and grown in large steps beyond the reserve.
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, -1);
  mallopt(M_TOP_PAD, 64 << 20);
  void* block = std::malloc(bytes);
  if (!block)
    return false;
  const auto begin = (reinterpret_cast<std::uintptr_t>(block) + huge_page - 1) & ~(huge_page - 1);
  const auto end = (reinterpret_cast<std::uintptr_t>(block) + bytes) & ~(huge_page - 1);
  const bool advised =
      end > begin && madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE) == 0;
  std::free(block); // back to the top of the heap, advised, for the run's allocations
  if (advised)
    reserved = bytes;
  return advised;
#else
  (void)bytes;
  return false;
#endif
}

} // namespace labelmesh
