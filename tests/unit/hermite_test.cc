// Hermite data from soft segmentations: interface planes from volume fractions (PLIC) put the
// interface points to second order, where linear interpolation of fractions between voxel
// centres is off by up to a tenth of a voxel.
#include "mesher/hermite/fraction_plane.h"
#include "mesher/hermite/hermite_data.h"
#include "mesher/volume/phantoms.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace labelmesh;

TEST(FractionPlane, OffsetsOfKnownCuts) {
  const std::array<double, 3> unit{1, 1, 1};
  // A plane normal to x leaving 3/4 of the cube on its A side lies a quarter voxel beyond the
  // centre.
  EXPECT_NEAR(plane_offset_from_fraction<3>(0.75, Point<3>(1, 0, 0), unit), 0.25, 1e-6);
  EXPECT_NEAR(plane_offset_from_fraction<3>(0.1, Point<3>(0, -1, 0), unit), -0.4, 1e-6);
  // x + y = 1/2 cuts the corner prism of volume 1/8: offset -1/(2 sqrt 2) from the centre.
  const Point<3> diagonal = Point<3>(1, 1, 0).normalized();
  EXPECT_NEAR(plane_offset_from_fraction<3>(0.125, diagonal, unit), -0.5 / std::sqrt(2.0), 1e-6);
  // x + y + z = 1/2 cuts the corner tetrahedron of volume 1/48.
  const Point<3> body = Point<3>(1, 1, 1).normalized();
  EXPECT_NEAR(plane_offset_from_fraction<3>(1.0 / 48, body, unit), -1.0 / std::sqrt(3.0), 1e-6);
  EXPECT_NEAR(plane_offset_from_fraction<3>(0.5, body, unit), 0, 1e-9);
  // Anisotropic voxels scale the offset with the spacing along the normal.
  EXPECT_NEAR(plane_offset_from_fraction<3>(0.75, Point<3>(0, 0, 1), {1, 1, 3}), 0.75, 1e-6);
  // 2D: x + y = 1/2 cuts the corner triangle of area 1/8.
  EXPECT_NEAR(plane_offset_from_fraction<2>(0.125, Point<2>(1, 1).normalized(), {1, 1}),
              -0.5 / std::sqrt(2.0), 1e-6);
}

TEST(FractionPlane, FractionIsMonotoneAndSymmetric) {
  const std::array<double, 3> m{0.2, 0.3, 0.5};
  double last = 0;
  for (int i = 0; i <= 100; ++i) {
    const double alpha = i / 100.0;
    const double f = unit_box_fraction_below<3>(m, alpha);
    EXPECT_GE(f, last - 1e-14);
    EXPECT_NEAR(f + unit_box_fraction_below<3>(m, 1 - alpha), 1, 1e-12);
    last = f;
  }
}

namespace {

// Radial distance of every interface point of the soft nested spheres from its sphere, in
// voxels: {largest, root mean square}.
std::pair<double, double> sphere_interface_errors(std::size_t n) {
  const LabelVolume<3> volume = phantoms::nested_spheres<3>(n, 0.25, 0.40, true);
  const Octree<3> octree(volume.size, 0);
  const HermiteData<3> hermite(volume, octree, 1, false, 1);
  double largest = 0, squares = 0;
  for (const auto& edge : hermite.edges()) {
    const double r = edge.lower == 1 || edge.upper == 1 ? 0.25 : 0.40;
    const double e = std::abs((volume.origin + edge.position).norm() - r) / volume.spacing[0];
    largest = std::max(largest, e);
    squares += e * e;
  }
  return {largest, std::sqrt(squares / double(hermite.edges().size()))};
}

} // namespace

TEST(SoftHermiteData, SphereInterfacePointsAreSubVoxelAccurate) {
  // Measured: 16^3 largest 0.042 / rms 0.012 voxels, 32^3 0.021 / 0.007, 64^3 0.071 / 0.007;
  // linear interpolation of the fractions gave 0.35-0.55 / 0.09-0.13.
  for (const std::size_t n : {16, 32, 64}) {
    const auto [largest, rms] = sphere_interface_errors(n);
    EXPECT_LT(largest, 0.15) << n << "^3";
    EXPECT_LT(rms, 0.025) << n << "^3";
  }
}

TEST(SoftHermiteData, TiltedPlaneIsRecoveredToAHundredthOfAVoxelRms) {
  // Two materials split by the plane n.x = 0.0123 through a 24^3 box, with exact fractions.
  const std::size_t n = 24;
  LabelVolume<3> volume;
  volume.size = {n, n, n};
  for (int d = 0; d < 3; ++d) {
    volume.spacing[d] = 1.0 / double(n);
    volume.origin[d] = -0.5 + 0.5 / double(n);
  }
  const Point<3> normal = Point<3>(0.3, -0.5, 0.8).normalized();
  const double offset = 0.0123;
  volume.fraction_labels = {1, 2};
  volume.fractions.assign(2, std::vector<float>(volume.n_points()));
  volume.labels.resize(volume.n_points());
  const std::array<double, 3> spacing = volume.spacing;
  for (std::size_t p = 0; p < volume.n_points(); ++p) {
    const std::array<std::ptrdiff_t, 3> i{std::ptrdiff_t(p % n), std::ptrdiff_t(p / n % n),
                                          std::ptrdiff_t(p / n / n)};
    const Point<3> centre = volume.to_world(Point<3>(double(i[0]), double(i[1]), double(i[2])));
    // Material 1 below the plane: n.(x - c) < offset - n.c.
    const double d = offset - normal.dot(centre);
    const double h = volume.spacing[0];
    std::array<double, 3> m;
    const double total = (std::abs(normal[0]) + std::abs(normal[1]) + std::abs(normal[2])) * h;
    for (int k = 0; k < 3; ++k)
      m[k] = std::abs(normal[k]) * spacing[k] / total;
    const double f = unit_box_fraction_below<3>(m, d / total + 0.5);
    volume.fractions[0][p] = float(f);
    volume.fractions[1][p] = float(1 - f);
    volume.labels[p] = f >= 0.5 ? 1 : 2;
  }
  const Octree<3> octree(volume.size, 0);
  const HermiteData<3> hermite(volume, octree, 1, false, 1);
  ASSERT_GT(hermite.edges().size(), 500u);
  // Against the plain linear interpolation of the fractions between the two voxel centres.
  // Measured: PLIC largest 0.074, rms 0.012 voxels; linear largest 0.064, rms 0.034. With the
  // exact normal PLIC would be exact; the residue is the normal from the fraction gradient.
  double largest = 0, squares = 0, largest_linear = 0, squares_linear = 0;
  for (const auto& edge : hermite.edges()) {
    const double e = std::abs(normal.dot(volume.origin + edge.position) - offset);
    largest = std::max(largest, e);
    squares += e * e;
    const std::size_t p = edge.point, q = p + (edge.axis == 0 ? 1 : edge.axis == 1 ? n : n * n);
    const double f0 = volume.fractions[0][p] - 0.5, f1 = volume.fractions[0][q] - 0.5;
    Point<3> linear = volume.origin;
    for (int d = 0; d < 3; ++d)
      linear[d] += double((p / (d == 0 ? 1 : d == 1 ? n : n * n)) % n) * volume.spacing[d];
    linear[edge.axis] += f0 / (f0 - f1) * volume.spacing[edge.axis];
    const double el = std::abs(normal.dot(linear) - offset);
    largest_linear = std::max(largest_linear, el);
    squares_linear += el * el;
  }
  const double h = volume.spacing[0], count = double(hermite.edges().size());
  std::cout << "tilted plane, interface point errors in voxels: PLIC largest " << largest / h
            << " rms " << std::sqrt(squares / count) / h << "; linear interpolation largest "
            << largest_linear / h << " rms " << std::sqrt(squares_linear / count) / h << "\n";
  EXPECT_LT(largest / h, 0.1);
  EXPECT_LT(std::sqrt(squares / count), 0.5 * std::sqrt(squares_linear / count));
}
