// The heap on huge pages (mesher/report/huge_page_heap.h) for each MPI rank of a run: every rank
// of comm reserves its share of three quarters of what its node has (address space only; the
// rest for threads, files and libraries). Collective over comm.
#pragma once

#include <mpi.h>

namespace labelmesh {

bool reserve_huge_page_heap_on_ranks(MPI_Comm comm);

} // namespace labelmesh
