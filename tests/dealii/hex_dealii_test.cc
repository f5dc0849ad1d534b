// Quad and hex meshes in deal.II: accepted with check_for_distorted_cells = true on every phantom
// and bundled map, material and boundary ids on every cell and boundary face; the written .msh
// files read back by deal.II and by gmsh with identical cells and ids (the other formats are read
// back in tests/unit/hex_output_test.cc); and the
// meshes on p4est (parallel::distributed::Triangulation), refined with hanging nodes. The HexP4est
// tests are collective: ctest also runs them on 2 MPI ranks.
#include "mesher/dealii/to_dealii.h"
#include "mesher/elements/hex_builder.h"
#include "mesher/elements/hex_conformity.h"
#include "mesher/improvement/hex/improve_hex_mesh.h"
#include "mesher/output/write_mesh.h"
#include "mesher/quality/hex_quality.h"
#include "mesher/volume/phantoms.h"
#include "mesher/volume/read_label_volume.h"
#include "tests/dealii/hex_test_meshes.h"

#include <deal.II/base/geometry_info.h>
#include <deal.II/base/mpi.h>
#include <deal.II/distributed/tria.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/grid/grid_in.h>
#include <deal.II/grid/tria.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_iterator.h>
#include <deal.II/lac/affine_constraints.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

namespace labelmesh {
namespace {

using test::improved;
using test::with_background;

namespace fs = std::filesystem;

class TempDir {
public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "labelmesh-hex-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr)
      throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

private:
  fs::path path_;
};

// A cell or face by its sorted vertex coordinates, independent of any numbering.
using Key = std::vector<std::array<double, 3>>;

template <int dim, typename List>
Key key_of(const CubeMesh<dim>& mesh, const List& vertices) {
  Key key;
  for (const std::uint32_t v : vertices) {
    std::array<double, 3> x{};
    for (int d = 0; d < dim; ++d)
      x[d] = mesh.vertices[v][d];
    key.push_back(x);
  }
  std::sort(key.begin(), key.end());
  return key;
}

template <typename Accessor>
Key key_of(const Accessor& object) {
  Key key;
  for (unsigned int v = 0; v < object->n_vertices(); ++v) {
    std::array<double, 3> x{};
    for (unsigned int d = 0; d < Accessor::AccessorType::space_dimension; ++d)
      x[d] = object->vertex(v)[d];
    key.push_back(x);
  }
  std::sort(key.begin(), key.end());
  return key;
}

// tria holds exactly mesh's cells (by vertex positions) with its materials, every boundary face
// carries the id of the facet with the same vertices, and every corner Jacobian of deal.II's own
// vertex order is positive.
template <int dim>
void expect_same_mesh(const CubeMesh<dim>& mesh, const dealii::Triangulation<dim>& tria) {
  ASSERT_EQ(tria.n_active_cells(), mesh.n_cells());
  std::map<Key, Label> material;
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    material[key_of(mesh, mesh.cells[c])] = mesh.materials[c];
  std::map<Key, BoundaryId> boundary;
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f)
    boundary[key_of(mesh, mesh.boundary_facets[f])] = mesh.boundary_ids[f];
  std::size_t n_boundary_faces = 0, wrong_cells = 0, wrong_faces = 0, non_positive = 0;
  for (const auto& cell : tria.active_cell_iterators()) {
    const auto found = material.find(key_of(cell));
    if (found == material.end() ||
        cell->material_id() != static_cast<dealii::types::material_id>(found->second))
      ++wrong_cells;
    CubePoints<dim, double> x;
    for (unsigned int v = 0; v < cell->n_vertices(); ++v)
      for (int d = 0; d < dim; ++d)
        x[v][d] = cell->vertex(v)[d];
    non_positive += !(cube_min_jacobian<dim>(x) > 0);
    for (const unsigned int f : cell->face_indices())
      if (cell->face(f)->at_boundary()) {
        ++n_boundary_faces;
        const auto face = boundary.find(key_of(cell->face(f)));
        if (face == boundary.end() || cell->face(f)->boundary_id() != face->second)
          ++wrong_faces;
      }
  }
  EXPECT_EQ(wrong_cells, 0u);
  EXPECT_EQ(wrong_faces, 0u);
  EXPECT_EQ(non_positive, 0u);
  EXPECT_EQ(n_boundary_faces, mesh.boundary_facets.size());
}

template <int dim>
void expect_accepted(const CubeMesh<dim>& mesh) {
  ASSERT_TRUE(check_conformity(mesh).ok()) << check_conformity(mesh).summary();
  dealii::Triangulation<dim> tria(dealii::Triangulation<dim>::none,
                                  /*check_for_distorted_cells=*/true);
  ASSERT_NO_THROW(to_dealii(mesh, tria));
  expect_same_mesh(mesh, tria);
  double total = 0;
  for (const auto& cell : tria.active_cell_iterators())
    total += cell->measure();
  EXPECT_NEAR(total, compute_statistics(mesh).total_volume, 1e-9 * std::abs(total));
  // The round trip gives the same cells.
  const auto back = cube_mesh_from_dealii(tria);
  EXPECT_EQ(back.n_cells(), mesh.n_cells());
  EXPECT_EQ(back.boundary_facets.size(), mesh.boundary_facets.size());
  const auto report = check_conformity(back); // without interfaces: those are not listed
  EXPECT_EQ(report.non_positive_cells + report.open_facets + report.over_shared_facets +
                report.misoriented_boundary_facets + report.unmatched_boundary_facets,
            0u)
      << report.summary();
}

TEST(HexDealII, PhantomsAreAcceptedWithDistortionCheck) {
  expect_accepted(mesh_hexahedra(phantoms::nested_spheres<3>(24), {}));
  expect_accepted(mesh_hexahedra(phantoms::nested_spheres<3>(24), with_background()));
  expect_accepted(mesh_hexahedra(phantoms::four_materials_along_line(24), with_background()));
  expect_accepted(mesh_hexahedra(phantoms::voronoi_polycrystal(24, 10, 3), {}));
  expect_accepted(mesh_hexahedra(phantoms::thin_sheets(24), {}));
  expect_accepted(mesh_hexahedra(phantoms::islands(24, 5), {}));
  expect_accepted(mesh_hexahedra(phantoms::touching_box(24), {}));
  expect_accepted(mesh_hexahedra(phantoms::random_noise<3>(12, 4, 1), with_background()));
  auto mirrored = phantoms::nested_spheres<3>(16);
  mirrored.direction(0, 0) = -1;
  expect_accepted(mesh_hexahedra(mirrored, {}));
}

TEST(HexDealII, QuadPhantomsAreAcceptedWithDistortionCheck) {
  expect_accepted(mesh_quadrilaterals(phantoms::nested_spheres<2>(48), {}));
  expect_accepted(mesh_quadrilaterals(phantoms::four_materials_at_point(32), with_background()));
  expect_accepted(mesh_quadrilaterals(phantoms::random_noise<2>(24, 5, 2), with_background()));
}

TEST(HexDealII, RealMapsAtFourVoxels) {
  for (const char* file : {"brodmann/brodmann.nii.gz", "mni152_pveseg/mni152_pveseg.nii.gz",
                           "frogtissue/frogtissue.mhd"}) {
    SCOPED_TRACE(file);
    const auto volume = read_label_volume<3>(std::string(LABELMESH_DATA_DIR) + "/" + file);
    MeshingParameters parameters;
    parameters.threads = 2;
    parameters.size = 4 * std::cbrt(volume.spacing[0] * volume.spacing[1] * volume.spacing[2]);
    expect_accepted(mesh_hexahedra(volume, parameters));
  }
}

// The improved meshes: the pillow sheets keep the mesh conforming and closed and every corner
// Jacobian positive for deal.II's own check.
TEST(HexDealII, ImprovedPhantomsAreAcceptedWithDistortionCheck) {
  expect_accepted(improved(mesh_hexahedra(phantoms::nested_spheres<3>(16), {})));
  expect_accepted(
      improved(mesh_hexahedra(phantoms::four_materials_along_line(12), with_background())));
  expect_accepted(improved(mesh_hexahedra(phantoms::voronoi_polycrystal(12, 6, 3), {})));
  expect_accepted(improved(mesh_hexahedra(phantoms::thin_sheets(16), {})));
  expect_accepted(improved(mesh_hexahedra(phantoms::random_noise<3>(8, 4, 1), with_background())));
  expect_accepted(improved(mesh_quadrilaterals(phantoms::random_noise<2>(24, 5, 2), {})));
}

template <int dim>
void check_readback(const CubeMesh<dim>& mesh) {
  TempDir dir;
  write_mesh(mesh, dir.file("mesh.msh"));
  {
    SCOPED_TRACE("msh through deal.II");
    dealii::Triangulation<dim> tria(dealii::Triangulation<dim>::none, true);
    dealii::GridIn<dim> in(tria);
    std::ifstream file(dir.file("mesh.msh"));
    in.read_msh(file);
    expect_same_mesh(mesh, tria);
  }
  if (std::system("command -v gmsh > /dev/null 2>&1") == 0) {
    SCOPED_TRACE("msh through gmsh");
    // gmsh re-saves it (only the elements of physical groups, i.e. label and id > 0) as MSH 2.2,
    // which deal.II reads back: the same cells and ids.
    const std::string command = "timeout 300 gmsh -nopopup " + dir.file("mesh.msh") +
                                " -save -format msh22 -o " + dir.file("gmsh.msh") + " > " +
                                dir.file("gmsh.log") + " 2>&1";
    ASSERT_EQ(std::system(command.c_str()), 0);
    std::ifstream file(dir.file("gmsh.msh"));
    std::string line;
    std::map<int, std::multiset<int>> tags; // element type -> physical tags
    while (std::getline(file, line) && line != "$Elements") {
    }
    std::size_t n = 0;
    file >> n;
    std::getline(file, line);
    for (std::size_t e = 0; e < n && std::getline(file, line); ++e) {
      std::istringstream fields(line);
      int tag, type, n_tags, physical = -1;
      fields >> tag >> type >> n_tags >> physical;
      tags[type].insert(physical);
    }
    std::multiset<int> cells, facets;
    for (const Label l : mesh.materials)
      if (l > 0)
        cells.insert(l);
    for (const BoundaryId id : mesh.boundary_ids)
      if (id > 0)
        facets.insert(static_cast<int>(id));
    EXPECT_EQ(tags[dim == 3 ? 5 : 3], cells);
    EXPECT_EQ(tags[dim == 3 ? 3 : 1], facets);
  }
}

TEST(HexDealII, WrittenFilesReadBack) {
  check_readback(mesh_hexahedra(phantoms::four_materials_along_line(12), with_background()));
  check_readback(mesh_hexahedra(phantoms::nested_spheres<3>(16), {}));
  check_readback(mesh_quadrilaterals(phantoms::four_materials_at_point(16), with_background()));
  check_readback(improved(mesh_hexahedra(phantoms::voronoi_polycrystal(12, 6, 3), {})));
}

TEST(HexDealII, RejectsInvertedCells) {
  auto mesh = mesh_hexahedra(phantoms::nested_spheres<3>(12), {});
  std::swap(mesh.cells[3][0], mesh.cells[3][1]);
  dealii::Triangulation<3> tria(dealii::Triangulation<3>::none, true);
  EXPECT_THROW(to_dealii(mesh, tria), Error);
}

// One global refinement (flat manifold: the children's vertices are the parents' maps at
// {0, 1/2, 1}^3): the children of negative measure, those with a corner Jacobian <= 0 (what
// check_for_distorted_cells tests on coarse cells), and the coarse cells deal.II reports as having
// distorted children (a DistortedCellList; deal.II 9.4.1's isotropic hex refinement does not seem
// to check, so the children are counted here).
struct RefinedChildren {
  std::size_t cells = 0, negative_measure = 0, non_positive_corner = 0, distorted_parents = 0;
  double min_measure = std::numeric_limits<double>::infinity();
};

RefinedChildren refine_once(dealii::Triangulation<3>& tria) {
  RefinedChildren r;
  try {
    tria.refine_global(1);
  } catch (const dealii::Triangulation<3>::DistortedCellList& e) {
    r.distorted_parents = e.distorted_cells.size();
  }
  for (const auto& cell : tria.active_cell_iterators()) {
    ++r.cells;
    const double measure = cell->measure();
    r.min_measure = std::min(r.min_measure, measure);
    r.negative_measure += !(measure > 0);
    dealii::Point<3> x[8];
    for (unsigned int v = 0; v < 8; ++v)
      x[v] = cell->vertex(v);
    dealii::Tensor<0, 3> det[8];
    dealii::GeometryInfo<3>::alternating_form_at_vertices(x, det);
    bool positive = true;
    for (const auto& d : det)
      positive = positive && static_cast<double>(d) > 0;
    r.non_positive_corner += !positive;
  }
  return r;
}

// Issue 4: an improved hex mesh of a real map stays valid after one global refinement. The frog
// tissue at 3 mm (166k hexahedra) with the default hex improvement (pillowing, flow, Ceres):
// checking validity at the corners and centres only, 44 of its children had negative measure
// (and more a negative corner Jacobian), as meshing it with the old check shows; with the check at
// the corners, edge midpoints, face centres and centres, none.
TEST(HexDealII, ImprovedFrogStaysValidAfterOneRefinement) {
  const auto volume =
      read_label_volume<3>(std::string(LABELMESH_DATA_DIR) + "/frogtissue/frogtissue.mhd");
  MeshingParameters parameters;
  parameters.threads = 2;
  parameters.size = 3;
  auto mesh = mesh_hexahedra(volume, parameters);
  HexImprovementParameters improvement;
  improvement.threads = 2;
  improve_hex_mesh(mesh, improvement);
  EXPECT_EQ(summarize_quality(mesh).n_inverted, 0u);
  std::size_t folded = 0; // valid at the corners and the centre, but not at all 27 points
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    const auto x = cell_points(mesh, c);
    folded += cube_min_jacobian<3>(x) > 0 && !cube_is_valid<3>(x);
  }
  EXPECT_EQ(folded, 0u);

  dealii::Triangulation<3> tria(dealii::Triangulation<3>::none, true);
  ASSERT_NO_THROW(to_dealii(mesh, tria));
  const auto children = refine_once(tria);
  std::cout << mesh.n_cells() << " hexahedra, " << children.cells
            << " children: " << children.negative_measure << " of negative measure (min "
            << children.min_measure << "), " << children.non_positive_corner
            << " with a corner Jacobian <= 0, " << children.distorted_parents
            << " parents with distorted children" << std::endl;
  EXPECT_EQ(children.cells, 8 * mesh.n_cells());
  EXPECT_EQ(children.negative_measure, 0u);
  EXPECT_EQ(children.non_positive_corner, 0u);
  EXPECT_EQ(children.distorted_parents, 0u);
}

// The folded hexahedron of HexQuality.FoldAtAnEdgeMidpointIsInvalid: deal.II accepts it (its
// corner Jacobians are positive), its refinement gives a child with a negative corner Jacobian
// (which deal.II 9.4's refinement does not report as a DistortedCellList); to_dealii rejects it.
TEST(HexDealII, FoldedCellIsRejectedBeforeRefinement) {
  CubeMesh<3> mesh;
  for (int k = 0; k < 8; ++k)
    mesh.vertices.push_back(Point<3>(k & 1, (k >> 1) & 1, (k >> 2) & 1));
  mesh.vertices[2] = Point<3>(0, 3, 0);
  mesh.vertices[5] = Point<3>(1, 0.5, 3);
  mesh.cells.push_back({{0, 1, 2, 3, 4, 5, 6, 7}});
  mesh.materials.push_back(1);
  for (const auto& face : cube_faces<3>()) {
    typename CubeMesh<3>::Facet facet;
    for (int v = 0; v < 4; ++v)
      facet[v] = mesh.cells[0][face[v]];
    mesh.boundary_facets.push_back(facet);
    mesh.boundary_ids.push_back(1);
  }
  {
    std::vector<dealii::Point<3>> vertices;
    for (const auto& v : mesh.vertices)
      vertices.emplace_back(v[0], v[1], v[2]);
    std::vector<dealii::CellData<3>> cells(1);
    for (unsigned int v = 0; v < 8; ++v)
      cells[0].vertices[v] = v;
    dealii::Triangulation<3> tria(dealii::Triangulation<3>::none, true);
    ASSERT_NO_THROW(tria.create_triangulation(vertices, cells, dealii::SubCellData()));
    const auto children = refine_once(tria);
    EXPECT_GE(children.non_positive_corner, 1u);
  }
  dealii::Triangulation<3> tria(dealii::Triangulation<3>::none, true);
  EXPECT_THROW(to_dealii(mesh, tria), Error);
  // The unit cube with the same facets goes in.
  mesh.vertices[2] = Point<3>(0, 1, 0);
  mesh.vertices[5] = Point<3>(1, 0, 1);
  EXPECT_NO_THROW(to_dealii(mesh, tria));
}

// Each .msh file of the comma-separated list, read by deal.II with the distortion check on.
template <typename F>
void for_each_msh_file(const std::string& files, const F& f) {
  std::stringstream list(files);
  for (std::string file; std::getline(list, file, ',');) {
    SCOPED_TRACE(file);
    dealii::Triangulation<3> tria(dealii::Triangulation<3>::none, true);
    ASSERT_NO_THROW(test::read_msh(file, tria));
    f(file, tria);
  }
}

// Measurement, not part of the test run: LABELMESH_HEX_REFINE_FILES=a.msh,b.msh read with deal.II
// (distortion check on), refined once; prints the counts of refine_once.
TEST(HexDealII, RefinedFilesFromEnvironment) {
  const char* files = std::getenv("LABELMESH_HEX_REFINE_FILES");
  if (files == nullptr)
    GTEST_SKIP() << "LABELMESH_HEX_REFINE_FILES not set";
  for_each_msh_file(files, [&](const std::string& file, dealii::Triangulation<3>& tria) {
    const auto mesh = cube_mesh_from_dealii(tria);
    std::size_t folded = 0, invalid = 0;
    for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
      const auto x = cell_points(mesh, c);
      invalid += !cube_is_valid<3>(x);
      folded += cube_min_jacobian<3>(x) > 0 && !cube_is_valid<3>(x);
    }
    const auto children = refine_once(tria);
    std::cout << file << ": " << mesh.n_cells() << " hexahedra, " << invalid
              << " not cube_is_valid (" << folded << " positive at corners and centre); "
              << children.cells << " children: " << children.negative_measure
              << " of negative measure (min " << children.min_measure << "), "
              << children.non_positive_corner << " with a corner Jacobian <= 0, "
              << children.distorted_parents << " parents with distorted children" << std::endl;
  });
}

// Collective: every rank builds the same mesh and hands all of it to p4est.
template <int dim>
void check_p4est(const CubeMesh<dim>& mesh, double refined_fraction = 0.5) {
  const MPI_Comm comm = MPI_COMM_WORLD;
  dealii::parallel::distributed::Triangulation<dim> tria(comm);
  ASSERT_NO_THROW(to_dealii(mesh, tria));
  EXPECT_EQ(tria.n_global_active_cells(), mesh.n_cells());
  const unsigned int n_ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
  if (n_ranks > 1) {
    EXPECT_LT(tria.n_locally_owned_active_cells(), mesh.n_cells());
  }
  // Coarse cell c is mesh cell c.
  const auto refine = test::cells_left_of(mesh, refined_fraction);
  for (const auto& cell : tria.active_cell_iterators())
    if (cell->is_locally_owned() && refine[cell->index()])
      cell->set_refine_flag();
  unsigned long n_refined = 0;
  for (const auto& cell : tria.active_cell_iterators())
    n_refined += cell->is_locally_owned() && cell->refine_flag_set();
  n_refined = dealii::Utilities::MPI::sum(n_refined, comm);
  tria.execute_coarsening_and_refinement();
  EXPECT_GT(tria.n_global_active_cells(), mesh.n_cells());
  const bool hanging =
      dealii::Utilities::MPI::max(static_cast<int>(tria.has_hanging_nodes()), comm) > 0;
  EXPECT_TRUE(hanging);
  // Children keep their parents' material and a positive measure; a Q1 space gets hanging node
  // constraints.
  double volume = 0;
  for (const auto& cell : tria.active_cell_iterators())
    if (cell->is_locally_owned()) {
      EXPECT_GT(cell->measure(), 0);
      volume += cell->measure();
    }
  volume = dealii::Utilities::MPI::sum(volume, comm);
  EXPECT_NEAR(volume, compute_statistics(mesh).total_volume,
              1e-9 * compute_statistics(mesh).total_volume);
  dealii::DoFHandler<dim> dofs(tria);
  dofs.distribute_dofs(dealii::FE_Q<dim>(1));
  dealii::IndexSet relevant;
  dealii::DoFTools::extract_locally_relevant_dofs(dofs, relevant);
  dealii::AffineConstraints<double> constraints(relevant);
  dealii::DoFTools::make_hanging_node_constraints(dofs, constraints);
  constraints.close();
  const auto n_constraints =
      dealii::Utilities::MPI::sum(static_cast<unsigned long>(constraints.n_constraints()), comm);
  EXPECT_GT(n_constraints, 0u) << n_refined << " of " << mesh.n_cells() << " cells refined";
}

TEST(HexP4est, PhantomsOnDistributedTriangulation) {
  {
    SCOPED_TRACE("nested spheres");
    check_p4est(mesh_hexahedra(phantoms::nested_spheres<3>(24), {}));
  }
  {
    SCOPED_TRACE("voronoi");
    check_p4est(mesh_hexahedra(phantoms::voronoi_polycrystal(24, 8, 2), {}));
  }
  {
    SCOPED_TRACE("four materials");
    check_p4est(mesh_hexahedra(phantoms::four_materials_along_line(16), with_background()));
  }
  // Pinches (cells touching only at a vertex or an edge) everywhere:
  {
    SCOPED_TRACE("thin sheets");
    check_p4est(mesh_hexahedra(phantoms::thin_sheets(24), {}));
  }
  {
    SCOPED_TRACE("islands");
    check_p4est(mesh_hexahedra(phantoms::islands(24, 5), {}));
  }
  {
    SCOPED_TRACE("touching box");
    check_p4est(mesh_hexahedra(phantoms::touching_box(24), {}));
  }
  {
    SCOPED_TRACE("random noise");
    check_p4est(mesh_hexahedra(phantoms::random_noise<3>(12, 4, 1), {}));
  }
  {
    SCOPED_TRACE("random noise 2D");
    check_p4est(mesh_quadrilaterals(phantoms::random_noise<2>(24, 4, 3), {}));
  }
  {
    SCOPED_TRACE("quadrants 2D");
    check_p4est(mesh_quadrilaterals(phantoms::four_materials_at_point(32), with_background()));
  }
  {
    SCOPED_TRACE("discs 2D");
    check_p4est(mesh_quadrilaterals(phantoms::nested_spheres<2>(40), {}));
  }
}

TEST(HexP4est, ImprovedPhantomsOnDistributedTriangulation) {
  {
    SCOPED_TRACE("voronoi");
    check_p4est(improved(mesh_hexahedra(phantoms::voronoi_polycrystal(12, 6, 3), {})));
  }
  {
    SCOPED_TRACE("thin sheets");
    check_p4est(improved(mesh_hexahedra(phantoms::thin_sheets(16), {})));
  }
  {
    SCOPED_TRACE("random noise");
    check_p4est(improved(mesh_hexahedra(phantoms::random_noise<3>(8, 4, 1), {})));
  }
  {
    SCOPED_TRACE("random noise 2D");
    check_p4est(improved(mesh_quadrilaterals(phantoms::random_noise<2>(24, 4, 3), {})));
  }
}

// Meshes written by the CLI (not part of the test run: LABELMESH_HEX_CHECK_FILES=a.msh,b.msh, run
// it serially and on 2 ranks): deal.II reads each with check_for_distorted_cells = true, and the
// mesh goes onto p4est, where the cells left of the 10th percentile of cell centres (at most
// 100,000) are refined. Rank 0 reads with the distortion check, the others without, and each
// drops its serial triangulation before p4est gets the mesh: every rank holds the whole coarse
// mesh there. At 8 M hexes (MNI152 at the voxel size) that does not fit on this machine: see
// HexP4est.DirectForestFromEnvironmentFiles in p4est_forest_test.cc.
TEST(HexP4est, FilesFromEnvironment) {
  const char* files = std::getenv("LABELMESH_HEX_CHECK_FILES");
  if (files == nullptr)
    GTEST_SKIP() << "LABELMESH_HEX_CHECK_FILES not set";
  test::for_each_listed_msh(files, [](const std::string& file, const CubeMesh<3>& mesh) {
    std::size_t non_positive = 0;
    for (std::size_t c = 0; c < mesh.n_cells(); ++c)
      non_positive += !cube_is_valid<3>(cell_points(mesh, c));
    EXPECT_EQ(non_positive, 0u);
    // Enough for hanging nodes; the children of 10% of 8 M cells would add 6 M cells on one rank.
    check_p4est(mesh, std::min(0.1, 1e5 / static_cast<double>(mesh.n_cells())));
    if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
      std::cout << file << ": p4est on " << dealii::Utilities::MPI::n_mpi_processes(MPI_COMM_WORLD)
                << " ranks, refined with hanging nodes" << std::endl;
  });
}

TEST(HexP4est, RealMapsOnDistributedTriangulation) {
  for (const char* file : {"brodmann/brodmann.nii.gz", "mni152_pveseg/mni152_pveseg.nii.gz",
                           "frogtissue/frogtissue.mhd"}) {
    SCOPED_TRACE(file);
    const auto volume = read_label_volume<3>(std::string(LABELMESH_DATA_DIR) + "/" + file);
    MeshingParameters parameters;
    parameters.threads = 1;
    parameters.size = 4 * std::cbrt(volume.spacing[0] * volume.spacing[1] * volume.spacing[2]);
    check_p4est(mesh_hexahedra(volume, parameters));
  }
}

} // namespace
} // namespace labelmesh
