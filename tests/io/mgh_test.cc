// FreeSurfer MGH/MGZ label maps (read by labelmesh itself) and the GIPL and MINC readers of ITK:
// files written here byte by byte (MGH) or by ITK's writers (GIPL, MINC), read back with
// read_label_volume, labels voxel-exact and geometry as nibabel's MGHHeader.get_affine() defines
// it.
#include "mesher/volume/read_label_volume.h"
#include "tests/io/expect_error.h"
#include "tests/io/scratch_dir.h"

// System Eigen in full before ITK, whose bundled Eigen 3.3 shares its include guards.
#include <Eigen/Dense>

#include <itkGiplImageIO.h>
#include <itkImage.h>
#include <itkImageFileWriter.h>
#include <itkImageRegionIteratorWithIndex.h>
#include <itkMINCImageIO.h>
#include <itk_zlib.h>

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <unistd.h>

namespace labelmesh {
namespace {

namespace fs = std::filesystem;

// A read error as every test expects it, and naming the file it cannot read.
void expect_error(const std::function<void()>& f, const std::string& needle) {
  const std::string what = test::expect_error(f, needle);
  EXPECT_EQ(what.rfind("cannot read '", 0), 0u) << "message: " << what;
}

// ---------------------------------------------------------------------------------------------
// Writing MGH files.

constexpr std::int32_t MRI_UCHAR = 0, MRI_INT = 1, MRI_FLOAT = 3, MRI_SHORT = 4;

// The fields of the 284-byte header, in file order.
struct MghHeader {
  std::int32_t version = 1;
  std::array<std::int32_t, 4> dims{1, 1, 1, 1}; // width, height, depth, nframes
  std::int32_t type = MRI_INT;
  std::int32_t dof = 0;
  std::int16_t good_ras = 1;
  std::array<float, 3> delta{1, 1, 1};
  // x_r x_a x_s y_r y_a y_s z_r z_a z_s: FreeSurfer's conformed (LIA) orientation.
  std::array<float, 9> mdc{-1, 0, 0, 0, 0, -1, 0, 1, 0};
  std::array<float, 3> c_ras{0, 0, 0};

  std::size_t n_voxels() const { return std::size_t(dims[0]) * dims[1] * dims[2] * dims[3]; }
};

void put_u32(std::vector<unsigned char>& out, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8)
    out.push_back(static_cast<unsigned char>(v >> shift));
}
void put_i32(std::vector<unsigned char>& out, std::int32_t v) {
  std::uint32_t u;
  std::memcpy(&u, &v, 4);
  put_u32(out, u);
}
void put_f32(std::vector<unsigned char>& out, float v) {
  std::uint32_t u;
  std::memcpy(&u, &v, 4);
  put_u32(out, u);
}

std::vector<unsigned char> encode(const MghHeader& h) {
  std::vector<unsigned char> out;
  put_i32(out, h.version);
  for (const std::int32_t d : h.dims)
    put_i32(out, d);
  put_i32(out, h.type);
  put_i32(out, h.dof);
  out.push_back(static_cast<unsigned char>(static_cast<std::uint16_t>(h.good_ras) >> 8));
  out.push_back(static_cast<unsigned char>(static_cast<std::uint16_t>(h.good_ras)));
  for (const float v : h.delta)
    put_f32(out, v);
  for (const float v : h.mdc)
    put_f32(out, v);
  for (const float v : h.c_ras)
    put_f32(out, v);
  out.resize(284, 0); // unused space
  return out;
}

// Voxel values as MGH stores them: big-endian, in the header's type.
std::vector<unsigned char> encode_voxels(const MghHeader& h, const std::vector<double>& values) {
  std::vector<unsigned char> out;
  out.reserve(values.size() * 4);
  for (const double v : values) {
    switch (h.type) {
    case MRI_UCHAR:
      out.push_back(static_cast<unsigned char>(v));
      break;
    case MRI_SHORT: {
      const auto s = static_cast<std::uint16_t>(static_cast<std::int16_t>(v));
      out.push_back(static_cast<unsigned char>(s >> 8));
      out.push_back(static_cast<unsigned char>(s));
      break;
    }
    case MRI_FLOAT:
      put_f32(out, static_cast<float>(v));
      break;
    default:
      put_i32(out, static_cast<std::int32_t>(v));
    }
  }
  return out;
}

bool is_gzip_name(const std::string& filename) {
  return filename.size() > 4 && (filename.compare(filename.size() - 4, 4, ".mgz") == 0);
}

// Header, voxels and a FreeSurfer-like footer (TR, flip angle, TE, TI, FoV and a tag), gzip
// compressed for .mgz.
void write_mgh(const std::string& filename, const MghHeader& h,
               const std::vector<unsigned char>& voxels) {
  std::vector<unsigned char> bytes = encode(h);
  bytes.insert(bytes.end(), voxels.begin(), voxels.end());
  for (const float v : {2300.0f, 0.15708f, 2.98f, 900.0f, 256.0f})
    put_f32(bytes, v);
  const std::string tag = "xform talairach.xfm";
  bytes.insert(bytes.end(), tag.begin(), tag.end());
  if (is_gzip_name(filename)) {
    gzFile gz = gzopen(filename.c_str(), "wb1");
    ASSERT_TRUE(gz);
    std::size_t done = 0;
    while (done < bytes.size()) {
      const auto n = static_cast<unsigned>(std::min<std::size_t>(bytes.size() - done, 1 << 24));
      ASSERT_EQ(gzwrite(gz, bytes.data() + done, n), static_cast<int>(n));
      done += n;
    }
    ASSERT_EQ(gzclose(gz), Z_OK);
  } else {
    std::ofstream out(filename, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  }
}

// An aparc+aseg-like label map on a w x h x d grid: cortex (3 left, 42 right) around white matter
// (2, 41), a hippocampus-like ball in each (17, 53), background 0. Left is +i (FreeSurfer's x axis
// points left in LIA). Asymmetric along every axis, so any flip shows.
Label aseg_label(const std::array<std::int32_t, 4>& dims, long i, long j, long k) {
  const double cx = 0.5 * dims[0], cy = 0.45 * dims[1], cz = 0.55 * dims[2];
  const double u = (i - cx) / dims[0], v = (j - cy) / dims[1], w = (k - cz) / dims[2];
  const double r2 = u * u + v * v + w * w;
  const bool left = i >= cx;
  const double hu = u - (left ? 0.16 : -0.16), hv = v - 0.08, hw = w + 0.05;
  if (hu * hu + hv * hv + hw * hw < 0.06 * 0.06)
    return left ? 17 : 53;
  if (r2 < 0.28 * 0.28)
    return left ? 2 : 41;
  if (r2 < 0.4 * 0.4)
    return left ? 3 : 42;
  return 0;
}

std::vector<Label> aseg_labels(const MghHeader& h) {
  std::vector<Label> labels;
  labels.reserve(h.n_voxels());
  for (long k = 0; k < h.dims[2]; ++k)
    for (long j = 0; j < h.dims[1]; ++j)
      for (long i = 0; i < h.dims[0]; ++i)
        labels.push_back(aseg_label(h.dims, i, j, k));
  return labels;
}

std::vector<unsigned char> encode_labels(const MghHeader& h, const std::vector<Label>& labels) {
  return encode_voxels(h, std::vector<double>(labels.begin(), labels.end()));
}

// Compares without printing millions of labels on a mismatch.
void expect_same_labels(const std::vector<Label>& got, const std::vector<Label>& want) {
  ASSERT_EQ(got.size(), want.size());
  std::size_t wrong = 0, first = 0;
  for (std::size_t p = 0; p < got.size(); ++p)
    if (got[p] != want[p] && wrong++ == 0)
      first = p;
  EXPECT_EQ(wrong, 0u) << "first at voxel number " << first << ": " << got[first] << " instead of "
                       << want[first];
}

// nibabel's MGHHeader.get_affine(), computed from the header's float fields:
//   M = Mdc.T @ diag(delta),  P0 = Pxyz_c - M @ (dims[:3] / 2.0).
Eigen::Matrix4d nibabel_vox2ras(const MghHeader& h) {
  Eigen::Matrix3d mdc; // hdr['Mdc'] as read: row a is the RAS direction of axis a
  for (int a = 0; a < 3; ++a)
    for (int e = 0; e < 3; ++e)
      mdc(a, e) = h.mdc[3 * a + e];
  const Eigen::Matrix3d m =
      mdc.transpose() * Eigen::Vector3d(h.delta[0], h.delta[1], h.delta[2]).asDiagonal();
  const Eigen::Vector3d pcrs_c(h.dims[0] / 2.0, h.dims[1] / 2.0, h.dims[2] / 2.0);
  Eigen::Matrix4d vox2ras = Eigen::Matrix4d::Identity();
  vox2ras.topLeftCorner<3, 3>() = m;
  vox2ras.topRightCorner<3, 1>() = Eigen::Vector3d(h.c_ras[0], h.c_ras[1], h.c_ras[2]) - m * pcrs_c;
  return vox2ras;
}

// World positions (LPS) of the corner voxels, the centre and one more voxel match
// diag(-1,-1,1) * vox2ras * (i,j,k,1).
void expect_nibabel_geometry(const LabelVolume<3>& v, const MghHeader& h) {
  const Eigen::Matrix4d vox2ras = nibabel_vox2ras(h);
  const long w = h.dims[0] - 1, ht = h.dims[1] - 1, d = h.dims[2] - 1;
  const std::vector<std::array<long, 3>> voxels = {{0, 0, 0},
                                                   {w, 0, 0},
                                                   {0, ht, 0},
                                                   {0, 0, d},
                                                   {w, ht, 0},
                                                   {w, 0, d},
                                                   {0, ht, d},
                                                   {w, ht, d},
                                                   {h.dims[0] / 2, h.dims[1] / 2, h.dims[2] / 2},
                                                   {w / 3, (2 * ht) / 3, d / 5}};
  for (const auto& ijk : voxels) {
    const Eigen::Vector4d ras = vox2ras * Eigen::Vector4d(ijk[0], ijk[1], ijk[2], 1);
    const Point<3> lps(-ras[0], -ras[1], ras[2]);
    const Point<3> world = v.to_world(Point<3>(ijk[0], ijk[1], ijk[2]));
    for (int e = 0; e < 3; ++e)
      EXPECT_NEAR(world[e], lps[e], 1e-4)
          << "voxel (" << ijk[0] << "," << ijk[1] << "," << ijk[2] << ") axis " << e;
  }
  for (int a = 0; a < 3; ++a)
    EXPECT_NEAR(v.spacing[a], h.delta[a], 1e-6) << "axis " << a;
  // The direction is orthonormal to rounding.
  EXPECT_LT((v.direction.transpose() * v.direction - Matrix<3>::Identity()).norm(), 1e-12);
}

MghHeader conformed(std::int32_t n, std::int32_t type) {
  MghHeader h;
  h.dims = {n, n, n, 1};
  h.type = type;
  h.c_ras = {12.5f, -18.25f, 30.75f};
  return h;
}

// ---------------------------------------------------------------------------------------------
// Reading.

TEST(ReadMgh, ConformedInt32Mgz) {
  const MghHeader h = conformed(64, MRI_INT);
  const std::vector<Label> labels = aseg_labels(h);
  const std::string f = temp("aseg64.mgz");
  write_mgh(f, h, encode_labels(h, labels));
  EXPECT_EQ(image_dimension(f), 3);
  const auto v = read_label_volume<3>(f);
  EXPECT_EQ(v.size, (std::array<std::size_t, 3>{64, 64, 64}));
  expect_same_labels(v.labels, labels);
  expect_nibabel_geometry(v, h);
  // LIA in LPS: x points left (+L), y inferior (-S), z anterior (-P).
  Matrix<3> lia;
  lia << 1, 0, 0, 0, 0, -1, 0, -1, 0;
  EXPECT_LT((v.direction - lia).norm(), 1e-12) << v.direction;
  // c_ras is the RAS position of voxel (32, 32, 32).
  const Point<3> c = v.to_world(Point<3>(32, 32, 32));
  EXPECT_NEAR(c[0], -12.5, 1e-5);
  EXPECT_NEAR(c[1], 18.25, 1e-5);
  EXPECT_NEAR(c[2], 30.75, 1e-5);
  // Every label of the map is there, left ones at larger i.
  std::map<Label, std::size_t> counts;
  for (const Label l : v.labels)
    ++counts[l];
  for (const Label l : {0, 2, 3, 17, 41, 42, 53})
    EXPECT_GT(counts[l], 0u) << "label " << l;
  EXPECT_EQ(v({42, 34, 32}), 17);
  EXPECT_EQ(v({22, 34, 32}), 53);

  // The same file uncompressed reads the same.
  write_mgh(temp("aseg64.mgh"), h, encode_labels(h, labels));
  const auto plain = read_label_volume<3>(temp("aseg64.mgh"));
  expect_same_labels(plain.labels, labels);
  EXPECT_LT((plain.origin - v.origin).norm(), 1e-12);
}

// A full-size aparc+aseg: 256^3 int32 at 1 mm, conformed.
TEST(ReadMgh, FullSizeAparcAsegMgz) {
  MghHeader h = conformed(256, MRI_INT);
  h.c_ras = {-0.7f, 17.9f, 2.3f};
  const std::string f = temp("aparc+aseg.mgz");
  std::vector<Label> labels = aseg_labels(h);
  write_mgh(f, h, encode_labels(h, labels));
  const auto v = read_label_volume<3>(f);
  EXPECT_EQ(v.size, (std::array<std::size_t, 3>{256, 256, 256}));
  expect_same_labels(v.labels, labels);
  expect_nibabel_geometry(v, h);
}

// A general oblique orientation (a rotation of LIA), non-isotropic voxels, odd sizes (where
// dims / 2.0 falls between voxel centres), uncompressed .mgh of bytes.
TEST(ReadMgh, ObliqueNonIsotropicUchar) {
  MghHeader h;
  h.dims = {31, 24, 17, 1};
  h.type = MRI_UCHAR;
  h.delta = {0.7f, 1.3f, 2.1f};
  h.c_ras = {-41.5f, 7.25f, 103.0f};
  Eigen::Matrix3d lia;
  lia << -1, 0, 0, 0, 0, 1, 0, -1, 0; // columns: x, y, z axes
  const Eigen::Matrix3d mdc =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix() * lia;
  for (int a = 0; a < 3; ++a)
    for (int e = 0; e < 3; ++e)
      h.mdc[3 * a + e] = static_cast<float>(mdc(e, a));
  const std::vector<Label> labels = aseg_labels(h);
  const std::string f = temp("oblique.mgh");
  write_mgh(f, h, encode_labels(h, labels));
  const auto v = read_label_volume<3>(f);
  EXPECT_EQ(v.size, (std::array<std::size_t, 3>{31, 24, 17}));
  expect_same_labels(v.labels, labels);
  expect_nibabel_geometry(v, h);
  EXPECT_LT((v.direction - Eigen::Vector3d(-1, -1, 1).asDiagonal() * mdc).norm(), 1e-6);
}

TEST(ReadMgh, VoxelTypes) {
  for (const std::int32_t type : {MRI_UCHAR, MRI_SHORT, MRI_INT, MRI_FLOAT}) {
    for (const std::string ext : {".mgh", ".mgz"}) {
      SCOPED_TRACE("type " + std::to_string(type) + ext);
      MghHeader h;
      h.dims = {9, 7, 5, 1};
      h.type = type;
      h.delta = {1.5f, 0.5f, 1.0f};
      h.c_ras = {3, 2, 1};
      std::vector<Label> labels = aseg_labels(h);
      // Values at the ends of each type's range.
      const Label high = type == MRI_UCHAR   ? 255
                         : type == MRI_SHORT ? 32767
                         : type == MRI_FLOAT ? 16777216
                                             : std::numeric_limits<Label>::max();
      const Label low = type == MRI_UCHAR   ? 0
                        : type == MRI_SHORT ? -32768
                        : type == MRI_FLOAT ? -16777216
                                            : std::numeric_limits<Label>::min();
      labels[0] = high;
      labels[1] = low;
      const std::string f = temp("type" + std::to_string(type) + ext);
      write_mgh(f, h, encode_labels(h, labels));
      const auto v = read_label_volume<3>(f);
      expect_same_labels(v.labels, labels);
      expect_nibabel_geometry(v, h);
    }
  }
  // Float voxels must hold integers.
  MghHeader h;
  h.dims = {3, 3, 3, 1};
  h.type = MRI_FLOAT;
  std::vector<double> values(27, 2.0);
  values[13] = 0.25;
  write_mgh(temp("halves.mgz"), h, encode_voxels(h, values));
  expect_error([] { read_label_volume<3>(temp("halves.mgz")); },
               "non-integer value 0.25 at voxel (1,1,1)");
}

// As FreeSurfer's mghRead: goodRASflag <= 0 leaves voxel sizes, Mdc and c_ras unread, so 1 mm
// conformed voxels centred at RAS 0, whatever those fields hold.
TEST(ReadMgh, GoodRasFlagUnsetMeansConformedDefault) {
  for (const std::int16_t flag : {0, -1}) {
    SCOPED_TRACE("goodRASflag " + std::to_string(flag));
    MghHeader h;
    h.dims = {8, 6, 4, 1};
    h.type = MRI_SHORT;
    h.good_ras = flag;
    h.delta = {std::nanf(""), 0, -3};
    h.mdc.fill(std::nanf(""));
    h.c_ras = {1e30f, 5, 5};
    const std::vector<Label> labels = aseg_labels(h);
    const std::string f = temp("noras.mgz");
    write_mgh(f, h, encode_labels(h, labels));
    const auto v = read_label_volume<3>(f);
    expect_same_labels(v.labels, labels);
    MghHeader defaults = h;
    defaults.good_ras = 1;
    defaults.delta = {1, 1, 1};
    defaults.mdc = MghHeader().mdc;
    defaults.c_ras = {0, 0, 0};
    expect_nibabel_geometry(v, defaults);
  }
}

// nframes > 1 is a fourth axis: not one label map, but a fraction image of nframes channels.
TEST(ReadMgh, FramesAreAFourthAxis) {
  MghHeader h;
  h.dims = {6, 5, 4, 2};
  h.type = MRI_FLOAT;
  std::vector<double> values;
  for (int frame = 0; frame < 2; ++frame)
    for (int k = 0; k < 4; ++k)
      for (int j = 0; j < 5; ++j)
        for (int i = 0; i < 6; ++i)
          values.push_back(frame == 0 ? i / 5.0 : 1 - i / 5.0);
  const std::string f = temp("frames.mgz");
  write_mgh(f, h, encode_voxels(h, values));
  EXPECT_EQ(image_dimension(f), 3);
  expect_error([&] { read_label_volume<3>(f); }, "pass it as fractions");
  const auto v = read_fraction_volume<3>({f}, {7, 8});
  EXPECT_EQ(v.size, (std::array<std::size_t, 3>{6, 5, 4}));
  EXPECT_EQ(v({0, 0, 0}), 8);
  EXPECT_EQ(v({5, 4, 3}), 7);
  expect_nibabel_geometry(v, h);
}

// ---------------------------------------------------------------------------------------------
// Bad files: every one a one-line Error naming the problem.

MghHeader small_header() {
  MghHeader h;
  h.dims = {4, 3, 2, 1};
  h.type = MRI_INT;
  return h;
}

void expect_header_error(const std::string& name, const MghHeader& h, const std::string& needle) {
  SCOPED_TRACE(name);
  for (const std::string ext : {".mgh", ".mgz"}) {
    const std::string f = temp(name + ext);
    write_mgh(f, h, std::vector<unsigned char>(4 * 4 * 3 * 2, 0));
    expect_error([&] { read_label_volume<3>(f); }, name + ext + "': " + needle);
    expect_error([&] { image_dimension(f); }, needle);
  }
}

TEST(ReadMghErrors, BadHeaders) {
  MghHeader h = small_header();
  h.version = 2;
  expect_header_error("version", h, "not an MGH file: version 2 (expected 1)");

  h = small_header();
  h.type = 99;
  expect_header_error("type99", h, "unsupported MGH type 99");
  h.type = 2; // MRI_LONG
  expect_header_error("type2", h, "unsupported MGH type 2");

  h = small_header();
  h.dims[0] = 0;
  expect_header_error("width0", h, "MGH width 0 (must be at least 1)");
  h = small_header();
  h.dims[1] = -3;
  expect_header_error("height", h, "MGH height -3 (must be at least 1)");
  h = small_header();
  h.dims[2] = std::numeric_limits<std::int32_t>::min();
  expect_header_error("depth", h, "MGH depth -2147483648");
  h = small_header();
  h.dims[3] = 0;
  expect_header_error("nframes", h, "MGH nframes 0 (must be at least 1)");
  h = small_header();
  h.dims = {70000, 70000, 70000, 1};
  expect_header_error("huge", h, "MGH dimensions 70000 x 70000 x 70000 x 1 are too large");
  h.dims = {2147483647, 2147483647, 2147483647, 2147483647};
  expect_header_error("overflow", h,
                      "MGH dimensions 2147483647 x 2147483647 x 2147483647 x 2147483647 are "
                      "too large (more than 2^31 voxels)");

  h = small_header();
  h.delta[1] = std::nanf("");
  expect_header_error("nanspacing", h, "MGH voxel size ysize NaN");
  h.delta[1] = 0;
  expect_header_error("zerospacing", h, "MGH voxel size ysize 0");
  h.delta[1] = 1;
  h.delta[2] = -std::numeric_limits<float>::infinity();
  expect_header_error("infspacing", h, "MGH voxel size zsize -inf");

  h = small_header();
  h.mdc[4] = std::nanf("");
  expect_header_error("nanmdc", h, "MGH direction cosine Mdc y_a NaN");
  h = small_header();
  h.mdc[0] = -1.1f;
  expect_header_error("longmdc", h,
                      "MGH direction cosines Mdc are not orthonormal: the x column has length");
  h = small_header();
  const float s = static_cast<float>(std::sqrt(0.5));
  h.mdc = {-1, 0, 0, -s, 0, -s, 0, 1, 0}; // unit columns, x and y at 45 degrees
  expect_header_error("skewmdc", h,
                      "MGH direction cosines Mdc are not orthonormal: the x and y columns");
  h = small_header();
  h.mdc = {-2e6f, 0, 0, 0, 0, -1, 0, 1, 0};
  expect_header_error("hugemdc", h, "MGH direction cosine Mdc x_r -2e+06");

  h = small_header();
  h.c_ras[2] = std::numeric_limits<float>::infinity();
  expect_header_error("infcras", h, "MGH centre c_ras c_s inf");
  h.c_ras[2] = 3e6f;
  expect_header_error("hugecras", h, "MGH centre c_ras c_s 3e+06");
}

TEST(ReadMghErrors, ShortOrGarbageFiles) {
  std::vector<unsigned char> bytes = encode(small_header());
  bytes.resize(100);
  std::ofstream(temp("short_header.mgh"), std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()), 100);
  expect_error([] { read_label_volume<3>(temp("short_header.mgh")); },
               "MGH header is truncated (100 of 284 bytes)");

  std::string garbage;
  for (int i = 0; i < 4096; ++i)
    garbage += static_cast<char>((i * 131 + 7) % 251);
  for (const std::string name : {"garbage.mgh", "garbage.mgz"}) {
    std::ofstream(temp(name), std::ios::binary) << garbage;
    expect_error([&] { read_label_volume<3>(temp(name)); }, "not an MGH file: version");
  }
  std::ofstream(temp("empty.mgz"), std::ios::binary).flush();
  expect_error([] { read_label_volume<3>(temp("empty.mgz")); }, "file is empty");
}

// Cut data: the .mgh loses its last voxels, the .mgz its compressed stream's second half.
TEST(ReadMghErrors, TruncatedData) {
  const MghHeader h = conformed(32, MRI_INT);
  const std::vector<unsigned char> voxels = encode_labels(h, aseg_labels(h));

  const std::string mgh = temp("cut.mgh");
  write_mgh(mgh, h, voxels);
  fs::resize_file(mgh, 284 + voxels.size() - 10);
  expect_error([&] { read_label_volume<3>(mgh); }, "cut.mgh': file is truncated or corrupt");

  const std::string mgz = temp("cut.mgz");
  write_mgh(mgz, h, voxels);
  fs::resize_file(mgz, fs::file_size(mgz) / 2);
  expect_error([&] { read_label_volume<3>(mgz); }, "cut.mgz': file is truncated or corrupt");
  // Cut inside the gzip header's first block: still an Error, not a crash.
  fs::resize_file(mgz, 40);
  expect_error([&] { read_label_volume<3>(mgz); }, "cut.mgz': ");
}

// A header claiming 1200^3 int32 voxels (6.9 GB) in a 4 KB file is refused at once, without
// allocating the claim.
TEST(ReadMghErrors, HugeClaimInSmallFileRefusedQuickly) {
  MghHeader h;
  h.dims = {1200, 1200, 1200, 1};
  h.type = MRI_INT;
  for (const std::string name : {"claim.mgh", "claim.mgz"}) {
    SCOPED_TRACE(name);
    write_mgh(temp(name), h, std::vector<unsigned char>(4096 - 284, 0));
    const auto start = std::chrono::steady_clock::now();
    expect_error([&] { read_label_volume<3>(temp(name)); }, "file is truncated or corrupt");
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_LT(seconds, 1.0);
  }
}

// ---------------------------------------------------------------------------------------------
// GIPL and MINC through ITK.

template <typename IO>
void write_itk_labels(const std::string& filename) {
  using Image = itk::Image<std::int16_t, 3>;
  auto image = Image::New();
  Image::RegionType region;
  region.SetSize({7, 5, 4});
  image->SetRegions(region);
  Image::SpacingType spacing;
  spacing[0] = 0.5;
  spacing[1] = 0.75;
  spacing[2] = 1.25;
  image->SetSpacing(spacing);
  Image::PointType origin;
  origin[0] = 1.0;
  origin[1] = -2.0;
  origin[2] = 3.5;
  image->SetOrigin(origin);
  image->Allocate();
  for (itk::ImageRegionIteratorWithIndex<Image> it(image, region); !it.IsAtEnd(); ++it) {
    const auto i = it.GetIndex();
    it.Set(static_cast<std::int16_t>((7 * i[0] + 3 * i[1] + 5 * i[2]) % 6 - 2));
  }
  auto writer = itk::ImageFileWriter<Image>::New();
  writer->SetImageIO(IO::New());
  writer->SetFileName(filename);
  writer->SetInput(image);
  writer->Update();
}

void expect_itk_labels(const std::string& filename, double tolerance) {
  SCOPED_TRACE(filename);
  EXPECT_EQ(image_dimension(filename), 3);
  const auto v = read_label_volume<3>(filename);
  ASSERT_EQ(v.size, (std::array<std::size_t, 3>{7, 5, 4}));
  for (long k = 0; k < 4; ++k)
    for (long j = 0; j < 5; ++j)
      for (long i = 0; i < 7; ++i)
        ASSERT_EQ(v({i, j, k}), (7 * i + 3 * j + 5 * k) % 6 - 2) << i << " " << j << " " << k;
  EXPECT_NEAR(v.spacing[0], 0.5, tolerance);
  EXPECT_NEAR(v.spacing[1], 0.75, tolerance);
  EXPECT_NEAR(v.spacing[2], 1.25, tolerance);
}

TEST(ReadItkFormats, Gipl) {
  write_itk_labels<itk::GiplImageIO>(temp("labels.gipl"));
  expect_itk_labels(temp("labels.gipl"), 1e-6);
  write_itk_labels<itk::GiplImageIO>(temp("labels.gipl.gz"));
  expect_itk_labels(temp("labels.gipl.gz"), 1e-6);
}

TEST(ReadItkFormats, Minc) {
  write_itk_labels<itk::MINCImageIO>(temp("labels.mnc"));
  expect_itk_labels(temp("labels.mnc"), 1e-6);
  const auto v = read_label_volume<3>(temp("labels.mnc"));
  EXPECT_NEAR(v.origin[0], 1.0, 1e-6);
  EXPECT_NEAR(v.origin[1], -2.0, 1e-6);
  EXPECT_NEAR(v.origin[2], 3.5, 1e-6);
}

TEST(ReadItkFormats, GarbageGiplAndMinc) {
  std::string garbage;
  for (int i = 0; i < 4096; ++i)
    garbage += static_cast<char>((i * 131 + 7) % 251);
  for (const std::string name : {"garbage.gipl", "garbage.mnc"}) {
    std::ofstream(temp(name), std::ios::binary) << garbage;
    expect_error([&] { read_label_volume<3>(temp(name)); }, name + "': ");
  }
}

} // namespace
} // namespace labelmesh
