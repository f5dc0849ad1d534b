#include "mesher/dealii/huge_page_heap_on_ranks.h"

#include "mesher/report/huge_page_heap.h"
#include "mesher/report/memory_budget.h"

namespace labelmesh {

bool reserve_huge_page_heap_on_ranks(const MPI_Comm comm) {
  MPI_Comm node;
  MPI_Comm_split_type(comm, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node);
  int ranks_on_node = 1;
  MPI_Comm_size(node, &ranks_on_node);
  MPI_Comm_free(&node);
  return reserve_huge_page_heap(available_memory_bytes() / 4 * 3 / std::uint64_t(ranks_on_node));
}

} // namespace labelmesh
