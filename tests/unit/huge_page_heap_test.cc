// The heap reserved on huge pages: the run's large blocks come from the advised reserve, whose
// pages the kernel may back with 2 MiB pages; the memory is usable as any other.
#include "mesher/report/huge_page_heap.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

namespace labelmesh {
namespace {

// The VmFlags of the mapping that holds address a ("" if none).
std::string vm_flags_at(const void* a) {
  const auto address = reinterpret_cast<std::uintptr_t>(a);
  std::ifstream smaps("/proc/self/smaps");
  std::string line;
  bool inside = false;
  while (std::getline(smaps, line)) {
    std::uintptr_t begin = 0, end = 0;
    char dash = 0;
    std::istringstream range(line);
    if (range >> std::hex >> begin >> dash >> end && dash == '-' &&
        line.find(':') > line.find(' ')) {
      inside = begin <= address && address < end;
      continue;
    }
    if (inside && line.rfind("VmFlags:", 0) == 0)
      return line;
  }
  return "";
}

TEST(HugePageHeap, LargeBlocksComeFromTheAdvisedReserve) {
  std::ifstream thp("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string modes;
  std::getline(thp, modes);
  if (modes.empty() || modes.find("[never]") != std::string::npos)
    GTEST_SKIP() << "transparent huge pages are off here";
  constexpr std::size_t mib = 1 << 20;
  // Too small a reserve to be worth it is refused.
  EXPECT_FALSE(reserve_huge_page_heap(mib));
  // More than 2 GiB, the largest trim threshold mallopt takes as a number: the reserve is kept
  // (address space only; nothing of it is touched but the block below).
  if (!reserve_huge_page_heap(3072 * mib))
    GTEST_SKIP() << "no 3 GiB of address space for the reserve";
  // Blocks larger than malloc's usual mmap threshold land in the advised heap ("hg").
  void* large = std::malloc(2560 * mib);
  ASSERT_NE(large, nullptr);
  std::string flags = vm_flags_at(static_cast<char*>(large) + 1280 * mib);
  EXPECT_NE(flags.find(" hg"), std::string::npos) << flags;
  std::free(large);
  const std::size_t bytes = 64 * mib;
  auto* block = static_cast<unsigned char*>(std::malloc(bytes));
  ASSERT_NE(block, nullptr);
  flags = vm_flags_at(block + bytes / 2);
  EXPECT_NE(flags.find(" hg"), std::string::npos) << flags;
  std::memset(block, 7, bytes);
  std::size_t sum = 0;
  for (std::size_t i = 0; i < bytes; i += 4096)
    sum += block[i];
  EXPECT_EQ(sum, 7 * (bytes / 4096));
  std::free(block);
  // A reserve as large as the one made is there already.
  EXPECT_TRUE(reserve_huge_page_heap(1024 * mib));
}

} // namespace
} // namespace labelmesh
