#include "mesher/input/read_vtu_field.h"

#include "mesher/core/types.h"
#include "mesher/input/mesh_input.h"
#include "mesher/input/vtk_data_array.h"
#include "mesher/input/vtk_xml.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <set>
#include <sstream>

namespace labelmesh {

namespace {

using input::XmlScanner;
using input::XmlTag;

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw Error(input::one_line(path + ": " + what));
}

std::string number(double x) {
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
}

// A <DataArray>: its tag and the text up to </DataArray>.
struct ArrayRef {
  std::string name;
  std::string_view tag;
  std::string_view text;
};

struct PieceArrays {
  std::string_view tag; // <Piece ...>
  std::optional<ArrayRef> points, connectivity, offsets;
  std::vector<ArrayRef> cell_data, point_data;
};

// What one VTK XML file holds, as views into its bytes.
struct VtkFile {
  std::string type; // UnstructuredGrid, PUnstructuredGrid, ...
  input::VtkBinaryLayout layout;
  std::vector<PieceArrays> pieces;
};

input::VtkBinaryLayout binary_layout(const std::string& path, const XmlTag& vtk_file) {
  const auto fail = [&](const std::string& what) { labelmesh::fail(path, what); };
  input::VtkBinaryLayout layout;
  const std::string order = vtk_file.attribute("byte_order");
  if (order == "LittleEndian" || order == "BigEndian")
    layout.swap_bytes = (order == "LittleEndian") != input::host_is_little_endian();
  else if (!order.empty())
    fail("byte_order '" + order.substr(0, 40) + "' is not LittleEndian or BigEndian");
  const std::string header_type = vtk_file.attribute("header_type");
  if (!header_type.empty() && header_type != "UInt32" && header_type != "UInt64")
    fail("header_type '" + header_type.substr(0, 40) + "' is not UInt32 or UInt64");
  layout.header_uint64 = header_type == "UInt64";
  const std::string compressor = vtk_file.attribute("compressor");
  if (!compressor.empty() && compressor != "vtkZLibDataCompressor")
    fail("compressor '" + compressor.substr(0, 40) + "' is not read (only vtkZLibDataCompressor)");
  layout.zlib = !compressor.empty();
  return layout;
}

VtkFile scan(const std::string& path, std::string_view bytes) {
  const auto fail = [&](const std::string& what) { labelmesh::fail(path, what); };
  XmlScanner xml(path, bytes);
  XmlTag tag;
  do
    if (!xml.next(tag))
      fail("not a VTK XML file (no <VTKFile>)");
  while (tag.closing);
  if (tag.name != "VTKFile")
    fail("not a VTK XML file (it starts with <" + std::string(tag.name.substr(0, 40)) + ">)");
  VtkFile file;
  file.type = tag.attribute("type");
  file.layout = binary_layout(path, tag);

  std::vector<std::string_view> open; // the elements around the current tag
  const auto inside = [&](std::string_view name) {
    return std::find(open.begin(), open.end(), name) != open.end();
  };
  while (xml.next(tag)) {
    if (tag.closing) {
      const auto it = std::find(open.rbegin(), open.rend(), tag.name);
      if (it != open.rend())
        open.erase(std::next(it).base(), open.end());
      continue;
    }
    if (tag.name == "AppendedData") {
      // Raw appended data may hold any byte: no tag is looked for past this one.
      const std::string encoding = tag.attribute("encoding");
      if (encoding != "raw" && encoding != "base64")
        fail("<AppendedData> encoding '" + encoding.substr(0, 40) + "' is not raw or base64");
      file.layout.appended_base64 = encoding == "base64";
      std::size_t marker = tag.end;
      while (marker < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[marker])))
        ++marker;
      if (marker >= bytes.size() || bytes[marker] != '_')
        fail("no '_' starts the appended data (truncated?)");
      std::size_t end = bytes.rfind("</AppendedData>");
      if (end == std::string_view::npos || end <= marker)
        end = bytes.size();
      file.layout.appended = bytes.substr(marker + 1, end - marker - 1);
      break;
    }
    if (tag.name == "Piece" && !inside("Piece"))
      file.pieces.push_back({tag.text, {}, {}, {}, {}, {}});
    if (tag.name == "DataArray") {
      ArrayRef array{tag.attribute("Name"), tag.text, {}};
      if (!tag.self_closing)
        array.text = xml.content_until("DataArray");
      if (!inside("Piece") || open.empty())
        continue;
      PieceArrays& piece = file.pieces.back();
      const std::string_view parent = open.back();
      if (parent == "Points" && !piece.points)
        piece.points = array;
      else if (parent == "Cells" && array.name == "connectivity")
        piece.connectivity = array;
      else if (parent == "Cells" && array.name == "offsets")
        piece.offsets = array;
      else if (parent == "CellData")
        piece.cell_data.push_back(array);
      else if (parent == "PointData")
        piece.point_data.push_back(array);
      continue;
    }
    if (!tag.self_closing)
      open.push_back(tag.name);
  }
  const std::size_t last = bytes.find_last_not_of(" \t\r\n");
  constexpr std::string_view closing = "</VTKFile>";
  if (last == std::string_view::npos || last + 1 < closing.size() ||
      bytes.substr(last + 1 - closing.size(), closing.size()) != closing)
    fail("the file does not end with </VTKFile> (truncated?)");
  return file;
}

std::uint64_t count(const std::string& path, const std::string& where, std::string_view tag,
                    const std::string& name, const std::string& fallback = "") {
  std::string text = input::attribute(tag, name);
  if (text.empty())
    text = fallback;
  std::uint64_t n = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), n);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size())
    fail(path, where + name + " '" + text.substr(0, 40) + "' is not a count");
  return n;
}

std::string names_of(const std::vector<ArrayRef>& arrays) {
  if (arrays.empty())
    return "none";
  std::string names;
  for (std::size_t i = 0; i < arrays.size() && i < 20; ++i)
    names += (i ? ", '" : "'") + arrays[i].name + "'";
  return arrays.size() > 20 ? names + ", ..." : names;
}

// Appends the cells of every piece of an UnstructuredGrid file to `field`.
void read_grid(const std::string& path, const VtkFile& file, const std::string& name,
               VtuCellField& field) {
  if (file.pieces.empty())
    fail(path, "no <Piece> in the file");
  for (std::size_t p = 0; p < file.pieces.size(); ++p) {
    const PieceArrays& piece = file.pieces[p];
    const std::string where = file.pieces.size() > 1 ? "piece " + std::to_string(p + 1) + ": " : "";
    const auto fail = [&](const std::string& what) { labelmesh::fail(path, where + what); };
    const std::uint64_t n_points = count(path, where, piece.tag, "NumberOfPoints");
    const std::uint64_t n_cells = count(path, where, piece.tag, "NumberOfCells");
    if (n_cells == 0)
      continue; // deal.II writes such pieces, on ranks without cells, without points
    if (!piece.points)
      fail("no <Points> array");
    if (!piece.connectivity || !piece.offsets)
      fail("no 'connectivity' and 'offsets' arrays in <Cells>");

    const ArrayRef* array = nullptr;
    for (const ArrayRef& a : piece.cell_data)
      if (a.name == name && !array)
        array = &a;
    const bool from_points = !array;
    for (const ArrayRef& a : piece.point_data)
      if (a.name == name && !array)
        array = &a;
    if (!array)
      fail("no field '" + name + "' (cell data: " + names_of(piece.cell_data) +
           "; point data: " + names_of(piece.point_data) + ")");
    const std::uint64_t components =
        count(path, where + "field '" + name + "': ", array->tag, "NumberOfComponents", "1");
    if (components != 1)
      fail("field '" + name + "' has " + std::to_string(components) +
           " components; a size field needs one component");
    if (count(path, where + "Points: ", piece.points->tag, "NumberOfComponents", "1") != 3)
      fail("the Points array does not have 3 components");
    if (n_points > std::numeric_limits<std::uint64_t>::max() / 3)
      fail("NumberOfPoints " + std::to_string(n_points) + " is too large");

    const auto read = [&](const ArrayRef& a, const std::string& what, std::uint64_t n) {
      return input::read_data_array(path, where + what, file.layout, a.tag, a.text, n);
    };
    const std::vector<double> offsets = read(*piece.offsets, "array 'offsets'", n_cells);
    // Offsets end each cell's points in connectivity: every cell has at least one point.
    double previous = 0;
    for (std::uint64_t c = 0; c < n_cells; ++c) {
      if (!(offsets[c] > previous) || offsets[c] != std::floor(offsets[c]) ||
          offsets[c] > 9007199254740992.0)
        fail("offset of cell " + std::to_string(c + 1) +
             " is not an integer past the previous one (offsets must increase)");
      previous = offsets[c];
    }
    const auto n_entries = static_cast<std::uint64_t>(previous);
    const std::vector<double> connectivity =
        read(*piece.connectivity, "array 'connectivity'", n_entries);
    const std::vector<double> points = read(*piece.points, "the Points array", 3 * n_points);
    for (std::uint64_t i = 0; i < points.size(); ++i)
      if (!std::isfinite(points[i]))
        fail("point " + std::to_string(i / 3 + 1) + " has a non-finite coordinate");
    for (std::uint64_t i = 0; i < n_entries; ++i) {
      const double v = connectivity[i];
      if (!(v >= 0 && v < double(n_points) && v == std::floor(v)))
        fail("connectivity entry " + std::to_string(i + 1) + " (" + number(v) +
             ") is not one of the " + std::to_string(n_points) + " points (0-based)");
    }
    const std::vector<double> values =
        read(*array, "field '" + name + "'", from_points ? n_points : n_cells);
    for (std::uint64_t i = 0; i < values.size(); ++i)
      if (!std::isfinite(values[i]))
        fail("field '" + name + "' is not finite at " + (from_points ? "point " : "cell ") +
             std::to_string(i + 1));

    field.from_point_data = field.from_point_data || from_points;
    std::size_t entry = 0;
    for (std::uint64_t c = 0; c < n_cells; ++c) {
      std::array<double, 3> lower, upper;
      lower.fill(std::numeric_limits<double>::infinity());
      upper.fill(-std::numeric_limits<double>::infinity());
      double sum = 0;
      const std::size_t first = entry;
      for (; entry < static_cast<std::size_t>(offsets[c]); ++entry) {
        const auto v = static_cast<std::size_t>(connectivity[entry]);
        for (int d = 0; d < 3; ++d) {
          lower[d] = std::min(lower[d], points[3 * v + d]);
          upper[d] = std::max(upper[d], points[3 * v + d]);
        }
        if (from_points)
          sum += values[v];
      }
      field.lower.push_back(lower);
      field.upper.push_back(upper);
      field.values.push_back(from_points ? sum / double(entry - first) : values[c]);
    }
  }
}

// The pieces a .pvtu lists, read one after the other; an error in one names both files.
void read_pvtu(const std::string& path, const VtkFile& file, const std::string& name,
               VtuCellField& field) {
  namespace fs = std::filesystem;
  const auto fail = [&](const std::string& what) { labelmesh::fail(path, what); };
  if (file.pieces.empty())
    fail("no <Piece Source=...> in the .pvtu");
  const fs::path directory = fs::path(path).parent_path();
  std::set<std::string> seen;
  for (const PieceArrays& piece : file.pieces) {
    const std::string source = input::attribute(piece.tag, "Source");
    if (source.empty())
      fail("a <Piece> has no Source");
    const fs::path piece_path = directory / source;
    std::error_code ec;
    if (fs::equivalent(piece_path, path, ec))
      fail("piece '" + source + "' is this .pvtu itself");
    fs::path canonical = fs::weakly_canonical(piece_path, ec);
    if (ec)
      canonical = piece_path.lexically_normal();
    if (!seen.insert(canonical.string()).second)
      fail("piece '" + source + "' is listed twice");
    try {
      const std::string bytes = input::read_whole_file(piece_path.string());
      const VtkFile piece_file = scan(piece_path.string(), bytes);
      if (piece_file.type != "UnstructuredGrid")
        labelmesh::fail(piece_path.string(), "a piece must be an UnstructuredGrid (.vtu), not '" +
                                                 piece_file.type.substr(0, 40) + "'");
      read_grid(piece_path.string(), piece_file, name, field);
    } catch (const Error& e) {
      fail(std::string("piece ") + e.what());
    }
  }
}

} // namespace

VtuCellField read_vtu_cell_field(const std::string& path, const std::string& name) {
  if (name.empty())
    fail(path, "no field name given");
  const std::string bytes = input::read_whole_file(path);
  const VtkFile file = scan(path, bytes);
  VtuCellField field;
  field.name = name;
  if (file.type == "PUnstructuredGrid")
    read_pvtu(path, file, name, field);
  else if (file.type == "UnstructuredGrid")
    read_grid(path, file, name, field);
  else
    fail(path, "not a VTK UnstructuredGrid or PUnstructuredGrid (type '" + file.type.substr(0, 40) +
                   "')");
  if (field.values.empty())
    fail(path, "the file holds no cells");
  return field;
}

} // namespace labelmesh
