#include "mesher/volume/read_nifti_header.h"
#include "mesher/volume/header_text.h"

#include "mesher/core/types.h"

#include <Eigen/Dense>
#include <itk_zlib.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <sstream>

namespace labelmesh {
namespace {

using namespace header_text;

namespace fs = std::filesystem;

// 2^31 voxels already need 8 GiB of labels: anything beyond is a broken header.
constexpr std::uint64_t max_voxels = std::uint64_t(1) << 31;
// No image is a million kilometres wide: larger coordinates are corrupt (and hang ITK's SVD).
constexpr double max_coordinate = 1e9;

// The raw header bytes and how to decode them.
class HeaderBytes {
public:
  HeaderBytes(const unsigned char* data, std::size_t size, bool big)
      : data_(data), size_(size), big_(big) {}

  template <typename T>
  T at(std::size_t offset) const {
    unsigned char bytes[sizeof(T)];
    std::memcpy(bytes, data_ + offset, sizeof(T));
    if (big_ != host_is_big_endian())
      std::reverse(bytes, bytes + sizeof(T));
    T value;
    std::memcpy(&value, bytes, sizeof(T));
    return value;
  }
  std::size_t size() const { return size_; }

private:
  const unsigned char* data_;
  std::size_t size_;
  bool big_;
};

// The fields labelmesh uses, of either NIfTI version, in double precision.
struct Fields {
  int version = 1; // 0: Analyze 7.5, 1: NIfTI-1, 2: NIfTI-2
  bool single_file = true;
  long long dim[8] = {};
  int datatype = 0, bitpix = 0, intent_code = 0;
  double pixdim[8] = {};
  double vox_offset = 0, scl_slope = 0, scl_inter = 0;
  int qform_code = 0, sform_code = 0;
  double quatern[3] = {}, qoffset[3] = {};
  double srow[3][4] = {};
};

Fields decode_nifti1(const HeaderBytes& h, const std::string& magic) {
  Fields f;
  f.version = magic.empty() ? 0 : 1;
  f.single_file = magic == "n+1";
  for (int i = 0; i < 8; ++i)
    f.dim[i] = h.at<std::int16_t>(40 + 2 * i);
  f.intent_code = h.at<std::int16_t>(68);
  f.datatype = h.at<std::int16_t>(70);
  f.bitpix = h.at<std::int16_t>(72);
  for (int i = 0; i < 8; ++i)
    f.pixdim[i] = h.at<float>(76 + 4 * i);
  f.vox_offset = h.at<float>(108);
  if (f.version == 0)
    return f; // Analyze 7.5: no scaling or orientation fields ITK would use
  f.scl_slope = h.at<float>(112);
  f.scl_inter = h.at<float>(116);
  f.qform_code = h.at<std::int16_t>(252);
  f.sform_code = h.at<std::int16_t>(254);
  for (int i = 0; i < 3; ++i) {
    f.quatern[i] = h.at<float>(256 + 4 * i);
    f.qoffset[i] = h.at<float>(268 + 4 * i);
  }
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c)
      f.srow[r][c] = h.at<float>(280 + 16 * r + 4 * c);
  return f;
}

Fields decode_nifti2(const HeaderBytes& h, const std::string& magic) {
  Fields f;
  f.version = 2;
  f.single_file = magic == "n+2";
  f.datatype = h.at<std::int16_t>(12);
  f.bitpix = h.at<std::int16_t>(14);
  for (int i = 0; i < 8; ++i)
    f.dim[i] = h.at<std::int64_t>(16 + 8 * i);
  for (int i = 0; i < 8; ++i)
    f.pixdim[i] = h.at<double>(104 + 8 * i);
  f.vox_offset = static_cast<double>(h.at<std::int64_t>(168));
  f.scl_slope = h.at<double>(176);
  f.scl_inter = h.at<double>(184);
  f.qform_code = h.at<std::int32_t>(344);
  f.sform_code = h.at<std::int32_t>(348);
  for (int i = 0; i < 3; ++i) {
    f.quatern[i] = h.at<double>(352 + 8 * i);
    f.qoffset[i] = h.at<double>(376 + 8 * i);
  }
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c)
      f.srow[r][c] = h.at<double>(400 + 32 * r + 8 * c);
  f.intent_code = h.at<std::int32_t>(504);
  return f;
}

// NIfTI datatype codes labelmesh reads, with their bits per component.
struct DataType {
  int code;
  int bits;
  VoxelType type;
  unsigned int components;
};
constexpr DataType data_types[] = {
    {2, 8, VoxelType::uint8, 1},     {4, 16, VoxelType::int16, 1},
    {8, 32, VoxelType::int32, 1},    {16, 32, VoxelType::float32, 1},
    {64, 64, VoxelType::float64, 1}, {256, 8, VoxelType::int8, 1},
    {512, 16, VoxelType::uint16, 1}, {768, 32, VoxelType::uint32, 1},
    {1024, 64, VoxelType::int64, 1}, {1280, 64, VoxelType::uint64, 1},
};

std::string datatype_name(int code) {
  switch (code) {
  case 128:
  case 2304:
    return "RGB colour pixels";
  case 32:
  case 1792:
  case 2048:
    return "complex values";
  case 1536:
    return "128-bit floats";
  default:
    return "";
  }
}

class Reader {
public:
  explicit Reader(const std::string& filename) : filename_(filename) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw Error("cannot read '" + filename_ + "': " + what);
  }

  RawImageHeader read() {
    const std::string name = lower(filename_);
    std::string header_file = filename_, data_file = filename_;
    const auto stem_of = [&](const char* suffix) {
      return filename_.substr(0, filename_.size() - std::strlen(suffix));
    };
    for (const char* suffix : {".hdr", ".hdr.gz", ".img", ".img.gz"})
      if (ends_with(name, suffix)) {
        const std::string stem = stem_of(suffix);
        header_file = fs::exists(stem + ".hdr") ? stem + ".hdr" : stem + ".hdr.gz";
        data_file = fs::exists(stem + ".img") ? stem + ".img" : stem + ".img.gz";
        if (!fs::exists(header_file))
          fail("its header '" + stem + ".hdr' does not exist");
        if (!fs::exists(data_file))
          fail("its voxel data file '" + stem + ".img' does not exist");
      }

    unsigned char bytes[540] = {};
    bool header_gzip = false;
    const int got = read_start(header_file, bytes, sizeof(bytes), header_gzip);
    if (got < 348)
      fail("file is truncated or corrupt (" + std::to_string(got) +
           " bytes, shorter than a NIfTI header)");

    int version = 0;
    bool big = false;
    for (const bool b : {false, true}) {
      const auto size = HeaderBytes(bytes, 4, b).at<std::int32_t>(0);
      if (size == 348 || size == 540) {
        version = size == 348 ? 1 : 2;
        big = b;
      }
    }
    if (version == 0)
      fail("not a valid NIfTI file (the header size field is neither 348 nor 540)");
    if (version == 2 && got < 540)
      fail("file is truncated or corrupt (" + std::to_string(got) +
           " bytes, shorter than a NIfTI-2 header)");
    const HeaderBytes h(bytes, static_cast<std::size_t>(got), big);

    // The magic says which NIfTI this is and where the voxels are; a .nii must carry it.
    const char* magic_at = reinterpret_cast<const char*>(bytes) + (version == 1 ? 344 : 4);
    const std::string magic(magic_at, strnlen(magic_at, 4));
    const bool single = header_file == data_file;
    Fields f;
    if (version == 1) {
      const bool nifti = magic == "n+1" || magic == "ni1";
      const bool blank = std::all_of(magic_at, magic_at + 4, [](char c) { return c == 0; });
      if (!nifti && !(blank && !single))
        fail("bad NIfTI magic '" + printable(magic_at, 4) + "' (a " +
             (single ? std::string(".nii file must say \"n+1\"")
                     : std::string(".hdr must say \"ni1\" or be a blank Analyze 7.5 header")) +
             ")");
      if (nifti && (magic == "n+1") != single)
        fail("NIfTI magic '" + magic + "' " +
             (single ? "is that of a .hdr/.img pair, but this is a single file"
                     : "is that of a single .nii file, but this is a .hdr/.img pair"));
      f = decode_nifti1(h, nifti ? magic : std::string());
    } else {
      if ((magic != "n+2" && magic != "ni2") || std::memcmp(magic_at + 4, "\r\n\032\n", 4) != 0)
        fail("bad NIfTI-2 magic '" + printable(magic_at, 8) + "'");
      if ((magic == "n+2") != single)
        fail("NIfTI-2 magic '" + magic + "' does not match the file layout");
      f = decode_nifti2(h, magic);
    }

    RawImageHeader r;
    r.format = f.version == 0 ? "Analyze 7.5" : f.version == 1 ? "NIfTI-1" : "NIfTI-2";
    r.big_endian = big;
    r.data_file = data_file;
    r.gzip = data_file == header_file ? header_gzip : starts_gzip(data_file);
    read_type(f, r);
    read_size(f, r);
    read_offset(f, r, single);
    read_scaling(f, r);
    read_geometry(f, r);
    return r;
  }

private:
  static std::string printable(const char* s, std::size_t n) {
    std::string out;
    for (std::size_t i = 0; i < n; ++i) {
      const auto c = static_cast<unsigned char>(s[i]);
      if (c >= 32 && c < 127 && c != '\'')
        out += static_cast<char>(c);
      else {
        char hex[8];
        std::snprintf(hex, sizeof(hex), "\\x%02x", c);
        out += hex;
      }
    }
    return out;
  }

  static bool starts_gzip(const std::string& file) {
    unsigned char two[2] = {};
    FILE* in = std::fopen(file.c_str(), "rb");
    if (!in)
      return false;
    const std::size_t n = std::fread(two, 1, 2, in);
    std::fclose(in);
    return n == 2 && two[0] == 0x1f && two[1] == 0x8b;
  }

  // The first bytes of file, through gzip if it is compressed (whatever its name says).
  int read_start(const std::string& file, unsigned char* out, unsigned n, bool& gzip) const {
    gzip = starts_gzip(file);
    gzFile gz = gzopen(file.c_str(), "rb");
    if (!gz)
      fail("cannot open it");
    const int got = gzread(gz, out, n);
    gzclose(gz);
    if (got < 0)
      fail("file is truncated or corrupt (its compressed header is damaged)");
    return got;
  }

  void read_type(const Fields& f, RawImageHeader& r) const {
    const DataType* type = nullptr;
    for (const DataType& t : data_types)
      if (t.code == f.datatype)
        type = &t;
    if (!type) {
      const std::string what = datatype_name(f.datatype);
      fail(what.empty() ? "unsupported NIfTI datatype " + std::to_string(f.datatype)
                        : "holds " + what + " (NIfTI datatype " + std::to_string(f.datatype) +
                              "), not labels");
    }
    if (f.bitpix != type->bits)
      fail("NIfTI bitpix " + std::to_string(f.bitpix) + " does not match datatype " +
           std::to_string(f.datatype) + " (" + std::to_string(type->bits) + " bits)");
    r.type = type->type;
    r.n_components = type->components;
  }

  void read_size(const Fields& f, RawImageHeader& r) const {
    long long n_dims = f.dim[0];
    if (n_dims < 1 || n_dims > 7)
      fail("NIfTI dim[0] is " + std::to_string(n_dims) + ", not a number of axes (1 to 7)");
    std::uint64_t voxels = 1;
    for (long long d = 1; d <= n_dims; ++d) {
      if (f.dim[d] < 1) {
        std::string sizes;
        for (long long e = 1; e <= n_dims; ++e)
          sizes += (e > 1 ? " x " : "") + std::to_string(f.dim[e]);
        fail("image is empty (size " + sizes + ")");
      }
      voxels *= static_cast<std::uint64_t>(f.dim[d]);
      if (voxels > max_voxels * 64)
        voxels = max_voxels * 64; // saturate: the check below refuses it
    }
    // Vector images (intent 1007) keep their components along dim[5].
    unsigned int components = r.n_components;
    if (f.intent_code == 1007 && n_dims == 5) {
      components *= static_cast<unsigned int>(std::min<long long>(f.dim[5], 1 << 16));
      n_dims = f.dim[4] > 1 ? 4 : 3;
    }
    if (voxels * r.n_components > max_voxels)
      fail("image is too large (" + std::to_string(voxels) + " voxels; at most 2^31 values)");
    // As ITK: trailing axes of size one beyond the third are not axes.
    while (n_dims > 3 && f.dim[n_dims] == 1)
      --n_dims;
    for (long long d = 1; d <= n_dims; ++d)
      r.size.push_back(static_cast<std::size_t>(f.dim[d]));
    r.n_components = components;
  }

  void read_offset(const Fields& f, RawImageHeader& r, bool single) const {
    const double minimum = single ? (f.version == 2 ? 544 : 352) : 0;
    if (!(f.vox_offset >= minimum) || f.vox_offset != std::floor(f.vox_offset) ||
        f.vox_offset > 1e15) {
      if (f.version == 1 && single && f.vox_offset == 0)
        fail("NIfTI vox_offset is 0: the voxels would overlap the header (a .nii needs 352 or "
             "more)");
      fail("NIfTI vox_offset " + number(f.vox_offset) + " is not a byte offset" +
           (single ? " past the header (at least " + number(minimum) + ")" : std::string()));
    }
    r.data_offset = static_cast<std::uint64_t>(f.vox_offset);
  }

  void read_scaling(const Fields& f, RawImageHeader& r) const {
    // As the NIfTI library: a zero or non-finite slope means no scaling.
    if (f.version == 0 || !std::isfinite(f.scl_slope) || f.scl_slope == 0)
      return;
    if (!std::isfinite(f.scl_inter))
      fail("NIfTI scl_inter " + number(f.scl_inter) + " is not a number");
    r.slope = f.scl_slope;
    r.intercept = f.scl_inter;
  }

  // Geometry in NIfTI's RAS frame, then flipped to ITK's LPS.
  void read_geometry(const Fields& f, RawImageHeader& r) const {
    const std::size_t n_axes = r.size.size();
    Eigen::Vector3d spacing = Eigen::Vector3d::Ones();
    bool pixdim_ok = true;
    for (std::size_t d = 0; d < std::min<std::size_t>(3, n_axes); ++d) {
      const double s = std::abs(f.pixdim[d + 1]);
      if (!std::isfinite(f.pixdim[d + 1]) || s > max_coordinate)
        fail("NIfTI pixdim[" + std::to_string(d + 1) + "] is " + number(f.pixdim[d + 1]) +
             ", not a voxel size");
      pixdim_ok = pixdim_ok && s > 0;
      spacing[d] = s;
    }

    Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();
    const bool qform = f.qform_code > 0, sform = f.sform_code > 0;
    if (qform || sform) {
      Eigen::Matrix3d s_direction, q_direction;
      Eigen::Vector3d s_origin, q_origin, s_lengths;
      const bool s_rigid = sform && sform_geometry(f, s_direction, s_origin, s_lengths);
      const bool q_ok = qform && qform_geometry(f, q_direction, q_origin);
      bool use_sform = s_rigid && (!qform || f.sform_code == 1 ||
                                   similar(s_direction, s_origin, q_direction, q_origin, spacing));
      if (!s_rigid && sform && !qform)
        use_sform = true; // sheared: its nearest rotation, as ITK's permissive mode
      if (use_sform) {
        direction = s_direction;
        origin = s_origin;
        if (!pixdim_ok)
          spacing = s_lengths; // a zero pixdim: the sform still knows the voxel size
      } else if (q_ok) {
        direction = q_direction;
        origin = q_origin;
      }
      pixdim_ok = pixdim_ok || use_sform;
    }
    if (!pixdim_ok)
      for (std::size_t d = 0; d < std::min<std::size_t>(3, n_axes); ++d)
        if (!(spacing[d] > 0))
          fail("NIfTI pixdim[" + std::to_string(d + 1) + "] is " + number(f.pixdim[d + 1]) +
               ", not a voxel size");

    // RAS to LPS.
    const Eigen::Vector3d flip(-1, -1, 1);
    if (qform || f.sform_code > 0) {
      direction = flip.asDiagonal() * direction;
      origin = flip.asDiagonal() * origin;
    }
    for (std::size_t d = 0; d < n_axes; ++d) {
      r.spacing.push_back(
          d < 3 ? spacing[d]
                : (std::isfinite(f.pixdim[d + 1]) && f.pixdim[d + 1] > 0 ? f.pixdim[d + 1] : 1.0));
      r.origin.push_back(d < 3 ? origin[d] : 0.0);
      std::vector<double> column(n_axes, 0.0);
      for (std::size_t e = 0; e < n_axes; ++e)
        column[e] = d < 3 && e < 3 ? direction(e, d) : (d == e ? 1.0 : 0.0);
      r.direction.push_back(column);
    }
    // A 2D image keeps the in-plane block, as ITK does; a rotation out of the plane leaves it
    // degenerate, which the volume reader replaces by the identity.
  }

  // The sform's rotation (columns normalised), translation and column lengths. Returns whether
  // the columns are orthogonal; if not, direction is their nearest rotation.
  bool sform_geometry(const Fields& f, Eigen::Matrix3d& direction, Eigen::Vector3d& origin,
                      Eigen::Vector3d& lengths) const {
    Eigen::Matrix3d m;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        const double x = f.srow[r][c];
        if (!std::isfinite(x) || std::abs(x) > max_coordinate)
          fail("NIfTI sform entry srow_" + std::string(1, "xyz"[r]) + "[" + std::to_string(c) +
               "] is " + number(x) + " (sform_code " + std::to_string(f.sform_code) + ")");
        if (c < 3)
          m(r, c) = x;
        else
          origin[r] = x;
      }
    }
    for (int c = 0; c < 3; ++c) {
      lengths[c] = m.col(c).norm();
      if (!(lengths[c] > 0))
        fail("NIfTI sform (sform_code " + std::to_string(f.sform_code) + ") has a zero column " +
             std::to_string(c) + ": it maps the image to a plane");
      direction.col(c) = m.col(c) / lengths[c];
    }
    // Orthogonal to float precision relative to the column lengths: micrometre voxels pass.
    const double off =
        (direction.transpose() * direction - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (std::abs(direction.determinant()) < 1e-6)
      fail("NIfTI sform (sform_code " + std::to_string(f.sform_code) +
           ") is singular: it maps the image to a plane");
    if (off <= 1e-4)
      return orthonormalize(direction), true;
    orthonormalize(direction);
    return false;
  }

  static void orthonormalize(Eigen::Matrix3d& m) {
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
    m = svd.matrixU() * svd.matrixV().transpose();
  }

  bool qform_geometry(const Fields& f, Eigen::Matrix3d& direction, Eigen::Vector3d& origin) const {
    for (int i = 0; i < 3; ++i) {
      if (!std::isfinite(f.quatern[i]) || std::abs(f.quatern[i]) > 1.0 + 1e-4)
        fail("NIfTI quatern_" + std::string(1, "bcd"[i]) + " is " + number(f.quatern[i]) +
             ", not a unit quaternion component (qform_code " + std::to_string(f.qform_code) + ")");
      if (!std::isfinite(f.qoffset[i]) || std::abs(f.qoffset[i]) > max_coordinate)
        fail("NIfTI qoffset_" + std::string(1, "xyz"[i]) + " is " + number(f.qoffset[i]) +
             " (qform_code " + std::to_string(f.qform_code) + ")");
    }
    double b = f.quatern[0], c = f.quatern[1], d = f.quatern[2];
    double a = 1.0 - (b * b + c * c + d * d);
    if (a < 1e-7) { // as the NIfTI library: a 180-degree rotation, renormalised
      const double norm = std::sqrt(b * b + c * c + d * d);
      if (!(norm > 0))
        return false;
      b /= norm, c /= norm, d /= norm;
      a = 0;
    } else {
      a = std::sqrt(a);
    }
    direction << a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c),
        2 * (b * c + a * d), a * a + c * c - b * b - d * d, 2 * (c * d - a * b),
        2 * (b * d - a * c), 2 * (c * d + a * b), a * a + d * d - c * c - b * b;
    if (f.pixdim[0] < 0)
      direction.col(2) *= -1; // qfac
    orthonormalize(direction);
    origin = Eigen::Vector3d(f.qoffset[0], f.qoffset[1], f.qoffset[2]);
    return true;
  }

  static bool similar(const Eigen::Matrix3d& a, const Eigen::Vector3d& oa, const Eigen::Matrix3d& b,
                      const Eigen::Vector3d& ob, const Eigen::Vector3d& spacing) {
    return (a - b).cwiseAbs().maxCoeff() < 1e-4 && (oa - ob).norm() < 1e-3 * spacing.minCoeff();
  }

  std::string filename_;
};

} // namespace

bool is_nifti_file_name(const std::string& filename) {
  const std::string name = lower(filename);
  for (const char* e : {".nii", ".nii.gz", ".hdr", ".hdr.gz", ".img", ".img.gz"})
    if (ends_with(name, e))
      return true;
  return false;
}

RawImageHeader read_nifti_header(const std::string& filename) {
  return Reader(filename).read();
}

} // namespace labelmesh
