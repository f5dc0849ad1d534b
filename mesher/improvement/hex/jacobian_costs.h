// The Ceres side of the Jacobian optimization (jacobian_optimization.h describes the method): the
// residuals of a cell, the cost functors of the global rounds (all corners free) and the local
// passes (one free vertex), the anchor that holds a vertex near its start, and the subspace a
// surface or curve vertex moves in. Apart from the rounds and passes, which only assemble them.
#pragma once

#include "mesher/elements/cube_mesh.h"
#include "mesher/quality/hex_quality.h"

#include <ceres/ceres.h>

#include <array>
#include <vector>

namespace labelmesh::hex {

// The residuals of one cell at its corners and centre: shortfall of the scaled Jacobian below the
// target, 1 - inverse condition number, and the Oddy metric mapped to [0, 1).
template <int dim>
struct CellResiduals {
  static constexpr int n_points = (1 << dim) + 1;
  static constexpr int n_residuals = 3 * n_points;
  double target, condition_weight, oddy_weight;

  template <typename T>
  bool evaluate(const T* const* x, T* r) const {
    CubePoints<dim, T> p;
    for (int k = 0; k < (1 << dim); ++k)
      for (int d = 0; d < dim; ++d)
        p[k][d] = x[k][d];
    for (int at = 0; at < n_points; ++at) {
      const Eigen::Matrix<T, dim, dim> j = cube_jacobian<dim, T>(p, at);
      const T sj = scaled_jacobian_of<T, dim>(j);
      r[3 * at] = sj < T(target) ? T(target) - sj : T(0);
      const T inverse = inverse_condition_of<T, dim>(j);
      r[3 * at + 1] = T(condition_weight) * (T(1) - inverse);
      if (inverse > T(1e-3)) {
        const T oddy = oddy_of<T, dim>(j);
        r[3 * at + 2] = T(oddy_weight) * oddy / (T(1) + oddy);
      } else
        r[3 * at + 2] = T(oddy_weight);
    }
    return true;
  }
};

struct HexCost : CellResiduals<3> {
  template <typename T>
  bool operator()(const T* a, const T* b, const T* c, const T* d, const T* e, const T* f,
                  const T* g, const T* h, T* r) const {
    const T* x[8] = {a, b, c, d, e, f, g, h};
    return evaluate(x, r);
  }
};

struct QuadCost : CellResiduals<2> {
  template <typename T>
  bool operator()(const T* a, const T* b, const T* c, const T* d, T* r) const {
    const T* x[4] = {a, b, c, d};
    return evaluate(x, r);
  }
};

// One cell with a single free vertex (slot `slot`), the others fixed: the residuals of
// CellResiduals with derivatives in dim unknowns only (the local passes).
template <int dim>
struct CellAroundVertex : CellResiduals<dim> {
  CubePoints<dim, double> fixed;
  int slot = 0;
  template <typename T>
  bool operator()(const T* x, T* r) const {
    std::array<std::array<T, dim>, (1 << dim)> points;
    const T* corners[1 << dim];
    for (int k = 0; k < (1 << dim); ++k) {
      for (int d = 0; d < dim; ++d)
        points[k][d] = k == slot ? x[d] : T(fixed[k][d]);
      corners[k] = points[k].data();
    }
    return this->evaluate(corners, r);
  }
};

template <int dim>
struct Anchor {
  Point<dim> start;
  double weight; // already divided by the length scale
  template <typename T>
  bool operator()(const T* x, T* r) const {
    for (int d = 0; d < dim; ++d)
      r[d] = T(weight) * (x[d] - T(start[d]));
    return true;
  }
};

// x + B delta: the moves of a vertex restricted to a linear subspace (tangent plane, curve line).
class Subspace : public ceres::Manifold {
public:
  Subspace(int ambient, std::vector<double> basis) // column-major ambient x tangent
      : ambient_(ambient), tangent_(static_cast<int>(basis.size()) / ambient),
        basis_(std::move(basis)) {}
  int AmbientSize() const override { return ambient_; }
  int TangentSize() const override { return tangent_; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    for (int i = 0; i < ambient_; ++i) {
      x_plus_delta[i] = x[i];
      for (int k = 0; k < tangent_; ++k)
        x_plus_delta[i] += basis_[k * ambient_ + i] * delta[k];
    }
    return true;
  }
  bool PlusJacobian(const double*, double* jacobian) const override {
    for (int i = 0; i < ambient_; ++i)
      for (int k = 0; k < tangent_; ++k)
        jacobian[i * tangent_ + k] = basis_[k * ambient_ + i];
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    for (int k = 0; k < tangent_; ++k) {
      y_minus_x[k] = 0;
      for (int i = 0; i < ambient_; ++i)
        y_minus_x[k] += basis_[k * ambient_ + i] * (y[i] - x[i]);
    }
    return true;
  }
  bool MinusJacobian(const double*, double* jacobian) const override {
    for (int k = 0; k < tangent_; ++k)
      for (int i = 0; i < ambient_; ++i)
        jacobian[k * ambient_ + i] = basis_[k * ambient_ + i];
    return true;
  }

private:
  int ambient_, tangent_;
  std::vector<double> basis_;
};

} // namespace labelmesh::hex
