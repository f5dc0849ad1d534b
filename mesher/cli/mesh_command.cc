#include "mesher/cli/mesh_command.h"

#include "mesher/cli/distinct_files.h"
#include "mesher/cli/meshing_memory.h"
#include "mesher/cli/run_options.h"
#include "mesher/cli/run_outputs.h"
#include "mesher/output/atomic_file.h"
#include "mesher/output/surface_writer.h"
#include "mesher/output/write_mesh.h"
#include "mesher/pipeline/make_hex_mesh.h"
#include "mesher/pipeline/make_tet_mesh.h"
#include "mesher/quality/hex_quality.h"
#include "mesher/report/cross_section.h"
#include "mesher/report/huge_page_heap.h"
#include "mesher/report/memory_budget.h"
#include "mesher/report/mesh_report.h"
#include "mesher/report/watchdog.h"

#include <algorithm>
#include <cstdint>
#include <iostream>
#include <sstream>

namespace labelmesh {

namespace {

std::string with_suffix(const std::string& report, const std::string& suffix) {
  const std::string extension = file_extension(report);
  return report.substr(0, report.size() - extension.size()) + suffix;
}
std::string svg_name(const std::string& report) {
  return with_suffix(report, ".svg");
}
std::string section_name(const std::string& report) {
  return with_suffix(report, "-section.svg");
}

// What differs between the two pipelines, for run() below.
template <int dim>
struct SimplexPipeline {
  static constexpr bool cubes = false;
  static TetMeshResult<dim> make(const LabelVolume<dim>& volume, const RunOptions& o,
                                 PhaseLog& log) {
    return make_simplex_mesh<dim>(volume, {o.mesh, o.improve, o.improvement, o.check}, &log);
  }
  static void set(MeshReport<dim>& report, const TetMeshResult<dim>& result) {
    report.mesh = &result.mesh;
    report.tet = &result.report;
  }
  static const SimplexMesh<dim>& surfaces(const SimplexMesh<dim>& mesh) { return mesh; }
  static void write_pictures(const TetMeshResult<dim>& result, const std::string& report,
                             OutputFiles& outputs, unsigned int threads) {
    write_histogram_svg(result.report.quality, svg_name(report));
    outputs.written(svg_name(report));
    write_cross_section_svg(result.mesh, section_name(report), 2, threads);
    outputs.written(section_name(report));
  }
  static std::string improvement_text(const TetMeshReport& report) {
    return report.improvement ? to_text(*report.improvement) : "";
  }
};

template <int dim>
struct CubePipeline {
  static constexpr bool cubes = true;
  static HexMeshResult<dim> make(const LabelVolume<dim>& volume, const RunOptions& o,
                                 PhaseLog& log) {
    return make_cube_mesh<dim>(volume, {o.mesh, o.improve, o.hex, o.check}, &log);
  }
  static void set(MeshReport<dim>& report, const HexMeshResult<dim>& result) {
    report.cube_mesh = &result.mesh;
    report.hex = &result.report;
  }
  // The interface quads as triangles (segments in 2D).
  static SimplexMesh<dim> surfaces(const CubeMesh<dim>& mesh) {
    SimplexMesh<dim> surfaces;
    surfaces.vertices = mesh.vertices;
    for (std::size_t f = 0; f < mesh.interface_facets.size(); ++f) {
      const auto& q = mesh.interface_facets[f];
      if constexpr (dim == 3) {
        surfaces.interface_facets.push_back({q[0], q[1], q[2]});
        surfaces.interface_facets.push_back({q[0], q[2], q[3]});
        surfaces.interface_materials.push_back(mesh.interface_materials[f]);
        surfaces.interface_materials.push_back(mesh.interface_materials[f]);
      } else {
        surfaces.interface_facets.push_back({q[0], q[1]});
        surfaces.interface_materials.push_back(mesh.interface_materials[f]);
      }
    }
    return surfaces;
  }
  static void write_pictures(const HexMeshResult<dim>& result, const std::string& report,
                             OutputFiles& outputs, unsigned int) {
    write_cube_histogram_svg(result.report.quality, svg_name(report));
    outputs.written(svg_name(report));
  }
  static std::string improvement_text(const HexMeshReport& report) {
    return report.improvement ? "hex improvement (time, quality after each step):\n" +
                                    report.improvement->to_text()
                              : "";
  }
};

// One run of either pipeline: read, check memory, mesh, write, report.
template <int dim, class Pipeline>
int run(const RunOptions& o) {
  PhaseLog log(!o.quiet);
  const Watchdog watchdog(log, o.time_limit);
  log.begin("read");
  const ReadOptions read = with_early_memory_check<dim>(o.read, o.mesh, Pipeline::cubes);
  const LabelVolume<dim> volume =
      o.fraction_files.empty() && o.fraction_labels.empty()
          ? read_label_volume<dim>(o.input, read)
          : read_fraction_volume<dim>(o.fraction_files.empty() ? std::vector<std::string>{o.input}
                                                               : o.fraction_files,
                                      o.fraction_labels, read);
  std::ostringstream size;
  for (int d = 0; d < dim; ++d)
    size << (d ? " x " : "") << volume.size[d];
  log.note("image " + size.str() + " voxels");
  // The heap the run is expected to fill, on huge pages (huge_page_heap.h): fewer page faults.
  // At most half of what is available, so that a tight address-space limit keeps room for the
  // rest (threads, files).
  const std::uint64_t expected = check_meshing_memory(volume, o.mesh, Pipeline::cubes);
  reserve_huge_page_heap(std::min(expected, available_memory_bytes() / 2));

  const auto result = Pipeline::make(volume, o, log);

  log.begin("write");
  OutputFiles outputs;
  write_mesh(result.mesh, o.output);
  outputs.written(o.output);
  if (!o.interfaces.empty())
    write_interfaces(Pipeline::surfaces(result.mesh), o.interfaces, outputs);
  log.end();

  MeshReport<dim> report;
  report.input = o.input.empty() ? o.fraction_files.front() : o.input;
  report.output = o.output;
  report.volume = &volume;
  report.parameters = &o.mesh;
  report.phases = &log;
  Pipeline::set(report, result);
  if (!o.report.empty()) {
    log.begin("pictures"); // the report's own writing is the one step it cannot time
    Pipeline::write_pictures(result, o.report, outputs, o.mesh.threads);
    log.end();
    AtomicFile file(o.report);
    file.stream() << to_json(report);
    file.commit();
  }
  outputs.keep();
  if (!o.quiet)
    std::cout << to_text(report) << Pipeline::improvement_text(result.report);
  return 0;
}

int image_dimension_of(const RunOptions& o) {
  return image_dimension(o.fraction_files.empty() ? o.input : o.fraction_files.front());
}

// Inputs, outputs and their pictures: no output may destroy an input or another output, and
// each must be writable before any work is done.
void check_run_files(const RunOptions& o) {
  RunFiles files;
  for (const std::string& image :
       o.fraction_files.empty() ? std::vector<std::string>{o.input} : o.fraction_files)
    for (const std::string& f : image_file_set(image))
      files.inputs.push_back(f);
  files.inputs.insert(files.inputs.end(), o.parameter_files.begin(), o.parameter_files.end());
  if (!o.mesh.adaptivity.size_field_file.empty())
    files.inputs.push_back(o.mesh.adaptivity.size_field_file);
  files.outputs.push_back(o.output);
  if (!o.report.empty()) {
    files.outputs.push_back(o.report);
    files.outputs.push_back(svg_name(o.report));
    files.outputs.push_back(section_name(o.report));
  }
  files.interface_pattern = o.interfaces;
  check_distinct_files(files);

  check_writable(o.output);
  check_writable(o.report);
  if (!o.report.empty()) {
    check_writable(svg_name(o.report));
    check_writable(section_name(o.report));
  }
  if (!o.interfaces.empty()) {
    const std::string extension = file_extension(o.interfaces);
    const bool known = image_dimension_of(o) == 2 ? extension == ".vtu" || extension == ".obj"
                                                  : is_supported_surface_extension(o.interfaces);
    if (!known)
      throw Error("unknown interface format '" + extension +
                  "' (use .stl, .ply or .obj; in 2D .vtu or .obj)");
    check_writable(o.interfaces);
  }
}

} // namespace

int run_mesh_command(int argc, char** argv) {
  const RunOptions o = parse_command_line(argc, argv);
  check_run_files(o); // before the input is read: a collision is named, not a read error
  const int dim = image_dimension_of(o);
  std::string elements = o.elements;
  if (elements == "auto")
    elements = dim == 2 ? "tri" : "tet";
  if (elements == "tri" && dim != 2)
    throw Error("--elements tri needs a 2D image (or a 3D image with one slice)");
  if (elements == "tet" && dim != 3)
    throw Error("--elements tet needs a 3D image; this one is 2D (use --elements tri)");
  if (elements == "quad" && dim != 2)
    throw Error("--elements quad needs a 2D image (use --elements hex)");
  if (elements == "hex" && dim != 3)
    throw Error("--elements hex needs a 3D image; this one is 2D (use --elements quad)");
  if (o.improvement.slabs > 1 && elements != "tet")
    throw Error("--slabs is for tetrahedra (--elements tet)");
  if (elements == "hex")
    return run<3, CubePipeline<3>>(o);
  if (elements == "quad")
    return run<2, CubePipeline<2>>(o);
  return elements == "tri" ? run<2, SimplexPipeline<2>>(o) : run<3, SimplexPipeline<3>>(o);
}

} // namespace labelmesh
