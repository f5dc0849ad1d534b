// One minimizer per leaf cell, shared by all materials (seed paper, section 4.2).
//
// A boundary cell solves one QEF over the Hermite data of all its material change edges, whatever
// materials they separate, so a cell crossed by three or more materials yields one non-manifold
// node and the meshes of all materials conform there. Interior cells take their centre.
#pragma once

#include "mesher/core/types.h"

#include <Eigen/Eigenvalues>

#include <vector>

namespace labelmesh {

template <int dim>
struct CellBox {
  Point<dim> lower, upper;        // the cell in aligned world coordinates
  std::array<bool, dim> pinned{}; // ghost axes: the minimizer lies on the box face
  Point<dim> pinned_value = Point<dim>::Zero();

  Point<dim> centre() const {
    Point<dim> c = 0.5 * (lower + upper);
    for (int d = 0; d < dim; ++d)
      if (pinned[d])
        c[d] = pinned_value[d];
    return c;
  }
};

template <int dim>
class CellMinimizer {
public:
  // truncation: relative threshold below which eigenvalues of the QEF matrix are dropped, which
  // keeps the minimizer at the mass point along directions the data do not fix (flat or
  // cylindrical features); margin: fraction of the cell width kept free at each face.
  CellMinimizer(double truncation, double margin) : truncation_(truncation), margin_(margin) {}

  void clear() {
    positions_.clear();
    normals_.clear();
  }
  void add(const Point<dim>& position, const Point<dim>& normal) {
    positions_.push_back(position);
    normals_.push_back(normal);
  }
  bool empty() const { return positions_.empty(); }

  // Minimizer of sum_i (n_i . (x - p_i))^2 over the free axes of the cell; pinned axes take the
  // box face, and the data are projected onto it (the interface is taken as perpendicular there).
  Point<dim> solve(const CellBox<dim>& cell) const {
    if (positions_.empty())
      return cell.centre();
    Point<dim> mass = Point<dim>::Zero();
    for (const auto& p : positions_)
      mass += p;
    mass /= double(positions_.size());

    Matrix<dim> ata = Matrix<dim>::Zero();
    Point<dim> atb = Point<dim>::Zero();
    for (std::size_t i = 0; i < positions_.size(); ++i) {
      Point<dim> n = normals_[i];
      Point<dim> p = positions_[i];
      for (int d = 0; d < dim; ++d)
        if (cell.pinned[d]) {
          n[d] = 0;
          p[d] = cell.pinned_value[d];
        }
      ata += n * n.transpose();
      atb += n * n.dot(p - mass);
    }
    for (int d = 0; d < dim; ++d)
      if (cell.pinned[d])
        mass[d] = cell.pinned_value[d];

    Eigen::SelfAdjointEigenSolver<Matrix<dim>> eigen(ata);
    const auto& values = eigen.eigenvalues();
    const double largest = values.cwiseAbs().maxCoeff();
    Point<dim> y = Point<dim>::Zero();
    if (largest > 0)
      for (int k = 0; k < dim; ++k)
        if (values[k] > truncation_ * largest) {
          const Point<dim> v = eigen.eigenvectors().col(k);
          y += v * (v.dot(atb) / values[k]);
        }
    Point<dim> x = mass + y;
    for (int d = 0; d < dim; ++d) {
      if (cell.pinned[d]) {
        x[d] = cell.pinned_value[d];
        continue;
      }
      const double width = cell.upper[d] - cell.lower[d];
      x[d] = std::clamp(x[d], cell.lower[d] + margin_ * width, cell.upper[d] - margin_ * width);
    }
    return x;
  }

private:
  double truncation_, margin_;
  std::vector<Point<dim>> positions_, normals_;
};

} // namespace labelmesh
