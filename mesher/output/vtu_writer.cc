#include "mesher/output/vtu_writer.h"

#include "mesher/output/atomic_file.h"
#include "mesher/output/check_mesh.h"
#include "mesher/output/text_buffer.h"

#include <cstdint>

namespace labelmesh {

namespace {

bool host_is_little_endian() {
  const std::uint16_t one = 1;
  return *reinterpret_cast<const unsigned char*>(&one) == 1;
}

template <int dim, typename Mesh>
void write_vtu_cells(const Mesh& mesh, const std::string& filename) {
  internal::check_mesh_for_output(mesh, filename);
  using Kind = internal::OutputCell<Mesh>;
  constexpr int nv = Kind::n_vertices;
  // VTK_TRIANGLE, VTK_TETRA; VTK_QUAD, VTK_HEXAHEDRON
  constexpr int vtk_type = Kind::cube ? (dim == 2 ? 9 : 12) : (dim == 2 ? 5 : 10);
  static_assert(sizeof(std::array<std::uint32_t, nv>) == nv * sizeof(std::uint32_t));

  const std::uint64_t n_points = mesh.n_vertices();
  const std::uint64_t n_cells = mesh.n_cells();

  // Appended blocks, each preceded by its UInt64 byte count; offsets count from the '_' marker.
  const std::uint64_t points_bytes = n_points * 3 * sizeof(double);
  const std::uint64_t connectivity_bytes = n_cells * nv * sizeof(std::int32_t);
  const std::uint64_t offsets_bytes = n_cells * sizeof(std::int64_t);
  const std::uint64_t types_bytes = n_cells * sizeof(std::uint8_t);
  const std::uint64_t materials_bytes = n_cells * sizeof(std::int32_t);
  const std::uint64_t header = sizeof(std::uint64_t);
  const std::uint64_t points_offset = 0;
  const std::uint64_t connectivity_offset = points_offset + header + points_bytes;
  const std::uint64_t offsets_offset = connectivity_offset + header + connectivity_bytes;
  const std::uint64_t types_offset = offsets_offset + header + offsets_bytes;
  const std::uint64_t materials_offset = types_offset + header + types_bytes;

  AtomicFile file(filename);
  {
    internal::TextBuffer out(file.stream());
    out << "<?xml version=\"1.0\"?>\n"
        << "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\""
        << (host_is_little_endian() ? "LittleEndian" : "BigEndian")
        << "\" header_type=\"UInt64\">\n"
        << "  <UnstructuredGrid>\n"
        << "    <Piece NumberOfPoints=\"" << n_points << "\" NumberOfCells=\"" << n_cells << "\">\n"
        << "      <Points>\n"
        << "        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" "
           "format=\"appended\" offset=\""
        << points_offset << "\"/>\n"
        << "      </Points>\n"
        << "      <Cells>\n"
        << "        <DataArray type=\"Int32\" Name=\"connectivity\" format=\"appended\" offset=\""
        << connectivity_offset << "\"/>\n"
        << "        <DataArray type=\"Int64\" Name=\"offsets\" format=\"appended\" offset=\""
        << offsets_offset << "\"/>\n"
        << "        <DataArray type=\"UInt8\" Name=\"types\" format=\"appended\" offset=\""
        << types_offset << "\"/>\n"
        << "      </Cells>\n"
        << "      <CellData Scalars=\"MaterialID\">\n"
        << "        <DataArray type=\"Int32\" Name=\"MaterialID\" format=\"appended\" offset=\""
        << materials_offset << "\"/>\n"
        << "      </CellData>\n"
        << "    </Piece>\n"
        << "  </UnstructuredGrid>\n"
        << "  <AppendedData encoding=\"raw\">\n"
        << "   _";

    out.write_binary(points_bytes);
    for (const auto& p : mesh.vertices) {
      double xyz[3] = {0.0, 0.0, 0.0};
      for (int d = 0; d < dim; ++d)
        xyz[d] = p[d];
      out.write(xyz, sizeof(xyz));
    }

    // Vertex indices are below 2^31 (checked above), so the uint32 cells are valid Int32 data.
    out.write_binary(connectivity_bytes);
    if constexpr (Kind::cube) {
      for (const auto& cell : mesh.cells)
        for (const int k : Kind::order())
          out.write_binary(cell[k]);
    } else
      out.write(mesh.cells.data(), connectivity_bytes);

    out.write_binary(offsets_bytes);
    for (std::int64_t c = 1; c <= static_cast<std::int64_t>(n_cells); ++c)
      out.write_binary(c * nv);

    out.write_binary(types_bytes);
    for (std::uint64_t c = 0; c < n_cells; ++c)
      out.write_binary(static_cast<std::uint8_t>(vtk_type));

    static_assert(sizeof(Label) == sizeof(std::int32_t));
    out.write_binary(materials_bytes);
    out.write(mesh.materials.data(), materials_bytes);

    out << "\n  </AppendedData>\n</VTKFile>\n";
  }
  file.commit();
}

} // namespace

template <int dim>
void write_vtu(const SimplexMesh<dim>& mesh, const std::string& filename) {
  write_vtu_cells<dim>(mesh, filename);
}

template <int dim>
void write_vtu(const CubeMesh<dim>& mesh, const std::string& filename) {
  write_vtu_cells<dim>(mesh, filename);
}

template void write_vtu<2>(const CubeMesh<2>&, const std::string&);
template void write_vtu<3>(const CubeMesh<3>&, const std::string&);
template void write_vtu<2>(const SimplexMesh<2>&, const std::string&);
template void write_vtu<3>(const SimplexMesh<3>&, const std::string&);

} // namespace labelmesh
