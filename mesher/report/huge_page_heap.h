// The heap on transparent huge pages, for runs that fill gigabytes.
//
// The first touch of each 4 KiB page costs a page fault: about 12 microseconds on this project's
// machines (virtual machines), so that a GiB of fresh memory costs 3 to 4 s, much of it in serial
// resizes. 2 MiB pages take 512 times fewer faults (measured in tests/benchmarks/README.md:
// Brodmann at 1 mm 6% faster, MNI152 8%, deal.II's side of meshing per rank 18%). Linux gives
// them to memory advised with MADV_HUGEPAGE where THP is in "madvise" mode (Debian's default),
// but glibc advises its heap only when GLIBC_TUNABLES=glibc.malloc.hugetlb=1 is set before the
// process starts. So the heap is grown once by what the run may need, advised, and kept: glibc
// serves the run's allocations from it. Untouched reserve is address space, not memory.
//
// LABELMESH_HUGE_PAGES=0 in the environment turns this off.
#pragma once

#include <cstdint>

namespace labelmesh {

// Grows the heap by bytes (address space only), advises it for huge pages, and keeps it: large
// blocks then come from the heap too (as they do already in every process that loads deal.II,
// whose SuperLU_DIST switches malloc's mmap off), and the heap is never trimmed. A reserve as
// large as one made before is not made again. Returns whether the reserve is there; false where
// it cannot be: not glibc on Linux, THP off, LABELMESH_HUGE_PAGES=0 or too small a reserve (then
// nothing has changed), the address space or the advice refused (then only malloc's settings
// above have).
bool reserve_huge_page_heap(std::uint64_t bytes);

} // namespace labelmesh
