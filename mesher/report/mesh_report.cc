#include "mesher/report/mesh_report.h"

#include "mesher/report/json_text.h"
#include <cmath>
#include <iomanip>
#include <sstream>

namespace labelmesh {

namespace {

std::string quoted(const std::string& s) {
  return json_string(s);
}

std::string number(double x) {
  return json_number(x);
}

template <int dim>
double voxel_measure(const LabelVolume<dim>& v) {
  double m = 1;
  for (int d = 0; d < dim; ++d)
    m *= v.spacing[d];
  return m;
}

struct MeshCounts {
  std::size_t vertices = 0, cells = 0, boundary_facets = 0, interface_facets = 0;
  const char* cell_type = "";
  const char* plural = "";
};

template <int dim>
MeshCounts counts_of(const MeshReport<dim>& r) {
  MeshCounts c;
  const auto fill = [&](const auto& m) {
    c.vertices = m.n_vertices();
    c.cells = m.n_cells();
    c.boundary_facets = m.boundary_facets.size();
    c.interface_facets = m.interface_facets.size();
  };
  if (r.cube_mesh) {
    fill(*r.cube_mesh);
    c.cell_type = dim == 3 ? "hexahedron" : "quadrilateral";
    c.plural = dim == 3 ? "hexahedra" : "quadrilaterals";
  } else {
    fill(*r.mesh);
    c.cell_type = dim == 3 ? "tetrahedron" : "triangle";
    c.plural = dim == 3 ? "tetrahedra" : "triangles";
  }
  return c;
}

} // namespace

template <int dim>
std::string to_json(const MeshReport<dim>& r) {
  std::ostringstream o;
  o.imbue(std::locale::classic());
  const auto& v = *r.volume;
  o << "{\n  \"labelmesh_report\": 1,\n  \"input\": " << quoted(r.input)
    << ",\n  \"output\": " << quoted(r.output) << ",\n  \"dimension\": " << dim
    << ",\n  \"image\": {\"size\": [";
  for (int d = 0; d < dim; ++d)
    o << (d ? ", " : "") << v.size[d];
  o << "], \"spacing\": [";
  for (int d = 0; d < dim; ++d)
    o << (d ? ", " : "") << number(v.spacing[d]);
  o << "], \"origin\": [";
  for (int d = 0; d < dim; ++d)
    o << (d ? ", " : "") << number(v.origin[d]);
  o << "], \"soft_segmentation\": " << (v.has_fractions() ? "true" : "false") << "},\n";

  const auto& p = *r.parameters;
  o << "  \"parameters\": {\"size\": " << number(p.size)
    << ", \"mesh_background\": " << (p.mesh_background ? "true" : "false")
    << ", \"indicator_smoothing_passes\": " << p.indicator_smoothing_passes
    << ", \"smoothed_interface_positions\": " << (p.smoothed_interface_positions ? "true" : "false")
    << ", \"qef_truncation\": " << number(p.qef_truncation)
    << ", \"cell_margin\": " << number(p.cell_margin)
    << ", \"min_relative_volume\": " << number(p.min_relative_volume)
    << ", \"one_piece_blocks\": " << (p.one_piece_blocks ? "true" : "false")
    << ", \"threads\": " << p.threads << "},\n";

  const auto& b = r.build();
  o << "  \"octree\": {\"leaf_level\": " << b.leaf_level
    << ", \"leaf_size\": " << number(b.leaf_size) << ", \"leaf_grid_points\": " << b.n_leaf_points
    << ", \"material_change_edges\": " << b.n_material_change_edges
    << ", \"boundary_cells\": " << b.n_boundary_cells
    << ", \"minimizers_pulled_for_validity\": " << b.n_pulled_minimizers
    << ", \"minimizers_pulled_to_centre\": " << b.n_centred_minimizers
    << ", \"repair_rounds\": " << b.repair_rounds
    << ", \"points_relabelled_to_unfold\": " << b.n_relabelled_points
    << ", \"folded_blocks_left\": " << b.n_folded_blocks;
  if (!b.leaves_per_level.empty()) {
    // Adaptive octree: level 0 holds the finest leaves, of width leaf_size.
    o << ", \"adaptive\": true, \"finest_level_in_voxels\": " << b.finest_level
      << ", \"ghost_cells\": " << b.n_ghost_cells
      << ", \"components_refined\": " << b.n_components_refined
      << ", \"components_lost\": " << b.n_components_lost << ", \"leaves_per_level\": [";
    for (std::size_t l = 0; l < b.leaves_per_level.size(); ++l)
      o << (l ? ", " : "") << b.leaves_per_level[l];
    o << "], \"cells_built_per_level\": [";
    for (std::size_t l = 0; l < b.cells_per_level.size(); ++l)
      o << (l ? ", " : "") << b.cells_per_level[l];
    o << "]";
    if (const auto& m = b.volume_matching)
      o << ", \"volume_matching\": {\"rounds\": " << m->rounds
        << ", \"moved_vertices\": " << m->moved_vertices
        << ", \"largest_relative_volume_error_before\": " << number(m->largest_error_before)
        << ", \"largest_relative_volume_error_after\": " << number(m->largest_error_after)
        << ", \"largest_move_per_edge_length\": " << number(m->largest_relative_move) << "}";
    if (r.tet)
      o << ", \"cells_remeshed_around\": " << r.tet->cells_remeshed_around;
  }
  o << "},\n";

  const MeshCounts m = counts_of(r);
  o << "  \"mesh\": {\"vertices\": " << m.vertices << ", \"cells\": " << m.cells
    << ", \"cell_type\": \"" << m.cell_type << "\""
    << ", \"boundary_facets\": " << m.boundary_facets
    << ", \"interface_facets\": " << m.interface_facets
    << ", \"total_volume\": " << number(r.statistics().total_volume)
    << ", \"boundary_area\": " << number(r.statistics().boundary_area) << "},\n";

  const auto counts = count_voxels(v, r.parameters ? r.parameters->threads : 1u);
  const double voxel = voxel_measure(v);
  o << "  \"materials\": [";
  bool first = true;
  for (const auto& [label, s] : r.statistics().materials) {
    const auto it = counts.find(label);
    const std::size_t n = it == counts.end() ? 0 : it->second;
    o << (first ? "\n" : ",\n") << "    {\"label\": " << label << ", \"voxels\": " << n
      << ", \"voxel_volume\": " << number(double(n) * voxel) << ", \"cells\": " << s.cells
      << ", \"volume\": " << number(s.volume) << ", \"relative_volume_difference\": "
      << number(n ? s.volume / (double(n) * voxel) - 1 : NAN)
      << ", \"surface_area\": " << number(s.surface_area);
    if (r.tet)
      if (const auto p = r.tet->pieces.find(label); p != r.tet->pieces.end())
        o << ", \"pieces_in_image\": " << p->second.in_image
          << ", \"pieces_in_mesh\": " << p->second.in_mesh;
    o << "}";
    first = false;
  }
  o << "\n  ],\n  \"interfaces\": [";
  first = true;
  for (const auto& [pair, area] : r.statistics().interface_areas) {
    o << (first ? "\n" : ",\n") << "    {\"materials\": [" << pair.first << ", " << pair.second
      << "], \"area\": " << number(area) << "}";
    first = false;
  }
  o << "\n  ],\n  \"quality\": " << labelmesh::to_json(r.quality());
  if (r.conformity()) {
    const auto& c = *r.conformity();
    o << ",\n  \"conformity\": {\"ok\": " << (c.ok() ? "true" : "false")
      << ", \"non_positive_cells\": " << c.non_positive_cells
      << ", \"facets_shared_by_more_than_two_cells\": " << c.over_shared_facets
      << ", \"open_facets\": " << c.open_facets
      << ", \"interface_mismatches\": " << c.interface_mismatches
      << ", \"duplicate_vertices\": " << c.duplicate_vertices
      << ", \"interior_facets\": " << c.interior_facets
      << ", \"interface_facets\": " << c.interface_facets
      << ", \"boundary_facets\": " << c.boundary_facets << "}";
  }
  if (r.tet && r.tet->improvement)
    o << ",\n  \"improvement\": " << to_json(*r.tet->improvement);
  if (r.hex && r.hex->improvement)
    o << ",\n  \"hex_improvement\": " << r.hex->improvement->to_json();
  o << ",\n  \"phases\": [";
  first = true;
  double total = 0;
  if (r.phases)
    for (const auto& phase : r.phases->phases()) {
      o << (first ? "\n" : ",\n") << "    {\"name\": " << quoted(phase.name)
        << ", \"seconds\": " << number(phase.seconds)
        << ", \"cpu_seconds\": " << number(phase.cpu_seconds)
        << ", \"peak_memory_mib\": " << number(phase.peak_memory_mib) << "}";
      total += phase.seconds;
      first = false;
    }
  const double peak_bytes = peak_memory_mib() * 1024 * 1024;
  o << "\n  ],\n  \"total_seconds\": " << number(total)
    << ",\n  \"peak_memory_mib\": " << number(peak_memory_mib())
    << ",\n  \"peak_bytes_per_element\": " << number(peak_bytes / double(counts_of(r).cells))
    << ",\n  \"peak_bytes_per_voxel\": " << number(peak_bytes / double(r.volume->n_points()))
    << "\n}\n";
  return o.str();
}

template <int dim>
std::string to_text(const MeshReport<dim>& r) {
  std::ostringstream o;
  o.imbue(std::locale::classic());
  o << std::setprecision(4);
  const MeshCounts m = counts_of(r);
  o << m.cells << " " << m.plural << ", " << m.vertices << " vertices, "
    << r.statistics().materials.size() << " materials, leaf size " << r.build().leaf_size;
  if (const auto& levels = r.build().leaves_per_level; !levels.empty()) {
    o << " to " << r.build().leaf_size * double(std::size_t(1) << (levels.size() - 1))
      << " (leaves per level from the finest:";
    for (const auto n : levels)
      o << " " << n;
    o << "; elements built:";
    for (const auto n : r.build().cells_per_level)
      o << " " << n;
    o << ")";
  }
  o << "\n";
  if (const auto& m = r.build().volume_matching)
    o << "volume matching: largest volume difference " << 100 * m->largest_error_before
      << "% before, " << 100 * m->largest_error_after << "% after (interfaces moved by at most "
      << 100 * m->largest_relative_move << "% of their edge lengths)\n";
  if (r.tet && r.tet->cells_remeshed_around > 0)
    o << "meshed again with the finest leaves around " << r.tet->cells_remeshed_around
      << " elements the improvement left below the quality floors\n";
  if (r.tet && !r.tet->pieces.empty()) {
    std::size_t in_image = 0, in_mesh = 0;
    std::string short_labels;
    for (const auto& [label, p] : r.tet->pieces) {
      in_image += p.in_image;
      in_mesh += p.in_mesh;
      if (p.in_mesh < p.in_image && short_labels.size() < 60)
        short_labels += (short_labels.empty() ? "" : ", ") + std::to_string(label);
    }
    o << "label pieces kept: " << in_mesh << " of " << in_image;
    if (in_mesh < in_image)
      o << " (lost in labels " << short_labels << ": a finer size keeps them)";
    o << "\n";
  }
  for (const auto& f : r.quality().figures)
    if (f.name == "min_dihedral" || f.name == "min_angle" || f.name == "liu_joe" ||
        f.name == "mean_ratio" || f.name == "edge_ratio" ||
        (r.cube_mesh && (f.name == "scaled_jacobian" || f.name == "condition")))
      o << "  " << f.name << ": min " << f.min << ", 1st percentile " << f.p01 << ", max " << f.max
        << "\n";
  const auto counts = count_voxels(*r.volume, r.parameters ? r.parameters->threads : 1u);
  const double voxel = voxel_measure(*r.volume);
  double worst = 0;
  Label worst_label = 0;
  for (const auto& [label, s] : r.statistics().materials) {
    const auto it = counts.find(label);
    if (it == counts.end() || it->second <= 1000)
      continue;
    const double e = std::abs(s.volume / (double(it->second) * voxel) - 1);
    if (e >= worst) {
      worst = e;
      worst_label = label;
    }
  }
  o << "  largest volume difference to the voxels (regions over 1000 voxels): " << 100 * worst
    << "% (label " << worst_label << ")\n";
  if (r.conformity())
    o << "  conformity: " << (r.conformity()->ok() ? "ok" : "FAILED: " + r.conformity()->summary())
      << "\n";
  // The process's peak resident memory, libraries included.
  const double peak = peak_memory_mib();
  o << "  peak memory " << peak << " MiB: " << std::lround(peak * 1024 * 1024 / double(m.cells))
    << " bytes per element, " << std::lround(peak * 1024 * 1024 / double(r.volume->n_points()))
    << " per voxel\n";
  return o.str();
}

template struct MeshReport<2>;
template struct MeshReport<3>;
template std::string to_json<2>(const MeshReport<2>&);
template std::string to_json<3>(const MeshReport<3>&);
template std::string to_text<2>(const MeshReport<2>&);
template std::string to_text<3>(const MeshReport<3>&);

} // namespace labelmesh
