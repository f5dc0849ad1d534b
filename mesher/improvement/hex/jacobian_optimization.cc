// The optimizer's cycles (jacobian_optimization.h describes the method): global rounds
// (jacobian_global_rounds.cc) until the worst cell stalls, then local passes
// (jacobian_local_passes.cc), repeated; and the moves a vertex may make, which both use.
#include "mesher/improvement/hex/jacobian_optimization.h"

#include "mesher/improvement/hex/jacobian_optimizer.h"

#include <algorithm>
#include <iomanip>
#include <limits>
#include <locale>
#include <sstream>

namespace labelmesh::hex {

template <int dim>
Optimizer<dim>::Optimizer(CubeMesh<dim>& mesh, const HexImprovementParameters& parameters)
    : mesh_(mesh), parameters_(parameters), topology_(mesh), features_(classify_vertices(mesh)),
      normals_(box_plane_normals(mesh)), original_(mesh.vertices) {
  feature_facets(mesh, facets_, keys_, n_keys_);
  facets_by_vertex(facets_, mesh.n_vertices(), facet_offsets_, vertex_facets_);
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

template <int dim>
OptimizationStatistics Optimizer<dim>::run() {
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

template <int dim>
void Optimizer<dim>::say_round(const OptimizationStatistics& s, double worst) const {
  std::ostringstream o;
  o.imbue(std::locale::classic());
  o << std::setprecision(3) << "optimization cycle " << s.cycles + 1 << ", global round "
    << s.rounds << ": worst scaled Jacobian " << worst << ", target " << target_;
  say(o.str());
}

template <int dim>
double Optimizer<dim>::scaled_jacobians(std::vector<double>& sj) const {
  sj.resize(mesh_.n_cells());
  double worst = std::numeric_limits<double>::infinity();
  for (std::size_t c = 0; c < mesh_.n_cells(); ++c) {
    sj[c] = cube_min_scaled_jacobian<dim>(cell_points(mesh_, c));
    worst = std::min(worst, sj[c]);
  }
  return worst;
}

template <int dim>
std::vector<double> Optimizer<dim>::move_basis(std::uint32_t v, bool free) const {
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

template class Optimizer<2>;
template class Optimizer<3>;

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
