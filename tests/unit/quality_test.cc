// Element quality figures and their mesh-wide summary.
#include "mesher/quality/quality_summary.h"
#include "mesher/quality/tet_quality.h"
#include "mesher/quality/triangle_quality.h"

#include <gtest/gtest.h>

#include <random>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <numeric>
#include <sstream>

using namespace labelmesh;

namespace {

const double regular_dihedral = std::acos(1. / 3.) * 180. / M_PI; // 70.528779...

// Regular tet with edge 2 sqrt(2), positively oriented.
const Point<3> ra(1, 1, 1), rb(1, -1, -1), rc(-1, -1, 1), rd(-1, 1, -1);

// The unit cube as the 6 Kuhn tets around its main diagonal, all congruent and positive.
TetMesh kuhn_cube() {
  TetMesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
  const int axes[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  const bool odd[6] = {false, true, true, false, false, true};
  for (int p = 0; p < 6; ++p) {
    std::array<std::uint32_t, 4> c{0, 1u << axes[p][0], (1u << axes[p][0]) | (1u << axes[p][1]), 7};
    if (odd[p])
      std::swap(c[1], c[2]);
    m.cells.push_back(c);
    m.materials.push_back(p < 3 ? 3 : 40);
  }
  return m;
}

} // namespace

TEST(TetQuality, RegularTet) {
  const TetQuality q = tet_quality(ra, rb, rc, rd);
  EXPECT_NEAR(q.volume, 8. / 3., 1e-14);
  EXPECT_NEAR(q.liu_joe, 1., 1e-14);
  EXPECT_NEAR(q.scaled_jacobian, 1., 1e-14);
  EXPECT_NEAR(q.edge_ratio, 1., 1e-14);
  EXPECT_NEAR(q.min_dihedral, 70.528779365509308, 1e-10);
  EXPECT_NEAR(q.max_dihedral, regular_dihedral, 1e-10);
  for (const double angle : dihedral_angles(ra, rb, rc, rd))
    EXPECT_NEAR(angle, regular_dihedral, 1e-10);

  // Shape figures do not change under scaling and translation.
  const Point<3> shift(10, -3, 7);
  const TetQuality s =
      tet_quality(1e-3 * ra + shift, 1e-3 * rb + shift, 1e-3 * rc + shift, 1e-3 * rd + shift);
  EXPECT_NEAR(s.volume, 8. / 3. * 1e-9, 1e-20);
  EXPECT_NEAR(s.liu_joe, 1., 1e-9);
  EXPECT_NEAR(s.scaled_jacobian, 1., 1e-9);
  EXPECT_NEAR(s.min_dihedral, regular_dihedral, 1e-6);
}

TEST(TetQuality, RightCornerTet) {
  const Point<3> o(0, 0, 0), x(1, 0, 0), y(0, 1, 0), z(0, 0, 1);
  const TetQuality q = tet_quality(o, x, y, z);
  EXPECT_NEAR(q.volume, 1. / 6., 1e-15);
  // Edges 1, 1, 1, sqrt2, sqrt2, sqrt2: 12 (1/2)^(2/3) / 9.
  EXPECT_NEAR(q.liu_joe, 12. * std::pow(0.5, 2. / 3.) / 9., 1e-14);
  EXPECT_NEAR(q.liu_joe, 0.83994736, 1e-8);
  EXPECT_NEAR(q.edge_ratio, std::sqrt(2.), 1e-14);
  // The corners at x, y, z have edge product 1 * sqrt2 * sqrt2 = 2, so sqrt2 / 2.
  EXPECT_NEAR(q.scaled_jacobian, std::sqrt(2.) / 2., 1e-14);
  // 90 degrees at the three axis edges, acos(1/sqrt3) at the three hypotenuse edges.
  const double hyp = std::acos(1. / std::sqrt(3.)) * 180. / M_PI; // 54.7356...
  const std::array<double, 6> angles = dihedral_angles(o, x, y, z);
  for (int e = 0; e < 3; ++e)
    EXPECT_NEAR(angles[e], 90., 1e-12) << e;
  for (int e = 3; e < 6; ++e)
    EXPECT_NEAR(angles[e], hyp, 1e-12) << e;
  EXPECT_NEAR(q.min_dihedral, 54.735610317245346, 1e-10);
  EXPECT_NEAR(q.max_dihedral, 90., 1e-12);
}

TEST(TetQuality, Sliver) {
  // Two crossing edges of length 2, a height 1e-4 apart: all edges fine, the volume nearly 0.
  const double h = 1e-4;
  const TetQuality q = tet_quality({1, 0, 0}, {-1, 0, 0}, {0, -1, h}, {0, 1, h});
  EXPECT_NEAR(q.volume, 4. * h / 6., 1e-18);
  EXPECT_GT(q.volume, 0.);
  EXPECT_LT(q.liu_joe, 0.003);
  EXPECT_GT(q.liu_joe, 0.);
  EXPECT_LT(q.scaled_jacobian, 2e-4);
  EXPECT_NEAR(q.edge_ratio, std::sqrt(2.), 1e-6);
  EXPECT_LT(q.min_dihedral, 0.1);
  EXPECT_GT(q.max_dihedral, 179.9);
}

TEST(TetQuality, InvertedAndFlat) {
  const TetQuality q = tet_quality(ra, rc, rb, rd);
  EXPECT_NEAR(q.volume, -8. / 3., 1e-14);
  EXPECT_NEAR(q.liu_joe, -1., 1e-14);
  EXPECT_NEAR(q.scaled_jacobian, -1., 1e-14);
  EXPECT_NEAR(q.min_dihedral, regular_dihedral, 1e-10);

  const TetQuality flat = tet_quality({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0});
  EXPECT_EQ(flat.volume, 0.);
  EXPECT_EQ(flat.liu_joe, 0.);
  EXPECT_EQ(flat.scaled_jacobian, 0.);

  // All four points equal: finite figures, no NaN.
  const TetQuality point = tet_quality(ra, ra, ra, ra);
  EXPECT_EQ(point.volume, 0.);
  EXPECT_EQ(point.liu_joe, 0.);
  EXPECT_EQ(point.scaled_jacobian, 0.);
  EXPECT_FALSE(std::isnan(point.min_dihedral));
}

TEST(TriangleQuality, EquilateralRightAndInverted) {
  const Point<2> a(0, 0), b(1, 0), c(0.5, std::sqrt(3.) / 2.);
  const TriangleQuality q = triangle_quality(a, b, c);
  EXPECT_NEAR(q.area, std::sqrt(3.) / 4., 1e-15);
  EXPECT_NEAR(q.min_angle, 60., 1e-12);
  EXPECT_NEAR(q.max_angle, 60., 1e-12);
  EXPECT_NEAR(q.edge_ratio, 1., 1e-15);
  EXPECT_NEAR(q.mean_ratio, 1., 1e-15);

  const TriangleQuality r = triangle_quality({0, 0}, {1, 0}, {0, 1});
  EXPECT_NEAR(r.area, 0.5, 1e-15);
  EXPECT_NEAR(r.min_angle, 45., 1e-12);
  EXPECT_NEAR(r.max_angle, 90., 1e-12);
  EXPECT_NEAR(r.edge_ratio, std::sqrt(2.), 1e-15);
  EXPECT_NEAR(r.mean_ratio, std::sqrt(3.) / 2., 1e-15);

  const TriangleQuality inv = triangle_quality(a, c, b);
  EXPECT_NEAR(inv.area, -std::sqrt(3.) / 4., 1e-15);
  EXPECT_NEAR(inv.mean_ratio, -1., 1e-15);
  EXPECT_NEAR(inv.min_angle, 60., 1e-12);

  const TriangleQuality flat = triangle_quality({0, 0}, {1, 0}, {3, 0});
  EXPECT_EQ(flat.area, 0.);
  EXPECT_EQ(flat.mean_ratio, 0.);
  EXPECT_NEAR(flat.max_angle, 180., 1e-12);
  EXPECT_NEAR(flat.min_angle, 0., 1e-12);
}

TEST(QualitySummary, PercentilesOfAKnownList) {
  // 1 .. 100 in a scrambled order: p01 = 1 + 0.01 * 99, p99 = 1 + 0.99 * 99.
  std::vector<double> values;
  for (int i = 0; i < 100; ++i)
    values.push_back(1 + (i * 37) % 100);
  const FigureSummary f = summarize_values("x", values, {{10.5, 50.}, {90.}, 0., 100., 10});
  EXPECT_EQ(f.name, "x");
  EXPECT_EQ(f.count, 100u);
  EXPECT_EQ(f.min, 1.);
  EXPECT_EQ(f.max, 100.);
  EXPECT_NEAR(f.mean, 50.5, 1e-12);
  EXPECT_NEAR(f.p01, 1.99, 1e-5);
  EXPECT_NEAR(f.p99, 99.01, 1e-5);
  ASSERT_EQ(f.below.size(), 2u);
  EXPECT_EQ(f.below[0].second, 10u); // 1 .. 10
  EXPECT_EQ(f.below[1].second, 49u); // 1 .. 49
  ASSERT_EQ(f.above.size(), 1u);
  EXPECT_EQ(f.above[0].second, 10u); // 91 .. 100
  // Bins [0,10), [10,20), ..., [90,100]: 9, 10, ..., 10, 11 (100 is in the last bin).
  ASSERT_EQ(f.histogram.counts.size(), 10u);
  EXPECT_EQ(f.histogram.counts[0], 9u);
  for (int b = 1; b < 9; ++b)
    EXPECT_EQ(f.histogram.counts[b], 10u) << b;
  EXPECT_EQ(f.histogram.counts[9], 11u);
  EXPECT_EQ(f.histogram.underflow + f.histogram.overflow, 0u);

  // Out of range values, a data-range histogram, one value, no value.
  const FigureSummary g = summarize_values("g", {-1., 0.5, 2.}, {{}, {}, 0., 1., 2});
  EXPECT_EQ(g.histogram.underflow, 1u);
  EXPECT_EQ(g.histogram.overflow, 1u);
  EXPECT_EQ(g.histogram.counts[1], 1u);
  const FigureSummary d = summarize_values("d", {4., 2., 3.}, {{}, {}, 0., 0., 2});
  EXPECT_EQ(d.histogram.lo, 2.);
  EXPECT_EQ(d.histogram.hi, 4.);
  EXPECT_EQ(d.histogram.counts[0], 1u);
  EXPECT_EQ(d.histogram.counts[1], 2u);
  const FigureSummary one = summarize_values("one", {5.}, {});
  EXPECT_EQ(one.p01, 5.);
  EXPECT_EQ(one.p99, 5.);
  const FigureSummary none = summarize_values("none", {}, {});
  EXPECT_EQ(none.count, 0u);
  EXPECT_TRUE(std::isnan(none.p01));
}

TEST(QualitySummary, KuhnCubeJsonAndSvg) {
  TetMesh m = kuhn_cube();
  const QualitySummary s = summarize_quality(m);
  EXPECT_EQ(s.dim, 3);
  EXPECT_EQ(s.n_cells, 6u);
  EXPECT_EQ(s.n_inverted, 0u);
  ASSERT_EQ(s.figures.size(), 7u);
  // Kuhn tets are congruent: edges 1, 1, 1, sqrt2, sqrt2, sqrt3.
  EXPECT_NEAR(s.figure("edge_length").max, (3. + 2. * std::sqrt(2.) + std::sqrt(3.)) / 6., 1e-14);
  EXPECT_NEAR(s.figure("edge_length").min, s.figure("edge_length").max, 1e-14);
  const FigureSummary& lj = s.figure("liu_joe");
  EXPECT_NEAR(lj.min, 12. * std::pow(0.5, 2. / 3.) / 10., 1e-14);
  EXPECT_NEAR(lj.max, lj.min, 1e-14);
  EXPECT_NEAR(lj.p01, lj.min, 1e-6);
  EXPECT_NEAR(lj.p99, lj.min, 1e-6);
  EXPECT_EQ(lj.histogram.counts[15], 6u); // 0.756 in [0.75, 0.8)
  EXPECT_NEAR(s.figure("volume").mean, 1. / 6., 1e-15);
  EXPECT_NEAR(s.figure("edge_ratio").max, std::sqrt(3.), 1e-14);
  EXPECT_NEAR(s.figure("min_dihedral").min, 45., 1e-10);
  EXPECT_NEAR(s.figure("max_dihedral").max, 90., 1e-10);
  EXPECT_EQ(s.figure("min_dihedral").histogram.counts[4], 6u); // [40, 50)
  EXPECT_THROW(s.figure("aspect"), Error);

  // An inverted cell is counted and shows in the thresholds.
  std::swap(m.cells[2][0], m.cells[2][1]);
  const QualitySummary inv = summarize_quality(m);
  EXPECT_EQ(inv.n_inverted, 1u);
  EXPECT_EQ(inv.figure("volume").below[0].second, 1u);
  EXPECT_EQ(inv.figure("liu_joe").histogram.underflow, 1u);

  const std::string json = to_json(s);
  EXPECT_NE(json.find("\"n_cells\": 6"), std::string::npos);
  EXPECT_NE(json.find("\"liu_joe\": {"), std::string::npos);
  EXPECT_NE(json.find("\"scaled_jacobian\": {"), std::string::npos);
  EXPECT_NE(json.find("\"counts\": [0, 0, 0, 0, 6, 0"), std::string::npos);
  EXPECT_EQ(std::count(json.begin(), json.end(), '{'), std::count(json.begin(), json.end(), '}'));
  EXPECT_EQ(std::count(json.begin(), json.end(), '['), std::count(json.begin(), json.end(), ']'));
  EXPECT_EQ(json.find("nan"), std::string::npos);
  EXPECT_EQ(json.find("inf"), std::string::npos);

  const std::string file = ::testing::TempDir() + "labelmesh_quality_test.svg";
  write_histogram_svg(s, file);
  std::ifstream in(file);
  const std::string svg((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.find("Liu-Joe"), std::string::npos);
  EXPECT_NE(svg.find("Mean edge length"), std::string::npos);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  EXPECT_EQ(std::count(svg.begin(), svg.end(), '<') - std::count(svg.begin(), svg.end(), '>'), 0);
  std::remove(file.c_str());
  EXPECT_THROW(write_histogram_svg(s, "/nonexistent-dir/q.svg"), Error);
}

TEST(QualitySummary, Triangles) {
  TriMesh m;
  m.vertices = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  m.cells = {{0, 1, 2}, {0, 2, 3}};
  m.materials = {1, 2};
  const QualitySummary s = summarize_quality(m);
  EXPECT_EQ(s.dim, 2);
  EXPECT_EQ(s.n_inverted, 0u);
  ASSERT_EQ(s.figures.size(), 6u);
  EXPECT_NEAR(s.figure("area").mean, 0.5, 1e-15);
  EXPECT_NEAR(s.figure("edge_length").mean, (2. + std::sqrt(2.)) / 3., 1e-14);
  EXPECT_NEAR(s.figure("mean_ratio").min, std::sqrt(3.) / 2., 1e-14);
  EXPECT_NEAR(s.figure("min_angle").min, 45., 1e-12);
  EXPECT_NEAR(s.figure("max_angle").max, 90., 1e-12);
  EXPECT_EQ(s.figure("min_angle").below[2].second, 0u); // none below 30
  EXPECT_NE(to_json(s).find("\"mean_ratio\": {"), std::string::npos);
  const std::string file = ::testing::TempDir() + "labelmesh_quality_test_2d.svg";
  EXPECT_NO_THROW(write_histogram_svg(s, file));
  std::remove(file.c_str());
}

TEST(QualitySummary, ManyCellsQuickly) {
  // 2M Kuhn tets (a 70^3 grid of cubes) in well under a few seconds.
  const int n = 70;
  TetMesh m;
  for (int k = 0; k <= n; ++k)
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i)
        m.vertices.emplace_back(i, j, k);
  const TetMesh cube = kuhn_cube();
  const auto index = [&](int i, int j, int k) {
    return std::uint32_t((k * (n + 1) + j) * (n + 1) + i);
  };
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        for (const auto& c : cube.cells) {
          std::array<std::uint32_t, 4> t;
          for (int v = 0; v < 4; ++v)
            t[v] = index(i + (c[v] & 1), j + ((c[v] >> 1) & 1), k + ((c[v] >> 2) & 1));
          m.cells.push_back(t);
          m.materials.push_back(1);
        }
  const QualitySummary s = summarize_quality(m);
  EXPECT_EQ(s.n_cells, 6u * n * n * n);
  EXPECT_EQ(s.n_inverted, 0u);
  EXPECT_NEAR(s.figure("volume").mean, 1. / 6., 1e-12);

  // Jiggled vertices and one inverted cell: the same summary, to the last digit, on 3 threads
  // (blocks of a fixed size, merged in order).
  std::mt19937 random(7);
  std::uniform_real_distribution<double> jiggle(-0.1, 0.1);
  for (auto& x : m.vertices)
    x += Point<3>(jiggle(random), jiggle(random), jiggle(random));
  std::swap(m.cells[12345][0], m.cells[12345][1]);
  const QualitySummary one = summarize_quality(m, 1), three = summarize_quality(m, 3);
  EXPECT_GE(one.n_inverted, 1u);
  EXPECT_EQ(to_json(one), to_json(three));
}

#include "mesher/quality/order_statistics.h"

namespace labelmesh {
namespace {

// Radix selection against sorting: negative values, ties, a mask, the ends, any thread count.
TEST(OrderStatistics, MatchSortingExactly) {
  std::mt19937 random(3);
  std::uniform_real_distribution<float> uniform(-2, 180);
  std::vector<float> values(50000);
  for (auto& x : values)
    x = random() % 7 == 0 ? -1.0f : random() % 11 == 0 ? 25.0f : uniform(random);
  const auto use = [&](const std::size_t i) { return i % 3 != 1; };
  std::vector<float> used;
  for (std::size_t i = 0; i < values.size(); ++i)
    if (use(i))
      used.push_back(values[i]);
  std::sort(used.begin(), used.end());
  for (const std::size_t k : {std::size_t(0), std::size_t(1), used.size() / 100, used.size() / 2,
                              used.size() - 2, used.size() - 1})
    for (const unsigned int threads : {1u, 3u}) {
      const auto [kth, next] = order_statistics(
          values.size(), k, use, [&](const std::size_t i) { return values[i]; }, threads);
      EXPECT_EQ(kth, used[k]) << "k " << k;
      EXPECT_EQ(next, used[std::min(k + 1, used.size() - 1)]) << "k " << k;
    }
  // Several ks in one call share its two passes: ks in one upper bin (ties at 25, the k-th and
  // the next key in different bins), in different bins, repeated, in any order.
  const std::vector<std::size_t> ks = {used.size() - 1,     0,
                                       used.size() / 100,   used.size() / 2,
                                       used.size() / 2 + 1, used.size() / 100,
                                       used.size() - 2};
  for (const unsigned int threads : {1u, 3u}) {
    const auto around = order_statistics(
        values.size(), ks, use, [&](const std::size_t i) { return values[i]; }, threads);
    ASSERT_EQ(around.size(), ks.size());
    for (std::size_t j = 0; j < ks.size(); ++j) {
      EXPECT_EQ(around[j].first, used[ks[j]]) << "k " << ks[j];
      EXPECT_EQ(around[j].second, used[std::min(ks[j] + 1, used.size() - 1)]) << "k " << ks[j];
    }
  }
}

} // namespace
} // namespace labelmesh
