#include "mesher/volume/read_mgh_header.h"
#include "mesher/volume/header_text.h"

#include "mesher/core/types.h"

#include <Eigen/Dense>

#include <itk_zlib.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace labelmesh {
namespace {

using namespace header_text;

constexpr int header_bytes = 284;
constexpr std::uint64_t max_voxels = std::uint64_t(1) << 31;
constexpr double max_magnitude = 1e6;
constexpr double orthonormal_tolerance = 1e-3;

[[noreturn]] void fail_for(const std::string& filename, const std::string& what) {
  throw Error("cannot read '" + filename + "': " + what);
}

// Big-endian fields of the header.
struct Bytes {
  const unsigned char* p;

  std::uint32_t u32(int at) const {
    return std::uint32_t(p[at]) << 24 | std::uint32_t(p[at + 1]) << 16 |
           std::uint32_t(p[at + 2]) << 8 | std::uint32_t(p[at + 3]);
  }
  std::int32_t i32(int at) const {
    const std::uint32_t u = u32(at);
    std::int32_t v;
    std::memcpy(&v, &u, 4);
    return v;
  }
  std::int16_t i16(int at) const {
    const std::uint16_t u = static_cast<std::uint16_t>(p[at] << 8 | p[at + 1]);
    std::int16_t v;
    std::memcpy(&v, &u, 2);
    return v;
  }
  double f32(int at) const {
    const std::uint32_t u = u32(at);
    float v;
    std::memcpy(&v, &u, 4);
    return v;
  }
};

} // namespace

RawImageHeader read_mgh_header(const std::string& filename) {
  const auto fail = [&](const std::string& what) { fail_for(filename, what); };

  // gzread reads plain files too, so a .mgh that is compressed (or a .mgz that is not) works.
  unsigned char raw[header_bytes];
  int got = 0;
  bool compressed = false;
  {
    gzFile gz = gzopen(filename.c_str(), "rb");
    if (!gz)
      fail("cannot open it");
    while (got < header_bytes) {
      const int n = gzread(gz, raw + got, static_cast<unsigned>(header_bytes - got));
      if (n <= 0)
        break;
      got += n;
    }
    compressed = gzdirect(gz) == 0;
    gzclose(gz);
  }
  if (got < header_bytes)
    fail("MGH header is truncated (" + std::to_string(got) + " of " + std::to_string(header_bytes) +
         " bytes)");
  const Bytes h{raw};

  const std::int32_t version = h.i32(0);
  if (version != 1)
    fail("not an MGH file: version " + std::to_string(version) + " (expected 1)");

  static const char* const dim_names[4] = {"width", "height", "depth", "nframes"};
  std::int32_t dims[4];
  std::uint64_t n_voxels = 1;
  for (int d = 0; d < 4; ++d) {
    dims[d] = h.i32(4 + 4 * d);
    if (dims[d] < 1)
      fail("MGH " + std::string(dim_names[d]) + " " + std::to_string(dims[d]) +
           " (must be at least 1)");
  }
  for (int d = 0; d < 4; ++d) {
    const auto extent = static_cast<std::uint64_t>(dims[d]);
    if (n_voxels > max_voxels / extent)
      fail("MGH dimensions " + std::to_string(dims[0]) + " x " + std::to_string(dims[1]) + " x " +
           std::to_string(dims[2]) + " x " + std::to_string(dims[3]) +
           " are too large (more than 2^31 voxels)");
    n_voxels *= extent;
  }

  RawImageHeader header;
  header.format = "MGH";
  const std::int32_t type = h.i32(20);
  switch (type) {
  case 0:
    header.type = VoxelType::uint8;
    break;
  case 1:
    header.type = VoxelType::int32;
    break;
  case 3:
    header.type = VoxelType::float32;
    break;
  case 4:
    header.type = VoxelType::int16;
    break;
  default:
    fail("unsupported MGH type " + std::to_string(type) +
         " (readable: 0 MRI_UCHAR, 1 MRI_INT, 3 MRI_FLOAT, 4 MRI_SHORT)");
  }
  // dof (bytes 24..27) is informational.

  Eigen::Vector3d sizes(1, 1, 1);
  Eigen::Matrix3d mdc; // columns: RAS direction of the x, y and z index axes
  mdc << -1, 0, 0, 0, 0, 1, 0, -1, 0;
  Eigen::Vector3d c_ras = Eigen::Vector3d::Zero();
  const std::int16_t good_ras = h.i16(28);
  if (good_ras > 0) {
    static const char* const size_names[3] = {"xsize", "ysize", "zsize"};
    for (int d = 0; d < 3; ++d) {
      sizes[d] = h.f32(30 + 4 * d);
      if (!std::isfinite(sizes[d]) || !(sizes[d] > 0) || sizes[d] >= max_magnitude)
        fail("MGH voxel size " + std::string(size_names[d]) + " " + number(sizes[d]) +
             " (must be finite, positive and below 1e6)");
    }
    static const char* const mdc_names[9] = {"x_r", "x_a", "x_s", "y_r", "y_a",
                                             "y_s", "z_r", "z_a", "z_s"};
    for (int k = 0; k < 9; ++k) {
      const double v = h.f32(42 + 4 * k);
      if (!std::isfinite(v) || std::abs(v) >= max_magnitude)
        fail("MGH direction cosine Mdc " + std::string(mdc_names[k]) + " " + number(v) +
             " (must be finite and below 1e6 in magnitude)");
      mdc(k % 3, k / 3) = v;
    }
    static const char* const c_names[3] = {"c_r", "c_a", "c_s"};
    for (int k = 0; k < 3; ++k) {
      c_ras[k] = h.f32(78 + 4 * k);
      if (!std::isfinite(c_ras[k]) || std::abs(c_ras[k]) >= max_magnitude)
        fail("MGH centre c_ras " + std::string(c_names[k]) + " " + number(c_ras[k]) +
             " (must be finite and below 1e6 in magnitude)");
    }
    static const char axis_names[3] = {'x', 'y', 'z'};
    for (int a = 0; a < 3; ++a) {
      const double length = mdc.col(a).norm();
      if (std::abs(length - 1) > orthonormal_tolerance)
        fail("MGH direction cosines Mdc are not orthonormal: the " + std::string(1, axis_names[a]) +
             " column has length " + number(length));
      for (int b = 0; b < a; ++b) {
        const double dot = mdc.col(a).dot(mdc.col(b));
        if (std::abs(dot) > orthonormal_tolerance)
          fail("MGH direction cosines Mdc are not orthonormal: the " +
               std::string(1, axis_names[b]) + " and " + std::string(1, axis_names[a]) +
               " columns have dot product " + number(dot));
      }
    }
    // The nearest orthonormal matrix: float32 cosines are orthonormal only to about 1e-7.
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(mdc, Eigen::ComputeFullU | Eigen::ComputeFullV);
    mdc = svd.matrixU() * svd.matrixV().transpose();
  }

  // nibabel's MGHHeader.get_affine(): c_ras is where index dims / 2.0 lies.
  const Eigen::Vector3d centre(dims[0] / 2.0, dims[1] / 2.0, dims[2] / 2.0);
  const Eigen::Vector3d p0 = c_ras - mdc * sizes.asDiagonal() * centre;
  const Eigen::Vector3d ras_to_lps(-1, -1, 1);

  const unsigned int n_axes = dims[3] > 1 ? 4 : 3;
  header.size.assign(dims, dims + n_axes);
  header.spacing.assign(n_axes, 1.0);
  header.origin.assign(n_axes, 0.0);
  header.direction.assign(n_axes, std::vector<double>(n_axes, 0.0));
  for (int a = 0; a < 3; ++a) {
    header.spacing[a] = sizes[a];
    header.origin[a] = ras_to_lps[a] * p0[a];
    for (int e = 0; e < 3; ++e)
      header.direction[a][e] = ras_to_lps[e] * mdc(e, a);
  }
  if (n_axes == 4)
    header.direction[3][3] = 1;

  header.n_components = 1;
  header.big_endian = true;
  header.data_file = filename;
  header.gzip = compressed;
  header.data_offset = header_bytes;
  return header;
}

} // namespace labelmesh
