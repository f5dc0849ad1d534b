// Late pillowing: the cells still with two faces on their material boundary (left out of a shrink
// set, or in a region that was given up) or in a doublet get a sheet of their own, at the end of
// pillow() and again after the optimization (pillow_remaining_defects). It works cell by cell,
// not by region, so it stands apart from the region search and copy placement.
#include "mesher/improvement/hex/pillowing_internal.h"

#include <array>
#include <limits>

namespace labelmesh::hex {

namespace {

// The corners of cell outer shrunk inside it into mesh.vertices[first, first + 2^dim): the images
// of the corners of [t, 1 - t]^dim under the cell's multilinear map (on a warped face, scaling
// towards the centroid folds the new cell).
template <int dim>
void shrink_corners(CubeMesh<dim>& mesh, const typename CubeMesh<dim>::Cell& outer,
                    std::uint32_t first, double t) {
  constexpr int nv = 1 << dim;
  for (int k = 0; k < nv; ++k) {
    Point<dim> y = Point<dim>::Zero();
    for (int m = 0; m < nv; ++m) {
      double weight = 1;
      for (int d = 0; d < dim; ++d) {
        const double xi = (k & (1 << d)) ? 1 - t : t;
        weight *= (m & (1 << d)) ? xi : 1 - xi;
      }
      y += weight * mesh.vertices[outer[m]];
    }
    mesh.vertices[first + k] = y;
  }
}

// A compass search over the inner corners mesh.vertices[first, first + 2^dim) of cell c for the
// best worst(), from best.
template <int dim, class Worst>
void search_inner_corners(CubeMesh<dim>& mesh, std::size_t c, std::uint32_t first,
                          const Worst& worst, double& best) {
  constexpr int nv = 1 << dim;
  const double length = cube_mean_edge_length<dim>(cell_points(mesh, c));
  double step = 0.1 * length;
  for (int iteration = 0; iteration < 60 && step > 1e-3 * length; ++iteration) {
    bool improved = false;
    for (int k = 0; k < nv; ++k)
      for (int d = 0; d < 2 * dim; ++d) {
        Point<dim> move = Point<dim>::Zero();
        move[d / 2] = d % 2 ? -step : step;
        improved = keep_if_better(mesh.vertices[first + k], move, worst, best) || improved;
      }
    if (!improved)
      step *= 0.5;
  }
}

} // namespace

// The cells still with two faces on their material boundary (left out of a shrink set, or in
// a region that was given up) or in a doublet get a sheet of their own: a shrunk copy of the
// cell inside it, and a new cell on each of its faces. Its faces stay where they were, so the
// mesh stays conforming, and each new cell has at most one face on the material boundary.
// Cells for which no shrink keeps all the new cells valid are left as they are (with search,
// after a search for the inner corners). Brodmann at 2 voxels: 136 -> 1 such cells left, frog
// at 3 mm: 351 -> 13 (measured).
template <int dim>
std::size_t pillow_cells_alone(CubeMesh<dim>& mesh, std::vector<std::uint8_t>& box_mask,
                               bool search) {
  constexpr int nv = 1 << dim, nf = 2 * dim;
  using Cell = typename CubeMesh<dim>::Cell;
  const CubeTopology<dim> topology(mesh);
  std::vector<char> bad;
  defects(mesh, topology, material_boundary_faces(mesh, topology), &bad);
  std::size_t done = 0;
  const std::size_t n_cells = mesh.n_cells();
  for (std::size_t c = 0; c < n_cells; ++c) {
    if (!bad[c])
      continue;
    const Cell outer = mesh.cells[c];
    Cell inner;
    const std::uint32_t first = static_cast<std::uint32_t>(mesh.n_vertices());
    for (int k = 0; k < nv; ++k)
      inner[k] = first + k;
    std::vector<Cell> cells = {inner};
    for (int f = 0; f < nf; ++f)
      cells.push_back(sheet_cell<dim>(outer, inner, f));
    mesh.vertices.resize(first + nv);
    const auto all_valid = [&] {
      for (const auto& cell : cells) {
        CubePoints<dim, double> x;
        for (int k = 0; k < nv; ++k)
          x[k] = mesh.vertices[cell[k]];
        if (!(cube_is_valid<dim>(x) && cube_min_scaled_jacobian<dim>(x) > min_new_cell_quality))
          return false;
      }
      return true;
    };
    // Fewer unacceptable cells first, then a higher worst score (as for the copies).
    const auto worst = [&] {
      double w = std::numeric_limits<double>::infinity();
      int unacceptable = 0;
      for (const auto& cell : cells) {
        CubePoints<dim, double> x;
        for (int k = 0; k < nv; ++k)
          x[k] = mesh.vertices[cell[k]];
        const double score = points_score<dim>(x, true);
        unacceptable += !(score > 0);
        w = std::min(w, score);
      }
      return w - 4 * unacceptable;
    };
    bool ok = false;
    double best = -std::numeric_limits<double>::infinity();
    std::array<Point<dim>, nv> best_inner;
    best_inner.fill(Point<dim>::Zero());
    for (const double t : {0.25, 0.15, 0.35}) {
      shrink_corners(mesh, outer, first, t);
      ok = all_valid();
      if (ok && !search)
        break;
      const double w = worst();
      if (w > best) {
        best = w;
        for (int k = 0; k < nv; ++k)
          best_inner[k] = mesh.vertices[first + k];
      }
    }
    if (search) {
      // A compass search over the inner corners, from the best shrink, for the worst new cell:
      // where no shrink is valid (a face warped against its neighbours), and where one is, for
      // the inner cell, which inherits the cell's worst angle. Brodmann at 1 mm, the 12 new cells
      // of 2 cells: worst 0.140 with the shrink alone, 0.155 searched (measured).
      for (int k = 0; k < nv; ++k)
        mesh.vertices[first + k] = best_inner[k];
      search_inner_corners(mesh, c, first, worst, best);
      ok = all_valid();
    }
    if (!ok) {
      mesh.vertices.resize(first);
      continue;
    }
    mesh.cells[c] = inner;
    for (std::size_t i = 1; i < cells.size(); ++i) {
      mesh.cells.push_back(cells[i]);
      mesh.materials.push_back(mesh.materials[c]);
    }
    box_mask.resize(mesh.n_vertices(), 0);
    ++done;
  }
  return done;
}

template <int dim>
std::size_t pillow_remaining_defects(CubeMesh<dim>& mesh) {
  std::vector<std::uint8_t> box_mask = box_face_masks(mesh);
  const std::size_t done = pillow_cells_alone(mesh, box_mask, true);
  if (done > 0)
    rebuild_facets(mesh, box_mask);
  return done;
}

template std::size_t pillow_cells_alone<2>(CubeMesh<2>&, std::vector<std::uint8_t>&, bool);
template std::size_t pillow_cells_alone<3>(CubeMesh<3>&, std::vector<std::uint8_t>&, bool);
template std::size_t pillow_remaining_defects<2>(CubeMesh<2>&);
template std::size_t pillow_remaining_defects<3>(CubeMesh<3>&);

} // namespace labelmesh::hex
