#include "mesher/improvement/tet/improve_in_slabs.h"

#include "mesher/elements/vertex_star.h"
#include "mesher/improvement/tet/improve_tet_mesh.h"
#include "mesher/improvement/tet/mesh_part.h"

#include <algorithm>
#include <chrono>
#include <limits>
#include <map>
#include <string>

namespace labelmesh {

namespace {
constexpr std::uint32_t none = std::numeric_limits<std::uint32_t>::max();
} // namespace

TetImprovementReport improve_tagged_part(TetMesh& mesh, std::vector<std::uint32_t>& tag,
                                         const std::uint32_t selected, const std::uint32_t new_tag,
                                         const TetImprovementParameters& parameters,
                                         const std::vector<char>* shared_elsewhere, PhaseLog* log,
                                         std::vector<std::uint32_t>* renumbered) {
  if (renumbered)
    renumbered->clear();
  std::vector<char> in_part(mesh.n_cells(), 0);
  std::size_t n_selected = 0;
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    n_selected += (in_part[c] = tag[c] == selected) != 0;
  if (n_selected == 0)
    return TetImprovementReport();
  if (n_selected == mesh.n_cells() && renumbered) {
    // All of it: what extract_part would copy is the mesh itself, and its rim. Every tag is
    // the selected one, so the tags need no memory while the improvement has its peak.
    std::vector<char>().swap(in_part);
    std::vector<std::uint32_t>().swap(tag);
    std::vector<char> frozen(mesh.n_vertices(), 0);
    if (shared_elsewhere)
      frozen = *shared_elsewhere;
    add_rim_facets(mesh);
    const TetImprovementPart options{&frozen, renumbered};
    TetImprovementReport report = improve_tet_mesh(mesh, parameters, log, &options);
    remove_rim_facets(mesh);
    tag.assign(mesh.n_cells(), new_tag);
    return report;
  }
  TetMeshPart part = extract_part(mesh, in_part);
  if (shared_elsewhere)
    for (std::size_t v = 0; v < part.whole_vertex.size(); ++v)
      part.frozen[v] |= (*shared_elsewhere)[part.whole_vertex[v]];
  std::vector<std::uint32_t> input_vertex;
  const TetImprovementPart options{&part.frozen, &input_vertex};
  TetImprovementReport report = improve_tet_mesh(part.mesh, parameters, log, &options);
  put_back(mesh, in_part, part, part.mesh, input_vertex, tag, new_tag);
  return report;
}

void mark_band_side(const TetMesh& mesh, const VertexStar& cells_of,
                    const std::vector<std::uint32_t>& tag, const std::uint32_t side,
                    const std::vector<char>& shared, const unsigned int rings,
                    const std::uint32_t cut, std::vector<std::uint32_t>& band_of) {
  std::vector<char> reached(shared);
  std::vector<std::uint32_t> frontier;
  for (std::uint32_t v = 0; v < shared.size(); ++v)
    if (shared[v])
      frontier.push_back(v);
  for (unsigned int ring = 0; ring < rings; ++ring) {
    std::vector<std::uint32_t> next;
    for (const auto v : frontier)
      for (auto c = cells_of.begin(v); c != cells_of.end(v); ++c) {
        if (tag[*c] != side || band_of[*c] == cut)
          continue;
        if (band_of[*c] != none)
          throw Error("slab " + std::to_string(side + 1) +
                      " is too thin for the bands at both its cuts; use fewer slabs");
        band_of[*c] = cut;
        for (const auto w : mesh.cells[*c])
          if (!reached[w]) {
            reached[w] = 1;
            next.push_back(w);
          }
      }
    frontier.swap(next);
  }
}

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
  using clock = std::chrono::steady_clock;
  const auto start = clock::now();
  const double cpu_start = process_cpu_seconds();
  SlabImprovementReport report;
  TetImprovementReport& whole = report.whole;
  whole.parameters = parameters;
  whole.vertices_before = mesh.n_vertices();
  const std::map<Label, double> input_volumes = material_volumes(mesh, nullptr, parameters.threads);
  if (log)
    log->begin("improvement: quality before");
  whole.before = measure_quality(mesh, nullptr, parameters, input_volumes, parameters.length_scale);

  // 1. The slabs.
  for (std::uint32_t s = 0; s < n_slabs; ++s) {
    if (log)
      log->note("slab " + std::to_string(s + 1) + " of " + std::to_string(n_slabs));
    report.slabs.push_back(improve_tagged_part(mesh, slab_of_cell, s, s, parameters, nullptr, log));
  }

  // 2. The bands, all found on the mesh of step 1; cut s's band is tagged n_slabs + s.
  std::vector<std::uint32_t> band_of(mesh.n_cells(), none);
  VertexStar cells_of;
  cells_of.build(mesh.n_vertices(), mesh.cells, {}, parameters.threads);
  for (std::uint32_t s = 0; s + 1 < n_slabs; ++s) {
    std::vector<char> lower(mesh.n_vertices(), 0), shared(mesh.n_vertices(), 0);
    for (std::size_t c = 0; c < mesh.n_cells(); ++c)
      if (slab_of_cell[c] == s)
        for (const auto v : mesh.cells[c])
          lower[v] = 1;
    for (std::size_t c = 0; c < mesh.n_cells(); ++c)
      if (slab_of_cell[c] == s + 1)
        for (const auto v : mesh.cells[c])
          shared[v] = lower[v];
    mark_band_side(mesh, cells_of, slab_of_cell, s, shared, band_rings, s, band_of);
    mark_band_side(mesh, cells_of, slab_of_cell, s + 1, shared, band_rings, s, band_of);
  }
  report.band_cells.assign(n_slabs > 0 ? n_slabs - 1 : 0, 0);
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    if (band_of[c] != none) {
      slab_of_cell[c] = n_slabs + band_of[c];
      ++report.band_cells[band_of[c]];
    }
  for (std::uint32_t s = 0; s + 1 < n_slabs; ++s) {
    if (log)
      log->note("band between slabs " + std::to_string(s + 1) + " and " + std::to_string(s + 2) +
                ": " + std::to_string(report.band_cells[s]) + " cells");
    report.bands.push_back(
        improve_tagged_part(mesh, slab_of_cell, n_slabs + s, s, parameters, nullptr, log));
  }
  remove_unused_vertices(mesh);

  // The whole mesh's report.
  const auto add_steps = [&whole](const std::vector<TetImprovementReport>& parts,
                                  const std::string& kind) {
    for (std::size_t i = 0; i < parts.size(); ++i) {
      for (TetImprovementStep step : parts[i].steps) {
        step.name = kind + " " + std::to_string(i + 1) + ": " + step.name;
        whole.steps.push_back(std::move(step));
      }
      whole.rounds = std::max(whole.rounds, parts[i].rounds);
      if (whole.length_scale == 0)
        whole.length_scale = parts[i].length_scale;
    }
  };
  add_steps(report.slabs, "slab");
  add_steps(report.bands, "band");
  for (const auto& slab : report.slabs)
    for (int k = 0; k < 4; ++k)
      whole.vertex_classes[k] += slab.vertex_classes[k];
  if (log)
    log->begin("improvement: report on the whole mesh");
  if (whole.length_scale == 0)
    whole.length_scale = parameters.length_scale;
  assess_improved_mesh(mesh, input_volumes, whole);
  whole.vertices_after = mesh.n_vertices();
  whole.seconds = std::chrono::duration<double>(clock::now() - start).count();
  whole.cpu_seconds = process_cpu_seconds() - cpu_start;
  if (log)
    log->end();
  return report;
}

} // namespace labelmesh
