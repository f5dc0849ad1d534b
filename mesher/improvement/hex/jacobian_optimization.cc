#include "mesher/improvement/hex/jacobian_optimization.h"

#include "mesher/core/parallel.h"
#include "mesher/improvement/hex/geometric_flow.h"
#include "mesher/improvement/hex/topology.h"
#include "mesher/quality/hex_quality.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <iostream>
#include <limits>
#include <locale>
#include <numeric>
#include <sstream>

namespace labelmesh::hex {

namespace {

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

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t x) {
    while (parent[x] != x)
      x = parent[x] = parent[parent[x]];
    return x;
  }
  void join(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b)
      parent[std::max(a, b)] = std::min(a, b);
  }
};

template <int dim>
class Optimizer {
public:
  static constexpr int nv = 1 << dim;

  Optimizer(CubeMesh<dim>& mesh, const HexImprovementParameters& parameters)
      : mesh_(mesh), parameters_(parameters), topology_(mesh), features_(classify_vertices(mesh)),
        normals_(box_plane_normals(mesh)), original_(mesh.vertices) {
    feature_facets(mesh, facets_, keys_, n_keys_);
    facet_offsets_.assign(mesh.n_vertices() + 1, 0);
    for (const auto& f : facets_)
      for (const auto v : f)
        ++facet_offsets_[v + 1];
    for (std::size_t v = 0; v < mesh.n_vertices(); ++v)
      facet_offsets_[v + 1] += facet_offsets_[v];
    vertex_facets_.resize(facet_offsets_.back());
    std::vector<std::uint32_t> fill(facet_offsets_.begin(), facet_offsets_.end() - 1);
    for (std::size_t f = 0; f < facets_.size(); ++f)
      for (const auto v : facets_[f])
        vertex_facets_[fill[v]++] = static_cast<std::uint32_t>(f);
    // Length scale: the mean edge length.
    double sum = 0;
    std::size_t count = 0;
    for (const auto& cell : mesh.cells)
      for (int k = 0; k < nv; ++k)
        for (int d = 0; d < dim; ++d)
          if (!(k & (1 << d))) {
            sum += (mesh.vertices[cell[k | (1 << d)]] - mesh.vertices[cell[k]]).norm();
            ++count;
          }
    length_ = count ? sum / count : 1;
  }

  OptimizationStatistics run() {
    OptimizationStatistics s;
    double previous_worst = -std::numeric_limits<double>::infinity();
    unsigned int stalled = 0;
    for (unsigned int round = 0; round < parameters_.optimization_rounds; ++round) {
      std::vector<double> sj;
      const double worst = scaled_jacobians(sj);
      if (worst >= parameters_.target_scaled_jacobian)
        break;
      if (worst <= previous_worst + 1e-4 && ++stalled >= 2)
        break;
      previous_worst = std::max(previous_worst, worst);
      ++s.rounds;
      // The target of this round lies a step above the worst cell: the shortfalls of the worst
      // cells dominate, so the minimum rises (rather than the sum over many mediocre cells).
      target_ = std::min(parameters_.target_scaled_jacobian, worst + parameters_.target_step);
      say_round(s, worst);
      solve_round(sj, s);
    }
    local_passes(s);
    ++s.cycles;
    // Later cycles: a global round for the cells near the worst (small patches, moved jointly),
    // then local passes again, which start from the new neighbours of the settled vertices.
    while (s.cycles < parameters_.optimization_cycles) {
      std::vector<double> sj;
      const double worst = scaled_jacobians(sj);
      target_ = std::min(parameters_.target_scaled_jacobian, worst + parameters_.target_step);
      ++s.rounds;
      say_round(s, worst);
      solve_round(sj, s);
      const std::size_t moves = s.local_moves;
      local_passes(s);
      ++s.cycles;
      if (s.local_moves == moves)
        break;
    }
    return s;
  }

private:
  void say(const std::string& line) const {
    if (parameters_.progress)
      parameters_.progress(line);
  }
  void say_round(const OptimizationStatistics& s, double worst) const {
    std::ostringstream o;
    o.imbue(std::locale::classic());
    o << std::setprecision(3) << "optimization cycle " << s.cycles + 1 << ", global round "
      << s.rounds << ": worst scaled Jacobian " << worst << ", target " << target_;
    say(o.str());
  }

  // Every cell's worst scaled Jacobian into sj; returns the smallest.
  double scaled_jacobians(std::vector<double>& sj) const {
    sj.resize(mesh_.n_cells());
    double worst = std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < mesh_.n_cells(); ++c) {
      sj[c] = cube_min_scaled_jacobian<dim>(cell_points(mesh_, c));
      worst = std::min(worst, sj[c]);
    }
    return worst;
  }

  // Local max-min passes: the global rounds lower a sum over many cells, which leaves single bad
  // cells behind (a surface quad with an angle near 180 degrees at one vertex). Here each vertex
  // of a cell below local_threshold, worst cells first, is optimized alone over its star (Ceres,
  // target a step above the star's worst cell) and the move is kept only if the star's worst
  // scaled Jacobian rises and every cell stays valid. Thin cells (thin_threshold) are bad too:
  // a move next to one may instead thicken it, if the star's worst scaled Jacobian stays.
  // Brodmann at 2 voxels: cells with a condition number above 1000 28 -> 0, max 1.0e4 -> 55.
  void local_passes(OptimizationStatistics& s) {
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
      // The vertices that shape a bad corner (it and its dim neighbours along the cell's edges)
      // or a bad centre (all), in that order.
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
      // Colours: vertices of one colour share no cell, so they move independently, in
      // parallel, with a result that does not depend on the thread count.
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

  // What the local passes judge a cell by, from one evaluation of its Jacobians at the corners
  // and the centre: the smallest scaled Jacobian (as cube_min_scaled_jacobian) and inverse
  // condition number, and how thick it is, the inverse condition numbers summed up to
  // thin_threshold (one vertex moves only some corners, so a thin cell's smallest value could
  // not rise by one move).
  struct CellShape {
    double scaled_jacobian, inverse_condition, thickness;
  };
  static CellShape shape_of(const CubePoints<dim, double>& x) {
    CellShape shape{std::numeric_limits<double>::infinity(),
                    std::numeric_limits<double>::infinity(), 0};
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

  // Vertex v's place that Ceres finds best for the cells around it (the move basis holds it on
  // its surface or curve).
  std::array<double, dim> solve_star(std::uint32_t v, const std::vector<double>& basis,
                                     double target, double condition_weight) const {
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

  // What a trial place of a vertex does to its star.
  struct StarShape {
    double worst = std::numeric_limits<double>::infinity();    // smallest scaled Jacobian
    double thinnest = std::numeric_limits<double>::infinity(); // smallest inverse condition
    double thickness = 0;                                      // summed CellShape::thickness
    double shortfall = 0; // sum of (target_scaled_jacobian - scaled Jacobian)_+^2 over cells
  };
  template <typename Iterator>
  StarShape star_shape(Iterator begin, Iterator end, const std::vector<double>& sj,
                       const std::vector<double>& ic) const {
    StarShape star;
    for (auto it = begin; it != end; ++it) {
      star.worst = std::min(star.worst, sj[*it]);
      star.thinnest = std::min(star.thinnest, ic[*it]);
      star.shortfall += shortfall_of(sj[*it]);
    }
    return star;
  }
  double shortfall_of(double scaled_jacobian) const {
    const double s = std::max(0.0, parameters_.target_scaled_jacobian - scaled_jacobian);
    return s * s;
  }

  bool improve_vertex(std::uint32_t v, std::vector<double>& sj, std::vector<double>& ic) {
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

  // The basis of the moves allowed to vertex v (column-major dim x k), k = 0 for a fixed vertex;
  // free: as an interior vertex (only its box planes hold it).
  std::vector<double> move_basis(std::uint32_t v, bool free = false) const {
    std::vector<Point<dim>> constraints;
    const Feature feature = free ? Feature::interior : features_.feature[v];
    if (feature == Feature::corner)
      return {};
    if (feature == Feature::surface) {
      Point<dim> n = Point<dim>::Zero();
      double area = 0;
      for (auto i = facet_offsets_[v]; i < facet_offsets_[v + 1]; ++i) {
        const Point<dim> a = facet_vector_area(mesh_, facets_[vertex_facets_[i]]);
        n += a;
        area += a.norm();
      }
      if (!(n.norm() > 0.2 * area))
        return {}; // no clear tangent plane
      constraints.push_back(n.normalized());
    }
    for (int k = 0; k < 2 * dim; ++k)
      if (features_.box_mask[v] & (1u << k))
        constraints.push_back(normals_[k]);
    std::vector<Point<dim>> allowed;
    if (feature == Feature::curve) {
      const auto [a, b] = features_.curve_neighbours[v];
      Point<dim> t = mesh_.vertices[b] - mesh_.vertices[a];
      if (!(t.norm() > 0))
        return {};
      allowed.push_back(t.normalized());
    } else
      for (int d = 0; d < dim; ++d)
        allowed.push_back(Point<dim>::Unit(d));
    // Orthonormal constraint directions, then the allowed directions without them.
    std::vector<Point<dim>> ortho;
    for (auto c : constraints) {
      for (const auto& o : ortho)
        c -= c.dot(o) * o;
      if (c.norm() > 1e-6)
        ortho.push_back(c.normalized());
    }
    std::vector<Point<dim>> basis;
    for (auto a : allowed) {
      for (const auto& o : ortho)
        a -= a.dot(o) * o;
      for (const auto& b : basis)
        a -= a.dot(b) * b;
      if (a.norm() > 0.3) // a curve nearly normal to its box plane does not move
        basis.push_back(a.normalized());
    }
    std::vector<double> out;
    for (const auto& b : basis)
      for (int d = 0; d < dim; ++d)
        out.push_back(b[d]);
    return out;
  }

  void solve_round(const std::vector<double>& sj, OptimizationStatistics& s) {
    const std::size_t n_vertices = mesh_.n_vertices();
    std::vector<char> is_free(n_vertices, 0), bad(mesh_.n_cells(), 0);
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
    std::vector<std::vector<double>> bases(n_vertices);
    std::vector<std::uint32_t> free_vertices;
    for (const auto v : candidates) {
      bases[v] = move_basis(v);
      if (!bases[v].empty()) {
        is_free[v] = 1;
        free_vertices.push_back(v);
      }
    }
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
        cost =
            new ceres::AutoDiffCostFunction<HexCost, HexCost::n_residuals, 3, 3, 3, 3, 3, 3, 3, 3>(
                functor);
      } else {
        auto* functor = new QuadCost;
        functor->target = target_;
        functor->condition_weight = parameters_.condition_weight;
        functor->oddy_weight = parameters_.oddy_weight;
        cost =
            new ceres::AutoDiffCostFunction<QuadCost, QuadCost::n_residuals, 2, 2, 2, 2>(functor);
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
                << " free vertices, " << cells.size() << " cells: " << summary.BriefReport()
                << "\n";

    // Patches: free vertices joined through their cells; each keeps its solution (or a part of
    // it) only if it leaves all its cells valid and its worst scaled Jacobian no lower.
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

} // namespace

template <int dim>
OptimizationStatistics optimize_jacobians(CubeMesh<dim>& mesh,
                                          const HexImprovementParameters& parameters) {
  Optimizer<dim> optimizer(mesh, parameters);
  return optimizer.run();
}

template OptimizationStatistics optimize_jacobians<2>(CubeMesh<2>&,
                                                      const HexImprovementParameters&);
template OptimizationStatistics optimize_jacobians<3>(CubeMesh<3>&,
                                                      const HexImprovementParameters&);

} // namespace labelmesh::hex
