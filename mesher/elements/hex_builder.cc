#include "mesher/elements/hex_builder.h"

#include "mesher/core/parallel.h"
#include "mesher/hermite/hermite_data.h"
#include "mesher/hermite/manifold_point_labels.h"
#include "mesher/minimizers/leaf_minimizers.h"
#include "mesher/octree/leaf_lattice.h"
#include "mesher/quality/hex_quality.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace labelmesh {

namespace {

using Index = std::ptrdiff_t;

template <int dim>
class CubeBuilder {
public:
  static constexpr int n_corners = 1 << dim;

  CubeBuilder(const LabelVolume<dim>& volume, const MeshingParameters& parameters, PhaseLog& log,
              SimplexBuildStatistics& statistics)
      : volume_(volume), parameters_(parameters), log_(log), statistics_(statistics),
        octree_(volume.size, leaf_level_for_size(volume, parameters.size)), lattice_(octree_) {}

  CubeMesh<dim> run() {
    const auto meshed_labels = select_meshed_labels(volume_, parameters_);
    statistics_.meshed_labels = meshed_labels;
    for (int d = 0; d < dim; ++d)
      if (lattice_.n_points[d] < 2) {
        std::ostringstream message;
        message << "the image (" << volume_.size[0];
        for (int e = 1; e < dim; ++e)
          message << " x " << volume_.size[e];
        if (octree_.leaf_level() == 0)
          message << " voxels) is too small to mesh: every axis needs at least 2 voxels";
        else
          message << " voxels) is too small to hold one leaf cell at size " << leaf_width()
                  << "; use a smaller --size";
        throw Error(message.str());
      }
    statistics_.leaf_level = octree_.leaf_level();
    statistics_.leaf_size = leaf_width();
    statistics_.n_leaf_points = lattice_.total_points;

    log_.begin("hermite data");
    // Folded material boundaries cannot be pillowed: relabel the few grid points that fold them.
    const auto unfold = [&](std::vector<Label>& labels, const std::array<std::size_t, dim>& n) {
      const ManifoldRepairStatistics r =
          make_point_labels_manifold<dim>(labels, n, meshed_labels, parameters_.one_piece_blocks);
      statistics_.n_relabelled_points = r.relabelled_points;
      statistics_.n_folded_blocks = r.folded_blocks_after;
    };
    HermiteData<dim> hermite(volume_, octree_, parameters_.indicator_smoothing_passes,
                             !parameters_.smoothed_interface_positions, parameters_.threads,
                             unfold);
    statistics_.n_material_change_edges = hermite.edges().size();
    labels_ = &hermite.point_labels();
    meshed_.assign(labels_->size(), 0);
    for (std::size_t p = 0; p < labels_->size(); ++p)
      meshed_[p] = std::binary_search(meshed_labels.begin(), meshed_labels.end(), (*labels_)[p]);

    log_.begin("minimizers");
    LeafMinimizers<dim> minimizers(volume_, octree_, lattice_, hermite, parameters_);
    minimizers_ = &minimizers;
    statistics_.n_boundary_cells = minimizers.n_boundary_cells();

    log_.begin("elements");
    repair();
    CubeMesh<dim> mesh = emit();
    log_.end();
    return mesh;
  }

private:
  double leaf_width() const {
    double product = 1;
    for (int d = 0; d < dim; ++d)
      product *= volume_.spacing[d] * double(octree_.stride());
    return std::pow(product, 1.0 / dim);
  }

  // The 2^dim cells around grid point p, lexicographic: bit d of k set means the cell above p
  // along axis d. (Cell storage index s along an axis spans grid points s - 1 and s.)
  std::array<std::size_t, n_corners> cells_of(std::size_t p) const {
    const auto i = lattice_.point_index(p);
    std::array<std::size_t, n_corners> cells;
    for (int k = 0; k < n_corners; ++k) {
      std::array<Index, dim> s;
      for (int d = 0; d < dim; ++d)
        s[d] = i[d] + ((k >> d) & 1);
      cells[k] = lattice_.cell(s);
    }
    return cells;
  }

  // Smallest ratio of a Jacobian of p's element at the points of cube_is_valid (corners, edge
  // midpoints, face centres, centre) to its value with all minimizers at their centres; the cells
  // entering ratios below the threshold go to bad.
  double evaluate(std::size_t p, std::vector<std::size_t>* bad) const {
    const auto cells = cells_of(p);
    CubePoints<dim, double> x, reference;
    for (int k = 0; k < n_corners; ++k) {
      x[k] = minimizers_->position(cells[k]);
      reference[k] = minimizers_->centre(cells[k]);
    }
    const auto j = cube_subcell_jacobians<dim, double>(x);
    const auto j0 = cube_subcell_jacobians<dim, double>(reference);
    double worst = std::numeric_limits<double>::infinity();
    for (int a = 0; a < cube_subcell_points<dim>; ++a) {
      const double ratio = j[a] / j0[a];
      worst = std::min(worst, ratio);
      if (bad && !(ratio >= parameters_.min_relative_volume)) {
        // The corners whose interpolation weight at point a is nonzero, and their neighbours
        // along each axis: the minimizers that enter J there (at a corner: it and its dim
        // neighbours; at the centre: all).
        std::array<bool, n_corners> involved{};
        for (int k = 0; k < n_corners; ++k) {
          bool weight = true;
          for (int d = 0, t = a; d < dim; ++d, t /= 3)
            weight = weight && (t % 3 == 1 || t % 3 == 2 * ((k >> d) & 1));
          if (weight) {
            involved[k] = true;
            for (int d = 0; d < dim; ++d)
              involved[k ^ (1 << d)] = true;
          }
        }
        for (int k = 0; k < n_corners; ++k)
          if (involved[k] && !minimizers_->is_centred(cells[k]))
            bad->push_back(cells[k]);
      }
    }
    return worst;
  }

  void repair() {
    const unsigned int threads = std::max(1u, parameters_.threads);
    std::vector<std::vector<std::size_t>> bad_per_thread(threads);
    parallel_for_chunks(lattice_.total_points, threads,
                        [&](std::size_t begin, std::size_t end, unsigned int thread) {
                          for (std::size_t p = begin; p < end; ++p)
                            if (meshed_[p])
                              evaluate(p, &bad_per_thread[thread]);
                        });
    std::vector<std::size_t> bad;
    for (auto& b : bad_per_thread)
      bad.insert(bad.end(), b.begin(), b.end());
    while (!bad.empty()) {
      ++statistics_.repair_rounds;
      std::sort(bad.begin(), bad.end());
      bad.erase(std::unique(bad.begin(), bad.end()), bad.end());
      std::vector<std::size_t> points;
      for (const std::size_t s : bad) {
        minimizers_->pull(s);
        // The grid points at the corners of cell s.
        const auto c = lattice_.cell_index(s);
        for (int k = 0; k < n_corners; ++k) {
          std::array<Index, dim> i;
          bool real = true;
          for (int d = 0; d < dim; ++d) {
            i[d] = c[d] - 1 + ((k >> d) & 1);
            real = real && i[d] >= 0 && i[d] < static_cast<Index>(lattice_.n_points[d]);
          }
          if (real)
            points.push_back(lattice_.point(i));
        }
      }
      std::sort(points.begin(), points.end());
      points.erase(std::unique(points.begin(), points.end()), points.end());
      bad.clear();
      for (const std::size_t p : points)
        if (meshed_[p])
          evaluate(p, &bad);
    }
    for (std::size_t s = 0; s < lattice_.total_cells; ++s)
      if (minimizers_->was_pulled(s)) {
        ++statistics_.n_pulled_minimizers;
        if (minimizers_->is_centred(s))
          ++statistics_.n_centred_minimizers;
      }
  }

  CubeMesh<dim> emit() {
    using Facet = typename CubeMesh<dim>::Facet;
    CubeMesh<dim> mesh;
    // Provisional vertex numbers: the cell storage index.
    if (lattice_.total_cells >= std::numeric_limits<std::uint32_t>::max())
      throw Error("the leaf lattice is too large for 32-bit vertex numbers; use a larger --size");
    constexpr auto faces = cube_faces<dim>();
    for (std::size_t p = 0; p < lattice_.total_points; ++p) {
      if (!meshed_[p])
        continue;
      const auto cells = cells_of(p);
      typename CubeMesh<dim>::Cell cell;
      for (int k = 0; k < n_corners; ++k)
        cell[k] = static_cast<std::uint32_t>(cells[k]);
      mesh.cells.push_back(cell);
      const Label label = (*labels_)[p];
      mesh.materials.push_back(label);
      const auto i = lattice_.point_index(p);
      for (int d = 0; d < dim; ++d)
        for (int side = 0; side < 2; ++side) {
          Facet facet;
          for (int v = 0; v < CubeMesh<dim>::vertices_per_facet; ++v)
            facet[v] = cell[faces[2 * d + side][v]];
          const Index j = i[d] + (side ? 1 : -1);
          if (j < 0 || j >= static_cast<Index>(lattice_.n_points[d])) {
            mesh.boundary_facets.push_back(facet);
            mesh.boundary_ids.push_back(static_cast<BoundaryId>(2 * d + side));
            continue;
          }
          const std::size_t q = side ? p + lattice_.point_stride[d] : p - lattice_.point_stride[d];
          if (!meshed_[q]) {
            mesh.boundary_facets.push_back(facet);
            mesh.boundary_ids.push_back(label_surface_boundary_id);
          } else if (label < (*labels_)[q]) {
            mesh.interface_facets.push_back(facet);
            mesh.interface_materials.push_back({label, (*labels_)[q]});
          }
        }
    }

    std::vector<std::uint32_t> number(lattice_.total_cells,
                                      std::numeric_limits<std::uint32_t>::max());
    for (const auto& cell : mesh.cells)
      for (const auto v : cell)
        number[v] = 0;
    std::uint32_t next = 0;
    for (std::size_t s = 0; s < lattice_.total_cells; ++s)
      if (number[s] == 0)
        number[s] = next++;
    mesh.vertices.resize(next);
    const Matrix<dim>& direction = volume_.direction;
    for (std::size_t s = 0; s < lattice_.total_cells; ++s)
      if (number[s] != std::numeric_limits<std::uint32_t>::max())
        mesh.vertices[number[s]] = volume_.origin + direction * minimizers_->position(s);
    // A mirroring direction matrix makes the cells left-handed: mirror their numbering along the
    // first reference axis, and reverse the facets.
    const bool mirrored = direction.determinant() < 0;
    for (auto& cell : mesh.cells) {
      for (auto& v : cell)
        v = number[v];
      if (mirrored)
        for (int k = 0; k < n_corners; k += 2)
          std::swap(cell[k], cell[k + 1]);
    }
    for (auto* list : {&mesh.boundary_facets, &mesh.interface_facets})
      for (auto& facet : *list) {
        for (auto& v : facet)
          v = number[v];
        if (mirrored)
          std::reverse(facet.begin(), facet.end());
      }
    return mesh;
  }

  const LabelVolume<dim>& volume_;
  const MeshingParameters& parameters_;
  PhaseLog& log_;
  SimplexBuildStatistics& statistics_;
  Octree<dim> octree_;
  LeafLattice<dim> lattice_;
  const std::vector<Label>* labels_ = nullptr;
  std::vector<char> meshed_;
  LeafMinimizers<dim>* minimizers_ = nullptr;
};

} // namespace

template <int dim>
CubeMesh<dim> mesh_cubes(const LabelVolume<dim>& volume, const MeshingParameters& parameters,
                         PhaseLog* log, SimplexBuildStatistics* statistics) {
  if (parameters.adaptivity.enabled)
    throw Error("adaptive meshes are tetrahedra and triangles for now: hexahedra and quads take "
                "--size only");
  PhaseLog quiet;
  SimplexBuildStatistics ignored;
  CubeBuilder<dim> builder(volume, parameters, log ? *log : quiet,
                           statistics ? *statistics : ignored);
  return builder.run();
}

template CubeMesh<2> mesh_cubes<2>(const LabelVolume<2>&, const MeshingParameters&, PhaseLog*,
                                   SimplexBuildStatistics*);
template CubeMesh<3> mesh_cubes<3>(const LabelVolume<3>&, const MeshingParameters&, PhaseLog*,
                                   SimplexBuildStatistics*);

} // namespace labelmesh
