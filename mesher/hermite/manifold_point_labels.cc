#include "mesher/hermite/manifold_point_labels.h"

#include <algorithm>

namespace labelmesh {

namespace {

// Is `set` (a subset of the block's corners) one face-connected piece (corners differing in one
// bit are face neighbours)?
template <int dim>
unsigned int component_of(unsigned int set, unsigned int seed) {
  unsigned int found = 1u << seed, frontier = found;
  while (frontier) {
    unsigned int next = 0;
    for (int k = 0; k < (1 << dim); ++k)
      if (frontier & (1u << k))
        for (int d = 0; d < dim; ++d)
          next |= 1u << (k ^ (1 << d));
    next &= set & ~found;
    found |= next;
    frontier = next;
  }
  return found;
}

int first_corner(unsigned int set) {
  int k = 0;
  while (!(set & (1u << k)))
    ++k;
  return k;
}

template <int dim>
bool folded_uncached(unsigned int inside, unsigned int mask) {
  mask &= inside;
  for (unsigned int rest = mask; rest;) {
    const unsigned int group = component_of<dim>(mask, first_corner(rest));
    rest &= ~group;
    const unsigned int others = inside & ~group;
    if (others && component_of<dim>(others, first_corner(others)) != others)
      return true;
  }
  return false;
}

template <int dim>
bool split_uncached(unsigned int inside, unsigned int mask) {
  mask &= inside;
  return mask && component_of<dim>(mask, first_corner(mask)) != mask;
}

// Per (inside, mask): bit 0 folded, bit 1 split.
template <int dim>
struct BlockTable {
  static constexpr unsigned int n = 1u << (1 << dim);
  std::vector<unsigned char> bits;
  BlockTable() : bits(n * n) {
    for (unsigned int inside = 0; inside < n; ++inside)
      for (unsigned int mask = 0; mask < n; ++mask)
        bits[inside * n + mask] = static_cast<unsigned char>(
            folded_uncached<dim>(inside, mask) | (split_uncached<dim>(inside, mask) << 1));
  }
  unsigned int operator()(unsigned int inside, unsigned int mask) const {
    return bits[inside * n + (mask & inside)];
  }
};

template <int dim>
const BlockTable<dim>& block_table() {
  static const BlockTable<dim> table;
  return table;
}

template <int dim>
class Repair {
public:
  static constexpr int n_corners = 1 << dim;
  using Index = std::ptrdiff_t;

  Repair(std::vector<Label>& labels, const std::array<std::size_t, dim>& n,
         const std::vector<Label>& meshed, bool one_piece)
      : labels_(labels), n_(n), meshed_(meshed), table_(block_table<dim>()), one_piece_(one_piece) {
    n_blocks_ = 1;
    for (int d = 0; d < dim; ++d) {
      block_stride_[d] = n_blocks_;
      n_blocks_ *= n[d] + 1;
      point_stride_[d] = d == 0 ? 1 : point_stride_[d - 1] * n[d - 1];
    }
  }

  ManifoldRepairStatistics run() {
    ManifoldRepairStatistics s;
    std::vector<std::size_t> folded;
    for (std::size_t b = 0; b < n_blocks_; ++b)
      if (cost(b))
        folded.push_back(b);
    s.folded_blocks_before = folded.size();
    while (!folded.empty() && s.sweeps < 32) {
      ++s.sweeps;
      std::vector<std::size_t> look = folded;
      std::size_t flips = 0;
      std::vector<Index> changed;
      for (const std::size_t b : folded)
        if (cost(b)) {
          changed.clear();
          unfold(b, changed);
          flips += changed.size();
          // A relabelling may fold a block around the point.
          for (const Index p : changed)
            for_blocks_around(p, [&](std::size_t c) { look.push_back(c); });
        }
      s.relabelled_points += flips;
      std::sort(look.begin(), look.end());
      look.erase(std::unique(look.begin(), look.end()), look.end());
      folded.clear();
      for (const std::size_t b : look)
        if (cost(b))
          folded.push_back(b);
      if (flips == 0)
        break;
    }
    s.folded_blocks_after = folded.size();
    return s;
  }

private:
  std::array<Index, dim> block_index(std::size_t b) const {
    std::array<Index, dim> i;
    for (int d = 0; d < dim; ++d) {
      i[d] = static_cast<Index>(b % (n_[d] + 1));
      b /= n_[d] + 1;
    }
    return i;
  }

  // Point index of corner k of block i, or -1 outside the image.
  Index corner_point(const std::array<Index, dim>& i, int k) const {
    Index p = 0;
    for (int d = 0; d < dim; ++d) {
      const Index c = i[d] - 1 + ((k >> d) & 1);
      if (c < 0 || c >= static_cast<Index>(n_[d]))
        return -1;
      p += c * static_cast<Index>(point_stride_[d]);
    }
    return p;
  }

  bool meshed(Label l) const { return std::binary_search(meshed_.begin(), meshed_.end(), l); }

  // The number of meshed materials whose boundary the block folds (or that it splits).
  int cost(std::size_t b) const {
    const auto i = block_index(b);
    unsigned int inside = 0;
    std::array<Label, n_corners> label{};
    for (int k = 0; k < n_corners; ++k) {
      const Index p = corner_point(i, k);
      if (p >= 0) {
        inside |= 1u << k;
        label[k] = labels_[p];
      }
    }
    std::array<unsigned int, n_corners> masks{};
    std::array<Label, n_corners> labels{};
    int n_labels = 0;
    unsigned int done = 0;
    for (int k = 0; k < n_corners; ++k) {
      if (!(inside & (1u << k)) || (done & (1u << k)))
        continue;
      unsigned int mask = 0;
      for (int j = k; j < n_corners; ++j)
        if ((inside & (1u << j)) && label[j] == label[k])
          mask |= 1u << j;
      done |= mask;
      masks[n_labels] = mask;
      labels[n_labels++] = label[k];
    }
    // A split counts where the material's pieces are kept apart by two or more labels (a
    // junction, whose vertex is held): against one other label the pieces' vertices can move,
    // and joining them would thicken thin diagonal sheets.
    const bool junction = one_piece_ && n_labels >= 3;
    int folded = 0;
    for (int m = 0; m < n_labels; ++m) {
      const unsigned int bits = table_(inside, masks[m]);
      if (meshed(labels[m]) && ((bits & 1u) || (junction && (bits & 2u))))
        ++folded;
    }
    return folded;
  }

  template <typename F>
  void for_blocks_around(Index p, const F& f) const {
    std::array<Index, dim> c;
    Index rest = p;
    for (int d = 0; d < dim; ++d) {
      c[d] = rest % static_cast<Index>(n_[d]);
      rest /= static_cast<Index>(n_[d]);
    }
    for (int k = 0; k < n_corners; ++k) {
      std::size_t b = 0;
      for (int d = 0; d < dim; ++d)
        b += static_cast<std::size_t>(c[d] + ((k >> d) & 1)) * block_stride_[d];
      f(b);
    }
  }

  // The summed cost of the blocks that contain point p.
  int cost_around(Index p) const {
    int total = 0;
    for_blocks_around(p, [&](std::size_t b) { total += cost(b); });
    return total;
  }

  // The best single relabelling of a corner of block b to a label of the block; made if it
  // lowers the folds around that corner, else the best pair; the relabelled points go to changed.
  void unfold(std::size_t b, std::vector<Index>& changed) {
    const auto i = block_index(b);
    std::array<Index, n_corners> point;
    std::vector<Label> present;
    for (int k = 0; k < n_corners; ++k) {
      point[k] = corner_point(i, k);
      if (point[k] >= 0)
        present.push_back(labels_[point[k]]);
    }
    std::sort(present.begin(), present.end());
    present.erase(std::unique(present.begin(), present.end()), present.end());
    int best_gain = 0;
    Index best_point = -1;
    Label best_label = 0;
    for (int k = 0; k < n_corners; ++k) {
      const Index p = point[k];
      if (p < 0)
        continue;
      const Label own = labels_[p];
      const int before = cost_around(p);
      for (const Label l : present) {
        if (l == own)
          continue;
        labels_[p] = l;
        const int gain = before - cost_around(p);
        labels_[p] = own;
        if (gain > best_gain) {
          best_gain = gain;
          best_point = p;
          best_label = l;
        }
      }
    }
    if (best_point >= 0) {
      labels_[best_point] = best_label;
      changed.push_back(best_point);
      return;
    }
    // No single relabelling helps (it would fold a neighbouring block): try two corners at once,
    // judged over the 3^dim blocks that share a corner with b.
    const int before = cost_near(i);
    int best_pair_gain = 0;
    std::array<Index, 2> best_points = {-1, -1};
    std::array<Label, 2> best_labels = {0, 0};
    for (int k = 0; k < n_corners; ++k)
      for (int j = k + 1; j < n_corners; ++j) {
        const Index p = point[k], q = point[j];
        if (p < 0 || q < 0)
          continue;
        const Label own_p = labels_[p], own_q = labels_[q];
        for (const Label a : present)
          for (const Label c : present) {
            if (a == own_p || c == own_q)
              continue;
            labels_[p] = a;
            labels_[q] = c;
            const int gain = before - cost_near(i);
            labels_[p] = own_p;
            labels_[q] = own_q;
            if (gain > best_pair_gain) {
              best_pair_gain = gain;
              best_points = {p, q};
              best_labels = {a, c};
            }
          }
      }
    for (int t = 0; t < 2 && best_points[0] >= 0; ++t) {
      labels_[best_points[t]] = best_labels[t];
      changed.push_back(best_points[t]);
    }
  }

  // The summed cost of the 3^dim blocks around block i (those sharing a corner with it).
  int cost_near(const std::array<Index, dim>& i) const {
    int total = 0;
    for (int k = 0; k < ipow3(); ++k) {
      std::size_t b = 0;
      bool inside = true;
      int rest = k;
      for (int d = 0; d < dim; ++d) {
        const Index c = i[d] + rest % 3 - 1;
        rest /= 3;
        inside = inside && c >= 0 && c <= static_cast<Index>(n_[d]);
        b += static_cast<std::size_t>(std::max<Index>(c, 0)) * block_stride_[d];
      }
      if (inside)
        total += cost(b);
    }
    return total;
  }
  static constexpr int ipow3() { return dim == 2 ? 9 : 27; }

  std::vector<Label>& labels_;
  std::array<std::size_t, dim> n_;
  const std::vector<Label>& meshed_;
  const BlockTable<dim>& table_;
  bool one_piece_;
  std::size_t n_blocks_ = 0;
  std::array<std::size_t, dim> block_stride_{}, point_stride_{};
};

} // namespace

template <int dim>
bool folded_block(unsigned int inside, unsigned int mask) {
  return block_table<dim>()(inside, mask) & 1u;
}

template <int dim>
bool split_block(unsigned int inside, unsigned int mask) {
  return block_table<dim>()(inside, mask) & 2u;
}

template <int dim>
ManifoldRepairStatistics
make_point_labels_manifold(std::vector<Label>& labels, const std::array<std::size_t, dim>& n,
                           const std::vector<Label>& meshed, bool one_piece) {
  Repair<dim> repair(labels, n, meshed, one_piece);
  return repair.run();
}

template bool folded_block<2>(unsigned int, unsigned int);
template bool folded_block<3>(unsigned int, unsigned int);
template bool split_block<2>(unsigned int, unsigned int);
template bool split_block<3>(unsigned int, unsigned int);
template ManifoldRepairStatistics make_point_labels_manifold<2>(std::vector<Label>&,
                                                                const std::array<std::size_t, 2>&,
                                                                const std::vector<Label>&, bool);
template ManifoldRepairStatistics make_point_labels_manifold<3>(std::vector<Label>&,
                                                                const std::array<std::size_t, 3>&,
                                                                const std::vector<Label>&, bool);

} // namespace labelmesh
