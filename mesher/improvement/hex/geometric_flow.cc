#include "mesher/improvement/hex/geometric_flow.h"

#include "mesher/improvement/hex/topology.h"
#include "mesher/quality/hex_quality.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace labelmesh::hex {

template <int dim>
bool cells_around_are_valid(const CubeMesh<dim>& mesh, const std::uint32_t* begin,
                            const std::uint32_t* end, double* worst_scaled_jacobian) {
  double worst = std::numeric_limits<double>::infinity();
  for (auto it = begin; it != end; ++it) {
    const auto x = cell_points(mesh, *it);
    if (!cube_is_valid<dim>(x))
      return false;
    worst = std::min(worst, cube_min_scaled_jacobian<dim>(x));
  }
  if (worst_scaled_jacobian)
    *worst_scaled_jacobian = worst;
  return true;
}

namespace {

template <int dim>
class Flow {
public:
  Flow(CubeMesh<dim>& mesh, const HexImprovementParameters& parameters)
      : mesh_(mesh), parameters_(parameters), topology_(mesh), features_(classify_vertices(mesh)),
        normals_(box_plane_normals(mesh)) {
    feature_facets(mesh, facets_, keys_, n_keys_);
    // Feature facets around each vertex (CSR).
    facets_by_vertex(facets_, mesh.n_vertices(), facet_offsets_, vertex_facets_);
    // Box surfaces (keys of boundary facets with a box id) get no normal motion.
    box_key_.assign(n_keys_, 0);
    for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f)
      if (mesh.boundary_ids[f] < 2 * dim)
        box_key_[keys_[f]] = 1;
  }

  FlowStatistics run() {
    FlowStatistics s;
    const std::size_t n = mesh_.n_vertices();
    std::vector<Point<dim>> normal(n, Point<dim>::Zero()), offset(n, Point<dim>::Zero());
    std::vector<double> h(n, 0), area(n, 0), speed(n, 0);
    for (unsigned int iteration = 0; iteration < parameters_.flow_iterations; ++iteration) {
      // Normals, umbrella offsets and curvature proxies of the surface vertices.
      for (std::size_t v = 0; v < n; ++v) {
        if (features_.feature[v] != Feature::surface)
          continue;
        Point<dim> sum = Point<dim>::Zero();
        for (auto i = facet_offsets_[v]; i < facet_offsets_[v + 1]; ++i)
          sum += facet_vector_area(mesh_, facets_[vertex_facets_[i]]);
        area[v] = sum.norm() / double(1 << (dim - 1));
        normal[v] = sum.norm() > 0 ? Point<dim>(sum.normalized()) : Point<dim>::Zero();
        Point<dim> centroid = Point<dim>::Zero();
        const auto begin = features_.ring_offsets[v], end = features_.ring_offsets[v + 1];
        for (auto i = begin; i < end; ++i)
          centroid += mesh_.vertices[features_.ring[i]];
        centroid /= double(std::max<std::uint32_t>(1, end - begin));
        offset[v] = centroid - mesh_.vertices[v];
        h[v] = offset[v].dot(normal[v]);
      }
      // Surface diffusion speeds, without their area-weighted mean per surface.
      std::vector<double> sum_speed(n_keys_, 0), sum_area(n_keys_, 0);
      for (std::size_t v = 0; v < n; ++v) {
        speed[v] = 0;
        if (features_.feature[v] != Feature::surface || box_key_[features_.surface_key[v]])
          continue;
        const auto begin = features_.ring_offsets[v], end = features_.ring_offsets[v + 1];
        double mean = 0;
        int count = 0;
        for (auto i = begin; i < end; ++i) {
          const auto w = features_.ring[i];
          // Neighbours on curves or corners: zero flux (they carry h_v).
          mean += features_.feature[w] == Feature::surface ? h[w] : h[v];
          ++count;
        }
        if (count == 0)
          continue;
        speed[v] = -(mean / count - h[v]);
        sum_speed[features_.surface_key[v]] += area[v] * speed[v];
        sum_area[features_.surface_key[v]] += area[v];
      }
      for (std::size_t v = 0; v < n; ++v)
        if (features_.feature[v] == Feature::surface && sum_area[features_.surface_key[v]] > 0 &&
            !box_key_[features_.surface_key[v]])
          speed[v] -= sum_speed[features_.surface_key[v]] / sum_area[features_.surface_key[v]];

      for (std::size_t v = 0; v < n; ++v) {
        Point<dim> d = Point<dim>::Zero();
        switch (features_.feature[v]) {
        case Feature::corner:
          continue;
        case Feature::surface: {
          const Point<dim> tangential = offset[v] - offset[v].dot(normal[v]) * normal[v];
          d = parameters_.flow_normal_step * speed[v] * normal[v] +
              parameters_.flow_tangential_step * tangential;
          break;
        }
        case Feature::curve: {
          const auto [a, b] = features_.curve_neighbours[v];
          const Point<dim> t = mesh_.vertices[b] - mesh_.vertices[a];
          if (t.norm() == 0)
            continue;
          const Point<dim> mid = 0.5 * (mesh_.vertices[a] + mesh_.vertices[b]);
          const Point<dim> u = t.normalized();
          d = parameters_.flow_tangential_step * (mid - mesh_.vertices[v]).dot(u) * u;
          break;
        }
        case Feature::interior: {
          Point<dim> weighted = Point<dim>::Zero();
          double total = 0;
          for (auto it = topology_.cells_begin(v); it != topology_.cells_end(v); ++it) {
            const auto x = cell_points(mesh_, *it);
            const double volume = std::max(0.0, cube_measure<dim>(x));
            Point<dim> c = Point<dim>::Zero();
            for (const auto& p : x)
              c += p / double(1 << dim);
            weighted += volume * c;
            total += volume;
          }
          if (!(total > 0))
            continue;
          d = parameters_.flow_interior_step * (weighted / total - mesh_.vertices[v]);
          break;
        }
        }
        d = project_to_planes<dim>(d, features_.box_mask[v], normals_);
        if (!(d.norm() > 0))
          continue;
        if (try_move(static_cast<std::uint32_t>(v), d)) {
          if (features_.feature[v] == Feature::surface)
            ++s.surface_moves;
          else if (features_.feature[v] == Feature::curve)
            ++s.curve_moves;
          else
            ++s.interior_moves;
        } else
          ++s.refused_moves;
      }
    }
    return s;
  }

private:
  bool try_move(std::uint32_t v, const Point<dim>& d) {
    double before = 0, after = 0;
    const auto begin = topology_.cells_begin(v), end = topology_.cells_end(v);
    if (!cells_around_are_valid(mesh_, begin, end, &before))
      before = -1;
    const double floor = std::min(before, parameters_.flow_quality_floor);
    const Point<dim> start = mesh_.vertices[v];
    double t = 1;
    for (int attempt = 0; attempt < 4; ++attempt, t *= 0.5) {
      mesh_.vertices[v] = start + t * d;
      if (cells_around_are_valid(mesh_, begin, end, &after) && after >= floor)
        return true;
    }
    mesh_.vertices[v] = start;
    return false;
  }

  CubeMesh<dim>& mesh_;
  const HexImprovementParameters& parameters_;
  CubeTopology<dim> topology_;
  VertexFeatures<dim> features_;
  std::array<Point<dim>, 2 * dim> normals_;
  std::vector<typename CubeMesh<dim>::Facet> facets_;
  std::vector<std::uint32_t> keys_;
  std::size_t n_keys_ = 0;
  std::vector<std::uint32_t> facet_offsets_, vertex_facets_;
  std::vector<char> box_key_;
};

} // namespace

template <int dim>
FlowStatistics smooth_by_geometric_flow(CubeMesh<dim>& mesh,
                                        const HexImprovementParameters& parameters) {
  Flow<dim> flow(mesh, parameters);
  return flow.run();
}

template FlowStatistics smooth_by_geometric_flow<2>(CubeMesh<2>&, const HexImprovementParameters&);
template FlowStatistics smooth_by_geometric_flow<3>(CubeMesh<3>&, const HexImprovementParameters&);
template bool cells_around_are_valid<2>(const CubeMesh<2>&, const std::uint32_t*,
                                        const std::uint32_t*, double*);
template bool cells_around_are_valid<3>(const CubeMesh<3>&, const std::uint32_t*,
                                        const std::uint32_t*, double*);

} // namespace labelmesh::hex
