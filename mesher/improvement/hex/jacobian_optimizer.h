// The Jacobian optimizer (jacobian_optimization.h describes the method), internal to its three
// files: jacobian_optimization.cc (the cycles of rounds and passes, and the moves a vertex may
// make), jacobian_global_rounds.cc (Ceres over every cell near the bad ones, kept per patch) and
// jacobian_local_passes.cc (one vertex at a time over its star). Callers use
// jacobian_optimization.h.
#pragma once

#include "mesher/improvement/hex/geometric_flow.h"
#include "mesher/improvement/hex/jacobian_optimization.h"
#include "mesher/improvement/hex/topology.h"
#include "mesher/quality/hex_quality.h"

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace labelmesh::hex {

template <int dim>
class Optimizer {
public:
  static constexpr int nv = 1 << dim;

  Optimizer(CubeMesh<dim>& mesh, const HexImprovementParameters& parameters);

  OptimizationStatistics run();

private:
  void say(const std::string& line) const {
    if (parameters_.progress)
      parameters_.progress(line);
  }
  void say_round(const OptimizationStatistics& s, double worst) const;

  // Every cell's worst scaled Jacobian into sj; returns the smallest.
  double scaled_jacobians(std::vector<double>& sj) const;

  // The basis of the moves allowed to vertex v (column-major dim x k), k = 0 for a fixed vertex;
  // free: as an interior vertex (only its box planes hold it).
  std::vector<double> move_basis(std::uint32_t v, bool free = false) const;

  // Global rounds (jacobian_global_rounds.cc).
  void solve_round(const std::vector<double>& sj, OptimizationStatistics& s);
  std::vector<std::uint32_t> free_vertices_of_round(const std::vector<double>& sj,
                                                    std::vector<char>& is_free,
                                                    std::vector<std::vector<double>>& bases) const;
  void solve_jointly(const std::vector<std::uint32_t>& cells,
                     const std::vector<std::uint32_t>& free_vertices,
                     const std::vector<char>& is_free,
                     const std::vector<std::vector<double>>& bases,
                     const std::vector<Point<dim>>& start,
                     std::vector<std::array<double, dim>>& x) const;
  void keep_patches(const std::vector<double>& sj, const std::vector<std::uint32_t>& cells,
                    const std::vector<std::uint32_t>& free_vertices,
                    const std::vector<char>& is_free, const std::vector<Point<dim>>& start,
                    const std::vector<std::array<double, dim>>& x, OptimizationStatistics& s);

  // Local passes (jacobian_local_passes.cc).
  void local_passes(OptimizationStatistics& s);
  std::vector<std::uint32_t> vertices_of_bad_cells(const std::vector<std::uint32_t>& bad,
                                                   const std::vector<double>& ic,
                                                   const std::vector<char>& settled) const;
  std::vector<std::vector<std::uint32_t>>
  colour_groups(const std::vector<std::uint32_t>& order) const;

  // What the local passes judge a cell by, from one evaluation of its Jacobians at the corners
  // and the centre: the smallest scaled Jacobian (as cube_min_scaled_jacobian) and inverse
  // condition number, and how thick it is, the inverse condition numbers summed up to
  // thin_threshold (one vertex moves only some corners, so a thin cell's smallest value could
  // not rise by one move).
  struct CellShape {
    double scaled_jacobian, inverse_condition, thickness;
  };
  static CellShape shape_of(const CubePoints<dim, double>& x);

  // Vertex v's place that Ceres finds best for the cells around it (the move basis holds it on
  // its surface or curve).
  std::array<double, dim> solve_star(std::uint32_t v, const std::vector<double>& basis,
                                     double target, double condition_weight) const;

  // What a trial place of a vertex does to its star.
  struct StarShape {
    double worst = std::numeric_limits<double>::infinity();    // smallest scaled Jacobian
    double thinnest = std::numeric_limits<double>::infinity(); // smallest inverse condition
    double thickness = 0;                                      // summed CellShape::thickness
    double shortfall = 0; // sum of (target_scaled_jacobian - scaled Jacobian)_+^2 over cells
  };
  template <typename Iterator>
  StarShape star_shape(Iterator begin, Iterator end, const std::vector<double>& sj,
                       const std::vector<double>& ic) const;
  double shortfall_of(double scaled_jacobian) const {
    const double s = std::max(0.0, parameters_.target_scaled_jacobian - scaled_jacobian);
    return s * s;
  }

  bool improve_vertex(std::uint32_t v, std::vector<double>& sj, std::vector<double>& ic);

  // In the local passes a cell with an inverse condition number below this (condition above 50)
  // is bad even with right angles: a sheet cell whose copy stayed next to its original is flat
  // in one direction, with a scaled Jacobian near 1. Frog at 1 voxel: condition up to 2.6e13.
  static constexpr double thin_threshold = 0.02;
  // The condition weight of the first Ceres solve next to a thin cell (else condition_weight).
  // MNI152 at 1.47 mm, worst scaled Jacobian / condition number: one solve at weight 1
  // 0.021 / 1741; first 0.3, then condition_weight: 0.074 / 85.
  static constexpr double thin_condition_weight = 0.3;

  CubeMesh<dim>& mesh_;
  const HexImprovementParameters& parameters_;
  CubeTopology<dim> topology_;
  VertexFeatures<dim> features_;
  std::array<Point<dim>, 2 * dim> normals_;
  std::vector<typename CubeMesh<dim>::Facet> facets_;
  std::vector<std::uint32_t> keys_;
  std::size_t n_keys_ = 0;
  std::vector<std::uint32_t> facet_offsets_, vertex_facets_;
  std::vector<Point<dim>> original_; // at the start: the centres of the feature balls
  double length_ = 1;
  double target_ = 0;
};

} // namespace labelmesh::hex
