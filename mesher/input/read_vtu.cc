// VTK XML UnstructuredGrid as vtu_writer.cc writes it: one Piece, Points, connectivity, offsets,
// types and the cell data MaterialID, all "appended" raw binary in the host's byte order with
// UInt64 (or UInt32) block headers. Inline ASCII, base64 and compressed data are refused by name
// (read_vtu_field.cc reads those, for one field).
#include "mesher/input/mesh_input.h"
#include "mesher/input/vtk_xml.h"

#include <cmath>
#include <map>

namespace labelmesh::input {

namespace {

struct ArrayTag {
  VtkScalar type = VtkScalar::UInt8;
  std::uint64_t offset = 0;
  std::uint64_t components = 1;
};

} // namespace

RawMesh read_vtu(const std::string& path, const std::string& bytes) {
  const auto fail = [&](const std::string& what) -> void { throw Error(path + ": " + what); };
  RawMesh raw;
  raw.format = "VTK XML UnstructuredGrid (.vtu)";
  if (bytes.find("<VTKFile") == std::string::npos)
    fail("not a VTK XML file (no <VTKFile>)");
  const std::string_view all(bytes);
  const auto vtk_tag_start = all.find("<VTKFile");
  const auto vtk_tag_end = all.find('>', vtk_tag_start);
  if (vtk_tag_end == std::string_view::npos)
    fail("the file ends in <VTKFile> (truncated?)");
  const std::string_view vtk_tag = all.substr(vtk_tag_start, vtk_tag_end - vtk_tag_start);
  if (attribute(vtk_tag, "type") != "UnstructuredGrid")
    fail("not a VTK UnstructuredGrid (type '" + attribute(vtk_tag, "type") + "')");
  if (!attribute(vtk_tag, "compressor").empty())
    fail("compressed .vtu data is not read (labelmesh writes raw appended data)");
  const std::string order = attribute(vtk_tag, "byte_order");
  if (order != (host_is_little_endian() ? "LittleEndian" : "BigEndian"))
    fail("byte order '" + order + "' is not this machine's");
  const std::string header_type = attribute(vtk_tag, "header_type");
  const std::size_t header_bytes = header_type == "UInt64" ? 8 : 4;
  if (!header_type.empty() && header_type != "UInt64" && header_type != "UInt32")
    fail("unknown header_type '" + header_type + "'");

  const auto appended = all.find("<AppendedData");
  if (appended == std::string_view::npos)
    fail("no <AppendedData> section (only appended raw data is read, as labelmesh writes it)");
  const std::string_view xml = all.substr(0, appended);
  const auto appended_end = all.find('>', appended);
  if (appended_end == std::string_view::npos)
    fail("the file ends in <AppendedData> (truncated?)");
  if (attribute(all.substr(appended, appended_end - appended), "encoding") != "raw")
    fail("appended data is not raw (base64 is not read)");
  const auto marker = all.find('_', appended_end);
  if (marker == std::string_view::npos)
    fail("no '_' starting the appended data (truncated?)");
  const std::size_t base = marker + 1;
  const auto last = bytes.find_last_not_of(" \t\r\n");
  if (last == std::string::npos || last + 1 < 10 ||
      bytes.compare(last + 1 - 10, 10, "</VTKFile>") != 0)
    fail("the file does not end with </VTKFile> (truncated?)");

  const auto piece_at = xml.find("<Piece");
  if (piece_at == std::string_view::npos)
    fail("no <Piece>");
  if (xml.find("<Piece", piece_at + 1) != std::string_view::npos)
    fail("more than one <Piece> (labelmesh writes one)");
  const std::string_view piece = xml.substr(piece_at, xml.find('>', piece_at) - piece_at);
  const auto count_of = [&](const std::string& name) {
    const std::string text = attribute(piece, name);
    TextReader number(path, text);
    if (text.empty())
      fail("<Piece> has no " + name);
    const std::int64_t n = number.to_integer(text, name);
    if (n < 0)
      fail(name + " is negative");
    return std::uint64_t(n);
  };
  const std::uint64_t n_points = count_of("NumberOfPoints");
  const std::uint64_t n_cells = count_of("NumberOfCells");
  // Before anything is allocated: the smallest arrays these counts need must fit in the file.
  if (n_points > bytes.size() / 12 || n_cells > bytes.size() / 6)
    fail(std::to_string(n_points) + " points and " + std::to_string(n_cells) +
         " cells do not fit in a file of " + std::to_string(bytes.size()) +
         " bytes (truncated, or wrong counts)");

  std::map<std::string, ArrayTag> arrays;
  for (auto at = xml.find("<DataArray"); at != std::string_view::npos;
       at = xml.find("<DataArray", at + 1)) {
    const std::string_view tag = xml.substr(at, xml.find('>', at) - at);
    const std::string name = attribute(tag, "Name");
    if (attribute(tag, "format") != "appended")
      fail("array '" + name + "' is not appended data (format '" + attribute(tag, "format") +
           "'; labelmesh writes appended raw data)");
    ArrayTag a;
    const std::string type = attribute(tag, "type");
    if (!vtk_scalar(type))
      fail("array '" + name + "' has unknown type '" + type + "'");
    a.type = *vtk_scalar(type);
    TextReader number(path, "");
    const std::string offset = attribute(tag, "offset");
    a.offset = std::uint64_t(number.to_integer(offset, "offset of array '" + name + "'"));
    const std::string components = attribute(tag, "NumberOfComponents");
    if (!components.empty())
      a.components = std::uint64_t(number.to_integer(components, "NumberOfComponents"));
    arrays[name] = a;
  }
  // One array's data: checks its block header against the expected size and the file's end.
  const auto data_of = [&](const std::string& name, std::uint64_t count,
                           std::uint64_t components) -> const char* {
    const auto it = arrays.find(name);
    if (it == arrays.end())
      fail("no array '" + name + "'");
    const ArrayTag& a = it->second;
    if (a.components != components)
      fail("array '" + name + "' has " + std::to_string(a.components) + " components, expected " +
           std::to_string(components));
    if (a.offset > bytes.size() || base + a.offset + header_bytes > bytes.size())
      fail("array '" + name + "' starts beyond the end of the file (truncated?)");
    const char* p = bytes.data() + base + a.offset;
    const std::uint64_t size = vtk_header_word(p, header_bytes == 8);
    const std::uint64_t expected = count * components * size_of(a.type);
    if (size != expected)
      fail("array '" + name + "' holds " + std::to_string(size) + " bytes, " +
           std::to_string(count) + " values need " + std::to_string(expected));
    if (size > bytes.size() - (base + a.offset + header_bytes))
      fail("array '" + name + "' is cut short by the end of the file (truncated)");
    return p + header_bytes;
  };

  // Cell types first: they decide the kind of mesh.
  const char* types = data_of("types", n_cells, 1);
  const VtkScalar types_type = arrays["types"].type;
  int vtk_type = 0;
  for (std::uint64_t c = 0; c < n_cells; ++c) {
    const int t = int(vtk_element(types_type, types, c));
    if (c == 0)
      vtk_type = t;
    else if (t != vtk_type)
      fail("mixed cell types (" + std::to_string(vtk_type) + " and " + std::to_string(t) +
           "); labelmesh writes one type per mesh");
  }
  switch (vtk_type) {
  case 5:
    raw.dim = 2;
    raw.cube = false;
    break;
  case 10:
    raw.dim = 3;
    raw.cube = false;
    break;
  case 9:
    raw.dim = 2;
    raw.cube = true;
    break;
  case 12:
    raw.dim = 3;
    raw.cube = true;
    break;
  case 0:
    if (n_cells == 0)
      fail("the file holds no cells");
    [[fallthrough]];
  default:
    fail("cell type " + std::to_string(vtk_type) +
         " is not a triangle (5), quad (9), tetrahedron (10) or hexahedron (12)");
  }
  const std::uint64_t nv = raw.vertices_per_cell();

  const char* points = data_of("Points", n_points, 3);
  raw.coordinates.resize(3 * n_points);
  for (std::uint64_t i = 0; i < 3 * n_points; ++i)
    raw.coordinates[i] = vtk_element(arrays["Points"].type, points, i);

  const char* offsets = data_of("offsets", n_cells, 1);
  for (std::uint64_t c = 0; c < n_cells; ++c)
    if (vtk_element(arrays["offsets"].type, offsets, c) != double((c + 1) * nv))
      fail("offsets of cell " + std::to_string(c + 1) + " do not match " + std::to_string(nv) +
           " vertices per cell");
  const char* connectivity = data_of("connectivity", n_cells * nv, 1);
  raw.cells.resize(n_cells * nv);
  for (std::uint64_t i = 0; i < n_cells * nv; ++i) {
    const double v = vtk_element(arrays["connectivity"].type, connectivity, i);
    if (!(v >= 0 && v < double(n_points)))
      fail("cell " + std::to_string(i / nv + 1) + " refers to point " +
           (std::isfinite(v) ? std::to_string(static_cast<long long>(v)) : std::string("nan")) +
           ", the file has " + std::to_string(n_points) + " (0-based)");
    raw.cells[i] = static_cast<std::uint32_t>(v);
  }
  const char* materials = data_of("MaterialID", n_cells, 1);
  raw.materials.resize(n_cells);
  for (std::uint64_t c = 0; c < n_cells; ++c) {
    const double m = vtk_element(arrays["MaterialID"].type, materials, c);
    if (m != std::floor(m) || m < -2147483648.0 || m > 2147483647.0)
      fail("MaterialID of cell " + std::to_string(c + 1) + " is no 32-bit label");
    raw.materials[c] = static_cast<Label>(m);
  }
  return raw;
}

} // namespace labelmesh::input
