// Touches and frees N MiB of fresh memory, so that the next process finds the guest's memory
// backed by the host (compare_binaries.py --warm; tests/benchmarks/README.md: on this project's
// virtual machines memory the guest has not touched lately costs about 3 s per GiB at first
// touch, and which runs pay for it differs from run to run).
//
//   warm_memory MIB
#include <sys/mman.h>

#include <cstdio>
#include <cstdlib>

int main(int argc, char** argv) {
  const long mib = argc == 2 ? std::atol(argv[1]) : 0;
  if (mib <= 0) {
    std::fprintf(stderr, "usage: warm_memory MIB\n");
    return 2;
  }
  const std::size_t bytes = std::size_t(mib) << 20;
  void* block = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (block == MAP_FAILED) {
    std::fprintf(stderr, "warm_memory: cannot map %ld MiB\n", mib);
    return 1;
  }
  madvise(block, bytes, MADV_HUGEPAGE);
  for (std::size_t i = 0; i < bytes; i += 4096)
    static_cast<volatile char*>(block)[i] = 1;
  munmap(block, bytes);
  return 0;
}
