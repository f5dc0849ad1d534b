// deal.II's own .vtu files read back as a size field (mesher/input/read_vtu_field.h): cell data
// that DataOut::write_vtu writes as point data of its patches, zlib-compressed at the default
// level and at no_compression (deal.II 9.4 writes no ascii .vtu when it has zlib), patches
// subdivided into several VTK cells or written as Lagrange cells, linear and quadratic
// tetrahedra, quadrilaterals (z = 0), and a .pvtu record of two pieces.
#include "mesher/input/read_vtu_field.h"

#include "tests/temp_dir.h"

#include <deal.II/base/data_out_base.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/grid/tria.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_iterator.h>
#include <deal.II/lac/vector.h>
#include <deal.II/numerics/data_out.h>

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <limits>

namespace labelmesh {
namespace {

// Distinct per cell and exact in float: 1 + i / 4 for active cell i.
template <int dim>
dealii::Vector<float> cell_values(const dealii::Triangulation<dim>& tria) {
  dealii::Vector<float> values(tria.n_active_cells());
  for (unsigned int i = 0; i < values.size(); ++i)
    values[i] = 1.0f + 0.25f * float(i);
  return values;
}

struct Output {
  unsigned int subdivisions = 1;
  bool compressed = true; // deal.II's default, best_compression
  bool lagrange = false;  // VtkFlags::write_higher_order_cells
};

// Returns the points of the first patch (cells of degree 2: 27 for hexahedra, 10 for
// tetrahedra).
template <int dim>
unsigned int write_vtu(const dealii::Triangulation<dim>& tria, const dealii::Vector<float>& values,
                       const std::string& path, const Output& output,
                       const std::vector<std::string>& pvtu_pieces = {}) {
  dealii::DataOut<dim> out;
  out.attach_triangulation(tria);
  out.add_data_vector(values, "size", dealii::DataOut<dim>::type_cell_data);
  dealii::DataOutBase::VtkFlags flags;
  if (!output.compressed)
    flags.compression_level = dealii::DataOutBase::VtkFlags::no_compression;
  flags.write_higher_order_cells = output.lagrange;
  out.set_flags(flags);
  out.build_patches(output.subdivisions);
  std::ofstream file(path);
  out.write_vtu(file);
  if (!pvtu_pieces.empty()) {
    std::ofstream record(path.substr(0, path.size() - 4) + ".pvtu");
    out.write_pvtu_record(record, pvtu_pieces);
  }
  return out.get_patches()[0].data.n_cols();
}

// VTK cells come patch by patch (active cell order), `per_cell` of them per cell: each has its
// cell's value and lies in its cell's box, and together they fill it.
template <int dim>
void expect_cell_values(const VtuCellField& field, const dealii::Triangulation<dim>& tria,
                        const dealii::Vector<float>& values, unsigned int per_cell,
                        std::size_t first = 0) {
  constexpr double tolerance = 1e-6; // deal.II writes Float32 points
  EXPECT_EQ(field.name, "size");
  EXPECT_TRUE(field.from_point_data);
  ASSERT_GE(field.values.size(), first + tria.n_active_cells() * per_cell);
  ASSERT_EQ(field.lower.size(), field.values.size());
  ASSERT_EQ(field.upper.size(), field.values.size());
  std::size_t k = first;
  for (const auto& cell : tria.active_cell_iterators()) {
    const auto [cell_lower, cell_upper] = cell->bounding_box().get_boundary_points();
    std::array<double, 3> lower, upper;
    lower.fill(std::numeric_limits<double>::infinity());
    upper.fill(-std::numeric_limits<double>::infinity());
    for (unsigned int s = 0; s < per_cell; ++s, ++k) {
      ASSERT_DOUBLE_EQ(field.values[k], values[cell->active_cell_index()]) << "VTK cell " << k;
      for (int d = 0; d < 3; ++d) {
        const double lo = d < dim ? cell_lower[d] : 0.0, hi = d < dim ? cell_upper[d] : 0.0;
        ASSERT_GE(field.lower[k][d], lo - tolerance) << "VTK cell " << k;
        ASSERT_LE(field.upper[k][d], hi + tolerance) << "VTK cell " << k;
        ASSERT_LE(field.lower[k][d], field.upper[k][d]);
        lower[d] = std::min(lower[d], field.lower[k][d]);
        upper[d] = std::max(upper[d], field.upper[k][d]);
      }
    }
    for (int d = 0; d < 3; ++d) {
      EXPECT_NEAR(lower[d], d < dim ? cell_lower[d] : 0.0, tolerance) << "cell " << cell;
      EXPECT_NEAR(upper[d], d < dim ? cell_upper[d] : 0.0, tolerance) << "cell " << cell;
    }
  }
}

TEST(VtuFieldDealII, HexahedraCompressedAndNot) {
  dealii::Triangulation<3> tria;
  dealii::GridGenerator::subdivided_hyper_cube(tria, 3, -1.0, 2.0);
  const auto values = cell_values(tria);
  TempDir dir("labelmesh-vtu-field");
  std::uintmax_t compressed_size = 0;
  for (const bool compressed : {true, false}) {
    SCOPED_TRACE(compressed ? "best_compression" : "no_compression");
    Output output;
    output.compressed = compressed;
    EXPECT_EQ(write_vtu(tria, values, dir.file("hexes.vtu"), output), 8u);
    // Both are zlib streams in VTK's blocks, base64 inline; no_compression stores them.
    std::ifstream in(dir.file("hexes.vtu"));
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("compressor=\"vtkZLibDataCompressor\""), std::string::npos);
    EXPECT_NE(text.find("format=\"binary\""), std::string::npos);
    if (compressed)
      compressed_size = text.size();
    else
      EXPECT_GT(text.size(), compressed_size);
    expect_cell_values(read_vtu_cell_field(dir.file("hexes.vtu"), "size"), tria, values, 1);
  }
}

TEST(VtuFieldDealII, SubdividedAndLagrangePatches) {
  dealii::Triangulation<3> tria;
  dealii::GridGenerator::subdivided_hyper_cube(tria, 2, 0.0, 1.0);
  tria.refine_global(1);
  const auto values = cell_values(tria);
  TempDir dir("labelmesh-vtu-field");
  Output subdivided;
  subdivided.subdivisions = 2; // 2^3 linear hexahedra per patch
  EXPECT_EQ(write_vtu(tria, values, dir.file("subdivided.vtu"), subdivided), 27u);
  expect_cell_values(read_vtu_cell_field(dir.file("subdivided.vtu"), "size"), tria, values, 8);

  Output lagrange = subdivided; // one VTK_LAGRANGE_HEXAHEDRON of 27 points per patch
  lagrange.lagrange = true;
  EXPECT_EQ(write_vtu(tria, values, dir.file("lagrange.vtu"), lagrange), 27u);
  expect_cell_values(read_vtu_cell_field(dir.file("lagrange.vtu"), "size"), tria, values, 1);
}

TEST(VtuFieldDealII, LinearAndQuadraticTetrahedra) {
  dealii::Triangulation<3> tria;
  dealii::GridGenerator::subdivided_hyper_cube_with_simplices(tria, 2, 0.0, 3.0);
  const auto values = cell_values(tria);
  TempDir dir("labelmesh-vtu-field");
  for (const unsigned int degree : {1u, 2u}) { // VTK_TETRA, VTK_QUADRATIC_TETRA (10 points)
    SCOPED_TRACE("degree " + std::to_string(degree));
    Output output;
    output.subdivisions = degree;
    EXPECT_EQ(write_vtu(tria, values, dir.file("tets.vtu"), output), degree == 1 ? 4u : 10u);
    expect_cell_values(read_vtu_cell_field(dir.file("tets.vtu"), "size"), tria, values, 1);
  }
}

TEST(VtuFieldDealII, QuadrilateralsAndAPvtuRecord) {
  dealii::Triangulation<2> quads;
  dealii::GridGenerator::subdivided_hyper_cube(quads, 4, 0.0, 1.0);
  const auto quad_values = cell_values(quads);
  dealii::Triangulation<2> shifted;
  dealii::GridGenerator::subdivided_hyper_cube(shifted, 2, 5.0, 6.0);
  dealii::Vector<float> shifted_values = cell_values(shifted);
  shifted_values *= 10.0f;
  TempDir dir("labelmesh-vtu-field");
  write_vtu(quads, quad_values, dir.file("a.vtu"), Output{}, {"a.vtu", "b.vtu"});
  write_vtu(shifted, shifted_values, dir.file("b.vtu"), Output{});
  expect_cell_values(read_vtu_cell_field(dir.file("a.vtu"), "size"), quads, quad_values, 1);

  const VtuCellField both = read_vtu_cell_field(dir.file("a.pvtu"), "size");
  ASSERT_EQ(both.values.size(), quads.n_active_cells() + shifted.n_active_cells());
  expect_cell_values(both, quads, quad_values, 1);
  expect_cell_values(both, shifted, shifted_values, 1, quads.n_active_cells());
}

} // namespace
} // namespace labelmesh
