// Uses an installed labelmesh from outside its tree (tests/install/find_package.sh): meshes the
// nested spheres phantom with tetrahedra, hands the mesh to deal.II and checks it there, and reads
// an image header through labelmesh::io.
// Usage: consumer PATH/TO/label_map   (e.g. examples/data/brodmann/brodmann.nii.gz)
#include "mesher/dealii/to_dealii.h"
#include "mesher/pipeline/make_tet_mesh.h"
#include "mesher/volume/phantoms.h"
#include "mesher/volume/read_label_volume.h"

#include <deal.II/grid/tria.h>

#include <cmath>
#include <cstdio>
#include <exception>
#include <map>
#include <string>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s LABEL_MAP\n", argv[0]);
    return 2;
  }
  try {
    // Core 1 (r < 0.25) in shell 2 (0.25 < r < 0.40) in background 0, 32 voxels per unit length.
    const std::size_t n = 32;
    const auto volume = labelmesh::phantoms::nested_spheres<3>(n);
    // The whole pipeline, as the CLI runs it: build, improve, check.
    const auto [mesh, report] = labelmesh::make_tet_mesh(volume);
    if (!report.conformity || !report.conformity->ok() || !report.improvement) {
      std::fprintf(stderr, "make_tet_mesh: no conformity check or no improvement report\n");
      return 1;
    }

    dealii::Triangulation<3> tria;
    labelmesh::to_dealii(mesh, tria);

    // Volume per material, and the voxels' volume per label (what the mesh reproduces).
    std::map<unsigned int, double> measure;
    std::map<unsigned int, unsigned int> cells;
    unsigned int not_positive = 0;
    for (const auto& cell : tria.active_cell_iterators()) {
      const double m = cell->measure();
      if (!(m > 0))
        ++not_positive;
      measure[cell->material_id()] += m;
      ++cells[cell->material_id()];
    }
    std::map<unsigned int, double> voxel_measure;
    const double voxel = volume.spacing[0] * volume.spacing[1] * volume.spacing[2];
    for (const auto label : volume.labels)
      voxel_measure[label] += voxel;

    const double core = labelmesh::phantoms::ball_measure<3>(0.25);
    const std::map<unsigned int, double> expected = {
        {1, core}, {2, labelmesh::phantoms::ball_measure<3>(0.40) - core}};
    const double expected_total = labelmesh::phantoms::ball_measure<3>(0.40);
    double total = 0;
    for (const auto& [id, m] : measure)
      total += m;

    std::printf("consumer: %zu vertices, %u cells, %zu materials\n", mesh.vertices.size(),
                tria.n_active_cells(), measure.size());
    for (const auto& [id, m] : measure)
      std::printf("  material %u: %u cells, volume %.6f (voxels %.6f, analytic %.6f)\n", id,
                  cells[id], m, voxel_measure[id], expected.count(id) ? expected.at(id) : 0.0);
    std::printf("  total volume %.6f, analytic %.6f\n", total, expected_total);

    bool ok = true;
    if (not_positive > 0) {
      std::printf("FAIL: %u cells with measure <= 0\n", not_positive);
      ok = false;
    }
    if (measure.size() != expected.size() || measure.count(1) != 1 || measure.count(2) != 1) {
      std::printf("FAIL: material ids are not {1, 2}\n");
      ok = false;
    }
    // Two tolerances. The mesher keeps each material's voxel volume (interfaces at edge
    // midpoints; tests/unit/simplex_mesher_test.cc), measured here within 0.3 %: 0.5 % per
    // material. Against the analytic balls, the voxelization at radii of 8 and 12.8 voxels is
    // itself off, deterministically, by +1.5 % (core), -0.8 % (shell) and -0.3 % (both): 2.5 % per
    // material and 1 % in total lie above that and far below what a wrong voxel size (a 1 % scale
    // error is 3 % in volume), a lost or merged material, or missing cells would give.
    const auto check = [&ok](const char* what, double value, double reference, double tolerance) {
      const double relative = value / reference - 1;
      if (!(std::abs(relative) < tolerance)) {
        std::printf("FAIL: %s off by %.2f %% (tolerance %.1f %%)\n", what, 100 * relative,
                    100 * tolerance);
        ok = false;
      }
    };
    for (const auto& [id, v] : expected) {
      const double m = measure.count(id) ? measure.at(id) : 0.0;
      const std::string name = "material " + std::to_string(id) + " volume";
      check((name + " vs. its voxels").c_str(), m, voxel_measure[id], 0.005);
      check((name + " vs. analytic").c_str(), m, v, 0.025);
    }
    check("total volume vs. analytic", total, expected_total, 0.01);

    // labelmesh::io: ITK resolved at the link, and it reads a real header.
    const int dimension = labelmesh::image_dimension(argv[1]);
    std::printf("  image_dimension(%s) = %d\n", argv[1], dimension);
    if (dimension != 3) {
      std::printf("FAIL: expected a 3D image\n");
      ok = false;
    }
    std::printf(ok ? "consumer: OK\n" : "consumer: FAILED\n");
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
}
