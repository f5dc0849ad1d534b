// The same problems on 2 MPI ranks (parallel::fullydistributed::Triangulation built on rank 0,
// METIS partition) and serially (rank 0, MPI_COMM_SELF): the solutions must agree to 1e-10
// relative at every DoF (matched by support point). Run by ctest with mpirun -np 2.
#include "fem/elasticity.h"
#include "fem/mesh.h"
#include "fem/nested_spheres.h"
#include "fem/poisson.h"
#include "mesher/dealii/mesh_per_rank.h"
#include "mesher/dealii/to_dealii.h"
#include "mesher/pipeline/make_tet_mesh.h"
#include "mesher/volume/phantoms.h"
#include "tests/fem/fem_test_meshes.h"
#include "tests/fem/kellogg_loop.h"

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/distributed/fully_distributed_tria.h>
#include <deal.II/grid/tria.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_iterator.h>

#include <gtest/gtest.h>

#include <cmath>
#include <map>

using namespace labelmesh;
using namespace labelmesh::fem;

namespace {

const MPI_Comm world = MPI_COMM_WORLD;
bool root() {
  return dealii::Utilities::MPI::this_mpi_process(world) == 0;
}

// max |a - b| / max |b| over DoFs matched by (component, support point); on rank 0.
double relative_difference(const std::vector<NodalValue<3>>& a,
                           const std::vector<NodalValue<3>>& b) {
  EXPECT_EQ(a.size(), b.size());
  if (a.size() != b.size())
    return 1;
  double diff = 0, scale = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].component, b[i].component);
    EXPECT_LT(a[i].point.distance(b[i].point), 1e-12) << "DoF " << i << " at " << a[i].point;
    diff = std::max(diff, std::abs(a[i].value - b[i].value));
    scale = std::max(scale, std::abs(b[i].value));
  }
  return diff / scale;
}

// Every rank owns a part, and the parts add up to the serial mesh.
void expect_partitioned(const dealii::Triangulation<3>& tria, const std::size_t serial_cells) {
  EXPECT_NE(dynamic_cast<const dealii::parallel::fullydistributed::Triangulation<3>*>(&tria),
            nullptr);
  std::size_t owned = 0;
  for (const auto& cell : tria.active_cell_iterators())
    owned += cell->is_locally_owned();
  EXPECT_GT(dealii::Utilities::MPI::min(owned, world), 0u);
  EXPECT_EQ(dealii::Utilities::MPI::sum(owned, world), serial_cells);
}

void spheres_on_two_ranks(const unsigned int n, const ImageForm form, const MeshKind kind,
                          const unsigned int degree, const SolverSettings& solver) {
  ASSERT_EQ(dealii::Utilities::MPI::n_mpi_processes(world), 2u) << "run with mpirun -np 2";
  NestedSpheres problem;
  problem.k_shell = 10;
  const auto tria = nested_spheres_triangulation(n, form, kind, world);
  PoissonSettings<3> settings;
  settings.degree = degree;
  settings.conductivity =
      MaterialTable("Conductivity", {{1, problem.k_core}, {2, problem.k_shell}});
  settings.source = std::make_shared<dealii::Functions::ConstantFunction<3>>(1.0);
  const auto outer = std::make_shared<dealii::ScalarFunctionFromFunctionObject<3>>(
      [problem](const dealii::Point<3>& x) { return problem.value(x.norm(), 2); });
  settings.dirichlet[6] = outer;
  settings.solver = solver;

  Poisson<3> parallel(*tria, settings);
  const SolveReport report = parallel.run();
  const ErrorNorms parallel_error = parallel.error(problem.exact());
  const auto parallel_values = parallel.gather_nodal_values();

  std::size_t serial_cells = 0;
  if (root()) {
    const auto serial_tria = nested_spheres_triangulation(n, form, kind, MPI_COMM_SELF);
    serial_cells = serial_tria->n_active_cells();
    Poisson<3> serial(*serial_tria, settings);
    const SolveReport serial_report = serial.run();
    const ErrorNorms serial_error = serial.error(problem.exact());
    const double d = relative_difference(parallel_values, serial.gather_nodal_values());
    std::cout << to_string(form) << " " << to_string(kind) << " n=" << n << " degree " << degree
              << ", " << report.method << ": " << serial.n_dofs() << " DoFs, 2 ranks "
              << report.iterations << " its / serial " << serial_report.iterations
              << " its, max relative difference " << d << ", L2 error " << parallel_error.l2
              << " / " << serial_error.l2 << std::endl;
    EXPECT_LE(d, 1e-10);
    EXPECT_NEAR(parallel_error.l2, serial_error.l2, 1e-10 * serial_error.l2);
    EXPECT_NEAR(parallel_error.h1_seminorm, serial_error.h1_seminorm,
                1e-10 * serial_error.h1_seminorm);
  }
  expect_partitioned(*tria, dealii::Utilities::MPI::broadcast(world, serial_cells, 0));
}

SolverSettings solver(const SolverKind kind, const double tolerance) {
  SolverSettings s;
  s.kind = kind;
  s.tolerance = tolerance;
  return s;
}

} // namespace

TEST(TwoRanks, PoissonSoftSpheresP1Amg) {
  spheres_on_two_ranks(32, ImageForm::soft, MeshKind::labelmesh, 1,
                       solver(SolverKind::cg_amg, 1e-13));
}

TEST(TwoRanks, PoissonSoftSpheresP2Mumps) {
  spheres_on_two_ranks(16, ImageForm::soft, MeshKind::labelmesh, 2, solver(SolverKind::mumps, 0));
}

TEST(TwoRanks, PoissonStaircaseQ1Amg) {
  spheres_on_two_ranks(32, ImageForm::binary, MeshKind::staircase, 1,
                       solver(SolverKind::cg_amg, 1e-13));
}

TEST(TwoRanks, ElasticityBarExactAndEqualToSerial) {
  const auto generate = [](dealii::Triangulation<3>& t) {
    test_meshes::mesh_volume(test_meshes::two_halves(8, 4, 4, 0.125), false, t);
  };
  dealii::ParameterHandler prm;
  ElasticitySettings<3>::declare_parameters(prm);
  parse_parameter_string(prm, "subsection Elasticity\n"
                              "  set Young's modulus = 1: 1, 2: 2\n"
                              "  set Poisson's ratio = 1: 0.2, 2: 0.4\n"
                              "  set Displacement = 0: 0, *, *; 2: *, 0, *; 4: *, *, 0\n"
                              "  set Traction = 1: 0.3, 0, 0\n"
                              "end\nsubsection Solver\n  set Tolerance = 1e-13\nend\n");
  ElasticitySettings<3> settings;
  settings.parse_parameters(prm);
  const auto tria = make_triangulation<3>(world, generate);
  Elasticity<3> parallel(*tria, settings);
  parallel.run();
  const auto values = parallel.gather_nodal_values();
  if (root()) {
    dealii::Triangulation<3> serial_tria;
    generate(serial_tria);
    Elasticity<3> serial(serial_tria, settings);
    serial.run();
    EXPECT_LE(relative_difference(values, serial.gather_nodal_values()), 1e-10);
    double error = 0;
    for (const auto& v : values) {
      const double exact =
          v.component == 0 ? (v.point[0] < 0 ? 0.3 * (v.point[0] + 0.5) : 0.15 + 0.15 * v.point[0])
                           : -0.2 * 0.3 * (v.point[v.component] + 0.25);
      error = std::max(error, std::abs(v.value - exact));
    }
    EXPECT_LT(error, 1e-10);
  }
}

TEST(TwoRanks, MeshingErrorOnRankZeroReachesEveryRank) {
  try {
    make_triangulation<3>(
        world, [](dealii::Triangulation<3>&) { throw Error("cannot read 'missing.nii.gz'"); });
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "cannot read 'missing.nii.gz'");
  }
}

TEST(TwoRanks, RemeshingLoopGivesTheSerialMeshesAndErrors) {
  // Kellogg's problem (gamma = 0.1) through the loop on both ranks (the image meshed on rank 0,
  // the cells distributed, the indicators summed per leaf over the ranks) and on each rank
  // alone: the same trees, meshes and errors.
  const KelloggLoop parallel = run_kellogg_loop(Kellogg(), 4, {}, world);
  const KelloggLoop serial = run_kellogg_loop(Kellogg(), 4, {}, MPI_COMM_SELF);
  ASSERT_EQ(parallel.cycles.size(), serial.cycles.size());
  for (std::size_t i = 0; i < serial.cycles.size(); ++i) {
    const CycleRecord &p = parallel.cycles[i], &s = serial.cycles[i];
    EXPECT_EQ(p.n_cells, s.n_cells) << "cycle " << i;
    EXPECT_EQ(p.n_leaves, s.n_leaves) << "cycle " << i;
    EXPECT_EQ(p.n_dofs, s.n_dofs) << "cycle " << i;
    EXPECT_NEAR(p.energy_error, s.energy_error, 1e-10 * s.energy_error) << "cycle " << i;
    // Indicators are floats (deal.II estimators use Vector<float>), summed in another order.
    EXPECT_NEAR(p.estimate, s.estimate, 1e-6 * s.estimate) << "cycle " << i;
  }
  ASSERT_EQ(parallel.octree.tree.n_leaves(), serial.octree.tree.n_leaves());
  for (std::size_t l = 0; l < serial.octree.tree.n_leaves(); ++l) {
    EXPECT_EQ(parallel.octree.tree.leaves()[l].anchor, serial.octree.tree.leaves()[l].anchor);
    EXPECT_EQ(parallel.octree.tree.leaves()[l].level, serial.octree.tree.leaves()[l].level);
  }
}

namespace {

// Every cell a rank has (owned and ghost) is the whole mesh's cell of its coarse id, to the bit:
// vertices in order, material, and the boundary ids of its faces.
void expect_cells_of_the_whole_mesh(const dealii::Triangulation<3>& tria, const TetMesh& whole) {
  std::map<std::array<std::uint32_t, 3>, BoundaryId> boundary;
  for (std::size_t f = 0; f < whole.boundary_facets.size(); ++f) {
    auto key = whole.boundary_facets[f];
    std::sort(key.begin(), key.end());
    boundary[key] = whole.boundary_ids[f];
  }
  std::size_t owned = 0, ghosts = 0, boundary_faces = 0;
  for (const auto& cell : tria.active_cell_iterators()) {
    ASSERT_FALSE(cell->is_artificial());
    (cell->is_locally_owned() ? owned : ghosts) += 1;
    const std::size_t c = cell->id().get_coarse_cell_id();
    ASSERT_LT(c, whole.n_cells());
    EXPECT_EQ(cell->material_id(), dealii::types::material_id(whole.materials[c]));
    for (unsigned int k = 0; k < 4; ++k)
      for (int d = 0; d < 3; ++d)
        ASSERT_EQ(cell->vertex(k)[d], whole.vertices[whole.cells[c][k]][d]) << "cell " << c;
    if (!cell->is_locally_owned())
      continue;
    for (const unsigned int f : cell->face_indices()) {
      if (!cell->face(f)->at_boundary())
        continue;
      std::array<std::uint32_t, 3> key;
      for (unsigned int k = 0; k < 3; ++k)
        key[k] = whole.cells[c][cell->reference_cell().face_to_cell_vertices(f, k, 1)];
      std::sort(key.begin(), key.end());
      const auto it = boundary.find(key);
      ASSERT_NE(it, boundary.end()) << "cell " << c << " face " << f;
      EXPECT_EQ(cell->face(f)->boundary_id(), it->second);
      ++boundary_faces;
    }
  }
  EXPECT_GT(owned, 0u);
  EXPECT_GT(ghosts, 0u);
  EXPECT_EQ(dealii::Utilities::MPI::sum(owned, world), whole.n_cells());
  EXPECT_EQ(dealii::Utilities::MPI::sum(boundary_faces, world), whole.boundary_facets.size());
}

} // namespace

TEST(TwoRanks, MeshPerRankIsTheWholeMesh) {
  // Many labels meeting at lines and points, and coarser leaves on a polycrystal: each rank
  // meshes its slab, and the ranks' cells are the serial mesh's.
  MeshingParameters coarse;
  coarse.size = 2.0 / 40;
  for (const auto& [volume, parameters] :
       {std::pair{phantoms::sector_junctions(32, 7), MeshingParameters()},
        std::pair{phantoms::voronoi_polycrystal(40, 10, 3), coarse}}) {
    dealii::parallel::fullydistributed::Triangulation<3> tria(world);
    const PerRankMeshReport report = mesh_per_rank(volume, parameters, tria);
    const TetMesh whole = mesh_tetrahedra(volume, parameters);
    EXPECT_EQ(report.global_cells, whole.n_cells());
    EXPECT_LT(report.owned_cells, whole.n_cells());
    expect_cells_of_the_whole_mesh(tria, whole);
  }
}

TEST(TwoRanks, PoissonOnAMeshPerRankIsTheSerialSolution) {
  // The soft spheres meshed per rank (raw elements) and serially: the same P1 solution.
  NestedSpheres problem;
  problem.k_shell = 10;
  const LabelVolume<3> volume = phantoms::nested_spheres<3>(24, 0.25, 0.40, true);
  dealii::parallel::fullydistributed::Triangulation<3> tria(world);
  mesh_per_rank(volume, MeshingParameters(), tria);
  PoissonSettings<3> settings;
  settings.conductivity =
      MaterialTable("Conductivity", {{1, problem.k_core}, {2, problem.k_shell}});
  settings.source = std::make_shared<dealii::Functions::ConstantFunction<3>>(1.0);
  settings.dirichlet[6] = std::make_shared<dealii::ScalarFunctionFromFunctionObject<3>>(
      [problem](const dealii::Point<3>& x) { return problem.value(x.norm(), 2); });
  settings.solver = solver(SolverKind::cg_amg, 1e-13);
  Poisson<3> parallel(tria, settings);
  parallel.run();
  const ErrorNorms parallel_error = parallel.error(problem.exact());
  const auto values = parallel.gather_nodal_values();
  if (root()) {
    dealii::Triangulation<3> serial_tria;
    to_dealii(mesh_tetrahedra(volume, MeshingParameters()), serial_tria);
    Poisson<3> serial(serial_tria, settings);
    serial.run();
    const ErrorNorms serial_error = serial.error(problem.exact());
    EXPECT_LE(relative_difference(values, serial.gather_nodal_values()), 1e-10);
    EXPECT_NEAR(parallel_error.h1_seminorm, serial_error.h1_seminorm,
                1e-10 * serial_error.h1_seminorm);
  }
}

TEST(TwoRanks, MeshPerRankErrorsReachEveryRank) {
  // One grid-point layer for two ranks, and an image of background only: every rank throws
  // the same Error, and none waits for the other.
  const auto expect_error = [](const LabelVolume<3>& volume, const MeshingParameters& parameters,
                               const std::string& part,
                               const PerRankImprovement& improvement = {}) {
    dealii::parallel::fullydistributed::Triangulation<3> tria(world);
    try {
      mesh_per_rank(volume, parameters, tria, nullptr, improvement);
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  MeshingParameters one_layer;
  one_layer.size = 1.0; // four-voxel leaves on a 4^3 image
  expect_error(phantoms::nested_spheres<3>(4), one_layer, "cannot cut 1 grid-point layers");
  LabelVolume<3> empty = phantoms::nested_spheres<3>(8);
  std::fill(empty.labels.begin(), empty.labels.end(), 0);
  expect_error(empty, MeshingParameters(), "nothing to mesh");
  // One slab for two ranks to improve.
  PerRankImprovement improve;
  improve.improve = true;
  improve.parameters.slabs = 1;
  expect_error(phantoms::nested_spheres<3>(16), MeshingParameters(), "1 slabs for 2 ranks",
               improve);
}

namespace {

// A cell by its vertices' coordinates (sorted, to the bit) and its material.
using CellKey = std::array<double, 13>;

std::vector<CellKey> owned_cell_keys(const dealii::Triangulation<3>& tria, double& volume) {
  std::vector<CellKey> keys;
  volume = 0;
  for (const auto& cell : tria.active_cell_iterators()) {
    if (!cell->is_locally_owned())
      continue;
    std::array<std::array<double, 3>, 4> x;
    for (unsigned int k = 0; k < 4; ++k)
      for (int d = 0; d < 3; ++d)
        x[k][d] = cell->vertex(k)[d];
    std::sort(x.begin(), x.end());
    CellKey key;
    for (int k = 0; k < 4; ++k)
      for (int d = 0; d < 3; ++d)
        key[3 * k + d] = x[k][d];
    key[12] = cell->material_id();
    keys.push_back(key);
    volume += cell->measure();
  }
  std::sort(keys.begin(), keys.end());
  return keys;
}

} // namespace

TEST(TwoRanks, ImprovedMeshPerRankIsTheOneRankMesh) {
  // Improved per rank in 2 and 3 slabs (on 2 ranks: one cut between the ranks, and one inside
  // rank 1 as well, each slab improved on its own in place): the cells of one rank alone with
  // the same slabs, and of the serial pipeline with the same slabs.
  const auto volume = phantoms::sector_junctions(32, 7);
  for (const std::size_t slabs : {2, 3}) {
    PerRankImprovement improvement;
    improvement.improve = true;
    improvement.parameters.slabs = unsigned(slabs);
    improvement.parameters.threads = 1;
    // The ranks are given their volume, whose voxels go once the elements exist; one rank
    // alone keeps its own.
    LabelVolume<3> given = volume;
    dealii::parallel::fullydistributed::Triangulation<3> tria(world);
    const PerRankMeshReport report =
        mesh_per_rank(std::move(given), MeshingParameters(), tria, nullptr, improvement);
    EXPECT_TRUE(given.labels.empty());
    EXPECT_EQ(given.size, volume.size);
    EXPECT_EQ(report.n_slabs, slabs);
    dealii::parallel::fullydistributed::Triangulation<3> alone(MPI_COMM_SELF);
    mesh_per_rank(volume, MeshingParameters(), alone, nullptr, improvement);
    double volume_here = 0, volume_alone = 0;
    const auto here = owned_cell_keys(tria, volume_here);
    const auto reference = owned_cell_keys(alone, volume_alone);
    EXPECT_GT(report.ghost_cells, 0u);
    EXPECT_EQ(dealii::Utilities::MPI::sum(here.size(), world), reference.size());
    std::size_t missing = 0;
    for (const auto& key : here)
      missing += !std::binary_search(reference.begin(), reference.end(), key);
    EXPECT_EQ(missing, 0u) << "slabs " << slabs;
    EXPECT_NEAR(dealii::Utilities::MPI::sum(volume_here, world), volume_alone,
                1e-10 * volume_alone); // summed in another order

    // One rank is the serial pipeline with as many slabs (make_tet_mesh, as `labelmesh mesh
    // --slabs` runs it).
    TetMeshParameters serial_parameters;
    serial_parameters.improvement = improvement.parameters;
    const TetMesh whole = make_tet_mesh(volume, serial_parameters).mesh;
    ASSERT_EQ(whole.n_cells(), reference.size());
    std::vector<CellKey> serial;
    for (std::size_t c = 0; c < whole.n_cells(); ++c) {
      std::array<std::array<double, 3>, 4> x;
      for (int k = 0; k < 4; ++k)
        for (int d = 0; d < 3; ++d)
          x[k][d] = whole.vertices[whole.cells[c][k]][d];
      std::sort(x.begin(), x.end());
      CellKey key;
      for (int k = 0; k < 4; ++k)
        for (int d = 0; d < 3; ++d)
          key[3 * k + d] = x[k][d];
      key[12] = whole.materials[c];
      serial.push_back(key);
    }
    std::sort(serial.begin(), serial.end());
    EXPECT_TRUE(serial == reference) << "slabs " << slabs;
  }
}

TEST(TwoRanks, MeshPerRankMeshesASlabAgainWhereItsRepairReachesFurther) {
  // Elements pulled back at 40% of their regular volume: 9 repair rounds on the whole image, more
  // than the first margin of 6 layers holds, so a rank meshes its slab again with a wider one,
  // alone, and frees the voxels it was given only once the repair ended within the margin. The
  // cells are still the whole mesh's.
  const auto volume = phantoms::sector_junctions(32, 7);
  MeshingParameters parameters;
  parameters.min_relative_volume = 0.4;
  for (const bool improve : {false, true}) {
    PerRankImprovement improvement;
    improvement.improve = improve;
    improvement.parameters.slabs = 3;
    improvement.parameters.threads = 1;
    LabelVolume<3> given = volume;
    dealii::parallel::fullydistributed::Triangulation<3> tria(world);
    const PerRankMeshReport report =
        mesh_per_rank(std::move(given), parameters, tria, nullptr, improvement);
    EXPECT_TRUE(given.labels.empty());
    EXPECT_GE(report.repair_rounds, 3u) << "the first margin suffices: nothing is tested";
    const unsigned int slabs_here = improve ? unsigned(report.end_slab - report.first_slab) : 1;
    EXPECT_GT(dealii::Utilities::MPI::max(report.attempts - slabs_here, world), 0u)
        << "no slab was meshed again";
    // Each slab's margin holds its own repair, not necessarily the other ranks'.
    EXPECT_TRUE(margin_suffices(report.slab, report.build.repair_rounds));
    if (!improve) {
      expect_cells_of_the_whole_mesh(tria, mesh_tetrahedra(volume, parameters));
      continue;
    }
    // Improved: the cells of one rank alone with the same slabs, which keeps its voxels.
    dealii::parallel::fullydistributed::Triangulation<3> alone(MPI_COMM_SELF);
    mesh_per_rank(volume, parameters, alone, nullptr, improvement);
    double volume_here = 0, volume_alone = 0;
    const auto here = owned_cell_keys(tria, volume_here);
    const auto reference = owned_cell_keys(alone, volume_alone);
    EXPECT_EQ(dealii::Utilities::MPI::sum(here.size(), world), reference.size());
    std::size_t missing = 0;
    for (const auto& key : here)
      missing += !std::binary_search(reference.begin(), reference.end(), key);
    EXPECT_EQ(missing, 0u);
  }
}
