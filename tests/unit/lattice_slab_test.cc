// Meshing in slabs (per-rank meshing's first stage): the slabs' elements, put together, are the
// whole image's elements, vertex for vertex and bit for bit.
#include "mesher/elements/lattice_slab.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/elements/simplex_measure.h"
#include "mesher/volume/phantoms.h"

#include <gtest/gtest.h>

#include <map>

namespace labelmesh {
namespace {

template <int dim, std::size_t n>
std::array<std::uint64_t, n> ids_of(const std::array<std::uint32_t, n>& local,
                                    const std::vector<std::uint64_t>& ids) {
  std::array<std::uint64_t, n> out;
  for (std::size_t k = 0; k < n; ++k)
    out[k] = ids[local[k]];
  return out;
}

// The whole lattice's mesh in whole-lattice vertex numbers.
template <int dim>
struct NumberedMesh {
  std::vector<std::array<std::uint64_t, dim + 1>> cells;
  std::vector<Label> materials;
  std::vector<std::array<std::uint64_t, dim>> boundary, interfaces;
  std::vector<BoundaryId> boundary_ids;
  std::map<std::uint64_t, Point<dim>> positions;
};

// Appends the slab's owned elements and facets; ghosts (if given) receives its ghost cells.
template <int dim>
void append(const SimplexSlabMesh<dim>& slab, NumberedMesh<dim>& out,
            NumberedMesh<dim>* ghosts = nullptr) {
  const auto& m = slab.mesh;
  for (std::size_t c = 0; c < m.n_cells(); ++c) {
    const bool owned = c >= slab.cells_owned.begin && c < slab.cells_owned.end;
    NumberedMesh<dim>* to = owned ? &out : ghosts;
    if (!to)
      continue;
    to->cells.push_back(ids_of<dim>(m.cells[c], slab.vertex_ids));
    to->materials.push_back(m.materials[c]);
  }
  for (std::size_t f = slab.boundary_owned.begin; f < slab.boundary_owned.end; ++f) {
    out.boundary.push_back(ids_of<dim>(m.boundary_facets[f], slab.vertex_ids));
    out.boundary_ids.push_back(m.boundary_ids[f]);
  }
  for (std::size_t f = slab.interfaces_owned.begin; f < slab.interfaces_owned.end; ++f)
    out.interfaces.push_back(ids_of<dim>(m.interface_facets[f], slab.vertex_ids));
  for (std::size_t v = 0; v < m.n_vertices(); ++v) {
    const auto [it, inserted] = out.positions.emplace(slab.vertex_ids[v], m.vertices[v]);
    // A vertex in two slabs sits at the same place in both, to the bit.
    if (!inserted)
      EXPECT_TRUE(it->second == m.vertices[v]) << "vertex " << slab.vertex_ids[v];
  }
}

template <int dim>
void expect_slabs_make_the_whole_mesh(const LabelVolume<dim>& volume,
                                      const MeshingParameters& parameters, std::size_t n_slabs,
                                      unsigned int min_repair_rounds = 0) {
  // One slab of all layers is mesh_simplices itself, and gives its vertex numbers.
  SimplexBuildStatistics build;
  const SimplexMesh<dim> serial = mesh_simplices<dim>(volume, parameters, nullptr, &build);
  const auto one = partition_into_slabs(volume, parameters, 1);
  ASSERT_EQ(one.size(), 1u);
  const SimplexSlabMesh<dim> whole = mesh_simplex_slab(volume, parameters, one[0]);
  ASSERT_EQ(whole.mesh.cells, serial.cells);
  ASSERT_TRUE(whole.mesh.vertices == serial.vertices);
  EXPECT_GE(whole.repair_rounds, min_repair_rounds) << "the repair is not exercised";
  NumberedMesh<dim> reference;
  append(whole, reference);

  // Slabs of at least two layers with two ghost layers: a slab's ghosts are the last and the
  // first elements of its neighbours.
  auto slabs = partition_into_slabs(volume, parameters, n_slabs, 2, 6);
  ASSERT_EQ(slabs.size(), n_slabs);
  NumberedMesh<dim> pieces;
  for (std::size_t s = 0; s < slabs.size(); ++s) {
    EXPECT_LE(slabs[s].begin + 2, slabs[s].end);
    EXPECT_EQ(slabs[s].begin, s == 0 ? 0 : slabs[s - 1].end);
    slabs[s].ghost_layers = 2;
    const SimplexSlabMesh<dim> slab = mesh_simplex_slab(volume, parameters, slabs[s]);
    ASSERT_TRUE(margin_suffices(slabs[s], slab.repair_rounds)) << slab.repair_rounds;
    EXPECT_EQ(slab.cells_owned.begin == 0, s == 0);
    EXPECT_EQ(slab.cells_owned.end == slab.mesh.n_cells(), s + 1 == slabs.size());
    const std::size_t first = pieces.cells.size();
    NumberedMesh<dim> ghosts;
    append(slab, pieces, &ghosts);
    const std::size_t below = slab.cells_owned.begin;
    ASSERT_LE(below, first);
    ASSERT_LE(first + slab.cells_owned.size() + ghosts.cells.size() - below,
              reference.cells.size());
    for (std::size_t g = 0; g < ghosts.cells.size(); ++g) {
      const std::size_t whole_index =
          g < below ? first - below + g : first + slab.cells_owned.size() + g - below;
      EXPECT_EQ(ghosts.cells[g], reference.cells[whole_index]) << "ghost " << g << " of " << s;
    }
    EXPECT_GT(slab.mesh.n_cells(), 0u);
    // Each slab's elements are positive on their own (its cut faces are open: no facets there).
    for (const auto& cell : slab.mesh.cells) {
      std::array<Point<dim>, dim + 1> x;
      for (int k = 0; k <= dim; ++k)
        x[k] = slab.mesh.vertices[cell[k]];
      ASSERT_GT(simplex_measure<dim>(x), 0);
    }
  }
  // The whole mesh's cells before each layer give each slab's cells, on any number of threads
  // (chunks of points that end inside layers).
  std::vector<std::uint32_t> counted;
  for (std::size_t s = 0; s < slabs.size(); ++s)
    counted.resize(counted.size() +
                       mesh_simplex_slab(volume, parameters, slabs[s]).cells_owned.size(),
                   std::uint32_t(s));
  EXPECT_EQ(slab_of_cells(slabs, build.cells_before_layer), counted);
  MeshingParameters threaded = parameters;
  threaded.threads = 3;
  SimplexBuildStatistics threaded_build;
  mesh_simplices<dim>(volume, threaded, nullptr, &threaded_build);
  EXPECT_EQ(threaded_build.cells_before_layer, build.cells_before_layer);

  EXPECT_EQ(pieces.cells, reference.cells);
  EXPECT_EQ(pieces.materials, reference.materials);
  EXPECT_EQ(pieces.boundary, reference.boundary);
  EXPECT_EQ(pieces.boundary_ids, reference.boundary_ids);
  EXPECT_EQ(pieces.interfaces, reference.interfaces);
  ASSERT_EQ(pieces.positions.size(), reference.positions.size());
  for (const auto& [id, x] : reference.positions)
    EXPECT_TRUE(pieces.positions.at(id) == x) << "vertex " << id;
}

TEST(LatticeSlabs, MakeTheWholeMeshOfJunctions) {
  const auto volume = phantoms::sector_junctions(40, 7);
  expect_slabs_make_the_whole_mesh<3>(volume, {}, 2, 1);
  expect_slabs_make_the_whole_mesh<3>(volume, {}, 7, 1);
}

TEST(LatticeSlabs, MakeTheWholeMeshOfCoarseLeavesAndNoise) {
  MeshingParameters coarse;
  coarse.size = 2.0 / 48; // two-voxel leaves
  expect_slabs_make_the_whole_mesh<3>(phantoms::voronoi_polycrystal(48, 12, 3), coarse, 3);
  MeshingParameters noise;
  noise.mesh_background = true;
  expect_slabs_make_the_whole_mesh<3>(phantoms::random_noise<3>(16, 3, 5), noise, 3, 1);
}

TEST(LatticeSlabs, MakeTheWholeMeshInTwoDimensions) {
  expect_slabs_make_the_whole_mesh<2>(phantoms::nested_spheres<2>(64), {}, 3);
}

TEST(LatticeSlabs, EmitTheElementsWithoutTheVoxels) {
  // What meshing per rank relies on to free the image before the elements' peak: once the
  // repair has ended, the voxels are not read again. Here they are overwritten instead (a label
  // that is not in the image, fractions of nothing), and the slab's elements are still those of
  // the untouched image. A hook that says no stops the build with the repair's rounds.
  for (const auto& volume :
       {phantoms::sector_junctions(24, 7), phantoms::nested_spheres<3>(24, 0.25, 0.40, true)}) {
    LatticeSlab slab = partition_into_slabs<3>(volume, {}, 2)[1];
    slab.ghost_layers = 1;
    const SimplexSlabMesh<3> reference = mesh_simplex_slab<3>(volume, {}, slab);
    ASSERT_GT(reference.mesh.n_cells(), 0u);
    LabelVolume<3> overwritten = volume;
    unsigned int calls = 0;
    const SimplexSlabMesh<3> result = mesh_simplex_slab<3>(
        overwritten, {}, slab, nullptr, nullptr, [&](const unsigned int rounds) {
          ++calls;
          EXPECT_EQ(rounds, reference.repair_rounds);
          std::fill(overwritten.labels.begin(), overwritten.labels.end(), Label(1234));
          for (auto& fraction : overwritten.fractions)
            std::fill(fraction.begin(), fraction.end(), 0.f);
          return true;
        });
    EXPECT_EQ(calls, 1u);
    EXPECT_EQ(result.mesh.cells, reference.mesh.cells);
    EXPECT_TRUE(result.mesh.vertices == reference.mesh.vertices);
    EXPECT_EQ(result.mesh.materials, reference.mesh.materials);
    EXPECT_EQ(result.mesh.interface_materials, reference.mesh.interface_materials);
    EXPECT_EQ(result.vertex_ids, reference.vertex_ids);

    const SimplexSlabMesh<3> stopped = mesh_simplex_slab<3>(volume, {}, slab, nullptr, nullptr,
                                                            [](unsigned int) { return false; });
    EXPECT_EQ(stopped.mesh.n_cells(), 0u);
    EXPECT_EQ(stopped.repair_rounds, reference.repair_rounds);
  }
}

TEST(LatticeSlabs, PartitionBalancesMeshedVoxels) {
  // The spheres' meshed voxels gather at the middle layers: equal shares make the middle slabs
  // thin.
  const auto volume = phantoms::nested_spheres<3>(64);
  const auto slabs = partition_into_slabs<3>(volume, {}, 4);
  ASSERT_EQ(slabs.size(), 4u);
  EXPECT_EQ(slabs.front().begin, 0u);
  EXPECT_EQ(slabs.back().end, slabs.back().n_layers);
  EXPECT_GT(slabs[0].end - slabs[0].begin, slabs[1].end - slabs[1].begin);
  EXPECT_GT(slabs[3].end - slabs[3].begin, slabs[2].end - slabs[2].begin);
  EXPECT_THROW(partition_into_slabs<3>(volume, {}, 65), Error);
  EXPECT_THROW(partition_into_slabs<3>(volume, {}, 33, 2), Error);
  for (const auto& slab : partition_into_slabs<3>(volume, {}, 32, 2))
    EXPECT_EQ(slab.end - slab.begin, 2u);
  EXPECT_THROW(partition_into_slabs<3>(volume, {}, 0), Error);
}

} // namespace
} // namespace labelmesh
