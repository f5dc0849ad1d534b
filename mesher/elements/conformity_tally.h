// What the conformity checks of simplex meshes (conformity.cc) and of quad / hex meshes
// (hex_conformity.cc) share: the counts of one facet from the cells that have it and the listed
// boundary and interface facets with its vertices, the listed facets no cell has, and the unused
// and duplicate vertices. The two differ in how they find the cells of a facet (sorted vertex
// sets there, cyclic order here) and in what a facet's direction is: they pass that in.
#pragma once

#include "mesher/core/parallel.h"
#include "mesher/elements/conformity.h"

#include <algorithm>
#include <array>
#include <vector>

namespace labelmesh {

// Mesh: SimplexMesh<dim> or CubeMesh<dim>. Facet entries (of cells and of listed facets) have
// .item, the cell or listed facet, and forward(entry) tells whether that facet runs in the
// direction of its canonical form.
template <int dim, class Mesh, class Forward>
class ConformityTally {
public:
  // same_side_counts: two cells on the same side of a shared facet are an interface mismatch.
  ConformityTally(const Mesh& mesh, ConformityReport& report, Forward forward,
                  bool same_side_counts)
      : mesh_(mesh), report_(report), forward_(forward), same_side_counts_(same_side_counts),
        boundary_matched_(mesh.boundary_facets.size(), 0),
        interface_matched_(mesh.interface_facets.size(), 0) {}

  // The entries [e, end) of the cells that have one facet; find_boundary() and find_interface()
  // return the listed boundary and interface facets with its vertices as [lo, hi). The facet
  // counts go to `counts` (the report, or one thread's share of it: facets added from several
  // threads at once must be distinct).
  template <class Iterator, class FindBoundary, class FindInterface>
  void add(Iterator e, Iterator end, const FindBoundary& find_boundary,
           const FindInterface& find_interface, ConformityReport& counts) {
    const auto n = end - e;
    if (n > 2)
      ++counts.over_shared_facets;
    else if (n == 1) {
      ++counts.boundary_facets;
      const auto [lo, hi] = find_boundary();
      if (lo == hi)
        ++counts.open_facets;
      else {
        for (auto b = lo; b != hi; ++b)
          boundary_matched_[b->item] = 1;
        if (hi - lo > 1)
          ++counts.unmatched_boundary_facets;
        if (forward_(*lo) != forward_(*e))
          ++counts.misoriented_boundary_facets;
      }
    } else {
      const auto& other = *(e + 1);
      const Label a = mesh_.materials[e->item], b = mesh_.materials[other.item];
      const auto [lo, hi] = find_interface();
      if (same_side_counts_ && forward_(*e) == forward_(other))
        ++counts.interface_mismatches; // two cells on the same side of the facet
      if (a == b) {
        ++counts.interior_facets;
        if (lo != hi)
          ++counts.interface_mismatches;
      } else {
        ++counts.interface_facets;
        bool good = hi - lo == 1;
        if (good) {
          interface_matched_[lo->item] = 1;
          const auto& pair = mesh_.interface_materials[lo->item];
          // Listed facets point from the smaller label into the larger one: outward of the
          // smaller label's cell.
          const auto& from = a < b ? *e : other;
          good = pair[0] == std::min(a, b) && pair[1] == std::max(a, b) &&
                 forward_(*lo) == forward_(from);
        }
        if (!good)
          ++counts.interface_mismatches;
      }
    }
  }

  // Once every facet is added: the listed facets no cell has, and the vertices no cell uses or
  // that share their position with another.
  void finish(const unsigned int threads) {
    for (const char m : boundary_matched_)
      if (!m)
        ++report_.unmatched_boundary_facets;
    for (const char m : interface_matched_)
      if (!m)
        ++report_.interface_mismatches;

    const std::size_t n = mesh_.n_vertices();
    std::vector<char> used(n, 0);
    parallel_for_chunks(mesh_.n_cells(), threads,
                        [&](const std::size_t begin, const std::size_t end, unsigned int) {
                          for (std::size_t c = begin; c < end; ++c)
                            for (const auto v : mesh_.cells[c])
                              store_mark(used[v], char(1));
                        });
    report_.unused_vertices += std::size_t(std::count(used.begin(), used.end(), char(0)));
    std::vector<std::array<double, dim>> positions(n);
    parallel_for_chunks(n, threads, [&](const std::size_t begin, const std::size_t end, unsigned) {
      for (std::size_t v = begin; v < end; ++v)
        for (int d = 0; d < dim; ++d)
          positions[v][d] = mesh_.vertices[v][d];
    });
    sort_on_threads(positions, threads);
    for (std::size_t v = 1; v < n; ++v)
      if (positions[v] == positions[v - 1])
        ++report_.duplicate_vertices;
  }

private:
  const Mesh& mesh_;
  ConformityReport& report_;
  Forward forward_;
  bool same_side_counts_;
  std::vector<char> boundary_matched_, interface_matched_;
};

} // namespace labelmesh
