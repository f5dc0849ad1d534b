#include "mesher/improvement/tet/edge_contraction.h"

#include "mesher/core/parallel.h"

#include "mesher/improvement/tet/measures.h"

#include <algorithm>
#include <limits>
#include <tuple>

namespace labelmesh::tet {

namespace {

constexpr std::uint32_t ghost = std::numeric_limits<std::uint32_t>::max();
// New cells must keep at least this mean ratio (flat ones are refused outright) ...
constexpr double flat_quality = 1e-3;
// ... and the neighbourhood's worst mean ratio may only drop to min(before, this).
constexpr double acceptable_quality = 0.2;

using Edge = std::pair<std::uint32_t, std::uint32_t>;

Edge make_edge(const std::uint32_t x, const std::uint32_t y) {
  return x < y ? Edge(x, y) : Edge(y, x);
}

template <typename T>
void sort_unique(std::vector<T>& v) {
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
}

// Elements of sorted a that are also in sorted b.
template <typename T>
std::vector<T> common(const std::vector<T>& a, const std::vector<T>& b) {
  std::vector<T> out;
  std::set_intersection(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(out));
  return out;
}

// The link of v in the tet complex closed by a ghost vertex over the boundary facets.
void volume_link(const ImprovementMesh& m, const std::uint32_t v, std::vector<std::uint32_t>& vs,
                 std::vector<Edge>& es) {
  vs.clear();
  es.clear();
  for (auto c = m.cells_of.begin(v); c != m.cells_of.end(v); ++c) {
    if (!m.cell_alive[*c])
      continue;
    std::array<std::uint32_t, 3> o;
    int j = 0;
    for (const auto w : m.mesh.cells[*c])
      if (w != v)
        o[j++] = w;
    vs.insert(vs.end(), o.begin(), o.end());
    es.push_back(make_edge(o[0], o[1]));
    es.push_back(make_edge(o[0], o[2]));
    es.push_back(make_edge(o[1], o[2]));
  }
  for (auto f = m.facets_of.begin(v); f != m.facets_of.end(v); ++f) {
    if (!m.facet_alive[*f] || !m.key_is_boundary(m.facet_key[*f]))
      continue;
    vs.push_back(ghost);
    for (const auto w : m.facets[*f])
      if (w != v)
        es.push_back(make_edge(w, ghost));
  }
  sort_unique(vs);
  sort_unique(es);
}

// The link of v in the complex of feature facets.
void feature_link(const ImprovementMesh& m, const std::uint32_t v, std::vector<std::uint32_t>& vs,
                  std::vector<Edge>& es) {
  vs.clear();
  es.clear();
  for (auto f = m.facets_of.begin(v); f != m.facets_of.end(v); ++f) {
    if (!m.facet_alive[*f])
      continue;
    std::array<std::uint32_t, 2> o;
    int j = 0;
    for (const auto w : m.facets[*f])
      if (w != v)
        o[j++] = w;
    vs.push_back(o[0]);
    vs.push_back(o[1]);
    es.push_back(make_edge(o[0], o[1]));
  }
  sort_unique(vs);
  sort_unique(es);
}

bool in_sorted(const std::vector<std::uint32_t>& v, const std::uint32_t x) {
  return std::binary_search(v.begin(), v.end(), x);
}

bool topology_allows(const ImprovementMesh& m, const std::uint32_t a, const std::uint32_t b,
                     std::vector<std::uint32_t>& common_neighbours) {
  std::vector<std::uint32_t> va, vb, vab;
  std::vector<Edge> ea, eb, eab;
  // Tet complex.
  volume_link(m, a, va, ea);
  volume_link(m, b, vb, eb);
  for (auto c = m.cells_of.begin(a); c != m.cells_of.end(a); ++c) {
    if (!m.cell_alive[*c] || !m.contains(*c, b))
      continue;
    std::array<std::uint32_t, 2> o;
    int j = 0;
    for (const auto w : m.mesh.cells[*c])
      if (w != a && w != b)
        o[j++] = w;
    vab.push_back(o[0]);
    vab.push_back(o[1]);
    eab.push_back(make_edge(o[0], o[1]));
  }
  for (auto f = m.facets_of.begin(a); f != m.facets_of.end(a); ++f) {
    if (!m.facet_alive[*f] || !m.key_is_boundary(m.facet_key[*f]))
      continue;
    const auto& t = m.facets[*f];
    if (t[0] != b && t[1] != b && t[2] != b)
      continue;
    vab.push_back(ghost);
    for (const auto w : t)
      if (w != a && w != b)
        eab.push_back(make_edge(w, ghost));
  }
  sort_unique(vab);
  sort_unique(eab);
  bool ok = true;
  for (const auto w : common(va, vb)) {
    if (w != ghost)
      common_neighbours.push_back(w);
    if (!in_sorted(vab, w))
      ok = false;
  }
  for (const auto& e : common(ea, eb))
    if (!std::binary_search(eab.begin(), eab.end(), e))
      ok = false;
  if (!ok)
    return false;

  // Complex of feature facets: the link of ab has no edges.
  if (m.facets_of.size(a) > 0) {
    feature_link(m, a, va, ea);
    feature_link(m, b, vb, eb);
    vab.clear();
    for (auto f = m.facets_of.begin(a); f != m.facets_of.end(a); ++f) {
      if (!m.facet_alive[*f])
        continue;
      const auto& t = m.facets[*f];
      if (t[0] == b || t[1] == b || t[2] == b)
        for (const auto w : t)
          if (w != a && w != b)
            vab.push_back(w);
    }
    sort_unique(vab);
    for (const auto w : common(va, vb))
      if (!in_sorted(vab, w))
        ok = false;
    if (!common(ea, eb).empty())
      ok = false;
    if (!ok)
      return false;
  }

  // Feature curves: a and b may not share a curve neighbour.
  for (auto p = m.curve_begin(a); p != m.curve_end(a); ++p)
    if (*p != b && std::find(m.curve_begin(b), m.curve_end(b), *p) != m.curve_end(b))
      return false;
  return true;
}

// Whether contracting ab would kill the last facet of a key or the last cell of a material.
bool vanishing_feature(const ImprovementMesh& m, const std::uint32_t a, const std::uint32_t b) {
  std::vector<std::pair<std::uint32_t, std::size_t>> keys;
  for (auto f = m.facets_of.begin(a); f != m.facets_of.end(a); ++f) {
    const auto& t = m.facets[*f];
    if (m.facet_alive[*f] && (t[0] == b || t[1] == b || t[2] == b))
      keys.emplace_back(m.facet_key[*f], 1);
  }
  std::sort(keys.begin(), keys.end());
  for (std::size_t i = 0; i < keys.size();) {
    std::size_t j = i;
    while (j < keys.size() && keys[j].first == keys[i].first)
      ++j;
    if (j - i >= m.facets_per_key[keys[i].first])
      return true;
    i = j;
  }
  std::vector<Label> materials;
  for (auto c = m.cells_of.begin(a); c != m.cells_of.end(a); ++c)
    if (m.cell_alive[*c] && m.contains(*c, b))
      materials.push_back(m.mesh.materials[*c]);
  std::sort(materials.begin(), materials.end());
  for (std::size_t i = 0; i < materials.size();) {
    std::size_t j = i;
    while (j < materials.size() && materials[j] == materials[i])
      ++j;
    if (j - i >= m.cells_per_material.at(materials[i]))
      return true;
    i = j;
  }
  return false;
}

} // namespace

const char* to_string(const ContractionRefusal refusal) {
  switch (refusal) {
  case ContractionRefusal::none:
    return "allowed";
  case ContractionRefusal::corner:
    return "end is a corner";
  case ContractionRefusal::leaves_box_face:
    return "would leave a box face";
  case ContractionRefusal::not_along_feature:
    return "not along the end's surface or curve";
  case ContractionRefusal::too_far:
    return "would move an interface too far";
  case ContractionRefusal::topology:
    return "link condition fails";
  case ContractionRefusal::feature_vanishes:
    return "an interface or material would vanish";
  case ContractionRefusal::inverts:
    return "would invert or flatten a tet";
  case ContractionRefusal::no_improvement:
    return "would not improve the neighbourhood";
  }
  return "";
}

ContractionCheck check_contraction(const ImprovementMesh& m, const std::uint32_t a,
                                   const std::uint32_t b, const ContractionGoal goal,
                                   const TetImprovementParameters& targets) {
  ContractionCheck check;
  const auto refuse = [&](const ContractionRefusal r) {
    check.refusal = r;
    return check;
  };
  if (m.is_frozen(a))
    return refuse(ContractionRefusal::corner);
  if (m.dimension[a] == corner &&
      (m.dimension[b] != corner ||
       std::find(m.curve_begin(a), m.curve_end(a), b) == m.curve_end(a)))
    return refuse(ContractionRefusal::corner);
  if ((m.box_faces[a] & ~m.box_faces[b]) != 0)
    return refuse(ContractionRefusal::leaves_box_face);
  if (m.dimension[a] == surface) {
    int shared = 0;
    for (auto f = m.facets_of.begin(a); f != m.facets_of.end(a); ++f) {
      const auto& t = m.facets[*f];
      shared += m.facet_alive[*f] && (t[0] == b || t[1] == b || t[2] == b);
    }
    if (shared != 2)
      return refuse(ContractionRefusal::not_along_feature);
  } else if (m.dimension[a] == curve) {
    if (std::find(m.curve_begin(a), m.curve_end(a), b) == m.curve_end(a))
      return refuse(ContractionRefusal::not_along_feature);
  }
  if (!m.within_feature_cap(a, m.mesh.vertices[b], targets.max_feature_displacement))
    return refuse(ContractionRefusal::too_far);
  if (!topology_allows(m, a, b, check.common_neighbours)) {
    sort_unique(check.common_neighbours);
    return refuse(ContractionRefusal::topology);
  }
  if (vanishing_feature(m, a, b))
    return refuse(ContractionRefusal::feature_vanishes);

  // Geometry: the cells of a without b, with a moved to b.
  const auto& x = m.mesh.vertices;
  double old_min = std::numeric_limits<double>::infinity(), new_min = old_min;
  double old_min_dihedral = old_min, new_min_dihedral = old_min;
  // For slivers: the worst of dihedral angle and Liu-Joe ratio, each relative to its target.
  const auto score = [&](const double dihedral, const double liu_joe) {
    return std::min(dihedral / targets.target_min_dihedral, liu_joe / targets.target_min_liu_joe);
  };
  double old_score = old_min, new_score = old_min;
  double old_max_ratio = 0, new_max_ratio = 0;
  for (auto c = m.cells_of.begin(a); c != m.cells_of.end(a); ++c) {
    if (!m.cell_alive[*c])
      continue;
    const auto& t = m.mesh.cells[*c];
    old_min = std::min(old_min, mean_ratio(x[t[0]], x[t[1]], x[t[2]], x[t[3]]));
    old_max_ratio = std::max(old_max_ratio, edge_ratio(x[t[0]], x[t[1]], x[t[2]], x[t[3]]));
    if (goal == ContractionGoal::shape) {
      const auto shape = tet_shape(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
      old_min_dihedral = std::min(old_min_dihedral, shape.min_dihedral);
      old_score = std::min(old_score, score(shape.min_dihedral, shape.liu_joe));
    }
    if (m.contains(*c, b))
      continue;
    std::array<Point<3>, 4> p;
    for (int k = 0; k < 4; ++k)
      p[k] = t[k] == a ? x[b] : x[t[k]];
    const double q = mean_ratio(p[0], p[1], p[2], p[3]);
    if (!(q > flat_quality))
      return refuse(ContractionRefusal::inverts);
    new_min = std::min(new_min, q);
    new_max_ratio = std::max(new_max_ratio, edge_ratio(p[0], p[1], p[2], p[3]));
    const double dihedral = min_dihedral(p[0], p[1], p[2], p[3]);
    new_min_dihedral = std::min(new_min_dihedral, dihedral);
    new_score = std::min(new_score, score(dihedral, q));
  }
  check.new_min_quality = new_min;
  check.new_min_dihedral = new_min_dihedral;
  if (goal == ContractionGoal::edge_ratio && !(new_max_ratio < old_max_ratio))
    return refuse(ContractionRefusal::no_improvement);
  if (goal == ContractionGoal::shape)
    return new_score > old_score + 0.01 &&
                   new_max_ratio <= std::max(old_max_ratio, targets.edge_ratio_threshold)
               ? check
               : refuse(ContractionRefusal::no_improvement);
  if (new_min < std::min(old_min, acceptable_quality))
    return refuse(ContractionRefusal::no_improvement);
  return check;
}

void contract(ImprovementMesh& m, const std::uint32_t a, const std::uint32_t b) {
  // To first order the interfaces around a move as if a moved to b.
  m.record_move(a, m.mesh.vertices[b] - m.mesh.vertices[a]);
  for (auto c = m.cells_of.begin(a); c != m.cells_of.end(a); ++c) {
    if (!m.cell_alive[*c])
      continue;
    auto& t = m.mesh.cells[*c];
    for (const auto w : t)
      m.dirty[w] = 1;
    if (m.contains(*c, b)) {
      m.cell_alive[*c] = 0;
      --m.cells_per_material[m.mesh.materials[*c]];
    } else {
      std::replace(t.begin(), t.end(), a, b);
      m.refresh_cell(*c);
    }
  }
  for (auto f = m.facets_of.begin(a); f != m.facets_of.end(a); ++f) {
    if (!m.facet_alive[*f])
      continue;
    auto& t = m.facets[*f];
    if (t[0] == b || t[1] == b || t[2] == b) {
      m.facet_alive[*f] = 0;
      --m.facets_per_key[m.facet_key[*f]];
    } else
      std::replace(t.begin(), t.end(), a, b);
  }
  m.vertex_alive[a] = 0;
  m.dirty[a] = m.dirty[b] = 1;
}

namespace {

bool clean_cell(const ImprovementMesh& m, const std::uint32_t c) {
  for (const auto v : m.mesh.cells[c])
    if (m.dirty[v])
      return false;
  return true;
}

} // namespace

bool remove_embedded_vertex(ImprovementMesh& m, const std::uint32_t p,
                            const TetImprovementParameters& parameters) {
  if (m.dirty[p] || !m.vertex_alive[p] || m.cells_of.size(p) > 8)
    return false;
  std::vector<std::uint32_t> neighbours;
  for (auto c = m.cells_of.begin(p); c != m.cells_of.end(p); ++c)
    if (m.cell_alive[*c])
      for (const auto w : m.mesh.cells[*c])
        if (w != p)
          neighbours.push_back(w);
  sort_unique(neighbours);
  double best = -1;
  std::uint32_t target = ghost;
  for (const auto w : neighbours) {
    if (m.dirty[w])
      continue;
    const auto check = check_contraction(m, p, w, ContractionGoal::validity, parameters);
    if (check.refusal == ContractionRefusal::none && check.new_min_quality > best) {
      best = check.new_min_quality;
      target = w;
    }
  }
  if (target == ghost)
    return false;
  contract(m, p, target);
  return true;
}

EdgeContractionStatistics
contract_edges(ImprovementMesh& m, const TetImprovementParameters& parameters, const bool slivers) {
  EdgeContractionStatistics statistics;
  const auto& x = m.mesh.vertices;
  const double threshold = parameters.edge_ratio_threshold;
  bool stale = false; // stars and classes behind the last changes
  for (unsigned int round = 0; round < parameters.max_contraction_rounds; ++round) {
    if (stale) {
      m.rebuild();
      stale = false;
    }
    // Needles worst first, then slivers and caps worst first (ties by number); found in cell
    // ranges on all threads.
    using Candidate = std::tuple<int, double, std::uint32_t>;
    std::vector<std::vector<Candidate>> found(std::max(1u, m.threads));
    parallel_for_chunks(
        m.mesh.n_cells(), m.threads, [&](std::size_t begin, std::size_t end, unsigned int thread) {
          for (std::size_t c = begin; c < end; ++c) {
            if (!m.cell_alive[c])
              continue;
            const auto& t = m.mesh.cells[c];
            const double ratio = edge_ratio(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
            const auto cell = static_cast<std::uint32_t>(c);
            if (ratio > threshold)
              found[thread].emplace_back(0, -ratio, cell);
            else if (slivers && (m.cached_dihedral[c] < parameters.target_min_dihedral ||
                                 m.cached_liu_joe[c] < parameters.target_min_liu_joe))
              found[thread].emplace_back(1, m.cached_dihedral[c], cell);
          }
        });
    std::vector<Candidate> bad;
    for (const auto& f : found)
      bad.insert(bad.end(), f.begin(), f.end());
    if (bad.empty())
      break;
    std::sort(bad.begin(), bad.end());
    ++statistics.rounds;
    std::size_t changes = 0;
    for (const auto& [kind, figure, c] : bad) {
      if (!m.cell_alive[c] || !clean_cell(m, c))
        continue;
      const auto& t = m.mesh.cells[c];
      const ContractionGoal goal = kind == 0 ? ContractionGoal::edge_ratio : ContractionGoal::shape;
      // Edges by length, shortest first: the three shortest for a needle, all for a sliver.
      std::array<std::pair<double, Edge>, 6> edges;
      int e = 0;
      for (int i = 0; i < 4; ++i)
        for (int j = i + 1; j < 4; ++j)
          edges[e++] = {(x[t[i]] - x[t[j]]).squaredNorm(), Edge(t[i], t[j])};
      std::sort(edges.begin(), edges.end());
      double best = -1;
      Edge chosen(ghost, ghost);
      std::vector<std::uint32_t> blocking;
      for (int k = 0; k < (kind == 0 ? 3 : 6) && (kind == 1 || chosen.first == ghost); ++k) {
        const auto [u, v] = edges[k].second;
        for (const auto& [from, to] : {Edge(u, v), Edge(v, u)}) {
          const auto check = check_contraction(m, from, to, goal, parameters);
          const double score = kind == 0 ? check.new_min_quality : check.new_min_dihedral;
          if (check.refusal == ContractionRefusal::none && score > best) {
            best = score;
            chosen = {from, to};
          }
          if (check.refusal == ContractionRefusal::topology)
            blocking.insert(blocking.end(), check.common_neighbours.begin(),
                            check.common_neighbours.end());
        }
      }
      if (chosen.first != ghost) {
        contract(m, chosen.first, chosen.second);
        ++statistics.contractions;
        ++changes;
        continue;
      }
      // The link condition failed: perhaps because of an embedded vertex; remove it, and try
      // this element again in the next round.
      sort_unique(blocking);
      for (const auto p : blocking)
        if (remove_embedded_vertex(m, p, parameters)) {
          ++statistics.embedded_vertices_removed;
          ++changes;
          break;
        }
    }
    stale = changes > 0;
    if (changes == 0)
      break;
  }
  if (stale)
    m.rebuild();
  return statistics;
}

} // namespace labelmesh::tet
