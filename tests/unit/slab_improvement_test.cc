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
#include "mesher/pipeline/make_tet_mesh.h"
#include "mesher/quality/quality_summary.h"
#include "mesher/volume/phantoms.h"

#include "tests/quality_floors.h"

#include <gtest/gtest.h>

#include <map>

namespace labelmesh {
namespace {

// Per cell of the whole mesh, the slab that owns it.
std::vector<std::uint32_t> slab_of_whole_cells(const LabelVolume<3>& volume,
                                               const MeshingParameters& parameters,
                                               const SimplexBuildStatistics& build,
                                               std::size_t n_slabs) {
  return slab_of_cells(partition_into_slabs(volume, parameters, n_slabs), build.cells_before_layer);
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
    std::vector<std::uint32_t> slab_of = slab_of_whole_cells(volume, {}, build, n_slabs);
    ASSERT_EQ(slab_of.size(), mesh.n_cells());
    const auto report = improve_in_slabs(mesh, slab_of, std::uint32_t(n_slabs), as_the_cli(build));
    print(n_slabs == 2 ? "2 slabs" : "3 slabs", mesh);
    EXPECT_EQ(report.bands.size(), n_slabs - 1);
    expect_quality_floors(mesh);
  }
}

TEST(SlabImprovement, PipelineInSlabsIsImproveInSlabsOnAnyThreads) {
  // make_tet_mesh with Slabs is improve_in_slabs on the raw mesh (what meshing per rank gives),
  // bit for bit on 1 and 2 threads, with one report of the whole mesh.
  const auto volume = phantoms::sector_junctions(32, 7);
  SimplexBuildStatistics build;
  TetMesh expected = mesh_simplices<3>(volume, {}, nullptr, &build);
  std::vector<std::uint32_t> slab_of = slab_of_whole_cells(volume, {}, build, 2);
  TetImprovementParameters improvement = as_the_cli(build);
  improvement.threads = 1;
  improve_in_slabs(expected, slab_of, 2, improvement);
  for (const unsigned int threads : {1u, 2u}) {
    TetMeshParameters parameters;
    parameters.meshing.threads = threads;
    parameters.improvement.slabs = 2;
    const auto [mesh, report] = make_tet_mesh(volume, parameters);
    EXPECT_EQ(mesh.cells, expected.cells) << threads << " threads";
    EXPECT_TRUE(mesh.vertices == expected.vertices) << threads << " threads";
    EXPECT_EQ(mesh.materials, expected.materials);
    EXPECT_EQ(mesh.boundary_facets, expected.boundary_facets);
    EXPECT_EQ(mesh.interface_facets, expected.interface_facets);
    // The report is the whole mesh's: its figures are the finished mesh's, its steps those of
    // both slabs and the band.
    ASSERT_TRUE(report.improvement.has_value());
    const auto& r = *report.improvement;
    EXPECT_EQ(r.parameters.slabs, 2u);
    EXPECT_EQ(r.before.cells, mesh_simplices<3>(volume, {}).n_cells());
    EXPECT_EQ(r.after.cells, mesh.n_cells());
    EXPECT_NEAR(r.after.min_dihedral, report.quality.figure("min_dihedral").min, 1e-6);
    EXPECT_LT(r.before.min_dihedral, r.after.min_dihedral);
    EXPECT_EQ(r.targets_met, r.misses.empty());
    EXPECT_EQ(r.vertices_after, mesh.n_vertices());
    std::size_t slab_steps = 0, band_steps = 0;
    for (const auto& step : r.steps) {
      slab_steps += step.name.rfind("slab ", 0) == 0;
      band_steps += step.name.rfind("band 1: ", 0) == 0;
    }
    EXPECT_GE(slab_steps, 2u);
    EXPECT_GE(band_steps, 1u);
    EXPECT_EQ(slab_steps + band_steps, r.steps.size());
  }
  // Slabs are for uniform tetrahedra.
  TetMeshParameters adaptive;
  adaptive.improvement.slabs = 2;
  adaptive.meshing.adaptivity.enabled = true;
  EXPECT_THROW(make_tet_mesh(volume, adaptive), Error);
}

TEST(SlabImprovement, AssessingTheWholeMeshChangesNothing) {
  const auto volume = phantoms::sector_junctions(24, 5);
  SimplexBuildStatistics build;
  TetMesh mesh = mesh_simplices<3>(volume, {}, nullptr, &build);
  const auto input_volumes = material_volumes(mesh, nullptr);
  improve_tet_mesh(mesh, as_the_cli(build));
  const TetMesh before = mesh;
  TetImprovementReport report;
  report.parameters = as_the_cli(build);
  report.parameters.target_min_dihedral = 80; // a target no mesh meets: misses are analysed
  report.length_scale = build.leaf_size;
  assess_improved_mesh(mesh, input_volumes, report);
  EXPECT_EQ(mesh.cells, before.cells);
  EXPECT_TRUE(mesh.vertices == before.vertices);
  EXPECT_EQ(mesh.materials, before.materials);
  EXPECT_EQ(mesh.boundary_facets, before.boundary_facets);
  EXPECT_EQ(mesh.boundary_ids, before.boundary_ids);
  EXPECT_EQ(mesh.interface_facets, before.interface_facets);
  EXPECT_EQ(mesh.interface_materials, before.interface_materials);
  EXPECT_FALSE(report.targets_met);
  ASSERT_FALSE(report.misses.empty());
  EXPECT_EQ(report.misses[0].elements, mesh.n_cells());
  EXPECT_EQ(report.after.cells, mesh.n_cells());
}

} // namespace
} // namespace labelmesh
