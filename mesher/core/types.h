// Basic types shared by every stage of the labelmesh pipeline.
#pragma once

#include <Eigen/Dense>

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace labelmesh {

// A label value as it appears in the input image. Material ids are always these values.
using Label = std::int32_t;

// Geometry is done in Eigen fixed-size vectors; dim is 2 or 3 everywhere.
template <int dim>
using Point = Eigen::Matrix<double, dim, 1>;

template <int dim>
using Matrix = Eigen::Matrix<double, dim, dim>;

// Every error a user can cause (bad file, bad option, nothing to mesh) is one of these: the CLI
// prints what() as one line and exits non-zero.
class Error : public std::runtime_error {
public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

} // namespace labelmesh
