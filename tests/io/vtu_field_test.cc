// One scalar per cell from VTK XML files (mesher/input/read_vtu_field.h), the size field of the
// adaptive octree: labelmesh's own .vtu, tiny files written here in every encoding VTK has
// (ascii, base64, appended raw and base64, zlib in one or several blocks, both byte orders, both
// header types, every scalar type), .pvtu records, and hostile files, which must each give one
// line naming the file (every prefix and every byte changed of the tiny files too).
#include "mesher/elements/hex_builder.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/input/read_vtu_field.h"
#include "mesher/output/vtu_writer.h"
#include "mesher/volume/phantoms.h"
#include "tests/io/expect_error.h"
#include "tests/io/scratch_dir.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>

namespace labelmesh {
namespace {

namespace fs = std::filesystem;

// A new file each time: rewriting a file in place makes ext4 flush it to disk on close
// (auto_da_alloc), which costs milliseconds for each of the thousands of hostile variants.
void spit(const std::string& path, const std::string& bytes) {
  fs::create_directories(fs::path(path).parent_path());
  fs::remove(path);
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The reader refuses `path`: one line naming it and containing `needle`.
void expect_refused(const std::string& path, const std::string& needle,
                    const std::string& field = "size") {
  SCOPED_TRACE(path + " [" + needle + "]");
  const std::string what = test::expect_error([&] { read_vtu_cell_field(path, field); }, needle);
  EXPECT_NE(what.find(path), std::string::npos) << what;
}

// Every bounding box holds its cell's vertices, and touches them on each side.
template <typename Mesh>
void expect_boxes_of_cells(const VtuCellField& field, const Mesh& mesh, int dim) {
  ASSERT_EQ(field.lower.size(), mesh.cells.size());
  ASSERT_EQ(field.upper.size(), mesh.cells.size());
  for (std::size_t c = 0; c < mesh.cells.size(); ++c)
    for (int d = 0; d < 3; ++d) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (const auto v : mesh.cells[c]) {
        const double x = d < dim ? mesh.vertices[v][d] : 0.0;
        lo = std::min(lo, x);
        hi = std::max(hi, x);
      }
      ASSERT_EQ(field.lower[c][d], lo) << "cell " << c << " axis " << d;
      ASSERT_EQ(field.upper[c][d], hi) << "cell " << c << " axis " << d;
    }
}

TEST(VtuField, LabelmeshTetMeshGivesItsMaterials) {
  const TetMesh mesh = mesh_tetrahedra(phantoms::nested_spheres<3>(10), {});
  const std::string path = temp("field_tets.vtu");
  write_vtu(mesh, path);
  const VtuCellField field = read_vtu_cell_field(path, "MaterialID");
  EXPECT_EQ(field.name, "MaterialID");
  EXPECT_FALSE(field.from_point_data);
  ASSERT_EQ(field.values.size(), mesh.n_cells());
  for (std::size_t c = 0; c < mesh.n_cells(); ++c)
    ASSERT_EQ(field.values[c], double(mesh.materials[c])) << "cell " << c;
  expect_boxes_of_cells(field, mesh, 3);
}

TEST(VtuField, LabelmeshTrianglesAndHexahedra) {
  const auto triangles = mesh_triangles(phantoms::nested_spheres<2>(12), {});
  write_vtu(triangles, temp("field_triangles.vtu"));
  const VtuCellField flat = read_vtu_cell_field(temp("field_triangles.vtu"), "MaterialID");
  ASSERT_EQ(flat.values.size(), triangles.n_cells());
  for (std::size_t c = 0; c < triangles.n_cells(); ++c)
    ASSERT_EQ(flat.values[c], double(triangles.materials[c]));
  expect_boxes_of_cells(flat, triangles, 2); // z = 0

  const HexMesh hexes = mesh_hexahedra(phantoms::nested_spheres<3>(8), {});
  write_vtu(hexes, temp("field_hexes.vtu"));
  const VtuCellField cubes = read_vtu_cell_field(temp("field_hexes.vtu"), "MaterialID");
  ASSERT_EQ(cubes.values.size(), hexes.n_cells());
  for (std::size_t c = 0; c < hexes.n_cells(); ++c)
    ASSERT_EQ(cubes.values[c], double(hexes.materials[c]));
  expect_boxes_of_cells(cubes, hexes, 3);
}

// ---------------------------------------------------------------------------------------------
// Tiny files: five points, a tetrahedron and a triangle, written in any encoding.

struct Array {
  std::string name; // "" writes no Name (as deal.II writes its Points)
  std::string type;
  int components = 1;
  std::vector<double> values;
};

struct Piece {
  std::vector<double> points; // 3 per point
  std::vector<std::vector<double>> cells;
  std::vector<double> types;
  std::vector<Array> point_data, cell_data;
  std::string n_cells; // NumberOfCells as written; "" the true count
};

struct Encoding {
  std::string format = "ascii"; // ascii, binary, appended
  bool appended_base64 = false;
  bool joint_base64 = false; // binary: header and data in one base64 stream (VTK uses two)
  bool zlib = false;
  std::size_t block_size = 0; // zlib: bytes per block; 0: one block (as deal.II writes)
  bool header64 = false;
  bool big_endian = false;
  std::string points_type = "Float64", index_type = "Int64";
  // Hostile variants.
  bool garbage_zlib = false;      // compressed bytes replaced by garbage
  bool cut_zlib = false;          // the zlib streams lose their last bytes
  std::uint64_t lie_n_blocks = 0; // compression header block count instead of the true one
  std::string compressor = "vtkZLibDataCompressor";
};

bool host_little() {
  const std::uint16_t one = 1;
  unsigned char first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

template <typename T>
void put(std::string& out, T x, bool big_endian) {
  char b[sizeof(T)];
  std::memcpy(b, &x, sizeof(T));
  if (big_endian == host_little())
    std::reverse(b, b + sizeof(T));
  out.append(b, sizeof(T));
}

std::string typed(const std::string& type, const std::vector<double>& values, bool big_endian) {
  std::string out;
  for (const double v : values) {
    if (type == "Float64")
      put(out, v, big_endian);
    else if (type == "Float32")
      put(out, float(v), big_endian);
    else if (type == "Int8")
      put(out, std::int8_t(v), big_endian);
    else if (type == "UInt8")
      put(out, std::uint8_t(v), big_endian);
    else if (type == "Int16")
      put(out, std::int16_t(v), big_endian);
    else if (type == "UInt16")
      put(out, std::uint16_t(v), big_endian);
    else if (type == "Int32")
      put(out, std::int32_t(v), big_endian);
    else if (type == "UInt32")
      put(out, std::uint32_t(v), big_endian);
    else if (type == "Int64")
      put(out, std::int64_t(v), big_endian);
    else if (type == "UInt64")
      put(out, std::uint64_t(v), big_endian);
    else
      throw std::logic_error("type " + type);
  }
  return out;
}

std::string base64(const std::string& bytes) {
  static const char digits[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::size_t n = std::min<std::size_t>(3, bytes.size() - i);
    std::uint32_t group = 0;
    for (std::size_t k = 0; k < 3; ++k)
      group = group << 8 | (k < n ? static_cast<unsigned char>(bytes[i + k]) : 0u);
    for (std::size_t k = 0; k < 4; ++k)
      out += k <= n ? digits[(group >> (18 - 6 * k)) & 63] : '=';
  }
  return out;
}

// A binary array as VTK lays it out: its header, and its (compressed) data.
std::pair<std::string, std::string> block(const std::string& data, const Encoding& e) {
  const auto word = [&](std::uint64_t x) {
    std::string w;
    if (e.header64)
      put(w, x, e.big_endian);
    else
      put(w, std::uint32_t(x), e.big_endian);
    return w;
  };
  if (!e.zlib)
    return {word(data.size()), data};
  const std::size_t size = e.block_size ? e.block_size : data.size();
  const std::size_t n = (data.size() + size - 1) / size;
  std::string header = word(e.lie_n_blocks ? e.lie_n_blocks : n) + word(size) +
                       word(e.block_size ? data.size() % size : size);
  std::string payload;
  for (std::size_t b = 0; b < n; ++b) {
    const std::string part = data.substr(b * size, size);
    std::string z(compressBound(part.size()), '\0');
    uLongf z_size = z.size();
    if (compress2(reinterpret_cast<Bytef*>(z.data()), &z_size,
                  reinterpret_cast<const Bytef*>(part.data()), part.size(), 6) != Z_OK)
      throw std::logic_error("compress2");
    z.resize(z_size);
    if (e.garbage_zlib)
      std::fill(z.begin(), z.end(), 'x');
    if (e.cut_zlib)
      z.resize(z.size() - 3);
    header += word(z.size());
    payload += z;
  }
  return {header, payload};
}

std::string ascii(const std::vector<double>& values) {
  std::ostringstream s;
  s.precision(17);
  for (const double v : values)
    s << v << ' ';
  return s.str();
}

std::vector<double> flat(const std::vector<std::vector<double>>& lists) {
  std::vector<double> all;
  for (const auto& l : lists)
    all.insert(all.end(), l.begin(), l.end());
  return all;
}

std::string vtu_text(const std::vector<Piece>& pieces, const Encoding& e,
                     const std::string& type = "UnstructuredGrid") {
  std::string appended;
  const auto data_array = [&](const Array& a) {
    std::string tag = "<DataArray type=\"" + a.type + "\"";
    if (!a.name.empty())
      tag += " Name=\"" + a.name + "\"";
    if (a.components != 1)
      tag += " NumberOfComponents=\"" + std::to_string(a.components) + "\"";
    tag += " format=\"" + e.format + "\"";
    if (e.format == "ascii")
      return tag + ">\n" + ascii(a.values) + "\n</DataArray>\n";
    const auto [header, data] = block(typed(a.type, a.values, e.big_endian), e);
    if (e.format == "binary")
      return tag + ">\n" +
             (e.joint_base64 ? base64(header + data) : base64(header) + base64(data)) +
             "\n</DataArray>\n";
    tag += " offset=\"" + std::to_string(appended.size()) + "\"/>\n";
    appended += e.appended_base64 ? base64(header) + base64(data) : header + data;
    return tag;
  };
  std::string s = "<?xml version=\"1.0\"?>\n<!-- vtu_field_test: <DataArray Name=\"decoy\"> -->\n";
  s += "<VTKFile type=\"" + type + "\" version=\"1.0\" byte_order=\"" +
       (e.big_endian ? "BigEndian" : "LittleEndian") + "\" header_type=\"" +
       (e.header64 ? "UInt64" : "UInt32") + "\"";
  if (e.zlib)
    s += " compressor=\"" + e.compressor + "\"";
  s += ">\n<UnstructuredGrid>\n";
  for (const Piece& p : pieces) {
    s += "<Piece NumberOfPoints=\"" + std::to_string(p.points.size() / 3) + "\" NumberOfCells=\"" +
         (p.n_cells.empty() ? std::to_string(p.cells.size()) : p.n_cells) + "\">\n";
    s += "<PointData Scalars=\"h\">\n";
    for (const Array& a : p.point_data)
      s += data_array(a);
    s += "</PointData>\n<CellData Scalars=\"size\">\n";
    for (const Array& a : p.cell_data)
      s += data_array(a);
    s += "</CellData>\n<Points>\n" + data_array({"", e.points_type, 3, p.points}) + "</Points>\n";
    std::vector<double> offsets;
    double end = 0;
    for (const auto& cell : p.cells)
      offsets.push_back(end += double(cell.size()));
    s += "<Cells>\n" + data_array({"connectivity", e.index_type, 1, flat(p.cells)}) +
         data_array({"offsets", e.index_type, 1, offsets}) +
         data_array({"types", "UInt8", 1, p.types}) + "</Cells>\n</Piece>\n";
  }
  s += "</UnstructuredGrid>\n";
  if (e.format == "appended")
    s += std::string("<AppendedData encoding=\"") + (e.appended_base64 ? "base64" : "raw") +
         "\">\n   _" + appended + "\n</AppendedData>\n";
  return s + "</VTKFile>\n";
}

// Cell 0: a tetrahedron with box [0,1]^3; cell 1: a triangle with box [0,2]x[0,3]x[0,4]; both
// shifted by `shift` in x. Cell data "size" (3, 7) and "fine" (1/8, 1/1000); point data "h"
// (1..5, means 2.5 and 10/3) and "velocity" (three components).
Piece tiny_piece(const std::string& field_type, double shift = 0) {
  Piece p;
  p.points = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 2, 3, 4};
  for (std::size_t i = 0; i < p.points.size(); i += 3)
    p.points[i] += shift;
  p.cells = {{0, 1, 2, 3}, {1, 2, 4}};
  p.types = {10, 5};
  p.cell_data = {{"size", field_type, 1, {3, 7}}, {"fine", "Float64", 1, {0.125, 1e-3}}};
  p.point_data = {{"h", field_type, 1, {1, 2, 3, 4, 5}},
                  {"velocity", "Float32", 3, std::vector<double>(15, 1.0)}};
  return p;
}

void expect_tiny(const std::string& path, double shift = 0, std::size_t copies = 1) {
  SCOPED_TRACE(path);
  const VtuCellField size = read_vtu_cell_field(path, "size");
  EXPECT_EQ(size.name, "size");
  EXPECT_FALSE(size.from_point_data);
  ASSERT_EQ(size.values.size(), 2 * copies);
  ASSERT_EQ(size.lower.size(), 2 * copies);
  ASSERT_EQ(size.upper.size(), 2 * copies);
  for (std::size_t k = 0; k < copies; ++k) {
    const double x = shift * double(k);
    EXPECT_EQ(size.values[2 * k], 3);
    EXPECT_EQ(size.values[2 * k + 1], 7);
    EXPECT_EQ(size.lower[2 * k], (std::array<double, 3>{x, 0, 0}));
    EXPECT_EQ(size.upper[2 * k], (std::array<double, 3>{x + 1, 1, 1}));
    EXPECT_EQ(size.lower[2 * k + 1], (std::array<double, 3>{x, 0, 0}));
    EXPECT_EQ(size.upper[2 * k + 1], (std::array<double, 3>{x + 2, 3, 4}));
  }
  const VtuCellField fine = read_vtu_cell_field(path, "fine");
  EXPECT_EQ(fine.values[0], 0.125);
  EXPECT_EQ(fine.values[1], 1e-3);

  const VtuCellField h = read_vtu_cell_field(path, "h");
  EXPECT_TRUE(h.from_point_data);
  ASSERT_EQ(h.values.size(), 2 * copies);
  EXPECT_DOUBLE_EQ(h.values[0], 2.5);
  EXPECT_DOUBLE_EQ(h.values[1], 10.0 / 3.0);
  EXPECT_EQ(h.lower, size.lower);
  EXPECT_EQ(h.upper, size.upper);
}

const std::vector<std::string> index_types = {"Int8",  "UInt8",  "Int16", "UInt16",
                                              "Int32", "UInt32", "Int64", "UInt64"};
const std::vector<std::string> field_types = {"Float32", "Float64", "Int8",   "UInt8", "Int16",
                                              "UInt16",  "Int32",   "UInt32", "Int64", "UInt64"};

// Every encoding: ascii, and binary (two or one base64 streams), appended raw and base64, each
// uncompressed, zlib in one block and in blocks of 7 bytes, header UInt32 and UInt64, little
// and big endian, with the scalar types taking turns.
std::vector<Encoding> every_encoding() {
  std::vector<Encoding> all;
  std::size_t k = 0;
  const auto add = [&](Encoding e) {
    e.points_type = k % 2 ? "Float32" : "Float64";
    e.index_type = index_types[k % index_types.size()];
    ++k;
    all.push_back(e);
  };
  for (int i = 0; i < 10; ++i)
    add(Encoding{});
  for (const std::string& kind : {"binary", "binary-joint", "appended", "appended-base64"})
    for (int zlib = 0; zlib < 3; ++zlib)
      for (const bool header64 : {false, true})
        for (const bool big : {false, true}) {
          Encoding e;
          e.format = kind.substr(0, kind.find('-'));
          e.joint_base64 = kind == "binary-joint";
          e.appended_base64 = kind == "appended-base64";
          e.zlib = zlib > 0;
          e.block_size = zlib == 2 ? 7 : 0;
          e.header64 = header64;
          e.big_endian = big;
          add(e);
        }
  return all;
}

std::string describe(const Encoding& e) {
  return e.format + (e.joint_base64 ? " joint" : "") + (e.appended_base64 ? " base64" : "") +
         (e.zlib ? " zlib/" + std::to_string(e.block_size) : "") + (e.header64 ? " UInt64" : "") +
         (e.big_endian ? " BigEndian" : "") + " " + e.points_type + " " + e.index_type;
}

TEST(VtuField, TinyFilesInEveryEncoding) {
  const auto encodings = every_encoding();
  for (std::size_t k = 0; k < encodings.size(); ++k) {
    SCOPED_TRACE(describe(encodings[k]));
    const std::string path = temp("tiny_" + std::to_string(k) + ".vtu");
    spit(path, vtu_text({tiny_piece(field_types[k % field_types.size()])}, encodings[k]));
    expect_tiny(path);
  }
}

TEST(VtuField, TwoPiecesInOneVtuAndAPvtu) {
  Encoding appended;
  appended.format = "appended";
  appended.zlib = true;
  spit(temp("two_pieces.vtu"), vtu_text({tiny_piece("Int32"), tiny_piece("Int32", 10)}, appended));
  expect_tiny(temp("two_pieces.vtu"), 10, 2);

  // Sources are relative to the .pvtu's directory; the pieces keep their order.
  Encoding binary;
  binary.format = "binary";
  binary.zlib = true;
  spit(temp("pvtu/a.vtu"), vtu_text({tiny_piece("Float32")}, Encoding{}));
  spit(temp("pvtu/sub/b.vtu"), vtu_text({tiny_piece("Float32", 10)}, binary));
  const std::string pvtu =
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"PUnstructuredGrid\" version=\"0.1\" "
      "byte_order=\"LittleEndian\">\n  <PUnstructuredGrid GhostLevel=\"0\">\n"
      "    <PPointData Scalars=\"h\">\n      <PDataArray type=\"Float32\" Name=\"h\"/>\n"
      "    </PPointData>\n    <PCellData>\n      <PDataArray type=\"Float32\" Name=\"size\"/>\n"
      "    </PCellData>\n    <PPoints>\n      <PDataArray type=\"Float64\" "
      "NumberOfComponents=\"3\"/>\n    </PPoints>\n    <Piece Source=\"a.vtu\"/>\n"
      "    <Piece Source=\"sub/b.vtu\"/>\n  </PUnstructuredGrid>\n</VTKFile>\n";
  spit(temp("pvtu/all.pvtu"), pvtu);
  expect_tiny(temp("pvtu/all.pvtu"), 10, 2);
}

// ---------------------------------------------------------------------------------------------
// Hostile files.

std::string tiny_text(const Encoding& e, const std::function<void(Piece&)>& change = {}) {
  Piece p = tiny_piece("Float64");
  if (change)
    change(p);
  return vtu_text({p}, e);
}

Encoding encoding(const std::string& format, bool zlib, bool base64 = false) {
  Encoding e;
  e.format = format;
  e.zlib = zlib;
  e.appended_base64 = base64;
  return e;
}

TEST(VtuField, MissingFilesFieldsAndNames) {
  expect_refused(temp("no_such_file.vtu"), "cannot open");
  fs::create_directories(temp("a_directory.vtu"));
  expect_refused(temp("a_directory.vtu"), "is a directory");

  const std::string path = temp("hostile_fields.vtu");
  spit(path, tiny_text(encoding("appended", true)));
  const std::string what =
      test::expect_error([&] { read_vtu_cell_field(path, "pressure"); }, "no field 'pressure'");
  EXPECT_NE(what.find(path), std::string::npos) << what;
  for (const std::string name : {"'size'", "'fine'", "'h'", "'velocity'"})
    EXPECT_NE(what.find(name), std::string::npos) << what;
  expect_refused(path, "needs one component", "velocity");
  // A name read from the file cannot break the message into two lines.
  spit(temp("newline_name.vtu"), tiny_text(Encoding{}, [](Piece& p) {
         p.cell_data.push_back({"two\nlines", "Float64", 1, {1, 2}});
       }));
  expect_refused(temp("newline_name.vtu"), "'two?lines'", "pressure");
  expect_refused(path, "no field name", "");

  spit(temp("hello.vtu"), "hello, world\n");
  expect_refused(temp("hello.vtu"), "not a VTK XML file");
  spit(temp("image.vtu"), vtu_text({tiny_piece("Float64")}, Encoding{}, "ImageData"));
  expect_refused(temp("image.vtu"), "not a VTK UnstructuredGrid");
  Encoding lz4 = encoding("binary", true);
  lz4.compressor = "vtkLZ4DataCompressor";
  spit(temp("lz4.vtu"), tiny_text(lz4));
  expect_refused(temp("lz4.vtu"), "vtkLZ4DataCompressor");
}

TEST(VtuField, TruncatedFilesAreRefusedAtEveryLength) {
  for (const Encoding& e : {encoding("ascii", false), encoding("binary", true),
                            encoding("appended", true), encoding("appended", false, true)}) {
    SCOPED_TRACE(describe(e));
    const std::string text = tiny_text(e);
    const std::size_t end = text.rfind("</VTKFile>") + std::strlen("</VTKFile>");
    const std::string path = temp("truncated.vtu");
    for (std::size_t n = 0; n < end; ++n) {
      spit(path, text.substr(0, n));
      const std::string what = test::expect_error([&] { read_vtu_cell_field(path, "size"); }, "");
      ASSERT_NE(what.find(path), std::string::npos) << n << " bytes: " << what;
    }
  }
  // labelmesh's own file cut in its appended data.
  const std::string full = temp("field_cut_tets.vtu");
  write_vtu(mesh_tetrahedra(phantoms::nested_spheres<3>(8), {}), full);
  const std::string bytes = slurp(full);
  for (const double fraction : {0.3, 0.6, 0.95}) {
    const std::string path = temp("field_cut.vtu");
    spit(path, bytes.substr(0, std::size_t(fraction * double(bytes.size()))));
    expect_refused(path, "truncated", "MaterialID");
  }
}

// A changed byte anywhere gives a field or one line naming the file: never a crash, a hang or an
// exception of another kind.
TEST(VtuField, ChangedBytesNeverCrash) {
  for (const Encoding& e : {encoding("ascii", false), encoding("binary", true),
                            encoding("appended", true), encoding("appended", false, true)}) {
    SCOPED_TRACE(describe(e));
    const std::string text = tiny_text(e);
    const std::string path = temp("changed.vtu");
    for (std::size_t i = 0; i < text.size(); ++i)
      for (const unsigned char change : {0x01, 0x80, 0xff}) {
        std::string bad = text;
        bad[i] = static_cast<char>(static_cast<unsigned char>(bad[i]) ^ change);
        spit(path, bad);
        try {
          const VtuCellField field = read_vtu_cell_field(path, "size");
          ASSERT_EQ(field.values.size(), field.lower.size());
        } catch (const Error& error) {
          const std::string what = error.what();
          ASSERT_NE(what.find(path), std::string::npos) << what;
          ASSERT_EQ(what.find('\n'), std::string::npos) << what;
        } catch (const std::exception& other) {
          FAIL() << "byte " << i << ": not a labelmesh::Error: " << other.what();
        }
      }
  }
}

TEST(VtuField, BadBase64AndZlibAreRefused) {
  std::string text = tiny_text(encoding("binary", true));
  const std::size_t data = text.find("Name=\"size\" format=\"binary\">\n") +
                           std::strlen("Name=\"size\" format=\"binary\">\n");
  text[data + 2] = '*';
  spit(temp("bad_base64.vtu"), text);
  expect_refused(temp("bad_base64.vtu"), "bad base64");
  text[data + 2] = '=';
  spit(temp("bad_padding.vtu"), text);
  expect_refused(temp("bad_padding.vtu"), "bad base64");

  Encoding garbage = encoding("appended", true);
  garbage.garbage_zlib = true;
  spit(temp("garbage_zlib.vtu"), tiny_text(garbage));
  expect_refused(temp("garbage_zlib.vtu"), "corrupt zlib data");
  Encoding cut = encoding("binary", true);
  cut.cut_zlib = true;
  spit(temp("cut_zlib.vtu"), tiny_text(cut));
  expect_refused(temp("cut_zlib.vtu"), "ends before its zlib stream does");
  Encoding blocks = encoding("appended", true);
  blocks.lie_n_blocks = 0xfffffff0u;
  spit(temp("many_blocks.vtu"), tiny_text(blocks));
  expect_refused(temp("many_blocks.vtu"), "more than the file holds");
}

TEST(VtuField, CountsThatDoNotFitAreRefused) {
  const auto huge = [](Piece& p) { p.n_cells = "4000000000000"; };
  spit(temp("huge_ascii.vtu"), tiny_text(encoding("ascii", false), huge));
  expect_refused(temp("huge_ascii.vtu"), "cannot hold");
  spit(temp("huge_raw.vtu"), tiny_text(encoding("appended", false), huge));
  expect_refused(temp("huge_raw.vtu"), "header gives");
  spit(temp("huge_zlib.vtu"), tiny_text(encoding("binary", true), huge));
  expect_refused(temp("huge_zlib.vtu"), "compression header");
  const auto not_a_count = [](Piece& p) { p.n_cells = "-2"; };
  spit(temp("negative.vtu"), tiny_text(encoding("ascii", false), not_a_count));
  expect_refused(temp("negative.vtu"), "is not a count");

  spit(temp("beyond.vtu"), tiny_text(encoding("ascii", false), [](Piece& p) {
         p.cells[1] = {1, 2, 9};
       }));
  expect_refused(temp("beyond.vtu"), "(9) is not one of the 5 points");
  std::string text = tiny_text(encoding("appended", false));
  const std::size_t offset = text.find("offset=\"", text.find("Name=\"size\"")) + 8;
  text.replace(offset, text.find('"', offset) - offset, "999999");
  spit(temp("offset.vtu"), text);
  expect_refused(temp("offset.vtu"), "beyond the end");
}

TEST(VtuField, NonFiniteNumbersAreRefused) {
  const auto nan_point = [](Piece& p) { p.points[4] = std::nan(""); };
  spit(temp("nan_ascii.vtu"), tiny_text(encoding("ascii", false), nan_point));
  expect_refused(temp("nan_ascii.vtu"), "non-finite coordinate");
  spit(temp("nan_binary.vtu"), tiny_text(encoding("binary", true), nan_point));
  expect_refused(temp("nan_binary.vtu"), "non-finite coordinate");
  const auto nan_value = [](Piece& p) { p.cell_data[0].values[1] = INFINITY; };
  spit(temp("inf_value.vtu"), tiny_text(encoding("appended", true), nan_value));
  expect_refused(temp("inf_value.vtu"), "not finite at cell 2");
}

TEST(VtuField, BadPvtuRecordsAreRefused) {
  const auto pvtu = [](const std::vector<std::string>& sources) {
    std::string s = "<?xml version=\"1.0\"?>\n<VTKFile type=\"PUnstructuredGrid\">\n"
                    "<PUnstructuredGrid GhostLevel=\"0\">\n";
    for (const auto& source : sources)
      s += "<Piece Source=\"" + source + "\"/>\n";
    return s + "</PUnstructuredGrid>\n</VTKFile>\n";
  };
  spit(temp("bad_pvtu/good.vtu"), tiny_text(Encoding{}));
  spit(temp("bad_pvtu/missing.pvtu"), pvtu({"good.vtu", "gone.vtu"}));
  expect_refused(temp("bad_pvtu/missing.pvtu"), "gone.vtu: cannot open");
  spit(temp("bad_pvtu/self.pvtu"), pvtu({"good.vtu", "self.pvtu"}));
  expect_refused(temp("bad_pvtu/self.pvtu"), "is this .pvtu itself");
  spit(temp("bad_pvtu/twice.pvtu"), pvtu({"good.vtu", "./good.vtu"}));
  expect_refused(temp("bad_pvtu/twice.pvtu"), "listed twice");
  spit(temp("bad_pvtu/outer.pvtu"), pvtu({"inner.pvtu"}));
  spit(temp("bad_pvtu/inner.pvtu"), pvtu({"good.vtu"}));
  expect_refused(temp("bad_pvtu/outer.pvtu"), "must be an UnstructuredGrid");
  spit(temp("bad_pvtu/none.pvtu"), pvtu({}));
  expect_refused(temp("bad_pvtu/none.pvtu"), "no <Piece Source");
  // An error inside a piece names both files.
  spit(temp("bad_pvtu/broken.vtu"), tiny_text(Encoding{}).substr(0, 300));
  spit(temp("bad_pvtu/broken.pvtu"), pvtu({"good.vtu", "broken.vtu"}));
  const std::string what = test::expect_error(
      [&] { read_vtu_cell_field(temp("bad_pvtu/broken.pvtu"), "size"); }, "truncated");
  EXPECT_NE(what.find(temp("bad_pvtu/broken.pvtu")), std::string::npos) << what;
  EXPECT_NE(what.find(temp("bad_pvtu/broken.vtu")), std::string::npos) << what;
}

} // namespace
} // namespace labelmesh
