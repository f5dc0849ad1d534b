// Pillowing, geometric flow and Ceres optimization of hex (quad) meshes on the phantoms: still
// valid and conforming, no cell with two faces on its material's boundary after pillowing, the
// worst and 1st-percentile scaled Jacobians raised, material volumes kept. Each case prints its
// benchmark note: time and quality per step.
#include "mesher/elements/hex_builder.h"
#include "mesher/elements/hex_conformity.h"
#include "mesher/improvement/hex/improve_hex_mesh.h"
#include "mesher/improvement/hex/jacobian_optimization.h"
#include "mesher/improvement/hex/topology.h"
#include "mesher/quality/hex_quality.h"
#include "mesher/volume/phantoms.h"

#include <gtest/gtest.h>

#include <iostream>
#include <map>

namespace labelmesh {
namespace {

struct Expectation {
  double min_scaled_jacobian = 0.2;
  double p01_scaled_jacobian = 0.5;
  double volume_tolerance = 0.03;
};

template <int dim>
HexImprovementReport expect_improved(const std::string& name, const LabelVolume<dim>& volume,
                                     MeshingParameters parameters = {}, Expectation expected = {}) {
  parameters.threads = 2;
  CubeMesh<dim> mesh = mesh_cubes<dim>(volume, parameters);
  HexImprovementParameters improvement;
  improvement.threads = 2;
  const auto report = improve_hex_mesh(mesh, improvement);
  std::cout << name << ":\n" << report.to_text();
  const auto conformity = check_conformity(mesh);
  EXPECT_TRUE(conformity.ok()) << name << ": " << conformity.summary();
  const auto& last = report.steps.back();
  EXPECT_EQ(last.inverted, 0u) << name;
  // Only cells left out of a shrink set (at saddle vertices) or in a skipped region may keep two
  // faces on their material boundary, and the report lists them with the reason.
  std::size_t excused = report.pillowing.cells_left_out;
  for (const auto s : report.pillowing.cell_status)
    excused += s == hex::PillowCell::skipped;
  EXPECT_LE(last.defects.cells_with_two_boundary_faces, excused) << name;
  if (excused == 0)
    EXPECT_EQ(last.defects.cells_with_two_boundary_faces, 0u) << name;
  std::size_t listed = 0;
  for (const auto& [label, n] : report.defects_by_material)
    listed += n;
  EXPECT_EQ(listed, last.defects.cells_with_two_boundary_faces) << name;
  for (const auto& note : report.defect_cells)
    EXPECT_TRUE(note.why == "left out of the shrink set" || note.why == "region not pillowed")
        << name << ": " << note.why;
  std::size_t below = 0;
  for (const auto& [why, n] : report.below_0_2_by_reason)
    below += n;
  EXPECT_EQ(below, report.cells_below_0_2) << name;
  below = 0;
  for (const auto& [why, n] : report.below_0_5_by_reason)
    below += n;
  EXPECT_EQ(below, report.cells_below_0_5) << name;
  if (last.min_scaled_jacobian < 0.2)
    EXPECT_FALSE(report.worst_cells.empty()) << name;
  EXPECT_EQ(last.defects.doublets, 0u) << name;
  // The report says whether the goals are met, and for each cell below 0.2 where it is worst.
  const bool goals_met = last.min_scaled_jacobian >= 0.2 && last.p01_scaled_jacobian >= 0.5 &&
                         last.defects.cells_with_two_boundary_faces == 0;
  EXPECT_EQ(report.to_text().find("NOT met") == std::string::npos, goals_met) << name;
  EXPECT_EQ(report.to_json().find("\"met\": false") == std::string::npos, goals_met) << name;
  for (const auto& note : report.worst_cells)
    EXPECT_FALSE(note.why.empty()) << name;
  EXPECT_GE(last.min_scaled_jacobian, expected.min_scaled_jacobian) << name;
  EXPECT_GE(last.p01_scaled_jacobian, expected.p01_scaled_jacobian) << name;
  // Volumes against the voxels, for regions over 1000 voxels.
  std::map<Label, std::size_t> counts;
  for (const Label l : volume.labels)
    ++counts[l];
  double voxel = 1;
  for (int d = 0; d < dim; ++d)
    voxel *= volume.spacing[d];
  for (const auto& [label, m] : compute_statistics(mesh).materials)
    if (counts[label] > 1000)
      EXPECT_NEAR(m.volume / (counts[label] * voxel), 1.0, expected.volume_tolerance)
          << name << " label " << label;
  return report;
}

MeshingParameters with_background() {
  MeshingParameters parameters;
  parameters.mesh_background = true;
  return parameters;
}

TEST(HexImprovement, NestedSpheres) {
  expect_improved("nested spheres 32", phantoms::nested_spheres<3>(32));
}

TEST(HexImprovement, FourMaterialsAlongALine) {
  expect_improved("four materials 24", phantoms::four_materials_along_line(24), with_background());
}

TEST(HexImprovement, TouchingBox) {
  expect_improved("touching box 32", phantoms::touching_box(32));
}

TEST(HexImprovement, Islands) {
  expect_improved("islands 24", phantoms::islands(24, 3));
}

// The worst cells sit at triple lines: they reach the targets only because curve vertices may
// leave their curve in the local passes (with them held on it: 0.18 / 0.32). Since the folded
// blocks are relabelled, no grain cell keeps two faces on its boundary (before, about 100 of
// 20000 did).
TEST(HexImprovement, VoronoiPolycrystal) {
  expect_improved("voronoi 24", phantoms::voronoi_polycrystal(24, 8, 7));
}

TEST(HexImprovement, ThinSheets) {
  // One-voxel sheets: p01 0.51 (0.45 with curve vertices held on their curves).
  expect_improved("thin sheets 32", phantoms::thin_sheets(32));
}

// Noise has the most saddles: the cells left out of the shrink sets there get a sheet of their
// own at the end, and no cell keeps two faces on its material boundary (before: 124 did).
TEST(HexImprovement, RandomNoise) {
  const auto report = expect_improved("random noise 12", phantoms::random_noise<3>(12, 4, 1),
                                      with_background(), {0.0, 0.05, 0.03});
  EXPECT_GT(report.pillowing.cells_left_out, 0u);
  EXPECT_GT(report.pillowing.cells_pillowed_alone, 0u);
  EXPECT_EQ(report.steps.back().defects.cells_with_two_boundary_faces, 0u);
}

TEST(QuadImprovement, DiscsQuadrantsNoise) {
  expect_improved("discs 64", phantoms::nested_spheres<2>(64));
  expect_improved("quadrants 40", phantoms::four_materials_at_point(40), with_background());
  expect_improved("noise 2D 24", phantoms::random_noise<2>(24, 4, 3), with_background(),
                  {0.2, 0.4, 0.03});
}

// Pillowing, flow and both optimization stages give the same mesh for any thread count (the
// local passes move independent vertices in parallel; Ceres' own threads would not, so the global
// rounds run it on one).
TEST(HexImprovement, DeterministicForAnyThreadCount) {
  const auto volume = phantoms::voronoi_polycrystal(16, 6, 11);
  std::vector<CubeMesh<3>> meshes;
  for (const unsigned int threads : {1u, 3u}) {
    MeshingParameters parameters;
    parameters.threads = threads;
    CubeMesh<3> mesh = mesh_cubes<3>(volume, parameters);
    HexImprovementParameters improvement;
    improvement.threads = threads;
    const auto report = improve_hex_mesh(mesh, improvement);
    EXPECT_GT(report.optimization.local_moves, 0u);
    meshes.push_back(std::move(mesh));
  }
  EXPECT_EQ(meshes[0].cells, meshes[1].cells);
  EXPECT_EQ(meshes[0].vertices, meshes[1].vertices);
}

// A small polycrystal, pillowed and smoothed: what the optimizer gets.
CubeMesh<3> polycrystal_before_optimization() {
  CubeMesh<3> mesh = mesh_cubes<3>(phantoms::voronoi_polycrystal(16, 6, 11), {});
  HexImprovementParameters before_optimization;
  before_optimization.optimization = false;
  improve_hex_mesh(mesh, before_optimization);
  return mesh;
}

// In the local passes, curve and corner vertices leave their curve by at most
// max_feature_displacement mean edge lengths, and that is what raises the worst cells at the
// triple lines of a polycrystal; with 0, corners stay where they are.
TEST(HexImprovement, FeatureVerticesMoveWithinTheirBall) {
  const CubeMesh<3> start = polycrystal_before_optimization();
  const auto features = hex::classify_vertices(start);
  double length = 0;
  std::size_t edges = 0;
  for (const auto& cell : start.cells)
    for (int k = 0; k < 8; ++k)
      for (int d = 0; d < 3; ++d)
        if (!(k & (1 << d))) {
          length += (start.vertices[cell[k | (1 << d)]] - start.vertices[cell[k]]).norm();
          ++edges;
        }
  length /= edges;
  const auto worst = [](const CubeMesh<3>& mesh) {
    double w = 1;
    for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
      EXPECT_TRUE(cube_is_valid<3>(cell_points(mesh, c)));
      w = std::min(w, cube_min_scaled_jacobian<3>(cell_points(mesh, c)));
    }
    return w;
  };
  std::map<double, double> worst_for;
  for (const double tolerance : {0.0, 0.3}) {
    CubeMesh<3> mesh = start;
    HexImprovementParameters parameters;
    parameters.max_feature_displacement = tolerance;
    hex::optimize_jacobians(mesh, parameters);
    double farthest = 0;
    std::size_t corners_moved = 0, feature_vertices = 0;
    for (std::size_t v = 0; v < mesh.n_vertices(); ++v) {
      const auto f = features.feature[v];
      if (f != hex::Feature::curve && f != hex::Feature::corner)
        continue;
      ++feature_vertices;
      const double moved = (mesh.vertices[v] - start.vertices[v]).norm();
      farthest = std::max(farthest, moved);
      corners_moved += f == hex::Feature::corner && moved > 0;
    }
    ASSERT_GT(feature_vertices, 100u);
    if (tolerance == 0)
      EXPECT_EQ(corners_moved, 0u);
    else {
      EXPECT_GT(corners_moved, 0u);
      EXPECT_LE(farthest, tolerance * length * (1 + 1e-9));
    }
    worst_for[tolerance] = worst(mesh);
    std::cout << "max feature displacement " << tolerance << ": worst scaled Jacobian "
              << worst_for[tolerance] << ", farthest feature move " << farthest / length
              << " mean edge lengths\n";
  }
  EXPECT_GT(worst_for[0.3], worst_for[0.0] + 0.02);
}

// Later cycles (one global round near the worst cells, then local passes) only ever raise the
// worst cell and the cells below 0.5 get fewer.
TEST(HexImprovement, LaterCyclesRaiseTheWorstCells) {
  const CubeMesh<3> start = polycrystal_before_optimization();
  std::map<unsigned int, std::pair<double, std::size_t>> result; // worst, cells below 0.5
  for (const unsigned int cycles : {1u, 3u}) {
    CubeMesh<3> mesh = start;
    HexImprovementParameters parameters;
    parameters.optimization_cycles = cycles;
    const auto s = hex::optimize_jacobians(mesh, parameters);
    EXPECT_LE(s.cycles, cycles);
    EXPECT_GE(s.cycles, 1u);
    double worst = 1;
    std::size_t below = 0;
    for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
      const auto x = cell_points(mesh, c);
      EXPECT_TRUE(cube_is_valid<3>(x));
      worst = std::min(worst, cube_min_scaled_jacobian<3>(x));
      below += cube_min_scaled_jacobian<3>(x) < 0.5;
    }
    result[cycles] = {worst, below};
    std::cout << cycles << " cycles (" << s.cycles << " made): worst " << worst << ", " << below
              << " cells below 0.5\n";
  }
  EXPECT_GE(result[3].first, result[1].first);
  EXPECT_LT(result[3].second, result[1].second);
}

// A sheet of its own for every cell with two faces on its material boundary, on an optimized but
// unpillowed mesh: every such cell gets one, the mesh stays valid and conforming, no cell keeps two
// boundary faces, and the material volumes stay as they were (the cells' faces do not move, so the
// seven new cells fill the old one exactly).
TEST(HexPillowing, RemainingDefectsGetASheetOfTheirOwn) {
  CubeMesh<3> mesh = mesh_cubes<3>(phantoms::nested_spheres<3>(24), {});
  HexImprovementParameters no_pillowing;
  no_pillowing.pillowing = false;
  improve_hex_mesh(mesh, no_pillowing);
  const std::size_t defects = hex::count_boundary_defects(mesh).cells_with_two_boundary_faces;
  ASSERT_GT(defects, 10u);
  const auto before = compute_statistics(mesh).materials;
  const std::size_t cells = mesh.n_cells();
  EXPECT_EQ(hex::pillow_remaining_defects(mesh), defects);
  EXPECT_EQ(mesh.n_cells(), cells + 6 * defects);
  EXPECT_EQ(hex::count_boundary_defects(mesh).cells_with_two_boundary_faces, 0u);
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    ASSERT_TRUE(cube_is_valid<3>(cell_points(mesh, c))) << c;
  const auto conformity = check_conformity(mesh);
  EXPECT_TRUE(conformity.ok()) << conformity.summary();
  const auto after = compute_statistics(mesh).materials;
  ASSERT_EQ(after.size(), before.size());
  for (const auto& [label, m] : before)
    EXPECT_NEAR(after.at(label).volume, m.volume, 1e-9 * m.volume) << "label " << label;
}

// A layer of cells squashed to a thousandth of their width keeps right angles (scaled Jacobian 1),
// so only the condition number sees it; the local passes thicken it. Before they judged cells by
// the scaled Jacobian alone and left such cells (frog at 1 voxel: condition up to 2.6e13).
TEST(HexOptimization, ThinCellsGetThicker) {
  LabelVolume<3> volume;
  volume.size = {8, 8, 8};
  volume.spacing = {1, 1, 1};
  volume.labels.assign(512, 1);
  CubeMesh<3> mesh = mesh_cubes<3>(volume, {});
  // The vertex planes x = const, and one in the middle with the one below it.
  std::vector<double> planes;
  for (const auto& x : mesh.vertices)
    planes.push_back(x[0]);
  std::sort(planes.begin(), planes.end());
  planes.erase(std::unique(planes.begin(), planes.end(),
                           [](double a, double b) { return std::abs(a - b) < 1e-9; }),
               planes.end());
  ASSERT_GT(planes.size(), 4u);
  const double plane = planes[planes.size() / 2], below = planes[planes.size() / 2 - 1];
  std::size_t moved = 0;
  for (auto& x : mesh.vertices)
    if (std::abs(x[0] - plane) < 1e-9) {
      x[0] = below + 0.001 * (plane - below);
      ++moved;
    }
  ASSERT_GT(moved, 10u);
  const auto max_condition = [](const CubeMesh<3>& m) {
    double worst = 0;
    for (std::size_t c = 0; c < m.n_cells(); ++c) {
      EXPECT_TRUE(cube_is_valid<3>(cell_points(m, c)));
      worst = std::max(worst, cube_quality<3>(cell_points(m, c)).max_condition);
    }
    return worst;
  };
  const double before = max_condition(mesh);
  ASSERT_GT(before, 100.0);
  HexImprovementParameters parameters;
  parameters.optimization_rounds = 0; // the local passes only
  parameters.optimization_cycles = 1;
  hex::optimize_jacobians(mesh, parameters);
  const double after = max_condition(mesh);
  std::cout << "squashed layer: max condition " << before << " -> " << after << "\n";
  EXPECT_LT(after, 10.0);
}

} // namespace
} // namespace labelmesh
