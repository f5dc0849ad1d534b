#include "mesher/elements/match_label_volumes.h"

#include "mesher/core/parallel.h"
#include "mesher/elements/simplex_measure.h"

#include <Eigen/SparseCholesky>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace labelmesh {

namespace {

// The gradient of a simplex's measure with respect to its vertex k.
template <int dim>
Point<dim> measure_gradient(const std::array<Point<dim>, dim + 1>& x, int k) {
  std::array<Point<dim>, dim + 1> g;
  if constexpr (dim == 3) {
    const Point<dim> a = x[1] - x[0], b = x[2] - x[0], c = x[3] - x[0];
    g[1] = b.cross(c) / 6.0;
    g[2] = c.cross(a) / 6.0;
    g[3] = a.cross(b) / 6.0;
  } else {
    const Point<dim> a = x[1] - x[0], b = x[2] - x[0];
    g[1] = Point<dim>(b[1], -b[0]) / 2.0;
    g[2] = Point<dim>(-a[1], a[0]) / 2.0;
  }
  if (k > 0)
    return g[k];
  Point<dim> sum = Point<dim>::Zero();
  for (int j = 1; j <= dim; ++j)
    sum -= g[j];
  return sum;
}

constexpr Label outside = std::numeric_limits<Label>::max(); // the unmeshed side of a surface

template <int dim>
class VolumeMatcher {
public:
  VolumeMatcher(SimplexMesh<dim>& mesh, const std::map<Label, double>& targets,
                unsigned int threads)
      : mesh_(mesh), targets_(targets), threads_(threads) {
    index_cells();
    classify_vertices();
  }

  LabelVolumeMatching run() {
    LabelVolumeMatching result;
    const auto largest_of = [](const std::vector<double>& errors) {
      double largest = 0;
      for (const double e : errors)
        largest = std::max(largest, std::abs(e));
      return largest;
    };
    std::vector<double> error = relative_errors();
    result.largest_error_before = result.largest_error_after = largest_of(error);
    while (result.rounds < 4 && result.largest_error_after >= 1e-5 && !pair_of_.empty()) {
      ++result.rounds;
      result.moved_vertices = move(error, result.largest_relative_move);
      error = relative_errors();
      result.largest_error_after = largest_of(error);
    }
    return result;
  }

private:
  void index_cells() {
    const std::size_t n = mesh_.n_vertices();
    first_cell_.assign(n + 1, 0);
    for (const auto& cell : mesh_.cells)
      for (const auto v : cell)
        ++first_cell_[v + 1];
    for (std::size_t v = 0; v < n; ++v)
      first_cell_[v + 1] += first_cell_[v];
    cells_of_.resize(first_cell_[n]);
    std::vector<std::size_t> next(first_cell_.begin(), first_cell_.end() - 1);
    for (std::size_t c = 0; c < mesh_.cells.size(); ++c)
      for (const auto v : mesh_.cells[c])
        cells_of_[next[v]++] = static_cast<std::uint32_t>(c);
  }

  // Which vertices may move (between exactly two sides), the pair of each, its length scale.
  void classify_vertices() {
    const std::size_t n = mesh_.n_vertices();
    std::vector<char> on_box(n, 0), on_surface(n, 0);
    for (std::size_t f = 0; f < mesh_.boundary_facets.size(); ++f)
      for (const auto v : mesh_.boundary_facets[f])
        (mesh_.boundary_ids[f] == label_surface_boundary_id ? on_surface : on_box)[v] = 1;
    for (const auto& [label, target] : targets_) {
      row_of_.emplace(label, static_cast<int>(labels_.size()));
      labels_.push_back(label);
      target_.push_back(target);
    }
    pair_of_vertex_.assign(n, -1);
    scale_.assign(n, 0);
    for (std::size_t v = 0; v < n; ++v) {
      if (on_box[v])
        continue;
      Label a = outside, b = outside;
      bool junction = false;
      for (std::size_t k = first_cell_[v]; k < first_cell_[v + 1]; ++k) {
        const Label l = mesh_.materials[cells_of_[k]];
        if (a == outside || l == a)
          a = l;
        else if (b == outside || l == b)
          b = l;
        else
          junction = true;
      }
      if (junction || a == outside || (b != outside) == bool(on_surface[v]))
        continue; // three sides, or two labels on the surface, or inside one material
      if (b != outside && b < a)
        std::swap(a, b);
      if (!row_of_.count(a) || (b != outside && !row_of_.count(b)))
        continue;
      const auto [it, inserted] =
          pair_index_.emplace(std::make_pair(a, b), static_cast<int>(pair_of_.size()));
      if (inserted)
        pair_of_.push_back({a, b});
      pair_of_vertex_[v] = it->second;
      movable_.push_back(static_cast<std::uint32_t>(v));
    }
    // The mean distance to the vertex's neighbours in its elements.
    parallel_for_chunks(movable_.size(), threads_,
                        [&](std::size_t begin, std::size_t end, unsigned) {
                          for (std::size_t i = begin; i < end; ++i) {
                            const auto v = movable_[i];
                            double sum = 0;
                            std::size_t count = 0;
                            for (std::size_t k = first_cell_[v]; k < first_cell_[v + 1]; ++k)
                              for (const auto w : mesh_.cells[cells_of_[k]])
                                if (w != v) {
                                  sum += (mesh_.vertices[w] - mesh_.vertices[v]).norm();
                                  ++count;
                                }
                            scale_[v] = count ? sum / double(count) : 0;
                          }
                        });
  }

  std::array<Point<dim>, dim + 1> corners(std::uint32_t c) const {
    std::array<Point<dim>, dim + 1> x;
    for (int k = 0; k <= dim; ++k)
      x[k] = mesh_.vertices[mesh_.cells[c][k]];
    return x;
  }

  // measure / target - 1 per targeted material (in cell order: the same sums on any thread count).
  std::vector<double> relative_errors() const {
    std::vector<double> volume(labels_.size(), 0);
    for (std::uint32_t c = 0; c < mesh_.cells.size(); ++c)
      if (const auto it = row_of_.find(mesh_.materials[c]); it != row_of_.end())
        volume[it->second] += simplex_measure<dim>(corners(c));
    std::vector<double> error(labels_.size(), 0);
    for (std::size_t l = 0; l < labels_.size(); ++l)
      error[l] = target_[l] > 0 ? volume[l] / target_[l] - 1 : 0;
    return error;
  }

  // One linearised step; returns the number of vertices moved.
  std::size_t move(const std::vector<double>& relative_error, double& largest_relative_move) {
    // The gradient of the first material's measure at each movable vertex.
    std::vector<Point<dim>> gradient(movable_.size(), Point<dim>::Zero());
    parallel_for_chunks(
        movable_.size(), threads_, [&](std::size_t begin, std::size_t end, unsigned) {
          for (std::size_t i = begin; i < end; ++i) {
            const auto v = movable_[i];
            const Label a = pair_of_[pair_of_vertex_[v]][0];
            for (std::size_t k = first_cell_[v]; k < first_cell_[v + 1]; ++k) {
              const auto c = cells_of_[k];
              if (mesh_.materials[c] != a)
                continue;
              const auto& cell = mesh_.cells[c];
              const int local = int(std::find(cell.begin(), cell.end(), v) - cell.begin());
              gradient[i] += measure_gradient<dim>(corners(c), local);
            }
          }
        });
    // Per pair: A = sum w |g| (the measure a unit scale moves), B = sum w^2 (its squared norm).
    std::vector<double> A(pair_of_.size(), 0), B(pair_of_.size(), 0);
    for (std::size_t i = 0; i < movable_.size(); ++i) {
      const auto v = movable_[i];
      const double w = scale_[v] * scale_[v];
      A[pair_of_vertex_[v]] += w * gradient[i].norm();
      B[pair_of_vertex_[v]] += w * w;
    }
    // The weighted least-norm scales: s = B^-1 M^T y with (M B^-1 M^T) y = E.
    const auto n = static_cast<Eigen::Index>(labels_.size());
    std::vector<Eigen::Triplet<double>> entries;
    double largest_diagonal = 0;
    std::vector<double> diagonal(labels_.size(), 0);
    for (std::size_t p = 0; p < pair_of_.size(); ++p) {
      if (!(B[p] > 0))
        continue;
      const double k = A[p] * A[p] / B[p];
      const int a = row_of_.at(pair_of_[p][0]);
      diagonal[a] += k;
      if (pair_of_[p][1] != outside) {
        const int b = row_of_.at(pair_of_[p][1]);
        diagonal[b] += k;
        entries.emplace_back(a, b, -k);
        entries.emplace_back(b, a, -k);
      }
    }
    for (const double d : diagonal)
      largest_diagonal = std::max(largest_diagonal, d);
    if (!(largest_diagonal > 0))
      return 0;
    for (Eigen::Index l = 0; l < n; ++l) // materials without free interfaces keep their error
      entries.emplace_back(l, l, diagonal[l] + 1e-9 * largest_diagonal);
    Eigen::SparseMatrix<double> N(n, n);
    N.setFromTriplets(entries.begin(), entries.end());
    Eigen::VectorXd E(n);
    for (Eigen::Index l = 0; l < n; ++l)
      E[l] = -relative_error[l] * target_[l];
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(N);
    if (solver.info() != Eigen::Success)
      return 0;
    const Eigen::VectorXd y = solver.solve(E);
    std::vector<double> s(pair_of_.size(), 0);
    for (std::size_t p = 0; p < pair_of_.size(); ++p)
      if (B[p] > 0) {
        double dy = y[row_of_.at(pair_of_[p][0])];
        if (pair_of_[p][1] != outside)
          dy -= y[row_of_.at(pair_of_[p][1])];
        s[p] = A[p] / B[p] * dy;
      }

    // The moves, at most a quarter of the vertex's mean edge length.
    std::vector<Point<dim>> step(movable_.size(), Point<dim>::Zero());
    std::vector<Point<dim>> start(movable_.size());
    for (std::size_t i = 0; i < movable_.size(); ++i) {
      const auto v = movable_[i];
      start[i] = mesh_.vertices[v];
      const double g = gradient[i].norm();
      if (!(g > 0))
        continue;
      const double w = scale_[v] * scale_[v];
      Point<dim> d = s[pair_of_vertex_[v]] * w / g * gradient[i];
      const double length = d.norm(), limit = 0.25 * scale_[v];
      if (length > limit)
        d *= limit / length;
      step[i] = d;
      largest_relative_move = std::max(largest_relative_move, std::min(length, limit) / scale_[v]);
    }
    std::vector<std::int64_t> slot(mesh_.n_vertices(), -1);
    for (std::size_t i = 0; i < movable_.size(); ++i)
      slot[movable_[i]] = static_cast<std::int64_t>(i);

    // Moves that shrink an element below a quarter of its measure are halved, then dropped.
    std::vector<std::uint32_t> touched;
    for (const auto v : movable_)
      for (std::size_t k = first_cell_[v]; k < first_cell_[v + 1]; ++k)
        touched.push_back(cells_of_[k]);
    std::sort(touched.begin(), touched.end());
    touched.erase(std::unique(touched.begin(), touched.end()), touched.end());
    std::vector<double> before(touched.size());
    for (std::size_t t = 0; t < touched.size(); ++t)
      before[t] = simplex_measure<dim>(corners(touched[t]));
    for (int attempt = 0;; ++attempt) {
      for (std::size_t i = 0; i < movable_.size(); ++i)
        mesh_.vertices[movable_[i]] = start[i] + step[i];
      std::vector<std::int64_t> shrink;
      for (std::size_t t = 0; t < touched.size(); ++t)
        if (!(simplex_measure<dim>(corners(touched[t])) >= 0.25 * before[t]))
          for (const auto v : mesh_.cells[touched[t]])
            if (slot[v] >= 0)
              shrink.push_back(slot[v]);
      if (shrink.empty())
        break;
      for (const auto i : shrink)
        step[i] = attempt < 4 ? Point<dim>(0.5 * step[i]) : Point<dim>::Zero();
    }
    std::size_t moved = 0;
    for (const auto& d : step)
      moved += d.squaredNorm() > 0;
    return moved;
  }

  SimplexMesh<dim>& mesh_;
  const std::map<Label, double>& targets_;
  unsigned int threads_;
  std::vector<std::size_t> first_cell_;
  std::vector<std::uint32_t> cells_of_;
  std::vector<Label> labels_;
  std::vector<double> target_;
  std::map<Label, int> row_of_;
  std::map<std::pair<Label, Label>, int> pair_index_;
  std::vector<std::array<Label, 2>> pair_of_;
  std::vector<int> pair_of_vertex_;
  std::vector<std::uint32_t> movable_;
  std::vector<double> scale_;
};

} // namespace

template <int dim>
LabelVolumeMatching match_label_volumes(SimplexMesh<dim>& mesh,
                                        const std::map<Label, double>& targets,
                                        unsigned int threads) {
  if (mesh.cells.empty() || targets.empty())
    return {};
  VolumeMatcher<dim> matcher(mesh, targets, threads);
  return matcher.run();
}

template LabelVolumeMatching match_label_volumes<2>(SimplexMesh<2>&, const std::map<Label, double>&,
                                                    unsigned int);
template LabelVolumeMatching match_label_volumes<3>(SimplexMesh<3>&, const std::map<Label, double>&,
                                                    unsigned int);

} // namespace labelmesh
