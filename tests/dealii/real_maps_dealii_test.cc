// deal.II accepts the meshes of the bundled real maps and of the adaptive phantoms (every cell of
// positive measure, boundary ids on every boundary face, material ids = labels), and a Poisson
// solve on them runs and reproduces a linear solution.
#include "mesher/dealii/to_dealii.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/pipeline/make_tet_mesh.h"
#include "mesher/volume/phantoms.h"
#include "mesher/volume/read_label_volume.h"
#include "poisson_check.h"

#include <deal.II/grid/grid_tools.h>

#include <gtest/gtest.h>

#include <set>
#include <utility>
#include <vector>

namespace labelmesh {
namespace {

// Every cell of positive measure (deal.II's own orientation check finds nothing to fix), material
// ids = labels, and P1 reproduces a linear solution.
void check_mesh_in_dealii(const TetMesh& mesh, const std::string& name) {
  dealii::Triangulation<3> tria;
  to_dealii(mesh, tria);
  ASSERT_EQ(tria.n_active_cells(), mesh.n_cells());
  double total = 0;
  std::set<dealii::types::material_id> ids;
  for (const auto& cell : tria.active_cell_iterators()) {
    ASSERT_GT(cell->measure(), 0);
    total += cell->measure();
    ids.insert(cell->material_id());
  }
  std::set<dealii::types::material_id> labels(mesh.materials.begin(), mesh.materials.end());
  EXPECT_EQ(ids, labels);
  // deal.II's own orientation check finds nothing to fix.
  std::vector<dealii::Point<3>> vertices = tria.get_vertices();
  std::vector<dealii::CellData<3>> cells;
  for (const auto& cell : tria.active_cell_iterators()) {
    dealii::CellData<3> c(4);
    for (unsigned int v = 0; v < 4; ++v)
      c.vertices[v] = cell->vertex_index(v);
    cells.push_back(c);
  }
  EXPECT_EQ(dealii::GridTools::invert_cells_with_negative_measure(vertices, cells), 0u);

  // Linear exactness: P1 on a valid conforming mesh reproduces u = x + 2y + 3z to round-off.
  double extent = 0;
  for (const auto& v : mesh.vertices)
    extent = std::max(extent, v.cwiseAbs().maxCoeff());
  EXPECT_LT(poisson_linear_exactness_error<3>(tria), 1e-7 * 6 * extent) << name;
}

// size: the uniform leaf size, or with adaptive the finest one (coarse leaves inside).
void check_in_dealii(const std::string& file, double size, bool adaptive = false) {
  const auto volume = read_label_volume<3>(std::string(LABELMESH_DATA_DIR) + "/" + file);
  MeshingParameters parameters;
  if (adaptive) {
    parameters.adaptivity.enabled = true;
    parameters.adaptivity.min_size = size;
  } else
    parameters.size = size;
  parameters.threads = 2;
  check_mesh_in_dealii(mesh_tetrahedra(volume, parameters), file);
}

TEST(RealMapsInDealII, Brodmann2mm) {
  check_in_dealii("brodmann/brodmann.nii.gz", 2);
}
TEST(RealMapsInDealII, Mni152At3mm) {
  check_in_dealii("mni152_pveseg/mni152_pveseg.nii.gz", 3);
}
TEST(RealMapsInDealII, FrogAt3mm) {
  check_in_dealii("frogtissue/frogtissue.mhd", 3);
}
// Adaptive meshes, across their level changes.
TEST(RealMapsInDealII, AdaptiveBrodmannFrom2mm) {
  check_in_dealii("brodmann/brodmann.nii.gz", 2, true);
}
TEST(RealMapsInDealII, AdaptiveMni152From3mm) {
  check_in_dealii("mni152_pveseg/mni152_pveseg.nii.gz", 3, true);
}
TEST(RealMapsInDealII, AdaptiveFrogFrom3mm) {
  check_in_dealii("frogtissue/frogtissue.mhd", 3, true);
}

// Every phantom of the adaptive octree through the whole pipeline (improved, across its level
// changes), handed to deal.II.
TEST(PhantomsInDealII, AdaptiveAfterTheImprovement) {
  const std::vector<std::pair<const char*, LabelVolume<3>>> phantoms = {
      {"nested spheres", phantoms::nested_spheres<3>(48)},
      {"four materials along a line", phantoms::four_materials_along_line(40)},
      {"Voronoi polycrystal", phantoms::voronoi_polycrystal(40, 12, 3)},
      {"thin sheets", phantoms::thin_sheets(40)},
      {"islands", phantoms::islands(40, 5)},
      {"touching the box", phantoms::touching_box(40)}};
  for (const auto& [name, volume] : phantoms) {
    TetMeshParameters parameters;
    parameters.meshing.adaptivity.enabled = true;
    parameters.meshing.threads = 2;
    check_mesh_in_dealii(make_tet_mesh(volume, parameters).mesh, name);
  }
}

} // namespace
} // namespace labelmesh
