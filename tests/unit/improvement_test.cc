// Tetrahedral mesh improvement (issue 3) on the phantoms: validity, conformity, volumes,
// interface positions, the quality targets, and the pieces: measures, classification, the
// seed's Fig. 10 case.
#include "mesher/elements/conformity.h"
#include "mesher/elements/mesh_statistics.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/improvement/tet/edge_contraction.h"
#include "mesher/improvement/tet/improve_tet_mesh.h"
#include "mesher/improvement/tet/improvement_mesh.h"
#include "mesher/improvement/tet/measures.h"
#include "mesher/improvement/tet/move_schedule.h"
#include "mesher/improvement/tet/quality_snapshot.h"
#include "mesher/pipeline/make_tet_mesh.h"
#include "mesher/quality/quality_summary.h"
#include "mesher/quality/tet_quality.h"
#include "mesher/volume/phantoms.h"

#include "tests/quality_floors.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <tuple>

namespace labelmesh {
namespace {

using tet::ImprovementMesh;

std::map<Label, std::size_t> voxel_counts(const LabelVolume<3>& v) {
  std::map<Label, std::size_t> counts;
  for (const Label l : v.labels)
    ++counts[l];
  return counts;
}

// The figures the targets are about, from the quality module (not the improvement's own code).
struct Figures {
  double min_dihedral, p01_dihedral, min_liu_joe, max_edge_ratio;
};

Figures figures_of(const TetMesh& mesh) {
  const auto q = summarize_quality(mesh);
  return {q.figure("min_dihedral").min, q.figure("min_dihedral").p01, q.figure("liu_joe").min,
          q.figure("edge_ratio").max};
}

// No inverted or flat tet, conforming, every region over 1000 voxels within 2% of its voxel
// volume.
void expect_valid(const LabelVolume<3>& volume, const TetMesh& mesh) {
  const auto conformity = check_conformity(mesh);
  EXPECT_TRUE(conformity.ok()) << conformity.summary();
  EXPECT_EQ(summarize_quality(mesh).n_inverted, 0u);
  EXPECT_GT(figures_of(mesh).min_liu_joe, 0.01); // nothing flat
  const double voxel = volume.spacing[0] * volume.spacing[1] * volume.spacing[2];
  const auto counts = voxel_counts(volume);
  for (const auto& [label, material] : compute_statistics(mesh).materials) {
    EXPECT_GT(material.volume, 0) << "label " << label;
    if (counts.at(label) > 1000)
      EXPECT_NEAR(material.volume / (double(counts.at(label)) * voxel), 1.0, 0.02)
          << "label " << label;
  }
}

void expect_targets(const TetMesh& mesh, const TetImprovementReport& report) {
  const Figures f = figures_of(mesh);
  EXPECT_GE(f.min_dihedral, 10);
  EXPECT_GE(f.p01_dihedral, 25);
  EXPECT_GE(f.min_liu_joe, 0.1);
  EXPECT_LE(f.max_edge_ratio, 8.5);
  EXPECT_TRUE(report.targets_met);
  EXPECT_TRUE(report.misses.empty());
  // The report's own figures agree with the quality module.
  EXPECT_NEAR(report.after.min_dihedral, f.min_dihedral, 1e-3);
  EXPECT_NEAR(report.after.p01_dihedral, f.p01_dihedral, 1e-3);
  EXPECT_NEAR(report.after.min_liu_joe, f.min_liu_joe, 1e-6);
  EXPECT_NEAR(report.after.max_edge_ratio, f.max_edge_ratio, 1e-9);
}

struct Improved {
  TetMesh input, mesh;
  TetImprovementReport report;
};

Improved improve(const LabelVolume<3>& volume, const MeshingParameters& meshing = {},
                 const TetImprovementParameters& parameters = {}) {
  Improved r;
  r.input = mesh_tetrahedra(volume, meshing);
  r.mesh = r.input;
  r.report = improve_tet_mesh(r.mesh, parameters);
  return r;
}

MeshingParameters with_background() {
  MeshingParameters p;
  p.mesh_background = true;
  return p;
}

// Distance from p to the triangle abc (Ericson, Real-Time Collision Detection, 5.1.5).
double distance_to_triangle(const Point<3>& p, const Point<3>& a, const Point<3>& b,
                            const Point<3>& c) {
  const Point<3> ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0)
    return ap.norm();
  const Point<3> bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3)
    return bp.norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0)
    return (ap - (d1 / (d1 - d3)) * ab).norm();
  const Point<3> cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6)
    return cp.norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0)
    return (ap - (d2 / (d2 - d6)) * ac).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0)
    return (bp - ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b)).norm();
  const double denom = 1 / (va + vb + vc);
  return (ap - (vb * denom) * ab - (vc * denom) * ac).norm();
}

// A triangulated surface taken from a mesh, for distances.
struct Surface {
  std::vector<std::array<Point<3>, 3>> triangles;
  std::vector<Point<3>> centres;
  std::vector<double> radii;

  void add(const Point<3>& a, const Point<3>& b, const Point<3>& c) {
    triangles.push_back({a, b, c});
    centres.push_back((a + b + c) / 3);
    radii.push_back(std::max(
        {(a - centres.back()).norm(), (b - centres.back()).norm(), (c - centres.back()).norm()}));
  }
  double distance(const Point<3>& p) const {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < triangles.size(); ++i) {
      const double reach = best + radii[i];
      if ((p - centres[i]).squaredNorm() >= reach * reach)
        continue; // no point of this triangle is closer than the best so far
      const auto& t = triangles[i];
      best = std::min(best, distance_to_triangle(p, t[0], t[1], t[2]));
    }
    return best;
  }
  // The points of a barycentric grid with k intervals per edge on every triangle.
  std::vector<Point<3>> samples(const int k) const {
    std::vector<Point<3>> points;
    for (const auto& t : triangles)
      for (int i = 0; i <= k; ++i)
        for (int j = 0; i + j <= k; ++j)
          points.push_back((double(i) * t[0] + double(j) * t[1] + double(k - i - j) * t[2]) / k);
    return points;
  }
};

// The interface between materials a < b, or with b == 0 the boundary on label surfaces.
Surface surface_of(const TetMesh& mesh, const Label a, const Label b) {
  Surface s;
  const auto& x = mesh.vertices;
  if (b == 0) {
    for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f)
      if (mesh.boundary_ids[f] == label_surface_boundary_id) {
        const auto& t = mesh.boundary_facets[f];
        s.add(x[t[0]], x[t[1]], x[t[2]]);
      }
  } else {
    for (std::size_t f = 0; f < mesh.interface_facets.size(); ++f)
      if (mesh.interface_materials[f] == std::array<Label, 2>{a, b}) {
        const auto& t = mesh.interface_facets[f];
        s.add(x[t[0]], x[t[1]], x[t[2]]);
      }
  }
  return s;
}

// Hausdorff distance (both directions) between a surface and the sphere |x| = r: exact from the
// surface side (per triangle the farthest vertex outside, the closest point inside), from the
// sphere side by 4000 points spread evenly over it (Fibonacci spiral).
double hausdorff_to_sphere(const Surface& s, const double r) {
  double worst = 0;
  const Point<3> origin = Point<3>::Zero();
  for (const auto& t : s.triangles) {
    for (const auto& v : t)
      worst = std::max(worst, v.norm() - r);
    worst = std::max(worst, r - distance_to_triangle(origin, t[0], t[1], t[2]));
  }
  const int n = 4000;
  const double golden = M_PI * (3 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1 - (2 * i + 1) / double(n), rho = std::sqrt(1 - z * z);
    const Point<3> p = r * Point<3>(rho * std::cos(golden * i), rho * std::sin(golden * i), z);
    worst = std::max(worst, s.distance(p));
  }
  return worst;
}

// Hausdorff distance between two surfaces, from a grid of 10 points on every triangle each way.
double hausdorff(const Surface& a, const Surface& b) {
  double worst = 0;
  for (const auto& p : a.samples(3))
    worst = std::max(worst, b.distance(p));
  for (const auto& p : b.samples(3))
    worst = std::max(worst, a.distance(p));
  return worst;
}

// Targets beyond reach, so that every step runs on meshes that are already good.
TetImprovementParameters demanding() {
  TetImprovementParameters p;
  p.target_p01_dihedral = 40;
  p.max_rounds = 2;
  return p;
}

TEST(TetMeasures, GradientsMatchFiniteDifferences) {
  std::mt19937 engine(5);
  std::uniform_real_distribution<double> u(-1, 1);
  int tested = 0;
  while (tested < 200) {
    std::array<Point<3>, 4> p;
    for (auto& x : p)
      x = Point<3>(u(engine), u(engine), u(engine));
    if (tet::signed_volume(p[0], p[1], p[2], p[3]) < 0.02)
      continue;
    ++tested;
    const double h = 1e-6;
    for (int m = 0; m < 4; ++m)
      for (int e = 0; e < 6; ++e) {
        const Point<3> g = tet::dihedral_gradient(p, e, m);
        for (int d = 0; d < 3; ++d) {
          auto plus = p, minus = p;
          plus[m][d] += h;
          minus[m][d] -= h;
          const double fd =
              (tet::dihedral_radians(plus)[e] - tet::dihedral_radians(minus)[e]) / (2 * h);
          EXPECT_NEAR(g[d], fd, 1e-5 * (1 + std::abs(fd)));
        }
      }
    for (int k = 0; k < 4; ++k) {
      const auto o = tet::with_vertex_first(k);
      const Point<3> g = tet::mean_ratio_gradient(p[o[0]], p[o[1]], p[o[2]], p[o[3]]);
      for (int d = 0; d < 3; ++d) {
        auto plus = p, minus = p;
        plus[k][d] += h;
        minus[k][d] -= h;
        const double fd = (tet::mean_ratio(plus[0], plus[1], plus[2], plus[3]) -
                           tet::mean_ratio(minus[0], minus[1], minus[2], minus[3])) /
                          (2 * h);
        EXPECT_NEAR(g[d], fd, 1e-5 * (1 + std::abs(fd)));
      }
    }
    // The cheap measures agree with the quality module.
    const TetQuality q = tet_quality(p[0], p[1], p[2], p[3]);
    const auto shape = tet::tet_shape(p[0], p[1], p[2], p[3]);
    EXPECT_NEAR(shape.liu_joe, q.liu_joe, 1e-12);
    EXPECT_NEAR(shape.min_dihedral, q.min_dihedral, 1e-5);
    EXPECT_NEAR(tet::min_dihedral(p[0], p[1], p[2], p[3]), q.min_dihedral, 1e-9);
    EXPECT_TRUE(
        tet::tet_within(p[0], p[1], p[2], p[3], {q.liu_joe * 0.999, q.min_dihedral * 0.999}));
    EXPECT_FALSE(tet::tet_within(p[0], p[1], p[2], p[3], {q.liu_joe * 1.001, 0}));
    EXPECT_FALSE(tet::tet_within(p[0], p[1], p[2], p[3], {0, q.min_dihedral * 1.001}));
  }
  // Inverted tets are never within any bounds.
  EXPECT_FALSE(tet::tet_within(Point<3>(0, 0, 0), Point<3>(0, 1, 0), Point<3>(1, 0, 0),
                               Point<3>(0, 0, 1), {0, 0}));
}

TEST(FeatureClassification, FourMaterialsInTheBox) {
  TetMesh mesh = mesh_tetrahedra(phantoms::four_materials_along_line(16), with_background());
  const TetMesh input = mesh; // the facet lists move into the ImprovementMesh
  const ImprovementMesh m(mesh, 0);
  std::array<std::size_t, 4> count{};
  for (std::size_t v = 0; v < mesh.n_vertices(); ++v)
    ++count[m.dimension[v]];
  // The line where four materials meet ends at two corners on the box, besides the 8 box corners
  // and the points where triple lines meet the box edges.
  EXPECT_GE(count[tet::corner], 10u);
  EXPECT_GT(count[tet::curve], 100u);
  EXPECT_GT(count[tet::surface], 1000u);
  EXPECT_GT(count[tet::interior], 1000u);
  // Box-face vertices know their faces; a vertex on three faces is a corner, on two a curve
  // vertex (box edge) or a corner.
  ASSERT_FALSE(input.boundary_facets.empty());
  EXPECT_TRUE(mesh.boundary_facets.empty());
  for (std::size_t f = 0; f < input.boundary_facets.size(); ++f)
    for (const auto v : input.boundary_facets[f])
      EXPECT_TRUE(m.box_faces[v] & (1u << input.boundary_ids[f]));
  for (std::size_t v = 0; v < mesh.n_vertices(); ++v) {
    const int faces = __builtin_popcount(m.box_faces[v]);
    if (faces == 3)
      EXPECT_EQ(m.dimension[v], tet::corner);
    if (faces == 2)
      EXPECT_LE(m.dimension[v], tet::curve);
    if (faces >= 1)
      EXPECT_LE(m.dimension[v], tet::surface);
  }
}

// The seed's Fig. 10, in 3D: a vertex inside a tet, joined to its four faces.
TEST(EdgeContraction, VertexInsideATet) {
  TetMesh mesh;
  mesh.vertices = {Point<3>(0, 0, 0), Point<3>(1, 0, 0), Point<3>(0, 1, 0), Point<3>(0, 0, 1),
                   Point<3>(0.25, 0.25, 0.25)};
  const std::uint32_t p = 4;
  mesh.cells = {{p, 1, 2, 3}, {0, p, 2, 3}, {0, 1, p, 3}, {0, 1, 2, p}};
  for (auto& c : mesh.cells)
    ASSERT_GT(tet::signed_volume(mesh.vertices[c[0]], mesh.vertices[c[1]], mesh.vertices[c[2]],
                                 mesh.vertices[c[3]]),
              0);
  mesh.materials.assign(4, 1);
  mesh.boundary_facets = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
  mesh.boundary_ids.assign(4, label_surface_boundary_id);
  ASSERT_TRUE(check_conformity(mesh).ok()) << check_conformity(mesh).summary();

  // A length scale so large that no feature displacement bound gets in the way.
  ImprovementMesh m(mesh, 100);
  EXPECT_EQ(m.dimension[p], tet::interior);
  // Contracting an edge of the outer tet would make two of the inner tets coincide.
  const auto check = tet::check_contraction(m, 0, 1, tet::ContractionGoal::validity);
  EXPECT_EQ(check.refusal, tet::ContractionRefusal::topology);
  EXPECT_TRUE(std::count(check.common_neighbours.begin(), check.common_neighbours.end(), p));
  // Removing the embedded vertex leaves the outer tet, and nothing else.
  EXPECT_TRUE(tet::remove_embedded_vertex(m, p));
  m.compact();
  EXPECT_EQ(mesh.n_cells(), 1u);
  EXPECT_EQ(mesh.n_vertices(), 4u);
  EXPECT_EQ(mesh.boundary_facets.size(), 4u);
  EXPECT_TRUE(check_conformity(mesh).ok()) << check_conformity(mesh).summary();
}

// ... and on an interface: a vertex inside an interface triangle between two materials.
TEST(EdgeContraction, VertexInsideAnInterfaceTriangle) {
  TetMesh mesh;
  mesh.vertices = {Point<3>(0, 0, 0),     Point<3>(1, 0, 0),      Point<3>(0, 1, 0),
                   Point<3>(0.3, 0.3, 0), Point<3>(0.3, 0.3, -1), Point<3>(0.3, 0.3, 1)};
  const std::uint32_t p = 3, below = 4, above = 5;
  // The interface triangles (p, i, j) turn counter-clockwise seen from above.
  const std::array<std::array<std::uint32_t, 3>, 3> fan = {{{p, 0, 1}, {p, 1, 2}, {p, 2, 0}}};
  for (const auto& t : fan) {
    mesh.cells.push_back({t[0], t[2], t[1], below});
    mesh.materials.push_back(1);
    mesh.cells.push_back({t[0], t[1], t[2], above});
    mesh.materials.push_back(2);
    mesh.interface_facets.push_back({t[0], t[1], t[2]});
    mesh.interface_materials.push_back({1, 2});
  }
  for (const auto& [i, j] :
       std::vector<std::pair<std::uint32_t, std::uint32_t>>{{0, 1}, {1, 2}, {2, 0}}) {
    mesh.boundary_facets.push_back({j, i, below});
    mesh.boundary_facets.push_back({i, j, above});
    mesh.boundary_ids.push_back(label_surface_boundary_id);
    mesh.boundary_ids.push_back(label_surface_boundary_id);
  }
  ASSERT_TRUE(check_conformity(mesh).ok()) << check_conformity(mesh).summary();

  ImprovementMesh m(mesh, 100);
  EXPECT_EQ(m.dimension[p], tet::surface);
  EXPECT_EQ(m.dimension[0], tet::curve); // the interface meets the boundary
  EXPECT_NE(tet::check_contraction(m, 0, 1, tet::ContractionGoal::validity).refusal,
            tet::ContractionRefusal::none);
  EXPECT_TRUE(tet::remove_embedded_vertex(m, p));
  m.compact();
  EXPECT_EQ(mesh.n_cells(), 2u);
  EXPECT_EQ(mesh.n_vertices(), 5u);
  EXPECT_EQ(mesh.interface_facets.size(), 1u);
  EXPECT_TRUE(check_conformity(mesh).ok()) << check_conformity(mesh).summary();
}

TEST(TetImprovement, NestedSpheres) {
  const std::size_t n = 32;
  const auto volume = phantoms::nested_spheres<3>(n);
  const auto r = improve(volume);
  expect_valid(volume, r.mesh);
  expect_targets(r.mesh, r.report);
  // Before: p01 dihedral 22.4 degrees (measured); the improvement did something.
  EXPECT_LT(figures_of(r.input).p01_dihedral, 25);
  EXPECT_GT(r.report.steps.size(), 0u);

  // Interface positions: TetImprovement.InterfacesStayWithinHalfAVoxel.
}

// Interfaces stay within half a voxel of the analytic surfaces, and of where they were before the
// improvement: Hausdorff distances of the core's interface (r = 0.25) and of the shell's boundary
// (r = 0.40) against the spheres and against the input mesh, for a label map at the voxel size
// and at two voxels, and for a soft segmentation.
TEST(TetImprovement, InterfacesStayWithinHalfAVoxel) {
  const std::size_t n = 32;
  const double voxel = 1.0 / double(n);
  struct Case {
    const char* name;
    bool fractions;
    double size; // in voxels
  };
  for (const Case& c : {Case{"labels, voxel size", false, 1}, Case{"labels, 2 voxels", false, 2},
                        Case{"fractions, voxel size", true, 1}}) {
    SCOPED_TRACE(c.name);
    const auto volume = phantoms::nested_spheres<3>(n, 0.25, 0.40, c.fractions);
    MeshingParameters meshing;
    meshing.size = c.size * voxel;
    if (c.fractions)
      meshing.indicator_smoothing_passes = 0;
    const auto r = improve(volume, meshing);
    expect_valid(volume, r.mesh);
    for (const auto& [a, b, radius] :
         {std::tuple<Label, Label, double>{1, 2, 0.25}, {2, 0, 0.40}}) {
      const Surface before = surface_of(r.input, a, b), after = surface_of(r.mesh, a, b);
      ASSERT_FALSE(after.triangles.empty());
      const double to_sphere_before = hausdorff_to_sphere(before, radius) / voxel;
      const double to_sphere_after = hausdorff_to_sphere(after, radius) / voxel;
      const double moved = hausdorff(before, after) / voxel;
      std::printf("[ %s, r = %.2f ] Hausdorff distance in voxels: to the sphere %.3f before, "
                  "%.3f after; after to before %.3f\n",
                  c.name, radius, to_sphere_before, to_sphere_after, moved);
      // The improvement moves no interface by more than half a voxel and brings none more than
      // 0.05 voxels farther from its sphere. At the voxel size the surfaces are within half a voxel
      // of the spheres (measured 0.36 and 0.49 voxels for labels, 0.09 and 0.11 for fractions);
      // leaves of two voxels place them up to about a voxel off before the improvement (0.88
      // and 1.07, measured).
      EXPECT_LE(moved, 0.5) << "r = " << radius;
      EXPECT_LE(to_sphere_after, to_sphere_before + 0.05) << "r = " << radius;
      if (c.size == 1)
        EXPECT_LE(to_sphere_after, 0.5) << "r = " << radius;
    }
  }
}

TEST(TetImprovement, FourMaterialsAlongALineKeepTheBox) {
  const auto volume = phantoms::four_materials_along_line(24);
  const auto r = improve(volume, with_background(), demanding());
  expect_valid(volume, r.mesh);
  // Box-face vertices stayed in their planes: the box is still exactly filled and covered.
  const auto stats = compute_statistics(r.mesh);
  EXPECT_NEAR(stats.total_volume, 1.0, 1e-9);
  EXPECT_NEAR(stats.boundary_area, 6.0, 1e-9);
  // Already good before (worst 24 degrees, 1st percentile 34); the worst does not get worse and
  // smoothing keeps the 1st percentile above its floor of 30 degrees.
  const Figures before = figures_of(r.input), after = figures_of(r.mesh);
  EXPECT_GE(after.min_dihedral, before.min_dihedral);
  EXPECT_GE(after.p01_dihedral, 30);
  EXPECT_FALSE(r.report.targets_met); // 40 degrees at the 1st percentile is out of reach
  ASSERT_FALSE(r.report.misses.empty());
  std::size_t explained = 0;
  for (const auto& [reason, count] : r.report.misses.front().reasons)
    explained += count;
  EXPECT_EQ(explained, r.report.misses.front().elements);
}

TEST(TetImprovement, VoronoiPolycrystal) {
  const auto volume = phantoms::voronoi_polycrystal(24, 12, 7);
  const auto r = improve(volume);
  expect_valid(volume, r.mesh);
  expect_targets(r.mesh, r.report);
  EXPECT_LT(figures_of(r.input).min_dihedral, 10); // triple lines and quadruple points
  EXPECT_EQ(compute_statistics(r.mesh).materials.size(), 12u);
}

TEST(TetImprovement, ThinSheets) {
  const auto volume = phantoms::thin_sheets(32);
  const auto r = improve(volume);
  expect_valid(volume, r.mesh);
  expect_targets(r.mesh, r.report);
  EXPECT_GT(figures_of(r.input).max_edge_ratio, 8.5); // needles before
}

// Where thin layers cross, and where seven labels meet along lines and fourteen at points, the
// worst tets may have all four vertices on feature curves and corners, none free to move. The
// corners of tets still below the floors may move (Corner displacement): on these crossing
// sheets (64^3, voxel size) the worst tet goes from 4.1 degrees with corners held to 13, the 1st
// percentile from 23.3 to 25.3.
TEST(TetImprovement, CornersOfTetsBelowTheFloorsMove) {
  const auto sheets = phantoms::crossing_sheets(64, 5);
  TetMeshParameters p; // the CLI's pipeline and defaults
  p.meshing.threads = 2;
  const auto moved = make_tet_mesh(sheets, p).mesh;
  p.improvement.corner_displacement = 0;
  const auto held = make_tet_mesh(sheets, p).mesh;
  EXPECT_LT(summarize_quality(held).figure("min_dihedral").min, 10.0);
  const QualitySummary q = summarize_quality(moved);
  EXPECT_TRUE(check_conformity(moved).ok());
  EXPECT_EQ(q.n_inverted, 0u);
  EXPECT_GE(q.figure("min_dihedral").min, 10.0);
  EXPECT_GE(q.figure("liu_joe").min, 0.1);
  // With corners held the 1st percentile is 23.3 degrees (layers 1.5 voxels thick, crossing:
  // the tets along their crossing lines have one vertex inside and the rest on curves and
  // corners); the corners of the tets below it move while it misses its target.
  EXPECT_LT(summarize_quality(held).figure("min_dihedral").p01, 25.0);
  EXPECT_GE(q.figure("min_dihedral").p01, 25.0);
  // Corners moved no farther than their bound (a quarter voxel here), so every material keeps
  // its volume to the improvement's usual tolerance.
  const auto before = compute_statistics(held), after = compute_statistics(moved);
  for (const auto& [label, material] : before.materials)
    EXPECT_NEAR(after.materials.at(label).volume / material.volume, 1.0, 0.01) << "label " << label;
  for (const double size : {0.0, 2.0 / 48}) {
    TetMeshParameters junctions;
    junctions.meshing.size = size;
    junctions.meshing.threads = 2;
    expect_quality_floors(make_tet_mesh(phantoms::sector_junctions(48, 3), junctions).mesh);
  }
}

TEST(TetImprovement, IslandsSurvive) {
  const auto volume = phantoms::islands(24, 3);
  const auto r = improve(volume, {}, demanding());
  expect_valid(volume, r.mesh);
  // Every single-voxel island keeps its interface: the same material pairs, none lost.
  std::map<std::array<Label, 2>, std::size_t> before, after;
  for (const auto& pair : r.input.interface_materials)
    ++before[pair];
  for (const auto& pair : r.mesh.interface_materials)
    ++after[pair];
  EXPECT_EQ(before.size(), after.size());
  for (const auto& [pair, count] : before)
    EXPECT_GT(after[pair], 0u);
}

TEST(TetImprovement, TouchingBox) {
  const auto volume = phantoms::touching_box(32);
  const auto r = improve(volume, {}, demanding());
  expect_valid(volume, r.mesh);
  EXPECT_GE(figures_of(r.mesh).min_dihedral, figures_of(r.input).min_dihedral);
}

TEST(TetImprovement, RandomNoise) {
  for (const std::uint32_t seed : {1u, 2u}) {
    const auto volume = phantoms::random_noise<3>(12, 4, seed);
    const auto r = improve(volume, with_background());
    expect_valid(volume, r.mesh);
    expect_targets(r.mesh, r.report);
    EXPECT_NEAR(compute_statistics(r.mesh).total_volume, 1.0, 1e-9);
  }
}

TEST(TetImprovement, EveryStepAloneKeepsTheMeshValid) {
  const auto volume = phantoms::voronoi_polycrystal(20, 8, 3);
  for (int step = 0; step < 3; ++step) {
    TetImprovementParameters p;
    p.edge_contraction = step == 0;
    p.geometric_flow = step == 1;
    p.sliver_optimization = step == 2;
    const auto r = improve(volume, {}, p);
    expect_valid(volume, r.mesh);
    ASSERT_FALSE(r.report.steps.empty());
    const std::string only = step == 0   ? "edge contraction"
                             : step == 1 ? "geometric flow"
                                         : "sliver optimization";
    for (const auto& s : r.report.steps)
      EXPECT_TRUE(s.name == only || (step == 1 && s.name == "volume restoration")) << s.name;
  }
  TetImprovementParameters off;
  off.edge_contraction = off.geometric_flow = off.sliver_optimization = false;
  const auto r = improve(volume, {}, off);
  EXPECT_EQ(r.mesh.cells, r.input.cells);
  EXPECT_EQ(r.mesh.vertices, r.input.vertices);
}

// Vertex moves run in blocks on all threads and flips are planned on all threads
// (move_schedule.h, flips.cc): the same mesh, to the bit, on 1, 2 and 3 threads.
TEST(TetImprovement, DeterministicForAnyThreadCount) {
  const auto volume = phantoms::voronoi_polycrystal(40, 24, 11);
  TetImprovementParameters p;
  p.threads = 1;
  const auto a = improve(volume, {}, p);
  ASSERT_GT(a.mesh.n_cells(), 100000u); // several blocks of every colour
  for (const unsigned int threads : {2u, 3u}) {
    p.threads = threads;
    const auto b = improve(volume, {}, p);
    EXPECT_EQ(a.mesh.cells, b.mesh.cells) << threads << " threads";
    EXPECT_EQ(a.mesh.vertices, b.mesh.vertices) << threads << " threads";
    EXPECT_EQ(a.mesh.interface_facets, b.mesh.interface_facets) << threads << " threads";
    EXPECT_EQ(a.report.after.p01_dihedral, b.report.after.p01_dihedral) << threads << " threads";
  }
}

// After the first measurement the improvement reads its figures from the cells' cached values,
// which every step keeps current: they must be the figures of the mesh it hands back.
TEST(TetImprovement, ReportedFiguresAreThoseOfTheResult) {
  const auto volume = phantoms::voronoi_polycrystal(24, 10, 5);
  TetImprovementParameters p;
  p.threads = 2;
  p.max_rounds = 3;
  p.target_min_dihedral = 40; // out of reach: every step and round runs
  const auto r = improve(volume, {}, p);
  ASSERT_GE(r.report.steps.size(), 4u);
  const QualitySnapshot fresh = measure_quality(r.mesh, nullptr, p, {}, r.report.length_scale);
  EXPECT_EQ(r.report.after.cells, fresh.cells);
  EXPECT_EQ(r.report.after.inverted, fresh.inverted);
  EXPECT_EQ(r.report.after.below_dihedral_target, fresh.below_dihedral_target);
  EXPECT_EQ(r.report.after.above_edge_ratio_threshold, fresh.above_edge_ratio_threshold);
  // The cache holds floats.
  EXPECT_NEAR(r.report.after.min_dihedral, fresh.min_dihedral, 1e-4);
  EXPECT_NEAR(r.report.after.p01_dihedral, fresh.p01_dihedral, 1e-4);
  EXPECT_NEAR(r.report.after.min_liu_joe, fresh.min_liu_joe, 1e-6);
  EXPECT_NEAR(r.report.after.p01_liu_joe, fresh.p01_liu_joe, 1e-6);
  EXPECT_DOUBLE_EQ(r.report.after.max_edge_ratio, fresh.max_edge_ratio);
}

// The schedule's promise: every listed vertex moves once, and no two vertices that move at once
// (blocks of one colour) share a cell, so a cell's moving vertices of one colour lie in one block.
// Returns the largest number of blocks in one colour.
std::size_t expect_independent_blocks(const TetMesh& mesh, const std::vector<std::uint32_t>& listed,
                                      const tet::MoveSchedule& schedule) {
  std::vector<int> times(listed.size(), 0);
  std::vector<std::size_t> block_of(mesh.n_vertices(), std::size_t(-1));
  std::size_t largest_colour = 0;
  for (std::size_t colour = 0; colour < schedule.n_colours(); ++colour) {
    largest_colour = std::max(largest_colour, schedule.n_blocks(colour));
    for (std::size_t b = schedule.first_block(colour);
         b < schedule.first_block(colour) + schedule.n_blocks(colour); ++b)
      for (auto i = schedule.begin(b); i != schedule.end(b); ++i) {
        ++times[*i];
        block_of[listed[*i]] = b;
      }
    for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
      std::size_t block = std::size_t(-1);
      for (const auto v : mesh.cells[c])
        if (block_of[v] != std::size_t(-1)) {
          EXPECT_TRUE(block == std::size_t(-1) || block == block_of[v]) << "cell " << c;
          block = block_of[v];
        }
    }
    std::fill(block_of.begin(), block_of.end(), std::size_t(-1));
  }
  for (const auto i : schedule.last())
    ++times[i];
  EXPECT_EQ(std::count(times.begin(), times.end(), 1), std::ptrdiff_t(listed.size()));
  return largest_colour;
}

using LateTest = tet::MoveSchedule::LateTest;

// The vertices that wait for the end are found cell by cell (long lists) or star by star
// (short ones): both ways are tested.
class MoveSchedule : public ::testing::TestWithParam<LateTest> {};

TEST_P(MoveSchedule, BlocksOfOneColourShareNoCell) {
  auto mesh = mesh_tetrahedra(phantoms::voronoi_polycrystal(40, 24, 3), {});
  tet::ImprovementMesh m(mesh, 0);
  std::vector<std::uint32_t> listed;
  for (std::uint32_t v = 0; v < mesh.n_vertices(); v += 2) // every other vertex
    listed.push_back(v);
  const tet::MoveSchedule schedule(m, listed, GetParam());
  EXPECT_GE(expect_independent_blocks(mesh, listed, schedule), 2u); // blocks to share out
  EXPECT_LT(schedule.last().size(), listed.size() / 20);            // few wait for the end
}

INSTANTIATE_TEST_SUITE_P(LateTests, MoveSchedule,
                         ::testing::Values(LateTest::by_cells, LateTest::by_stars));

TEST(MoveSchedule, BothTestsOfWhoWaitsFindTheSameVertices) {
  auto mesh = mesh_tetrahedra(phantoms::voronoi_polycrystal(40, 24, 3), {});
  // Graded along x (a schedule needs no valid cells): edges at large x span several blocks.
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& x : mesh.vertices) {
    lo = std::min(lo, x[0]);
    hi = std::max(hi, x[0]);
  }
  for (auto& x : mesh.vertices)
    x[0] = std::exp(20 * (x[0] - lo) / (hi - lo));
  tet::ImprovementMesh m(mesh, 0);
  std::vector<std::uint32_t> listed(mesh.n_vertices());
  std::iota(listed.begin(), listed.end(), 0u);
  const tet::MoveSchedule by_cells(m, listed, LateTest::by_cells);
  const tet::MoveSchedule by_stars(m, listed, LateTest::by_stars);
  EXPECT_GT(by_cells.last().size(), listed.size() / 100); // many wait
  EXPECT_EQ(by_cells.last(), by_stars.last());
  ASSERT_EQ(by_cells.n_blocks(), by_stars.n_blocks());
  for (std::size_t b = 0; b < by_cells.n_blocks(); ++b)
    EXPECT_TRUE(std::equal(by_cells.begin(b), by_cells.end(b), by_stars.begin(b), by_stars.end(b)));
  expect_independent_blocks(mesh, listed, by_cells);
}

TEST(StarChanges, AVertexIsTriedAgainOnlyOnceItsStarMoved) {
  auto mesh = mesh_tetrahedra(phantoms::voronoi_polycrystal(24, 12, 3), {});
  tet::ImprovementMesh m(mesh, 0);
  tet::StarChanges changes(mesh.n_vertices());
  const std::uint32_t v = mesh.cells[mesh.n_cells() / 2][0];
  std::vector<char> in_star(mesh.n_vertices(), 0);
  for (auto c = m.cells_of.begin(v); c != m.cells_of.end(v); ++c)
    for (const auto w : mesh.cells[*c])
      in_star[w] = 1;
  const auto far =
      static_cast<std::uint32_t>(std::find(in_star.begin(), in_star.end(), 0) - in_star.begin());
  const auto& first_cell = mesh.cells[*m.cells_of.begin(v)];
  const std::uint32_t neighbour = first_cell[0] == v ? first_cell[1] : first_cell[0];
  ASSERT_LT(far, mesh.n_vertices());
  EXPECT_TRUE(changes.changed_since_last_try(m, v)); // never tried
  EXPECT_FALSE(changes.changed_since_last_try(m, v));
  changes.count_move(far); // outside the star: no change
  EXPECT_FALSE(changes.changed_since_last_try(m, v));
  changes.count_move(neighbour);
  EXPECT_TRUE(changes.changed_since_last_try(m, v));
  EXPECT_FALSE(changes.changed_since_last_try(m, v));
  changes.count_move(v); // its own move too
  EXPECT_TRUE(changes.changed_since_last_try(m, v));
  EXPECT_TRUE(changes.changed_since_last_try(m, neighbour)); // each vertex on its own
}

} // namespace
} // namespace labelmesh
