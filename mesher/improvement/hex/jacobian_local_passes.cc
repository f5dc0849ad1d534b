// The local passes of the Jacobian optimization: after the global rounds, which lower a sum over
// many cells, the vertices of the cells still bad are optimized one at a time over their star
// (Ceres with dim unknowns) and kept only if the star's worst cell rises (max-min), in parallel
// by colour. Apart from the global rounds (jacobian_global_rounds.cc), which move patches jointly.
#include "mesher/improvement/hex/jacobian_costs.h"
#include "mesher/improvement/hex/jacobian_optimizer.h"

#include "mesher/core/parallel.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace labelmesh::hex {

// Local max-min passes: the global rounds lower a sum over many cells, which leaves single bad
// cells behind (a surface quad with an angle near 180 degrees at one vertex). Here each vertex
// of a cell below local_threshold, worst cells first, is optimized alone over its star (Ceres,
// target a step above the star's worst cell) and the move is kept only if the star's worst
// scaled Jacobian rises and every cell stays valid. Thin cells (thin_threshold) are bad too:
// a move next to one may instead thicken it, if the star's worst scaled Jacobian stays.
// Brodmann at 2 voxels: cells with a condition number above 1000 28 -> 0, max 1.0e4 -> 55.
template <int dim>
void Optimizer<dim>::local_passes(OptimizationStatistics& s) {
  // A vertex whose move was refused is tried again only after a vertex of its star moved.
  std::vector<char> settled(mesh_.n_vertices(), 0);
  for (unsigned int sweep = 0; sweep < parameters_.local_sweeps; ++sweep) {
    std::vector<double> sj(mesh_.n_cells()), ic(mesh_.n_cells());
    std::vector<std::uint32_t> bad;
    for (std::size_t c = 0; c < mesh_.n_cells(); ++c) {
      const CellShape shape = shape_of(cell_points(mesh_, c));
      sj[c] = shape.scaled_jacobian;
      ic[c] = shape.inverse_condition;
      if (sj[c] < parameters_.local_threshold || ic[c] < thin_threshold)
        bad.push_back(static_cast<std::uint32_t>(c));
    }
    std::stable_sort(bad.begin(), bad.end(),
                     [&](std::uint32_t a, std::uint32_t b) { return sj[a] < sj[b]; });
    const std::vector<std::uint32_t> order = vertices_of_bad_cells(bad, ic, settled);
    const std::vector<std::vector<std::uint32_t>> groups = colour_groups(order);
    const unsigned int threads = std::max(1u, parameters_.threads);
    std::size_t moved = 0;
    for (const auto& group : groups) {
      std::vector<char> result(group.size(), 0);
      parallel_for_chunks(group.size(), threads, [&](std::size_t b, std::size_t e, unsigned int) {
        for (std::size_t i = b; i < e; ++i)
          result[i] = improve_vertex(group[i], sj, ic);
      });
      for (std::size_t i = 0; i < group.size(); ++i) {
        const auto v = group[i];
        if (!result[i]) {
          settled[v] = 1;
          continue;
        }
        ++moved;
        for (auto it = topology_.cells_begin(v); it != topology_.cells_end(v); ++it)
          for (const auto w : mesh_.cells[*it])
            settled[w] = 0;
      }
    }
    s.local_moves += moved;
    ++s.local_sweeps;
    say("optimization cycle " + std::to_string(s.cycles + 1) + ", local sweep " +
        std::to_string(sweep + 1) + ": " + std::to_string(bad.size()) + " bad cells, " +
        std::to_string(moved) + " of " + std::to_string(order.size()) + " vertices moved");
    if (moved == 0)
      break;
  }
}

// The vertices that shape a bad corner of the cells bad (it and its dim neighbours along the
// cell's edges) or a bad centre (all), in that order, unless settled.
template <int dim>
std::vector<std::uint32_t>
Optimizer<dim>::vertices_of_bad_cells(const std::vector<std::uint32_t>& bad,
                                      const std::vector<double>& ic,
                                      const std::vector<char>& settled) const {
  std::vector<std::uint32_t> order;
  std::vector<char> listed(mesh_.n_vertices(), 0);
  const auto list = [&](std::uint32_t v) {
    if (!listed[v] && !settled[v]) {
      listed[v] = 1;
      order.push_back(v);
    }
  };
  for (const auto c : bad) {
    const auto q = cube_quality<dim>(cell_points(mesh_, c));
    for (int at = 0; at < nv; ++at)
      if (q.at[at].scaled_jacobian < parameters_.local_threshold) {
        list(mesh_.cells[c][at]);
        for (int d = 0; d < dim; ++d)
          list(mesh_.cells[c][at ^ (1 << d)]);
      }
    if (q.at[nv].scaled_jacobian < parameters_.local_threshold || ic[c] < thin_threshold)
      for (const auto v : mesh_.cells[c])
        list(v);
  }
  return order;
}

// Colours: vertices of one colour share no cell, so they move independently, in
// parallel, with a result that does not depend on the thread count.
template <int dim>
std::vector<std::vector<std::uint32_t>>
Optimizer<dim>::colour_groups(const std::vector<std::uint32_t>& order) const {
  std::vector<int> colour(mesh_.n_vertices(), -1);
  std::vector<std::vector<std::uint32_t>> groups;
  std::vector<char> used;
  for (const auto v : order) {
    used.assign(groups.size() + 1, 0);
    for (auto it = topology_.cells_begin(v); it != topology_.cells_end(v); ++it)
      for (const auto w : mesh_.cells[*it])
        if (colour[w] >= 0)
          used[colour[w]] = 1;
    int k = 0;
    while (used[k])
      ++k;
    colour[v] = k;
    if (k == static_cast<int>(groups.size()))
      groups.emplace_back();
    groups[k].push_back(v);
  }
  return groups;
}

template <int dim>
typename Optimizer<dim>::CellShape Optimizer<dim>::shape_of(const CubePoints<dim, double>& x) {
  CellShape shape{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                  0};
  for (int at = 0; at <= nv; ++at) {
    const auto j = cube_jacobian<dim, double>(x, at);
    const double s = scaled_jacobian_of<double, dim>(j);
    shape.scaled_jacobian = std::min(shape.scaled_jacobian, std::isfinite(s) ? s : 0.0);
    double q = inverse_condition_of<double, dim>(j);
    q = std::isfinite(q) ? q : 0.0;
    shape.inverse_condition = std::min(shape.inverse_condition, q);
    shape.thickness += std::clamp(q, 0.0, thin_threshold);
  }
  return shape;
}

template <int dim>
std::array<double, dim> Optimizer<dim>::solve_star(std::uint32_t v,
                                                   const std::vector<double>& basis, double target,
                                                   double condition_weight) const {
  std::array<double, dim> x;
  for (int d = 0; d < dim; ++d)
    x[d] = mesh_.vertices[v][d];
  ceres::Problem problem;
  for (auto it = topology_.cells_begin(v); it != topology_.cells_end(v); ++it) {
    auto* functor = new CellAroundVertex<dim>;
    functor->target = target;
    functor->condition_weight = condition_weight;
    functor->oddy_weight = parameters_.oddy_weight;
    functor->fixed = cell_points(mesh_, *it);
    while (mesh_.cells[*it][functor->slot] != v)
      ++functor->slot;
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<CellAroundVertex<dim>, CellResiduals<dim>::n_residuals,
                                        dim>(functor),
        nullptr, x.data());
  }
  if (static_cast<int>(basis.size()) < dim * dim)
    problem.SetManifold(x.data(), new Subspace(dim, basis));
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 10;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  // A few digits suffice: the move is judged by the star's worst cell, not by the cost.
  options.function_tolerance = 1e-3;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  return x;
}

template <int dim>
template <typename Iterator>
typename Optimizer<dim>::StarShape Optimizer<dim>::star_shape(Iterator begin, Iterator end,
                                                              const std::vector<double>& sj,
                                                              const std::vector<double>& ic) const {
  StarShape star;
  for (auto it = begin; it != end; ++it) {
    star.worst = std::min(star.worst, sj[*it]);
    star.thinnest = std::min(star.thinnest, ic[*it]);
    star.shortfall += shortfall_of(sj[*it]);
  }
  return star;
}

template <int dim>
bool Optimizer<dim>::improve_vertex(std::uint32_t v, std::vector<double>& sj,
                                    std::vector<double>& ic) {
  // Curve and corner vertices move freely here, within a ball around their place at the
  // start: a line of the staircase curve is no better a constraint than that ball.
  const bool loose =
      parameters_.max_feature_displacement > 0 &&
      (features_.feature[v] == Feature::curve || features_.feature[v] == Feature::corner);
  const std::vector<double> basis = move_basis(v, loose);
  const double radius = parameters_.max_feature_displacement * length_;
  if (basis.empty())
    return false;
  const auto begin = topology_.cells_begin(v), end = topology_.cells_end(v);
  StarShape before = star_shape(begin, end, sj, ic);
  const bool thin = before.thinnest < thin_threshold;
  if (thin)
    for (auto it = begin; it != end; ++it)
      before.thickness += shape_of(cell_points(mesh_, *it)).thickness;
  const Point<dim> start = mesh_.vertices[v];
  std::vector<CellShape> shapes; // of the star's cells, at the trial place
  // Moves v towards x, the whole way or part of it (down to 1/8); keeps the first place that
  // leaves every cell valid and that better() accepts, and updates sj and ic there.
  const auto try_move = [&](const std::array<double, dim>& x, const auto& better) {
    for (double t = 1; t > 0.1; t *= 0.5) {
      for (int d = 0; d < dim; ++d)
        mesh_.vertices[v][d] = start[d] + t * (x[d] - start[d]);
      if (loose) {
        const Point<dim> offset = mesh_.vertices[v] - original_[v];
        if (offset.norm() > radius)
          mesh_.vertices[v] = original_[v] + offset * (radius / offset.norm());
      }
      StarShape after;
      bool valid = true;
      shapes.clear();
      for (auto it = begin; it != end && valid; ++it) {
        const auto q = cell_points(mesh_, *it);
        valid = cube_is_valid<dim>(q);
        shapes.push_back(shape_of(q));
        after.worst = std::min(after.worst, shapes.back().scaled_jacobian);
        after.thinnest = std::min(after.thinnest, shapes.back().inverse_condition);
        after.thickness += shapes.back().thickness;
        after.shortfall += shortfall_of(shapes.back().scaled_jacobian);
      }
      if (valid && better(after)) {
        std::size_t i = 0;
        for (auto it = begin; it != end; ++it, ++i) {
          sj[*it] = shapes[i].scaled_jacobian;
          ic[*it] = shapes[i].inverse_condition;
        }
        return true;
      }
    }
    mesh_.vertices[v] = start;
    return false;
  };
  const auto no_thinner = [&](const StarShape& after) {
    return after.thinnest >= std::min(before.thinnest, thin_threshold) - 1e-12;
  };
  // Max-min: the star's worst scaled Jacobian rises and no cell becomes thin(ner), or its thin
  // cells get thicker and the worst scaled Jacobian stays (up to local_threshold).
  const auto raises_worst = [&](const StarShape& after) {
    return (after.worst > before.worst + 1e-6 && no_thinner(after)) ||
           (thin && after.thickness > before.thickness + 1e-3 * thin_threshold &&
            after.worst >= std::min(before.worst, parameters_.local_threshold) - 1e-12);
  };
  const double target =
      std::min(parameters_.target_scaled_jacobian, before.worst + parameters_.target_step);
  // Next to a thin cell the condition number leads first (its angles can be right); if that
  // move is refused, the scaled Jacobian leads, as elsewhere: a cell can be thin because one
  // corner is nearly flat, and weighting the condition alone then stalls it.
  const double weights[2] = {thin ? thin_condition_weight : parameters_.condition_weight,
                             parameters_.condition_weight};
  for (int attempt = 0; attempt < (thin && weights[0] != weights[1] ? 2 : 1); ++attempt)
    if (try_move(solve_star(v, basis, target, weights[attempt]), raises_worst))
      return true;
  // The star's worst cell may be worst at a corner v does not shape, so no move of v raises
  // it; then v may still raise the star's other bad cells, aiming at the target: kept if the
  // worst stays, no cell becomes thin(ner), and the star's shortfall below the target drops.
  if (!parameters_.shortfall_moves || before.shortfall <= 0)
    return false;
  return try_move(
      solve_star(v, basis, parameters_.target_scaled_jacobian, parameters_.condition_weight),
      [&](const StarShape& after) {
        return after.worst >= before.worst - 1e-12 && no_thinner(after) &&
               after.shortfall < (1 - 1e-3) * before.shortfall;
      });
}

template void Optimizer<2>::local_passes(OptimizationStatistics&);
template void Optimizer<3>::local_passes(OptimizationStatistics&);

} // namespace labelmesh::hex
