#include "mesher/octree/octree_dual.h"

#include "mesher/core/parallel.h"
#include "mesher/core/types.h"

#include <algorithm>
#include <stdexcept>

namespace labelmesh {

namespace {

template <int dim>
constexpr std::uint64_t n_patterns = dim == 3 ? 27 : 9;

// Units found from one range of grid points, their ring cells still as keys leaf * 3^dim +
// pattern, which are numbered once all ranges are done.
template <int dim>
struct PendingUnit {
  std::uint32_t low, high;
  std::uint8_t axis, n_ring;
  std::array<std::uint64_t, 2 * (dim - 1)> ring;
};

} // namespace

template <int dim>
OctreeDual<dim>::OctreeDual(const AdaptiveOctree<dim>& tree, unsigned int threads) {
  const auto& n = tree.n_units();
  const auto point_key = [&](const Coordinates& x) {
    std::uint64_t key = 0;
    for (int d = dim - 1; d >= 0; --d)
      key = key * static_cast<std::uint64_t>(n[d] + 1) + static_cast<std::uint64_t>(x[d]);
    return key;
  };

  // Grid points: the corners of all leaves.
  std::vector<std::uint64_t> keys;
  keys.reserve(tree.n_leaves() * (1u << dim));
  for (const auto& leaf : tree.leaves())
    for (int c = 0; c < (1 << dim); ++c) {
      Coordinates x = leaf.anchor;
      for (int d = 0; d < dim; ++d)
        x[d] += ((c >> d) & 1) * leaf.width();
      keys.push_back(point_key(x));
    }
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  if (keys.size() >= box_face)
    throw Error("the octree has too many grid points for 32-bit vertex numbers; use a larger "
                "--min-size or --interface-size");
  points_.resize(keys.size());
  for (std::size_t p = 0; p < keys.size(); ++p) {
    std::uint64_t rest = keys[p];
    for (int d = 0; d < dim; ++d) {
      points_[p][d] = static_cast<std::int64_t>(rest % static_cast<std::uint64_t>(n[d] + 1));
      rest /= static_cast<std::uint64_t>(n[d] + 1);
    }
  }
  const auto point_number = [&](const Coordinates& x) {
    const auto it = std::lower_bound(keys.begin(), keys.end(), point_key(x));
    if (it == keys.end() || *it != point_key(x))
      throw std::logic_error("octree dual: an edge ends between grid points");
    return static_cast<std::uint32_t>(it - keys.begin());
  };

  // The dual cell holding the finest cell at `unit`, which may lie beyond the domain.
  const auto cell_key = [&](Coordinates unit, const AdaptiveOctree<dim>*& leaf_tree,
                            std::size_t& leaf) {
    std::uint64_t pattern = 0, scale = 1;
    for (int d = 0; d < dim; ++d) {
      int side = 0;
      if (unit[d] < 0) {
        side = -1;
        unit[d] = 0;
      } else if (unit[d] >= n[d]) {
        side = 1;
        unit[d] = n[d] - 1;
      }
      pattern += static_cast<std::uint64_t>(side + 1) * scale;
      scale *= 3;
    }
    leaf = leaf_tree->locate(unit);
    return static_cast<std::uint64_t>(leaf) * n_patterns<dim> + pattern;
  };

  // Counter-clockwise quadrants around +axis, as (side along u, side along v), 1 = above.
  const int quadrants[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};

  const unsigned int chunks = std::max(1u, threads) * 8;
  std::vector<std::vector<PendingUnit<dim>>> found(chunks);
  parallel_for_chunks(chunks, threads, [&](std::size_t cbegin, std::size_t cend, unsigned int) {
    const AdaptiveOctree<dim>* t = &tree;
    for (std::size_t chunk = cbegin; chunk < cend; ++chunk) {
      const std::size_t begin = points_.size() * chunk / chunks;
      const std::size_t end = points_.size() * (chunk + 1) / chunks;
      for (std::size_t p = begin; p < end; ++p) {
        const Coordinates& x = points_[p];
        for (int d = 0; d < dim; ++d) {
          // The units along axis d at p: the edge towards +d, and half edges to the box faces.
          for (int kind = 0; kind < 3; ++kind) {
            std::int64_t along;
            if (kind == 0 && x[d] < n[d])
              along = x[d]; // edge to the next grid point
            else if (kind == 1 && x[d] == 0)
              along = -1; // half edge from the lower box face
            else if (kind == 2 && x[d] == n[d])
              along = n[d]; // half edge to the upper box face
            else
              continue;
            PendingUnit<dim> unit;
            unit.axis = static_cast<std::uint8_t>(d);
            std::array<std::uint64_t, 2 * (dim - 1)> ring;
            std::int64_t length = std::numeric_limits<std::int64_t>::max();
            bool starts = false;
            for (int q = 0; q < 2 * (dim - 1); ++q) {
              Coordinates probe = x;
              probe[d] = along;
              if constexpr (dim == 2) {
                const int u = 1 - d;
                // Ordered so that (m0, m1, high end) is counter-clockwise.
                const int side = d == 0 ? 1 - q : q;
                probe[u] = x[u] + (side ? 0 : -1);
              } else {
                const int u = (d + 1) % 3, v = (d + 2) % 3;
                probe[u] = x[u] + (quadrants[q][0] ? 0 : -1);
                probe[v] = x[v] + (quadrants[q][1] ? 0 : -1);
              }
              std::size_t leaf;
              ring[q] = cell_key(probe, t, leaf);
              if (leaf == AdaptiveOctree<dim>::none)
                throw std::logic_error("octree dual: a ring probe found no leaf");
              const auto& l = tree.leaves()[leaf];
              length = std::min(length, l.anchor[d] + l.width() - x[d]);
              starts = starts || l.anchor[d] == x[d];
            }
            // Distinct cells in cyclic order: a coarser leaf may fill two quadrants. With fewer
            // than 3 (2 in 2D) the segment runs inside a face (a leaf), not along an edge.
            unit.n_ring = 0;
            for (int q = 0; q < 2 * (dim - 1); ++q) {
              const std::uint64_t previous = ring[(q + 2 * (dim - 1) - 1) % (2 * (dim - 1))];
              if (ring[q] != previous)
                unit.ring[unit.n_ring++] = ring[q];
            }
            if (unit.n_ring < (dim == 3 ? 3 : 2))
              continue;
            if (kind == 0) {
              if (!starts)
                throw std::logic_error("octree dual: a grid point inside an edge");
              Coordinates y = x;
              y[d] += length;
              unit.low = static_cast<std::uint32_t>(p);
              unit.high = point_number(y);
            } else if (kind == 1) {
              unit.low = box_face;
              unit.high = static_cast<std::uint32_t>(p);
            } else {
              unit.low = static_cast<std::uint32_t>(p);
              unit.high = box_face;
            }
            found[chunk].push_back(unit);
          }
        }
      }
    }
  });

  // Number the dual cells: all keys that occur in a ring, in key order.
  std::vector<std::uint64_t> cell_keys;
  for (const auto& list : found)
    for (const auto& unit : list)
      for (int q = 0; q < unit.n_ring; ++q)
        cell_keys.push_back(unit.ring[q]);
  std::sort(cell_keys.begin(), cell_keys.end());
  cell_keys.erase(std::unique(cell_keys.begin(), cell_keys.end()), cell_keys.end());
  cells_.resize(cell_keys.size());
  for (std::size_t c = 0; c < cell_keys.size(); ++c) {
    Cell& cell = cells_[c];
    cell.leaf = static_cast<std::size_t>(cell_keys[c] / n_patterns<dim>);
    std::uint64_t pattern = cell_keys[c] % n_patterns<dim>;
    for (int d = 0; d < dim; ++d) {
      cell.outside[d] = static_cast<std::int8_t>(int(pattern % 3) - 1);
      pattern /= 3;
    }
    n_ghost_cells_ += cell.is_ghost();
  }
  std::size_t total = 0;
  for (const auto& list : found)
    total += list.size();
  units_.reserve(total);
  for (const auto& list : found)
    for (const auto& pending : list) {
      EdgeUnit unit;
      unit.low = pending.low;
      unit.high = pending.high;
      unit.axis = pending.axis;
      unit.n_ring = pending.n_ring;
      for (int q = 0; q < pending.n_ring; ++q)
        unit.ring[q] = static_cast<std::uint32_t>(
            std::lower_bound(cell_keys.begin(), cell_keys.end(), pending.ring[q]) -
            cell_keys.begin());
      units_.push_back(unit);
    }
  found.clear();

  // Units around each cell (compressed rows, in unit order).
  cell_unit_offsets_.assign(cells_.size() + 1, 0);
  for (const auto& unit : units_)
    for (int q = 0; q < unit.n_ring; ++q)
      ++cell_unit_offsets_[unit.ring[q] + 1];
  for (std::size_t c = 0; c < cells_.size(); ++c)
    cell_unit_offsets_[c + 1] += cell_unit_offsets_[c];
  cell_units_.resize(cell_unit_offsets_.back());
  std::vector<std::size_t> next(cell_unit_offsets_.begin(), cell_unit_offsets_.end() - 1);
  for (std::size_t u = 0; u < units_.size(); ++u)
    for (int q = 0; q < units_[u].n_ring; ++q)
      cell_units_[next[units_[u].ring[q]]++] = static_cast<std::uint32_t>(u);
}

template class OctreeDual<2>;
template class OctreeDual<3>;

} // namespace labelmesh
