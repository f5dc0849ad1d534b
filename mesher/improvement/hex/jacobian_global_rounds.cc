// The global rounds of the Jacobian optimization: the vertices of the cells below the round's
// target are freed (in their move bases), Ceres minimizes over every cell touching them at once,
// and each patch of free vertices keeps the solution (or a part of it) only where no cell gets
// worse. Apart from the local passes (jacobian_local_passes.cc), which move one vertex at a time.
#include "mesher/improvement/hex/jacobian_costs.h"
#include "mesher/improvement/hex/jacobian_optimizer.h"

#include "mesher/core/union_find.h"

#include <algorithm>
#include <cstdlib>
#include <iostream>
#include <limits>

namespace labelmesh::hex {

template <int dim>
void Optimizer<dim>::solve_round(const std::vector<double>& sj, OptimizationStatistics& s) {
  const std::size_t n_vertices = mesh_.n_vertices();
  std::vector<char> is_free(n_vertices, 0);
  std::vector<std::vector<double>> bases(n_vertices);
  const std::vector<std::uint32_t> free_vertices = free_vertices_of_round(sj, is_free, bases);
  if (free_vertices.empty())
    return;
  // Residual cells: all cells touching a free vertex.
  std::vector<std::uint32_t> cells;
  for (const auto v : free_vertices)
    for (auto it = topology_.cells_begin(v); it != topology_.cells_end(v); ++it)
      cells.push_back(*it);
  std::sort(cells.begin(), cells.end());
  cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
  s.free_vertices += free_vertices.size();
  s.residual_cells += cells.size();

  std::vector<std::array<double, dim>> x(n_vertices);
  const std::vector<Point<dim>> start = mesh_.vertices;
  for (const auto c : cells)
    for (const auto v : mesh_.cells[c])
      for (int d = 0; d < dim; ++d)
        x[v][d] = mesh_.vertices[v][d];

  solve_jointly(cells, free_vertices, is_free, bases, start, x);
  keep_patches(sj, cells, free_vertices, is_free, start, x, s);
}

// The vertices the round frees: those of the cells below the target (with grow_patches also
// those of the cells around them) that may move at all (a non-empty move basis, into bases).
template <int dim>
std::vector<std::uint32_t>
Optimizer<dim>::free_vertices_of_round(const std::vector<double>& sj, std::vector<char>& is_free,
                                       std::vector<std::vector<double>>& bases) const {
  std::vector<char> bad(mesh_.n_cells(), 0);
  for (std::size_t c = 0; c < mesh_.n_cells(); ++c)
    bad[c] = sj[c] < target_;
  std::vector<std::uint32_t> candidates;
  for (std::size_t c = 0; c < mesh_.n_cells(); ++c)
    if (bad[c])
      for (const auto v : mesh_.cells[c]) {
        if (parameters_.grow_patches)
          for (auto it = topology_.cells_begin(v); it != topology_.cells_end(v); ++it)
            for (const auto w : mesh_.cells[*it])
              candidates.push_back(w);
        else
          candidates.push_back(v);
      }
  std::sort(candidates.begin(), candidates.end());
  candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
  std::vector<std::uint32_t> free_vertices;
  for (const auto v : candidates) {
    bases[v] = move_basis(v);
    if (!bases[v].empty()) {
      is_free[v] = 1;
      free_vertices.push_back(v);
    }
  }
  return free_vertices;
}

// Ceres over the residual cells, the free vertices in x (from start) held in their move bases.
template <int dim>
void Optimizer<dim>::solve_jointly(const std::vector<std::uint32_t>& cells,
                                   const std::vector<std::uint32_t>& free_vertices,
                                   const std::vector<char>& is_free,
                                   const std::vector<std::vector<double>>& bases,
                                   const std::vector<Point<dim>>& start,
                                   std::vector<std::array<double, dim>>& x) const {
  ceres::Problem problem;
  for (const auto c : cells) {
    std::array<double*, nv> blocks;
    for (int k = 0; k < nv; ++k)
      blocks[k] = x[mesh_.cells[c][k]].data();
    ceres::CostFunction* cost;
    if constexpr (dim == 3) {
      auto* functor = new HexCost;
      functor->target = target_;
      functor->condition_weight = parameters_.condition_weight;
      functor->oddy_weight = parameters_.oddy_weight;
      cost = new ceres::AutoDiffCostFunction<HexCost, HexCost::n_residuals, 3, 3, 3, 3, 3, 3, 3, 3>(
          functor);
    } else {
      auto* functor = new QuadCost;
      functor->target = target_;
      functor->condition_weight = parameters_.condition_weight;
      functor->oddy_weight = parameters_.oddy_weight;
      cost = new ceres::AutoDiffCostFunction<QuadCost, QuadCost::n_residuals, 2, 2, 2, 2>(functor);
    }
    problem.AddResidualBlock(cost, nullptr, std::vector<double*>(blocks.begin(), blocks.end()));
  }
  for (const auto c : cells)
    for (const auto v : mesh_.cells[c]) {
      double* block = x[v].data();
      if (!is_free[v])
        problem.SetParameterBlockConstant(block);
    }
  for (const auto v : free_vertices) {
    double* block = x[v].data();
    if (static_cast<int>(bases[v].size()) < dim * dim)
      problem.SetManifold(block, new Subspace(dim, bases[v]));
    auto* anchor = new Anchor<dim>{start[v], parameters_.displacement_weight / length_};
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Anchor<dim>, dim, dim>(anchor),
                             nullptr, block);
  }
  ceres::Solver::Options options;
  // Conjugate gradients on the normal equations: the problem is large and sparse but well
  // conditioned near a valid mesh, and a factorization (and its OpenMP threads) costs more.
  options.linear_solver_type = ceres::CGNR;
  options.preconditioner_type = ceres::JACOBI;
  options.max_linear_solver_iterations = 100;
  options.max_num_iterations = static_cast<int>(parameters_.max_solver_iterations);
  // One thread: Ceres sums gradients and normal-equation products per thread, in an order that
  // depends on the thread count, and the mesh must not.
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (std::getenv("LABELMESH_HEX_DEBUG"))
    std::cerr << "hex optimization: target " << target_ << ", " << free_vertices.size()
              << " free vertices, " << cells.size() << " cells: " << summary.BriefReport() << "\n";
}

// Patches: free vertices joined through their cells; each keeps its solution x (or a part of
// it) only if it leaves all its cells valid and its worst scaled Jacobian no lower.
template <int dim>
void Optimizer<dim>::keep_patches(const std::vector<double>& sj,
                                  const std::vector<std::uint32_t>& cells,
                                  const std::vector<std::uint32_t>& free_vertices,
                                  const std::vector<char>& is_free,
                                  const std::vector<Point<dim>>& start,
                                  const std::vector<std::array<double, dim>>& x,
                                  OptimizationStatistics& s) {
  const std::size_t n_vertices = mesh_.n_vertices();
  UnionFind patches(n_vertices);
  for (const auto c : cells) {
    std::uint32_t first = no_cell;
    for (const auto v : mesh_.cells[c])
      if (is_free[v]) {
        if (first == no_cell)
          first = v;
        else
          patches.join(first, v);
      }
  }
  std::vector<std::vector<std::uint32_t>> patch_cells(n_vertices), patch_vertices(n_vertices);
  for (const auto v : free_vertices)
    patch_vertices[patches.find(v)].push_back(v);
  for (const auto c : cells)
    for (const auto v : mesh_.cells[c])
      if (is_free[v]) {
        patch_cells[patches.find(v)].push_back(c);
        break;
      }
  for (const auto root : free_vertices) {
    if (patches.find(root) != root)
      continue;
    const auto& pv = patch_vertices[root];
    const auto& pc = patch_cells[root];
    double before = std::numeric_limits<double>::infinity();
    for (const auto c : pc)
      before = std::min(before, sj[c]);
    // A cell may not drop below its own old value, or below the target if it was above.
    const auto acceptable = [&](std::uint32_t c) {
      const auto q = cell_points(mesh_, c);
      return cube_is_valid<dim>(q) &&
             cube_min_scaled_jacobian<dim>(q) >= std::min(sj[c], target_) - 1e-12;
    };
    // The whole step, or the largest of its halves (down to 1/8) that every cell accepts; if
    // none does, the full step with the free vertices of the refusing cells put back, until no
    // cell refuses (a put-back cell is its old self again).
    bool scaled_step = false;
    for (double t = 1; t > 0.1 && !scaled_step; t *= 0.5) {
      for (const auto v : pv)
        for (int d = 0; d < dim; ++d)
          mesh_.vertices[v][d] = start[v][d] + t * (x[v][d] - start[v][d]);
      scaled_step = std::all_of(pc.begin(), pc.end(), acceptable);
    }
    if (scaled_step) {
      ++s.patches_kept;
      continue;
    }
    for (const auto v : pv)
      for (int d = 0; d < dim; ++d)
        mesh_.vertices[v][d] = x[v][d];
    std::size_t put_back = 0;
    for (bool changed = true; changed;) {
      changed = false;
      for (const auto c : pc) {
        if (acceptable(c))
          continue;
        for (const auto v : mesh_.cells[c])
          if (is_free[v] && mesh_.vertices[v] != start[v]) {
            mesh_.vertices[v] = start[v];
            ++put_back;
            changed = true;
          }
      }
    }
    if (std::getenv("LABELMESH_HEX_DEBUG"))
      std::cerr << "  patch of " << pv.size() << " vertices, " << pc.size()
                << " cells: " << put_back << " vertices put back\n";
    if (put_back == 0)
      ++s.patches_kept;
    else if (put_back < pv.size())
      ++s.patches_reduced;
    else
      ++s.patches_reverted;
  }
}

template void Optimizer<2>::solve_round(const std::vector<double>&, OptimizationStatistics&);
template void Optimizer<3>::solve_round(const std::vector<double>&, OptimizationStatistics&);

} // namespace labelmesh::hex
