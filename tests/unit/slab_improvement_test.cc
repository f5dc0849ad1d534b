// The tet improvement slab by slab (per-rank meshing's improvement): frozen vertices stay, the
// parts go back into one conforming mesh, and the result meets the quality floors of the
// whole-mesh improvement.
#include "mesher/elements/conformity.h"
#include "mesher/elements/lattice_slab.h"
#include "mesher/elements/mesh_statistics.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/improvement/tet/improve_in_slabs.h"
#include "mesher/improvement/tet/improve_tet_mesh.h"
#include "mesher/improvement/tet/mesh_part.h"
#include "mesher/quality/quality_summary.h"
#include "mesher/volume/phantoms.h"

#include "tests/quality_floors.h"

#include <gtest/gtest.h>

#include <map>

namespace labelmesh {
namespace {

// The whole mesh and, per cell, the slab that owns it (slab meshes in order are the whole mesh).
std::vector<std::uint32_t> slab_of_cells(const LabelVolume<3>& volume,
                                         const MeshingParameters& parameters, std::size_t n_slabs) {
  std::vector<std::uint32_t> slab_of;
  const auto slabs = partition_into_slabs(volume, parameters, n_slabs);
  for (std::size_t s = 0; s < slabs.size(); ++s)
    slab_of.resize(slab_of.size() +
                       mesh_simplex_slab(volume, parameters, slabs[s]).cells_owned.size(),
                   std::uint32_t(s));
  return slab_of;
}

TetImprovementParameters as_the_cli(const SimplexBuildStatistics& build) {
  TetImprovementParameters p;
  p.threads = 2;
  p.length_scale = build.leaf_size;
  return p;
}

void print(const char* what, const TetMesh& mesh) {
  const auto q = summarize_quality(mesh);
  std::printf("%s: %zu cells, min dihedral %.2f, p01 %.2f, min Liu-Joe %.3f\n", what,
              mesh.n_cells(), q.figure("min_dihedral").min, q.figure("min_dihedral").p01,
              q.figure("liu_joe").min);
}

TEST(SlabImprovement, FrozenVerticesStayAndThePartGoesBack) {
  const auto volume = phantoms::sector_junctions(32, 7);
  SimplexBuildStatistics build;
  TetMesh mesh = mesh_simplices<3>(volume, {}, nullptr, &build);
  // The lower half of the cells (by centroid) is the part.
  std::vector<char> in_part(mesh.n_cells(), 0);
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    double z = 0;
    for (const auto v : mesh.cells[c])
      z += mesh.vertices[v][2];
    in_part[c] = z < 0;
  }
  TetMeshPart part = extract_part(mesh, in_part);
  std::size_t n_frozen = 0, n_rim = 0;
  for (const char f : part.frozen)
    n_frozen += f;
  for (const auto id : part.mesh.boundary_ids)
    n_rim += id == part_rim_boundary_id;
  EXPECT_GT(n_frozen, 100u);
  EXPECT_GT(n_rim, 100u);
  // The part is closed: a mesh of its own.
  EXPECT_TRUE(check_conformity(part.mesh).ok()) << check_conformity(part.mesh).summary();
  const TetMesh before = part.mesh;
  std::vector<std::uint32_t> input_vertex;
  const TetImprovementPart options{&part.frozen, &input_vertex};
  const auto report = improve_tet_mesh(part.mesh, as_the_cli(build), nullptr, &options);
  EXPECT_GT(report.after.min_dihedral, report.before.min_dihedral + 5);
  // Every frozen vertex is still there, where it was; others moved.
  std::vector<char> kept(before.n_vertices(), 0);
  std::size_t moved = 0;
  for (std::size_t v = 0; v < input_vertex.size(); ++v) {
    kept[input_vertex[v]] = 1;
    if (part.frozen[input_vertex[v]])
      EXPECT_TRUE(part.mesh.vertices[v] == before.vertices[input_vertex[v]]) << v;
    else
      moved += !(part.mesh.vertices[v] == before.vertices[input_vertex[v]]);
  }
  for (std::size_t v = 0; v < before.n_vertices(); ++v)
    if (part.frozen[v])
      EXPECT_TRUE(kept[v]) << "frozen vertex " << v << " was removed";
  EXPECT_GT(moved, 100u);
  // Back in the whole mesh: conforming, positive, the same volume per material.
  const auto volumes_before = compute_statistics(mesh).materials;
  std::vector<std::uint32_t> tags(mesh.n_cells(), 0);
  put_back(mesh, in_part, part, part.mesh, input_vertex, tags, 1);
  remove_unused_vertices(mesh);
  const auto conformity = check_conformity(mesh);
  EXPECT_TRUE(conformity.ok()) << conformity.summary();
  EXPECT_EQ(summarize_quality(mesh).n_inverted, 0u);
  for (const auto& [label, m] : compute_statistics(mesh).materials)
    EXPECT_NEAR(m.volume, volumes_before.at(label).volume, 0.02 * volumes_before.at(label).volume)
        << label;
}

TEST(SlabImprovement, MeetsTheFloorsOfTheWholeImprovement) {
  const auto volume = phantoms::sector_junctions(48, 7);
  SimplexBuildStatistics build;
  const TetMesh raw = mesh_simplices<3>(volume, {}, nullptr, &build);
  TetMesh whole = raw;
  improve_tet_mesh(whole, as_the_cli(build));
  print("whole", whole);
  for (const std::size_t n_slabs : {2, 3}) {
    TetMesh mesh = raw;
    std::vector<std::uint32_t> slab_of = slab_of_cells(volume, {}, n_slabs);
    ASSERT_EQ(slab_of.size(), mesh.n_cells());
    const auto report = improve_in_slabs(mesh, slab_of, std::uint32_t(n_slabs), as_the_cli(build));
    print(n_slabs == 2 ? "2 slabs" : "3 slabs", mesh);
    EXPECT_EQ(report.bands.size(), n_slabs - 1);
    expect_quality_floors(mesh);
  }
}

} // namespace
} // namespace labelmesh
