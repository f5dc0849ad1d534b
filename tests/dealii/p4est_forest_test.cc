// Quad and hex meshes on p4est directly (to_p4est_connectivity, without a deal.II
// triangulation): the connectivity's faces are the mesh's faces; the forest, refined, 2:1 balanced
// (faces, edges and corners), partitioned, with a ghost layer and a Q1 node numbering with hanging
// nodes (p4est_lnodes), has exactly as many cells as parallel::distributed::Triangulation makes of
// the same mesh with the same cells refined. The HexP4est tests are collective: ctest also runs
// them on 2 MPI ranks.
#include "mesher/dealii/p4est_connectivity.h"
#include "mesher/dealii/to_dealii.h"
#include "mesher/elements/hex_builder.h"
#include "mesher/elements/hex_pinches.h"
#include "mesher/improvement/hex/improve_hex_mesh.h"
#include "mesher/volume/phantoms.h"
#include "mesher/volume/read_label_volume.h"
#include "tests/dealii/hex_test_meshes.h"

#include <deal.II/base/mpi.h>
#include <deal.II/distributed/tria.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_iterator.h>

#include <p4est_extended.h>
#include <p4est_ghost.h>
#include <p4est_lnodes.h>
#include <p8est_extended.h>
#include <p8est_ghost.h>
#include <p8est_lnodes.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <map>
#include <sstream>

namespace labelmesh {
namespace {

using test::cells_left_of;
using test::improved;
using test::with_background;

// p4est's 2D and 3D functions under one name each.
template <int dim>
struct P4est;
template <>
struct P4est<2> {
  using forest = p4est_t;
  using quadrant = p4est_quadrant_t;
  static constexpr auto connect_full = P4EST_CONNECT_FULL;
  static constexpr auto* new_forest = &p4est_new_ext;
  static constexpr auto* refine = &p4est_refine;
  static constexpr auto* balance = &p4est_balance;
  static constexpr auto* partition = &p4est_partition;
  static constexpr auto* ghost_new = &p4est_ghost_new;
  static constexpr auto* ghost_destroy = &p4est_ghost_destroy;
  static constexpr auto* lnodes_new = &p4est_lnodes_new;
  static constexpr auto* lnodes_destroy = &p4est_lnodes_destroy;
  static constexpr auto* destroy = &p4est_destroy;
};
template <>
struct P4est<3> {
  using forest = p8est_t;
  using quadrant = p8est_quadrant_t;
  static constexpr auto connect_full = P8EST_CONNECT_FULL;
  static constexpr auto* new_forest = &p8est_new_ext;
  static constexpr auto* refine = &p8est_refine;
  static constexpr auto* balance = &p8est_balance;
  static constexpr auto* partition = &p8est_partition;
  static constexpr auto* ghost_new = &p8est_ghost_new;
  static constexpr auto* ghost_destroy = &p8est_ghost_destroy;
  static constexpr auto* lnodes_new = &p8est_lnodes_new;
  static constexpr auto* lnodes_destroy = &p8est_lnodes_destroy;
  static constexpr auto* destroy = &p8est_destroy;
};

struct ForestCounts {
  std::uint64_t cells = 0;          // global quadrants after refinement and balance
  std::uint64_t hanging_cells = 0;  // cells with a hanging face or edge (lnodes face_code)
  std::uint64_t nodes = 0;          // global Q1 nodes, hanging ones not counted
  std::uint64_t max_rank_cells = 0; // the largest partition
};

// Collective: the mesh on p4est, trees (cells) with refine[t] refined once, then 2:1 balanced
// across faces, edges and corners, partitioned, ghosted and numbered for Q1.
template <int dim>
ForestCounts forest_counts(CubeMesh<dim> mesh, const std::vector<char>& refine) {
  using P = P4est<dim>;
  const MPI_Comm comm = MPI_COMM_WORLD;
  auto connectivity = to_p4est_connectivity(std::move(mesh));
  auto* forest = P::new_forest(comm, connectivity.get(), 0, 0, 1, 0, nullptr,
                               const_cast<char*>(refine.data()));
  P::refine(
      forest, 0,
      [](typename P::forest* f, p4est_topidx_t tree, typename P::quadrant* q) -> int {
        return q->level == 0 && static_cast<const char*>(f->user_pointer)[tree];
      },
      nullptr);
  P::balance(forest, P::connect_full, nullptr);
  P::partition(forest, 0, nullptr);
  auto* ghost = P::ghost_new(forest, P::connect_full);
  auto* lnodes = P::lnodes_new(forest, ghost, 1);

  ForestCounts counts;
  counts.cells = static_cast<std::uint64_t>(forest->global_num_quadrants);
  for (p4est_locidx_t e = 0; e < lnodes->num_local_elements; ++e)
    counts.hanging_cells += lnodes->face_code[e] != 0;
  counts.hanging_cells = dealii::Utilities::MPI::sum(counts.hanging_cells, comm);
  counts.nodes = dealii::Utilities::MPI::sum(static_cast<std::uint64_t>(lnodes->owned_count), comm);
  counts.max_rank_cells =
      dealii::Utilities::MPI::max(static_cast<std::uint64_t>(forest->local_num_quadrants), comm);
  P::lnodes_destroy(lnodes);
  P::ghost_destroy(ghost);
  P::destroy(forest);
  return counts;
}

// The mesh's interior faces, counted by their vertex sets after the pinch split p4est sees.
template <int dim>
std::size_t interior_faces(CubeMesh<dim> mesh) {
  split_pinched_vertices(mesh);
  std::map<std::array<std::uint32_t, CubeMesh<dim>::vertices_per_facet>, int> count;
  for (const auto& cell : mesh.cells)
    for (const auto& face : cube_face_table<dim>) {
      std::array<std::uint32_t, CubeMesh<dim>::vertices_per_facet> key;
      for (std::size_t i = 0; i < face.size(); ++i)
        key[i] = cell[face[i]];
      std::sort(key.begin(), key.end());
      ++count[key];
    }
  std::size_t shared = 0;
  for (const auto& [key, n] : count)
    shared += n == 2;
  return shared;
}

// Faces of the connectivity that lead to another tree or to another face of the same tree.
template <int dim, typename Connectivity>
std::size_t connected_faces(const Connectivity& conn) {
  constexpr int nf = 2 * dim;
  std::size_t connected = 0;
  for (p4est_topidx_t t = 0; t < conn.num_trees; ++t)
    for (int f = 0; f < nf; ++f)
      connected += conn.tree_to_tree[nf * t + f] != t || conn.tree_to_face[nf * t + f] != f;
  return connected;
}

template <int dim>
void expect_faces_are_the_mesh_faces(const CubeMesh<dim>& mesh) {
  const auto connectivity = to_p4est_connectivity(mesh);
  if constexpr (dim == 2)
    EXPECT_TRUE(p4est_connectivity_is_valid(connectivity.get()));
  else
    EXPECT_TRUE(p8est_connectivity_is_valid(connectivity.get()));
  EXPECT_EQ(static_cast<std::size_t>(connectivity->num_trees), mesh.n_cells());
  // Each interior face is seen from both of its trees; the rest are the boundary facets.
  const std::size_t interior = interior_faces(mesh);
  EXPECT_EQ(connected_faces<dim>(*connectivity), 2 * interior);
  EXPECT_EQ(mesh.n_cells() * CubeMesh<dim>::facets_per_cell - 2 * interior,
            mesh.boundary_facets.size());
}

TEST(P4estConnectivity, FacesAreTheMeshFaces) {
  expect_faces_are_the_mesh_faces(mesh_hexahedra(phantoms::nested_spheres<3>(16), {}));
  expect_faces_are_the_mesh_faces(mesh_hexahedra(phantoms::voronoi_polycrystal(16, 8, 2), {}));
  expect_faces_are_the_mesh_faces(mesh_hexahedra(phantoms::thin_sheets(16), {}));
  expect_faces_are_the_mesh_faces(mesh_hexahedra(phantoms::islands(16, 5), {}));
  expect_faces_are_the_mesh_faces(
      mesh_hexahedra(phantoms::random_noise<3>(10, 4, 1), with_background()));
  expect_faces_are_the_mesh_faces(improved(mesh_hexahedra(phantoms::thin_sheets(12), {})));
  expect_faces_are_the_mesh_faces(mesh_quadrilaterals(phantoms::random_noise<2>(24, 4, 3), {}));
  expect_faces_are_the_mesh_faces(mesh_quadrilaterals(phantoms::nested_spheres<2>(32), {}));
}

TEST(P4estConnectivity, RejectsBadMeshes) {
  EXPECT_THROW(to_p4est_connectivity(CubeMesh<3>{}), Error);
  auto mesh = mesh_hexahedra(phantoms::nested_spheres<3>(8), {});
  ASSERT_GT(mesh.n_cells(), 0u);
  mesh.materials.pop_back();
  EXPECT_THROW(to_p4est_connectivity(mesh), Error);
  mesh.materials.push_back(mesh.materials.back());
  std::swap(mesh.cells[0][0], mesh.cells[0][1]); // left-handed
  EXPECT_THROW(to_p4est_connectivity(mesh), Error);
  mesh.cells[0][0] = static_cast<std::uint32_t>(mesh.n_vertices());
  EXPECT_THROW(to_p4est_connectivity(mesh), Error);
}

// p4est straight from the mesh and through deal.II agree cell for cell in number.
template <int dim>
void expect_same_forest_as_dealii(const CubeMesh<dim>& mesh) {
  const auto refine = cells_left_of(mesh, 0.5);
  const ForestCounts direct = forest_counts(mesh, refine);
  EXPECT_GT(direct.cells, mesh.n_cells());
  EXPECT_GT(direct.hanging_cells, 0u);
  EXPECT_GT(direct.nodes, mesh.n_vertices());

  dealii::parallel::distributed::Triangulation<dim> tria(MPI_COMM_WORLD);
  to_dealii(mesh, tria);
  for (const auto& cell : tria.active_cell_iterators())
    if (cell->is_locally_owned() && refine[cell->index()])
      cell->set_refine_flag();
  tria.execute_coarsening_and_refinement();
  EXPECT_EQ(tria.n_global_active_cells(), direct.cells);
}

TEST(HexP4est, DirectForestMatchesTheDistributedTriangulation) {
  {
    SCOPED_TRACE("nested spheres");
    expect_same_forest_as_dealii(mesh_hexahedra(phantoms::nested_spheres<3>(16), {}));
  }
  {
    SCOPED_TRACE("thin sheets");
    expect_same_forest_as_dealii(mesh_hexahedra(phantoms::thin_sheets(16), {}));
  }
  {
    SCOPED_TRACE("islands");
    expect_same_forest_as_dealii(mesh_hexahedra(phantoms::islands(16, 5), {}));
  }
  {
    SCOPED_TRACE("improved random noise");
    expect_same_forest_as_dealii(improved(mesh_hexahedra(phantoms::random_noise<3>(8, 4, 1), {})));
  }
  {
    SCOPED_TRACE("random noise 2D");
    expect_same_forest_as_dealii(mesh_quadrilaterals(phantoms::random_noise<2>(24, 4, 3), {}));
  }
  {
    // Three tissues against the background, with many junctions and islands.
    SCOPED_TRACE("MNI152 at 4 voxels");
    const auto volume = read_label_volume<3>(std::string(LABELMESH_DATA_DIR) +
                                             "/mni152_pveseg/mni152_pveseg.nii.gz");
    MeshingParameters parameters;
    parameters.threads = 1;
    parameters.size = 4 * volume.spacing[0];
    expect_same_forest_as_dealii(mesh_hexahedra(volume, parameters));
  }
}

// Measurement, not part of the test run: LABELMESH_HEX_FOREST_FILES=a.msh,b.msh, .msh files
// written by the CLI, run on 2 ranks. Rank 0 reads each with check_for_distorted_cells, the others
// without; every rank then drops its deal.II triangulation and hands the mesh to p4est directly,
// where at most 100,000 cells (left of the 10th percentile of cell centres) are refined. For the
// meshes of millions of cells that parallel::distributed::Triangulation cannot take on this
// machine (tests/benchmarks/README.md, "p4est for meshes of millions of hexes").
TEST(HexP4est, DirectForestFromEnvironmentFiles) {
  const char* files = std::getenv("LABELMESH_HEX_FOREST_FILES");
  if (files == nullptr)
    GTEST_SKIP() << "LABELMESH_HEX_FOREST_FILES not set";
  test::for_each_listed_msh(files, [](const std::string& file, CubeMesh<3> mesh) {
    const auto refine =
        cells_left_of(mesh, std::min(0.1, 1e5 / static_cast<double>(mesh.n_cells())));
    const auto n_refined = static_cast<std::uint64_t>(std::count(refine.begin(), refine.end(), 1));
    const std::size_t n_cells = mesh.n_cells(), n_vertices = mesh.n_vertices();
    const ForestCounts counts = forest_counts(std::move(mesh), refine);
    EXPECT_GE(counts.cells, n_cells + 7 * n_refined);
    EXPECT_GT(counts.hanging_cells, 0u);
    EXPECT_GT(counts.nodes, n_vertices);
    const unsigned int n_ranks = dealii::Utilities::MPI::n_mpi_processes(MPI_COMM_WORLD);
    if (n_ranks > 1) {
      EXPECT_LT(counts.max_rank_cells, counts.cells);
    }
    if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
      std::cout << file << ": p4est on " << n_ranks << " ranks: " << n_refined << " cells refined, "
                << counts.cells << " cells after 2:1 balance (largest rank "
                << counts.max_rank_cells << "), " << counts.hanging_cells << " with hanging nodes, "
                << counts.nodes << " Q1 nodes" << std::endl;
  });
}

} // namespace
} // namespace labelmesh
