#include "mesher/output/surface_writer.h"

#include "mesher/output/atomic_file.h"
#include "mesher/output/text_buffer.h"
#include "mesher/output/write_mesh.h"

#include <Eigen/Geometry>

namespace labelmesh {

namespace {

template <typename Simplices>
void check_indices(const Simplices& simplices, std::size_t n_vertices,
                   const std::string& filename) {
  for (const auto& simplex : simplices)
    for (const std::uint32_t v : simplex)
      if (v >= n_vertices)
        throw Error("cannot write " + filename + ": vertex index " + std::to_string(v) +
                    " out of range (" + std::to_string(n_vertices) + " vertices)");
}

void write_stl(const std::vector<Point<3>>& vertices,
               const std::vector<std::array<std::uint32_t, 3>>& triangles,
               internal::TextBuffer& out) {
  // Binary STL is little endian by definition; the records are copied as the host stores them.
#if defined(__BYTE_ORDER__)
  static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "binary STL output needs a little "
                                                           "endian host");
#endif
  char header[80] = "labelmesh binary STL";
  out.write(header, sizeof(header));
  out.write_binary(static_cast<std::uint32_t>(triangles.size()));
  for (const auto& t : triangles) {
    const Point<3>& a = vertices[t[0]];
    const Point<3>& b = vertices[t[1]];
    const Point<3>& c = vertices[t[2]];
    Point<3> normal = (b - a).cross(c - a);
    const double norm = normal.norm();
    if (norm > 0)
      normal /= norm;
    float record[12];
    for (int d = 0; d < 3; ++d) {
      record[d] = static_cast<float>(normal[d]);
      record[3 + d] = static_cast<float>(a[d]);
      record[6 + d] = static_cast<float>(b[d]);
      record[9 + d] = static_cast<float>(c[d]);
    }
    out.write(record, sizeof(record));
    out.write_binary(std::uint16_t(0));
  }
}

void write_ply(const std::vector<Point<3>>& vertices,
               const std::vector<std::array<std::uint32_t, 3>>& triangles,
               internal::TextBuffer& out) {
  out << "ply\nformat ascii 1.0\ncomment labelmesh surface\nelement vertex " << vertices.size()
      << "\nproperty double x\nproperty double y\nproperty double z\nelement face "
      << triangles.size() << "\nproperty list uchar uint vertex_indices\nend_header\n";
  for (const auto& p : vertices)
    out << p[0] << ' ' << p[1] << ' ' << p[2] << '\n';
  for (const auto& t : triangles)
    out << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
}

void write_obj_vertices(const std::vector<Point<3>>& vertices, internal::TextBuffer& out) {
  for (const auto& p : vertices)
    out << "v " << p[0] << ' ' << p[1] << ' ' << p[2] << '\n';
}

} // namespace

bool is_supported_surface_extension(const std::string& filename_or_extension) {
  const std::string extension = file_extension(filename_or_extension);
  return extension == ".stl" || extension == ".ply" || extension == ".obj";
}

void write_surface(const std::vector<Point<3>>& vertices,
                   const std::vector<std::array<std::uint32_t, 3>>& triangles,
                   const std::string& filename) {
  const std::string extension = file_extension(filename);
  if (!is_supported_surface_extension(extension))
    throw Error("unknown surface format '" + extension + "' (use .stl, .ply or .obj)");
  check_indices(triangles, vertices.size(), filename);
  if (extension == ".stl" && triangles.size() > 0xffffffffu)
    throw Error("cannot write " + filename + ": too many triangles for STL");

  AtomicFile file(filename);
  {
    internal::TextBuffer out(file.stream());
    if (extension == ".stl") {
      write_stl(vertices, triangles, out);
    } else if (extension == ".ply") {
      write_ply(vertices, triangles, out);
    } else {
      out << "# labelmesh surface\n";
      write_obj_vertices(vertices, out);
      for (const auto& t : triangles)
        out << "f " << std::size_t(t[0]) + 1 << ' ' << std::size_t(t[1]) + 1 << ' '
            << std::size_t(t[2]) + 1 << '\n';
    }
  }
  file.commit();
}

void write_polylines(const std::vector<Point<2>>& vertices,
                     const std::vector<std::vector<std::uint32_t>>& polylines,
                     const std::string& filename) {
  const std::string extension = file_extension(filename);
  if (extension != ".vtu" && extension != ".obj")
    throw Error("unknown polyline format '" + extension + "' (use .vtu or .obj)");
  check_indices(polylines, vertices.size(), filename);

  AtomicFile file(filename);
  {
    internal::TextBuffer out(file.stream());
    if (extension == ".obj") {
      out << "# labelmesh polylines\n";
      for (const auto& p : vertices)
        out << "v " << p[0] << ' ' << p[1] << " 0\n";
      for (const auto& line : polylines) {
        if (line.empty())
          continue;
        out << 'l';
        for (const std::uint32_t v : line)
          out << ' ' << std::size_t(v) + 1;
        out << '\n';
      }
    } else {
      // Small data: ASCII keeps this writer short.
      out << "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" "
             "byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <UnstructuredGrid>\n"
          << "    <Piece NumberOfPoints=\"" << vertices.size() << "\" NumberOfCells=\""
          << polylines.size() << "\">\n      <Points>\n"
          << "        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" "
             "format=\"ascii\">\n";
      for (const auto& p : vertices)
        out << p[0] << ' ' << p[1] << " 0\n";
      out << "        </DataArray>\n      </Points>\n      <Cells>\n"
          << "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n";
      for (const auto& line : polylines)
        for (const std::uint32_t v : line)
          out << v << '\n';
      out << "        </DataArray>\n"
          << "        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n";
      std::size_t offset = 0;
      for (const auto& line : polylines) {
        offset += line.size();
        out << offset << '\n';
      }
      out << "        </DataArray>\n"
          << "        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n";
      for (std::size_t i = 0; i < polylines.size(); ++i)
        out << "4\n"; // VTK_POLY_LINE
      out << "        </DataArray>\n      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n"
          << "</VTKFile>\n";
    }
  }
  file.commit();
}

} // namespace labelmesh
