#include "mesher/improvement/tet/improve_in_slabs.h"

#include "mesher/elements/vertex_star.h"
#include "mesher/improvement/tet/improve_tet_mesh.h"
#include "mesher/improvement/tet/mesh_part.h"

#include <limits>
#include <string>

namespace labelmesh {

SlabImprovementReport improve_in_slabs(TetMesh& mesh, std::vector<std::uint32_t>& slab_of_cell,
                                       const std::uint32_t n_slabs,
                                       const TetImprovementParameters& parameters,
                                       const unsigned int band_rings, PhaseLog* log) {
  if (slab_of_cell.size() != mesh.n_cells())
    throw Error("improve_in_slabs: one slab number per cell is needed");
  for (const auto s : slab_of_cell)
    if (s >= n_slabs)
      throw Error("improve_in_slabs: slab number " + std::to_string(s) + " of " +
                  std::to_string(n_slabs));
  SlabImprovementReport report;
  // One part: cut out, improved with its shared vertices frozen, put back with `tag`.
  const auto improve_part = [&](const std::uint32_t selected, const std::uint32_t tag) {
    std::vector<char> in_part(mesh.n_cells(), 0);
    bool any = false;
    for (std::size_t c = 0; c < mesh.n_cells(); ++c)
      any |= (in_part[c] = slab_of_cell[c] == selected) != 0;
    if (!any)
      return TetImprovementReport();
    TetMeshPart part = extract_part(mesh, in_part);
    std::vector<std::uint32_t> input_vertex;
    const TetImprovementPart options{&part.frozen, &input_vertex};
    TetImprovementReport r = improve_tet_mesh(part.mesh, parameters, log, &options);
    put_back(mesh, in_part, part, part.mesh, input_vertex, slab_of_cell, tag);
    return r;
  };

  // 1. The slabs.
  for (std::uint32_t s = 0; s < n_slabs; ++s) {
    if (log)
      log->note("slab " + std::to_string(s + 1) + " of " + std::to_string(n_slabs));
    report.slabs.push_back(improve_part(s, s));
  }

  // 2. The bands, all found on the mesh of step 1: cut s's band is tagged n_slabs + s.
  constexpr std::uint32_t none = std::numeric_limits<std::uint32_t>::max();
  VertexStar cells_of;
  cells_of.build(mesh.n_vertices(), mesh.cells, {}, parameters.threads);
  std::vector<std::uint32_t> band_of(mesh.n_cells(), none);
  std::vector<char> reached(mesh.n_vertices(), 0);
  report.band_cells.assign(n_slabs > 0 ? n_slabs - 1 : 0, 0);
  for (std::uint32_t s = 0; s + 1 < n_slabs; ++s) {
    std::vector<std::uint32_t> shared;
    for (std::uint32_t v = 0; v < mesh.n_vertices(); ++v) {
      bool lower = false, upper = false;
      for (auto c = cells_of.begin(v); c != cells_of.end(v); ++c) {
        lower |= slab_of_cell[*c] == s;
        upper |= slab_of_cell[*c] == s + 1;
      }
      if (lower && upper)
        shared.push_back(v);
    }
    for (const std::uint32_t side : {s, s + 1}) {
      std::vector<std::uint32_t> frontier = shared, visited = shared;
      for (const auto v : shared)
        reached[v] = 1;
      for (unsigned int ring = 0; ring < band_rings; ++ring) {
        std::vector<std::uint32_t> next;
        for (const auto v : frontier)
          for (auto c = cells_of.begin(v); c != cells_of.end(v); ++c) {
            if (slab_of_cell[*c] != side || band_of[*c] == s)
              continue;
            if (band_of[*c] != none)
              throw Error("slab " + std::to_string(side + 1) +
                          " is too thin for the bands at both its cuts; use fewer slabs");
            band_of[*c] = s;
            ++report.band_cells[s];
            for (const auto w : mesh.cells[*c])
              if (!reached[w]) {
                reached[w] = 1;
                next.push_back(w);
                visited.push_back(w);
              }
          }
        frontier.swap(next);
      }
      for (const auto v : visited)
        reached[v] = 0;
    }
  }
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    if (band_of[c] != none)
      slab_of_cell[c] = n_slabs + band_of[c];

  for (std::uint32_t s = 0; s + 1 < n_slabs; ++s) {
    if (log)
      log->note("band between slabs " + std::to_string(s + 1) + " and " + std::to_string(s + 2) +
                ": " + std::to_string(report.band_cells[s]) + " cells");
    report.bands.push_back(improve_part(n_slabs + s, s));
  }
  remove_unused_vertices(mesh);
  return report;
}

} // namespace labelmesh
