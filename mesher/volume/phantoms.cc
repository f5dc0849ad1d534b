#include "mesher/volume/phantoms.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace labelmesh::phantoms {

namespace {

template <int dim>
LabelVolume<dim> unit_box(std::size_t n) {
  LabelVolume<dim> v;
  for (int d = 0; d < dim; ++d) {
    v.size[d] = n;
    v.spacing[d] = 1.0 / double(n);
    v.origin[d] = -0.5 + 0.5 / double(n);
  }
  v.labels.assign(v.n_points(), 0);
  return v;
}

template <int dim>
Point<dim> centre_of(const LabelVolume<dim>& v, std::size_t p) {
  Point<dim> x;
  for (int d = 0; d < dim; ++d) {
    x[d] = v.origin[d] + double(p % v.size[d]) * v.spacing[d];
    p /= v.size[d];
  }
  return x;
}

// Deterministic uniform numbers in [0,1) from the raw 32-bit engine output (the standard
// distributions are implementation defined).
struct Uniform {
  explicit Uniform(std::uint32_t seed) : engine(seed) {}
  double operator()() { return double(engine()) / 4294967296.0; }
  std::mt19937 engine;
};

// Fraction of the voxel [lo, lo+h]^dim inside the ball of radius r at the origin.
template <int dim>
double ball_fraction(const Point<dim>& lo, double h, double r) {
  // Quick exits by the distance of the voxel's nearest and farthest points.
  double near = 0, far = 0;
  for (int d = 0; d < dim; ++d) {
    const double a = lo[d], b = lo[d] + h;
    const double nearest = a > 0 ? a : (b < 0 ? b : 0);
    near += nearest * nearest;
    far += std::max(a * a, b * b);
  }
  if (far <= r * r)
    return 1;
  if (near >= r * r)
    return 0;
  // Exact chord length along the last axis, Gauss-Legendre (8 points) over the others.
  static const double gx[8] = {-0.9602898564975363, -0.7966664774136267, -0.5255324099163290,
                               -0.1834346424956498, 0.1834346424956498,  0.5255324099163290,
                               0.7966664774136267,  0.9602898564975363};
  static const double gw[8] = {0.1012285362903763, 0.2223810344533745, 0.3137066458778873,
                               0.3626837833783620, 0.3626837833783620, 0.3137066458778873,
                               0.2223810344533745, 0.1012285362903763};
  const double z0 = lo[dim - 1], z1 = lo[dim - 1] + h;
  double sum = 0;
  const int n_outer = dim == 3 ? 8 : 1;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < n_outer; ++j) {
      double rho2 = 0, w = gw[i] / 2;
      const double x = lo[0] + h * (gx[i] + 1) / 2;
      rho2 += x * x;
      if (dim == 3) {
        const double y = lo[1] + h * (gx[j] + 1) / 2;
        rho2 += y * y;
        w *= gw[j] / 2;
      }
      if (rho2 >= r * r)
        continue;
      const double half = std::sqrt(r * r - rho2);
      const double len = std::max(0.0, std::min(z1, half) - std::max(z0, -half));
      sum += w * len / h;
    }
  return sum;
}

} // namespace

template <int dim>
double ball_measure(double r) {
  return dim == 3 ? 4.0 / 3.0 * M_PI * r * r * r : M_PI * r * r;
}

template <int dim>
LabelVolume<dim> nested_spheres(std::size_t n, double r_core, double r_shell, bool fractions) {
  auto v = unit_box<dim>(n);
  const double h = 1.0 / double(n);
  if (fractions) {
    v.fraction_labels = {0, 1, 2};
    v.fractions.assign(3, std::vector<float>(v.n_points()));
  }
  for (std::size_t p = 0; p < v.n_points(); ++p) {
    const Point<dim> x = centre_of(v, p);
    const double r = x.norm();
    v.labels[p] = r < r_core ? 1 : (r < r_shell ? 2 : 0);
    if (fractions) {
      const Point<dim> lo = x - Point<dim>::Constant(h / 2);
      const double core = ball_fraction<dim>(lo, h, r_core);
      const double ball = ball_fraction<dim>(lo, h, r_shell);
      v.fractions[0][p] = float(1 - ball);
      v.fractions[1][p] = float(core);
      v.fractions[2][p] = float(ball - core);
      // Labels are the argmax of the fractions, so both views agree.
      const double f[3] = {1 - ball, core, ball - core};
      v.labels[p] = Label(std::max_element(f, f + 3) - f);
    }
  }
  return v;
}

LabelVolume<3> four_materials_along_line(std::size_t n) {
  auto v = unit_box<3>(n);
  for (std::size_t p = 0; p < v.n_points(); ++p) {
    const Point<3> x = centre_of(v, p);
    // The line passes near the centre, tilted against z.
    const double a = x[0] - 0.03 - 0.2 * x[2], b = x[1] + 0.02 - 0.1 * x[2];
    v.labels[p] = 1 + (a > 0 ? 1 : 0) + (b > 0 ? 2 : 0);
  }
  return v;
}

LabelVolume<2> four_materials_at_point(std::size_t n) {
  auto v = unit_box<2>(n);
  for (std::size_t p = 0; p < v.n_points(); ++p) {
    const Point<2> x = centre_of(v, p);
    const double a = x[0] - 0.03 + 0.2 * x[1], b = x[1] + 0.02 - 0.1 * x[0];
    v.labels[p] = 1 + (a > 0 ? 1 : 0) + (b > 0 ? 2 : 0);
  }
  return v;
}

LabelVolume<3> voronoi_polycrystal(std::size_t n, unsigned int grains, std::uint32_t seed) {
  auto v = unit_box<3>(n);
  Uniform uniform(seed);
  std::vector<Point<3>> centres(grains);
  for (auto& c : centres)
    for (int d = 0; d < 3; ++d)
      c[d] = uniform() - 0.5;
  for (std::size_t p = 0; p < v.n_points(); ++p) {
    const Point<3> x = centre_of(v, p);
    std::size_t best = 0;
    for (std::size_t g = 1; g < grains; ++g)
      if ((x - centres[g]).squaredNorm() < (x - centres[best]).squaredNorm())
        best = g;
    v.labels[p] = Label(best + 1);
  }
  return v;
}

LabelVolume<3> thin_sheets(std::size_t n) {
  auto v = unit_box<3>(n);
  const double h = 1.0 / double(n);
  const Point<3> normal = Point<3>(1, 0.3, 0.2).normalized();
  for (std::size_t p = 0; p < v.n_points(); ++p) {
    const double s = centre_of(v, p).dot(normal);
    if (std::abs(s + 0.25) < 0.5 * h)
      v.labels[p] = 1; // one voxel thick
    else if (std::abs(s) < h)
      v.labels[p] = 2; // two voxels thick
    else if (std::abs(s - 0.25) < 1.5 * h)
      v.labels[p] = 3;
  }
  return v;
}

LabelVolume<3> islands(std::size_t n, std::uint32_t seed) {
  auto v = unit_box<3>(n);
  for (std::size_t p = 0; p < v.n_points(); ++p)
    if (centre_of(v, p)[0] > 0.1)
      v.labels[p] = 3;
  Uniform uniform(seed);
  const std::size_t count = std::max<std::size_t>(4, v.n_points() / 200);
  for (std::size_t k = 0; k < count; ++k) {
    const auto p = static_cast<std::size_t>(uniform() * double(v.n_points())) % v.n_points();
    v.labels[p] = 1 + Label(k % 2);
  }
  return v;
}

LabelVolume<3> sector_junctions(std::size_t n, std::uint32_t seed) {
  auto v = unit_box<3>(n);
  Uniform uniform(seed);
  const double tilt[2] = {0.4 * uniform() - 0.2, 0.4 * uniform() - 0.2};
  const Point<3> centre(0.1 * uniform() - 0.05, 0.1 * uniform() - 0.05, 0.1 * uniform() - 0.05);
  const Point<3> slab_normal =
      Point<3>(0.6 * uniform() - 0.3, 0.6 * uniform() - 0.3, 1).normalized();
  const double slab_offset = uniform();
  for (std::size_t p = 0; p < v.n_points(); ++p) {
    const Point<3> x = centre_of(v, p) - centre;
    if (x.norm() > 0.45)
      continue;
    const double theta = std::atan2(x[1] + tilt[1] * x[2], x[0] + tilt[0] * x[2]);
    const int sector = int(std::floor((theta + M_PI) / (2 * M_PI) * 7)) % 7;
    const int slab = int(std::floor((x.dot(slab_normal) + 1) * 3 + slab_offset)) % 3;
    v.labels[p] = Label(1 + sector + 7 * slab);
  }
  return v;
}

LabelVolume<3> crossing_sheets(std::size_t n, std::uint32_t seed) {
  auto v = unit_box<3>(n);
  const double h = 1.0 / double(n);
  Uniform uniform(seed);
  const auto direction = [&] {
    return Point<3>(2 * uniform() - 1, 2 * uniform() - 1, 2 * uniform() - 1).normalized();
  };
  const Point<3> a_normal = direction(), b_normal = direction();
  const double a_offset = uniform(), b_offset = uniform();
  for (std::size_t p = 0; p < v.n_points(); ++p) {
    const Point<3> x = centre_of(v, p);
    if (x.norm() > 0.45)
      continue;
    // Layer indices along the two directions (thickness 1.5 and 2 voxels).
    const int a = int(std::floor((x.dot(a_normal) + 2) / (1.5 * h) + a_offset)) % 4;
    const int b = int(std::floor((x.dot(b_normal) + 2) / (2 * h) + b_offset)) % 3;
    v.labels[p] = Label(1 + a + 4 * b);
  }
  return v;
}

LabelVolume<3> touching_box(std::size_t n) {
  auto v = unit_box<3>(n);
  const Point<3> corner(0.35, 0.35, 0.35);
  for (std::size_t p = 0; p < v.n_points(); ++p) {
    const Point<3> x = centre_of(v, p);
    if ((x - corner).norm() < 0.3)
      v.labels[p] = 1;
    else if (std::abs(x[1] + 0.2) < 0.1)
      v.labels[p] = 2;
  }
  return v;
}

template <int dim>
LabelVolume<dim> random_noise(std::size_t n, unsigned int n_labels, std::uint32_t seed) {
  auto v = unit_box<dim>(n);
  Uniform uniform(seed);
  for (auto& l : v.labels)
    l = Label(std::min<unsigned int>(n_labels - 1, unsigned(uniform() * n_labels)));
  return v;
}

template LabelVolume<2> nested_spheres<2>(std::size_t, double, double, bool);
template LabelVolume<3> nested_spheres<3>(std::size_t, double, double, bool);
template double ball_measure<2>(double);
template double ball_measure<3>(double);
template LabelVolume<2> random_noise<2>(std::size_t, unsigned int, std::uint32_t);
template LabelVolume<3> random_noise<3>(std::size_t, unsigned int, std::uint32_t);

} // namespace labelmesh::phantoms
