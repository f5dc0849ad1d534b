// The solution-adaptive remeshing loop: finite element error estimates refine the octree, and
// the image is meshed again on it.
//
//   for cycle = 0, 1, ...:
//     mesh the label map on the current octree       make_simplex_mesh_on_octree (mesher/pipeline)
//     hand it to deal.II, on one or N ranks           to_dealii, make_triangulation (fem/mesh.h)
//     solve and estimate the error per cell           the caller's CycleSolver
//     give each leaf the squared indicators of the cells whose centroid it holds
//     mark leaves (fixed fraction or fixed number, as deal.II's GridRefinement), split them,
//     merge families of small error where the geometry allows, restore 2:1
//
// Why not let deal.II refine its own cells? Their children are the parent's halves: a child of a
// cell on a curved interface keeps the parent's flat facet, so refinement never brings the mesh
// closer to the image's interfaces. Meshing the image again on a finer octree contours every
// interface from the image at every cycle. Leaves may become finer than the voxels (down to
// "Finest size"): labels are then those of the nearest voxel and interfaces stay on the voxel
// faces the image puts them on, so the geometry stays the image's while the elements shrink,
// which a singular solution needs. Within a voxel of the image's faces leaves stay at least a
// voxel wide (may_split in mesher/octree/build_octree.h): the ghost cells there are half a voxel
// thick.
//
// Cycle 0's octree is build_label_octree's for the meshing parameters as given (its "Min size"
// is the geometry's finest leaf); only the solution makes leaves finer than that. Coarsening
// never makes a leaf coarser than cycle 0's leaf there, so the geometry criteria always hold.
//
// Parallel: every rank holds the image and the (small) octree and applies the same marks;
// rank 0 alone meshes, and the cells reach the ranks through make_triangulation. Indicator sums
// per leaf are reduced over the ranks, so every rank marks the same leaves.
#pragma once

#include "fem/linear_problem.h"
#include "mesher/octree/build_octree.h"
#include "mesher/pipeline/make_tet_mesh.h"

#include <deal.II/base/convergence_table.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/grid/tria.h>
#include <deal.II/lac/vector.h>

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace labelmesh::fem {

enum class LeafMarking {
  fixed_fraction, // the leaves of largest error that hold a fraction of the squared estimate
  fixed_number    // a fraction of the leaves, those of largest error
};

struct RemeshingLoopSettings {
  unsigned int cycles = 8;          // meshes at most, cycle 0 included
  double tolerance = 0;             // stop once the estimate is at most this
  unsigned long max_dofs = 1000000; // stop once a cycle has at least this many DoFs
  LeafMarking marking = LeafMarking::fixed_fraction;
  double refine_fraction = 0.5;
  double coarsen_fraction = 0; // 0: no coarsening
  // Finest leaves the solution may ask for, in world units; 0: a 64th of the voxel (at most 256
  // times smaller than a voxel).
  double finest_size = 0;
  // Per cycle: OUTPUT-CYCLE.vtu (.pvtu on several ranks); empty: none.
  std::string output;
  // The convergence table as text (ConvergenceTable::write_text); empty: none.
  std::string table_file;
  bool verbose = true; // progress lines on rank 0

  // Subsection "Adaptive loop": Cycles, Tolerance, Maximum DoFs, Marking (fixed fraction |
  // fixed number), Refine fraction, Coarsen fraction, Finest size, Output, Convergence table.
  static void declare_parameters(dealii::ParameterHandler& prm);
  void parse_parameters(dealii::ParameterHandler& prm);
};

// What the loop hands the problem at each cycle.
template <int dim>
struct CycleInput {
  unsigned int cycle = 0;
  const dealii::Triangulation<dim>* tria = nullptr;
  // Per active cell (active_cell_index; zero off this rank): the level of the octree leaf that
  // holds its centroid, in voxels (log2 of the leaf width: -3 is an eighth of a voxel).
  dealii::Vector<float> leaf_level;
  // Where to write this cycle's solution (basename without extension), empty: do not write.
  std::string output;
};

// What the problem returns.
struct CycleOutput {
  dealii::Vector<float> indicators; // eta_K per active cell (active_cell_index), zero off-rank
  double estimate = 0;              // (sum eta_K^2)^(1/2) over all ranks
  // Against an exact solution, where one is known: L2, H1 seminorm, energy ||k^1/2 grad e||.
  std::optional<double> l2_error, h1_error, energy_error;
  unsigned long n_dofs = 0;
  double solve_seconds = 0, estimate_seconds = 0;
  // Quantities of interest (name, value; the same names every cycle), e.g. an elastic body's
  // compliance or its largest stress: columns of the convergence table and the progress line.
  std::vector<std::pair<std::string, double>> quantities;
};

template <int dim>
using CycleSolver = std::function<CycleOutput(const CycleInput<dim>&)>;

// One row of the loop's record, the same on every rank.
struct CycleRecord {
  unsigned int cycle = 0;
  std::size_t n_cells = 0, n_leaves = 0;
  unsigned long n_dofs = 0;
  int finest_level = 0; // of the leaves, in voxels (log2 of the width)
  double estimate = 0, l2_error = -1, h1_error = -1, energy_error = -1; // -1: unknown
  double mesh_seconds = 0, solve_seconds = 0, estimate_seconds = 0;
  // The mesh's checks, as labelmesh's report has them.
  double min_dihedral = 0, min_liu_joe = 0;
  // Largest |material volume / image volume - 1| (voxel counts, or fraction sums if soft).
  double max_volume_deviation = 0;
  std::size_t cells_below_floors = 0;
  bool conforming = false;
  std::size_t marked_refine = 0, merged = 0;
  std::vector<std::pair<std::string, double>> quantities; // CycleOutput's
};

// Copies a cycle's DoFs, estimate, errors and times into its record.
void record_solution(const CycleOutput& out, CycleRecord& record);

template <int dim>
class RemeshingLoop {
public:
  // mesh: the pipeline's parameters (adaptivity is switched on; its sizes give cycle 0's tree).
  RemeshingLoop(const LabelVolume<dim>& volume, const TetMeshParameters& mesh,
                const RemeshingLoopSettings& settings, MPI_Comm comm);

  // Runs the cycles until the tolerance, the DoF budget or the cycle count stops them.
  void run(const CycleSolver<dim>& solve);

  // Called on each cycle's mesh (on rank 0) before it goes to deal.II, e.g. to give the boundary
  // facets of an electrode their own boundary id.
  void set_mesh_hook(std::function<void(SimplexMesh<dim>&)> hook) { hook_ = std::move(hook); }

  const std::vector<CycleRecord>& records() const { return records_; }
  // cycle, cells, DoFs, leaves, finest, estimate, L2, H1, energy (where known), the quantities,
  // min dihedral, mesh/solve/estimate seconds; rates of the estimate and errors against DoFs.
  dealii::ConvergenceTable convergence_table() const;
  const LabelOctree<dim>& octree() const { return octree_; }

private:
  void mark_and_adapt(const std::vector<double>& leaf_error, CycleRecord& record);

  const LabelVolume<dim>& volume_;
  TetMeshParameters mesh_;
  RemeshingLoopSettings settings_;
  MPI_Comm comm_;
  LabelOctree<dim> geometry_; // cycle 0: coarsening stops at its leaves
  LabelOctree<dim> octree_;   // the current tree
  std::vector<CycleRecord> records_;
  std::function<void(SimplexMesh<dim>&)> hook_;
};

// The same problem on uniform meshes, one per leaf size (in voxels, e.g. 8, 4, 2, 1), as the
// loop's reference: the pipeline with every leaf at that size (the adaptive lattice with equal
// minimum, maximum and interface sizes, so the geometry is the loop's). Records as the loop's.
template <int dim>
std::vector<CycleRecord>
uniform_remeshing(const LabelVolume<dim>& volume, const TetMeshParameters& mesh,
                  const std::vector<double>& sizes_in_voxels, const CycleSolver<dim>& solve,
                  MPI_Comm comm, bool verbose = true,
                  const std::function<void(SimplexMesh<dim>&)>& hook = {});

// A ConvergenceTable of records (what RemeshingLoop::convergence_table gives).
dealii::ConvergenceTable convergence_table(const std::vector<CycleRecord>& records);

enum class ErrorKind { l2, h1, energy, estimate };

// The rate against DoFs between two records, -log(e_last / e_first) / log(N_last / N_first).
double dof_rate(const std::vector<CycleRecord>& records, std::size_t first, std::size_t last,
                ErrorKind kind);

} // namespace labelmesh::fem
