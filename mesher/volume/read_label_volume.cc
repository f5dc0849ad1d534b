#include "mesher/volume/read_label_volume.h"
#include "mesher/volume/header_text.h"

#include "mesher/report/memory_budget.h"
#include "mesher/volume/read_data_checks.h"
#include "mesher/volume/read_header_checks.h"
#include "mesher/volume/read_meta_header.h"
#include "mesher/volume/read_mgh_header.h"
#include "mesher/volume/read_nifti_header.h"
#include "mesher/volume/read_raw_voxels.h"

// ITK's headers pull in its bundled Eigen 3.3, which shares Eigen's include guards and namespace.
// Including all of the system Eigen first makes ITK's copy a no-op, so one Eigen is used here as
// everywhere else in labelmesh.
#include <Eigen/Dense>

#include <itkGiplImageIOFactory.h>
#include <itkImageIOBase.h>
#include <itkImageIOFactory.h>
#include <itkMINCImageIOFactory.h>
#include <itkMRCImageIOFactory.h>
#include <itkMetaImageIOFactory.h>
#include <itkNiftiImageIOFactory.h>
#include <itkNrrdImageIOFactory.h>
#include <itkTIFFImageIOFactory.h>
#include <itkVTKImageIOFactory.h>
#include <itk_zlib.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <type_traits>

#include <fcntl.h>
#include <unistd.h>

namespace labelmesh {
namespace {

using namespace header_text;

namespace fs = std::filesystem;

// LabelVolume indexes with std::size_t, but 2^31 voxels already need 8 GiB of labels: anything
// beyond is a broken header, not an image someone means to mesh.
constexpr std::size_t max_voxels = std::size_t(1) << 31;

// Our libraries do not use ITK's generated IO factory registration (UseITK.cmake), so the formats
// we promise are registered here, once, before the first read.
void register_image_io() {
  static std::once_flag once;
  std::call_once(once, [] {
    itk::NiftiImageIOFactory::RegisterOneFactory();
    itk::NrrdImageIOFactory::RegisterOneFactory();
    itk::MetaImageIOFactory::RegisterOneFactory();
    itk::TIFFImageIOFactory::RegisterOneFactory();
    itk::VTKImageIOFactory::RegisterOneFactory();
    itk::MRCImageIOFactory::RegisterOneFactory();
    itk::GiplImageIOFactory::RegisterOneFactory();
    itk::MINCImageIOFactory::RegisterOneFactory();
  });
}

[[noreturn]] void fail(const std::string& filename, const std::string& what) {
  throw Error("cannot read '" + filename + "': " + what);
}

// The format a file name claims, for messages; empty if the extension is not one we know.
std::string claimed_format(const std::string& filename) {
  const std::string name = lower(filename);
  for (const char* e : {".nii", ".nii.gz", ".hdr", ".img", ".img.gz"})
    if (ends_with(name, e))
      return "NIfTI";
  for (const char* e : {".nrrd", ".nhdr"})
    if (ends_with(name, e))
      return "NRRD";
  for (const char* e : {".mha", ".mhd"})
    if (ends_with(name, e))
      return "MetaImage";
  for (const char* e : {".mrc", ".map", ".ccp4", ".rec"})
    if (ends_with(name, e))
      return "MRC";
  for (const char* e : {".tif", ".tiff"})
    if (ends_with(name, e))
      return "TIFF";
  if (ends_with(name, ".vtk"))
    return "VTK";
  for (const char* e : {".mgh", ".mgz", ".mgh.gz"})
    if (ends_with(name, e))
      return "MGH";
  for (const char* e : {".gipl", ".gipl.gz"})
    if (ends_with(name, e))
      return "GIPL";
  if (ends_with(name, ".mnc"))
    return "MINC";
  return "";
}

// ITK's bundled NIfTI and TIFF libraries print their own complaints to stderr; the user gets our
// one-line error instead, so stderr is muted while ITK looks at a file.
class QuietStderr {
public:
  QuietStderr() : saved_(dup(STDERR_FILENO)) {
    const int null = open("/dev/null", O_WRONLY);
    if (saved_ >= 0 && null >= 0)
      dup2(null, STDERR_FILENO);
    if (null >= 0)
      close(null);
  }
  ~QuietStderr() {
    if (saved_ >= 0) {
      dup2(saved_, STDERR_FILENO);
      close(saved_);
    }
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

private:
  int saved_;
};

template <typename T>
std::string to_string_exact(T value) {
  if constexpr (std::is_floating_point_v<T>) {
    if (std::isnan(value))
      return "NaN";
    if (std::isinf(value))
      return value > 0 ? "inf" : "-inf";
    char buffer[64];
    const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
    return std::string(buffer, result.ptr);
  } else {
    return std::to_string(value);
  }
}

std::string join(const std::vector<std::size_t>& values, const char* separator) {
  std::string s;
  for (std::size_t i = 0; i < values.size(); ++i)
    s += (i ? separator : "") + std::to_string(values[i]);
  return s;
}

template <typename T>
struct TypeTag {
  using type = T;
};

// One image file, opened and its header read: axes exactly as the file stores them.
struct ImageFile {
  std::string filename;
  itk::ImageIOBase::Pointer io;
  std::vector<std::size_t> size;
  std::vector<double> spacing;
  std::vector<double> origin;
  std::vector<std::vector<double>> direction; // direction[j]: world direction of index axis j
  itk::IOComponentEnum component = itk::IOComponentEnum::UNKNOWNCOMPONENTTYPE;
  itk::IOPixelEnum pixel = itk::IOPixelEnum::UNKNOWNPIXELTYPE;
  std::size_t component_size = 0; // bytes
  unsigned int n_components = 1;
  // Set for the formats labelmesh reads itself (NIfTI): then io is null.
  std::optional<RawImageHeader> raw;
  // Set when the header's voxel size cannot be trusted (ITK would silently use 1).
  std::string bad_spacing;

  unsigned int n_dims() const { return static_cast<unsigned int>(size.size()); }

  std::size_t n_voxels() const {
    std::size_t n = 1;
    for (std::size_t s : size)
      n *= s;
    return n;
  }

  // Number of leading axes that matter: trailing axes of size one are dropped (never below 2).
  unsigned int effective_dims() const {
    unsigned int d = n_dims();
    while (d > 2 && size[d - 1] == 1)
      --d;
    return d;
  }
};

// Bytes of one component of the types we read (the C types ITK names them after); 0 for others.
std::size_t component_size(itk::IOComponentEnum type) {
  using C = itk::IOComponentEnum;
  switch (type) {
  case C::UCHAR:
  case C::CHAR:
    return 1;
  case C::USHORT:
  case C::SHORT:
    return 2;
  case C::UINT:
  case C::INT:
    return sizeof(int);
  case C::ULONG:
  case C::LONG:
    return sizeof(long);
  case C::ULONGLONG:
  case C::LONGLONG:
    return sizeof(long long);
  case C::FLOAT:
    return sizeof(float);
  case C::DOUBLE:
    return sizeof(double);
  default:
    return 0;
  }
}

itk::IOComponentEnum itk_component(VoxelType type) {
  using C = itk::IOComponentEnum;
  switch (type) {
  case VoxelType::uint8:
    return C::UCHAR;
  case VoxelType::int8:
    return C::CHAR;
  case VoxelType::uint16:
    return C::USHORT;
  case VoxelType::int16:
    return C::SHORT;
  case VoxelType::uint32:
    return C::UINT;
  case VoxelType::int32:
    return C::INT;
  case VoxelType::uint64:
    return C::ULONGLONG;
  case VoxelType::int64:
    return C::LONGLONG;
  case VoxelType::float32:
    return C::FLOAT;
  case VoxelType::float64:
    return C::DOUBLE;
  }
  return C::UNKNOWNCOMPONENTTYPE;
}

// A file labelmesh reads itself: its validated header instead of ITK's.
ImageFile open_raw_image(const std::string& filename, RawImageHeader header) {
  ImageFile f;
  f.filename = filename;
  f.size = header.size;
  f.spacing = header.spacing;
  f.origin = header.origin;
  f.direction = header.direction;
  f.component = itk_component(header.type);
  f.component_size = voxel_type_size(header.type);
  f.n_components = header.n_components;
  f.pixel = f.n_components > 1 ? itk::IOPixelEnum::VECTOR : itk::IOPixelEnum::SCALAR;
  f.raw = std::move(header);
  return f;
}

// MetaImage and detached NRRD headers name a separate data file; when it is missing, say so
// instead of calling the data corrupt.
std::string missing_data_file(const std::string& filename) {
  const std::string data = named_data_file(filename);
  std::error_code ec;
  return data.empty() || fs::exists(data, ec) ? "" : fs::path(data).filename().string();
}

ImageFile open_image(const std::string& filename) {
  register_image_io();

  std::error_code ec;
  const fs::path path(filename);
  if (filename.empty() || !fs::exists(path, ec))
    fail(filename, "no such file");
  if (fs::is_directory(path, ec))
    fail(filename, "is a directory, not an image file");
  if (!std::ifstream(filename, std::ios::binary))
    fail(filename, "cannot open it (permission denied?)");
  if (fs::file_size(path, ec) == 0)
    fail(filename, "file is empty");
  if (ends_with(lower(filename), ".vti"))
    fail(filename,
         "VTK XML images (.vti) are not supported by ITK 5.2; convert it to .vtk, .nii.gz, "
         ".nrrd or .mha");

  // ITK's TIFF reader follows looping page chains forever and sizes buffers by the header.
  if (const std::string problem = check_tiff_structure(filename); !problem.empty())
    fail(filename, problem);
  ImageFile f;
  if (claimed_format(filename) == "MGH")
    f = open_raw_image(filename, read_mgh_header(filename));
  else if (is_nifti_file_name(filename))
    f = open_raw_image(filename, read_nifti_header(filename));
  else
    f.bad_spacing = check_header_before_itk(filename);
  f.filename = filename;
  if (!f.raw) {
    try {
      QuietStderr quiet;
      f.io = itk::ImageIOFactory::CreateImageIO(filename.c_str(), itk::IOFileModeEnum::ReadMode);
    } catch (const std::exception&) {
      f.io = nullptr;
    }
    const std::string format = claimed_format(filename);
    if (!f.io) {
      if (format.empty())
        fail(filename, "unknown image format (readable: NIfTI .nii/.nii.gz, NRRD .nrrd/.nhdr, "
                       "MetaImage .mha/.mhd, MRC .mrc/.map, TIFF .tif, VTK .vtk, MGH .mgh/.mgz, "
                       "GIPL .gipl, MINC .mnc)");
      fail(filename, "not a valid " + format + " file (corrupt header or not an image)");
    }

    try {
      QuietStderr quiet;
      f.io->SetFileName(filename);
      f.io->ReadImageInformation();
    } catch (const std::exception&) {
      const std::string missing = missing_data_file(filename);
      if (!missing.empty())
        fail(filename, "its data file '" + missing + "' does not exist");
      if (!f.bad_spacing.empty())
        fail(filename, "corrupt header: " + f.bad_spacing);
      fail(filename,
           "corrupt or unreadable " + (format.empty() ? std::string("image") : format) + " header");
    }

    const unsigned int n_dims = f.io->GetNumberOfDimensions();
    if (n_dims == 0)
      fail(filename, "image has no axes");
    for (unsigned int d = 0; d < n_dims; ++d) {
      f.size.push_back(f.io->GetDimensions(d));
      f.spacing.push_back(f.io->GetSpacing(d));
      f.origin.push_back(f.io->GetOrigin(d));
      f.direction.push_back(f.io->GetDirection(d));
      f.direction.back().resize(n_dims, 0.0);
    }
    f.component = f.io->GetComponentType();
    f.component_size = component_size(f.component);
    if (f.component_size == 0)
      fail(filename, "unsupported pixel component type '" +
                         itk::ImageIOBase::GetComponentTypeAsString(f.component) + "'");
    f.pixel = f.io->GetPixelType();
    f.n_components = std::max(1u, f.io->GetNumberOfComponents());
  }

  // Sizes are checked with overflow in mind: a corrupt header can claim anything.
  std::size_t n = 1;
  for (std::size_t s : f.size) {
    if (s == 0)
      fail(filename, "image is empty (size " + join(f.size, " x ") + ")");
    n = (n > max_voxels * 64 / s) ? max_voxels * 64 : n * s;
  }
  if (n > max_voxels / f.n_components)
    fail(filename, "image is too large (size " + join(f.size, " x ") + ", " +
                       std::to_string(f.n_components) + " component(s); at most 2^31 values)");
  return f;
}

// Inflates a whole zlib (or gzip) stream into out, which it must fill exactly. Returns an empty
// string on success, else what is wrong with the data.
std::string inflate_exactly(const std::vector<unsigned char>& in, std::vector<unsigned char>& out) {
  z_stream zs{};
  if (inflateInit2(&zs, 15 + 32) != Z_OK) // 15 + 32: zlib or gzip header
    return "cannot start zlib";
  // zlib counts in uInt: feed both sides in pieces below 4 GiB.
  constexpr std::size_t piece = std::size_t(1) << 30;
  std::size_t in_next = 0, out_next = 0;
  int status = Z_OK;
  while (status == Z_OK) {
    if (zs.avail_in == 0 && in_next < in.size()) {
      zs.next_in = const_cast<Bytef*>(in.data() + in_next);
      zs.avail_in = static_cast<uInt>(std::min(piece, in.size() - in_next));
      in_next += zs.avail_in;
    }
    if (zs.avail_out == 0 && out_next < out.size()) {
      zs.next_out = out.data() + out_next;
      zs.avail_out = static_cast<uInt>(std::min(piece, out.size() - out_next));
      out_next += zs.avail_out;
    }
    // Both sides are refilled above, so Z_BUF_ERROR means all input or all output is used up.
    status = inflate(&zs, Z_NO_FLUSH);
  }
  const std::size_t produced = zs.total_out;
  inflateEnd(&zs);
  if (status == Z_STREAM_END && produced == out.size())
    return "";
  if (status == Z_STREAM_END)
    return truncated_message + " (its compressed data holds fewer voxels than the header says)";
  if (status == Z_BUF_ERROR && produced == out.size())
    return truncated_message + " (its compressed data holds more voxels than the header says)";
  if (status == Z_BUF_ERROR)
    return truncated_message + " (its compressed data ends early)";
  return truncated_message + " (invalid compressed data)";
}

// MetaIO trusts the header's CompressedDataSize (the bundled frog map's is wrong) and zero-fills
// whatever a short zlib stream leaves out, so compressed MetaImage data is inflated here instead,
// checking that the stream yields exactly the voxels the header promises. Returns false when the
// file is not of that kind (ITK then reads it).
bool read_compressed_metaimage(const ImageFile& f, std::vector<unsigned char>& buffer) {
  if (std::string(f.io->GetNameOfClass()) != "MetaImageIO")
    return false;
  const std::optional<MetaHeader> h = read_meta_header(f.filename);
  if (!h || !h->compressed || h->header_size != 0)
    return false;
  const std::optional<fs::path> path = meta_data_path(f.filename, *h);
  if (!path)
    return false;
  std::ifstream data(*path, std::ios::binary);
  if (!data)
    fail(f.filename, "its data file '" + h->data_file + "' does not exist");
  const std::streamoff start = h->data_file == "LOCAL" ? h->local_offset : 0;
  data.seekg(0, std::ios::end);
  const std::streamoff end = data.tellg();
  if (start < 0 || end < start)
    fail(f.filename, truncated_message);
  std::vector<unsigned char> compressed(static_cast<std::size_t>(end - start));
  data.seekg(start);
  data.read(reinterpret_cast<char*>(compressed.data()),
            static_cast<std::streamsize>(compressed.size()));
  if (!data)
    fail(f.filename, "cannot read its compressed data");
  const std::string problem = inflate_exactly(compressed, buffer);
  if (!problem.empty())
    fail(f.filename, problem);

  const std::size_t width = f.component_size;
  const bool big = f.io->GetByteOrder() == itk::IOByteOrderEnum::BigEndian;
  if (width > 1 && big != host_is_big_endian())
    for (std::size_t i = 0; i + width <= buffer.size(); i += width)
      std::reverse(buffer.begin() + i, buffer.begin() + i + width);
  return true;
}

// The whole pixel buffer as the file stores it (component type and interleaving untouched).
// Calls fn(TypeTag<T>{}) with the C++ type of the file's pixel components.
template <typename F>
void with_component_type(const ImageFile& f, F&& fn) {
  using C = itk::IOComponentEnum;
  switch (f.component) {
  case C::UCHAR:
    return fn(TypeTag<unsigned char>{});
  case C::CHAR:
    return fn(TypeTag<signed char>{});
  case C::USHORT:
    return fn(TypeTag<unsigned short>{});
  case C::SHORT:
    return fn(TypeTag<short>{});
  case C::UINT:
    return fn(TypeTag<unsigned int>{});
  case C::INT:
    return fn(TypeTag<int>{});
  case C::ULONG:
    return fn(TypeTag<unsigned long>{});
  case C::LONG:
    return fn(TypeTag<long>{});
  case C::ULONGLONG:
    return fn(TypeTag<unsigned long long>{});
  case C::LONGLONG:
    return fn(TypeTag<long long>{});
  case C::FLOAT:
    return fn(TypeTag<float>{});
  case C::DOUBLE:
    return fn(TypeTag<double>{});
  default:
    fail(f.filename, "unsupported pixel component type '" +
                         itk::ImageIOBase::GetComponentTypeAsString(f.component) + "'");
  }
}

// NIfTI's scl_slope and scl_inter: the values are slope * stored + intercept, as doubles.
template <typename T>
std::vector<unsigned char> rescaled(const std::vector<unsigned char>& stored, std::size_t n,
                                    double slope, double intercept) {
  std::vector<unsigned char> out(n * sizeof(double));
  for (std::size_t i = 0; i < n; ++i) {
    T value;
    std::memcpy(&value, stored.data() + i * sizeof(T), sizeof(T));
    const double scaled = slope * static_cast<double>(value) + intercept;
    std::memcpy(out.data() + i * sizeof(double), &scaled, sizeof(double));
  }
  return out;
}

std::vector<unsigned char> read_raw_pixels(ImageFile& f) {
  std::vector<unsigned char> buffer = read_raw_voxels(*f.raw);
  if (f.raw->slope == 1 && f.raw->intercept == 0)
    return buffer;
  const std::size_t n = f.n_voxels() * f.n_components;
  std::vector<unsigned char> values;
  with_component_type(f, [&](auto tag) {
    using T = typename decltype(tag)::type;
    values = rescaled<T>(buffer, n, f.raw->slope, f.raw->intercept);
  });
  f.component = itk::IOComponentEnum::DOUBLE;
  f.component_size = sizeof(double);
  return values;
}

template <int dim>
void announce_geometry(const ReadOptions& options, const LabelVolume<dim>& volume) {
  if (options.before_reading_voxels)
    options.before_reading_voxels(
        std::vector<std::size_t>(volume.size.begin(), volume.size.end()),
        std::vector<double>(volume.spacing.begin(), volume.spacing.end()));
}

// before_allocating runs once the file is known to hold what its header promises (a truncated
// file is its own fault, whatever else a caller would refuse), before anything is allocated.
std::vector<unsigned char> read_pixels(ImageFile& f,
                                       const std::function<void()>& before_allocating = {}) {
  // The header's promise is checked against the file first.
  if (f.raw) {
    check_raw_voxels_present(*f.raw);
  } else if (const std::string problem = check_data_complete(
                 f.filename, *f.io,
                 f.n_voxels() * f.n_components * static_cast<std::uintmax_t>(f.component_size));
             !problem.empty()) {
    fail(f.filename, problem);
  }
  if (before_allocating)
    before_allocating();
  // The pixels as stored, then 4 bytes of label (or of fraction) per value.
  const std::uint64_t values = std::uint64_t(f.n_voxels()) * f.n_components;
  require_memory(values * (f.component_size + 4), "reading '" + f.filename + "'");
  if (f.raw)
    return read_raw_pixels(f);
  const std::size_t bytes = f.n_voxels() * f.n_components * f.component_size;
  std::vector<unsigned char> buffer;
  try {
    buffer.resize(bytes);
  } catch (const std::bad_alloc&) {
    fail(f.filename, "not enough memory for " + std::to_string(bytes >> 20) + " MiB of pixels");
  }
  if (read_compressed_metaimage(f, buffer))
    return buffer;

  itk::ImageIORegion region(f.n_dims());
  for (unsigned int d = 0; d < f.n_dims(); ++d) {
    region.SetIndex(d, 0);
    region.SetSize(d, f.size[d]);
  }
  try {
    QuietStderr quiet;
    f.io->SetIORegion(region);
    f.io->Read(buffer.data());
  } catch (const std::exception&) {
    const std::string missing = missing_data_file(f.filename);
    if (!missing.empty())
      fail(f.filename, "its data file '" + missing + "' does not exist");
    fail(f.filename, truncated_message);
  }
  return buffer;
}

template <typename T>
T load(const unsigned char* data, std::size_t i) {
  T value;
  std::memcpy(&value, data + i * sizeof(T), sizeof(T));
  return value;
}

std::string voxel_string(const ImageFile& f, std::size_t p, unsigned int n_axes) {
  std::string s = "(";
  for (unsigned int d = 0; d < n_axes; ++d) {
    const std::size_t extent = d < f.n_dims() ? f.size[d] : 1;
    s += (d ? "," : "") + std::to_string(p % extent);
    p /= extent;
  }
  return s + ")";
}

// Colour, complex and multi-channel pixels are no label map; say what they are instead.
void require_scalar_pixels(const ImageFile& f) {
  using P = itk::IOPixelEnum;
  if (f.pixel == P::RGB || f.pixel == P::RGBA)
    fail(f.filename, "holds RGB colour pixels, not labels");
  if (f.pixel == P::COMPLEX)
    fail(f.filename, "holds complex values, not labels");
  if (f.n_components > 1)
    fail(f.filename, "holds " + std::to_string(f.n_components) +
                         "-component pixels: not a label map; pass it as fractions");
}

// A label map for dim has dim axes; further axes must be of size one.
template <int dim>
void require_axes(const ImageFile& f, unsigned int extra_axes = 0) {
  const unsigned int wanted = dim + extra_axes;
  if (f.n_dims() == 1)
    fail(f.filename, "is a 1D image; labelmesh needs 2D or 3D");
  if (f.n_dims() < wanted)
    fail(f.filename, "is a " + std::to_string(f.n_dims()) + "D image, but a " +
                         std::to_string(wanted) + "D image is needed here");
  for (unsigned int d = wanted; d < f.n_dims(); ++d)
    if (f.size[d] != 1) {
      if (dim == 2 && extra_axes == 0 && f.n_dims() == 3)
        fail(f.filename, "is a 3D image with " + std::to_string(f.size[2]) +
                             " slices, but a 2D image is needed here");
      fail(f.filename, "is a " + std::to_string(f.effective_dims()) + "D image (size " +
                           join(f.size, " x ") + "): not a single label map; pass it as fractions");
    }
}

template <int dim>
void check_spacing_option(const ReadOptions& options, const std::string& what) {
  if (!options.spacing)
    return;
  const std::vector<double>& s = *options.spacing;
  if (s.size() != static_cast<std::size_t>(dim))
    throw Error("invalid spacing override for " + what + ": " + std::to_string(s.size()) +
                " value(s) given, but the image is " + std::to_string(dim) +
                "D: give one per axis");
  for (std::size_t d = 0; d < s.size(); ++d)
    if (!(s[d] > 0) || !std::isfinite(s[d]))
      throw Error("invalid spacing override for " + what + ": " + to_string_exact(s[d]) +
                  " on axis " + std::to_string(d) + " is not a positive number");
}

// Geometry of the first dim axes; axes of size one beyond them are dropped.
template <int dim>
void set_geometry(const ImageFile& f, const ReadOptions& options, LabelVolume<dim>& volume) {
  for (int d = 0; d < dim; ++d) {
    volume.size[d] = f.size[d];
    volume.spacing[d] = f.spacing[d];
    volume.origin[d] = f.origin[d];
    for (int e = 0; e < dim; ++e)
      volume.direction(e, d) = f.direction[d][e];
  }
  if (options.spacing) {
    for (int d = 0; d < dim; ++d)
      volume.spacing[d] = (*options.spacing)[d];
  } else {
    if (!f.bad_spacing.empty())
      fail(f.filename, f.bad_spacing + "; give a spacing override (--spacing)");
    for (int d = 0; d < dim; ++d)
      if (!(f.spacing[d] > 0) || !std::isfinite(f.spacing[d]))
        fail(f.filename, "invalid voxel spacing " + to_string_exact(f.spacing[d]) + " on axis " +
                             std::to_string(d) + "; give a spacing override");
  }
  // Far beyond any image (a light year in nanometres is 1e25): corrupt, and squared lengths
  // would overflow in the mesher.
  for (int d = 0; d < dim; ++d) {
    const double extent = volume.spacing[d] * double(volume.size[d]);
    if (volume.spacing[d] < 1e-12 || extent > 1e12)
      fail(f.filename, "voxel size " + to_string_exact(volume.spacing[d]) + " on axis " +
                           std::to_string(d) +
                           " is outside what labelmesh meshes (1e-12 to an "
                           "image 1e12 wide)");
  }
  for (int d = 0; d < dim; ++d)
    if (!std::isfinite(volume.origin[d]) || std::abs(volume.origin[d]) > 1e12)
      fail(f.filename,
           "invalid origin " + to_string_exact(volume.origin[d]) + " on axis " + std::to_string(d));
  // Like ITK's reader, fall back to the identity for degenerate (or, after dropping an axis,
  // out-of-plane) directions rather than produce a flattened mesh.
  const double det = volume.direction.determinant();
  if (!std::isfinite(det) || std::abs(det) < 1e-6)
    volume.direction.setIdentity();
}

// Converts scalar pixels to labels: floats must hold integers, and every value must fit a Label.
// The first offending voxel is named, so a probability map passed by mistake is easy to spot.
template <typename T>
void convert_labels(const ImageFile& f, const unsigned char* data, unsigned int n_axes,
                    std::vector<Label>& labels) {
  const std::size_t n = f.n_voxels();
  labels.resize(n);
  constexpr Label lo = std::numeric_limits<Label>::min();
  constexpr Label hi = std::numeric_limits<Label>::max();
  for (std::size_t p = 0; p < n; ++p) {
    const T value = load<T>(data, p);
    if constexpr (std::is_floating_point_v<T>) {
      if (!(value == std::floor(value)))
        fail(f.filename, "holds non-integer value " + to_string_exact(value) + " at voxel " +
                             voxel_string(f, p, n_axes) +
                             ": not a label map; pass it as fractions");
      if (static_cast<double>(value) < lo || static_cast<double>(value) > hi)
        fail(f.filename, "holds value " + to_string_exact(value) + " at voxel " +
                             voxel_string(f, p, n_axes) + ", outside the 32-bit label range");
    } else if constexpr (std::numeric_limits<T>::digits > 31) {
      if ((std::is_signed_v<T> && value < static_cast<T>(lo)) || value > static_cast<T>(hi))
        fail(f.filename, "holds value " + to_string_exact(value) + " at voxel " +
                             voxel_string(f, p, n_axes) + ", outside the 32-bit label range");
    }
    labels[p] = static_cast<Label>(value);
  }
}

void apply_merge(std::vector<Label>& labels, const std::map<Label, Label>& merge) {
  if (merge.empty())
    return;
  // Neighbouring voxels mostly share a label: remember the last lookup.
  Label last_in = 0, last_out = 0;
  bool have_last = false;
  for (Label& l : labels) {
    if (!have_last || l != last_in) {
      last_in = l;
      const auto it = merge.find(l);
      last_out = it == merge.end() ? l : it->second;
      have_last = true;
    }
    l = last_out;
  }
}

// One channel of a buffer as floats: element offset + p * stride for voxel p, which selects an
// interleaved component (offset m, stride n_channels) or a block along a channel axis (m * n, 1).
std::vector<float> convert_fraction(const ImageFile& f, const std::vector<unsigned char>& buffer,
                                    std::size_t n, std::size_t offset, std::size_t stride,
                                    unsigned int n_axes) {
  std::vector<float> values(n);
  with_component_type(f, [&](auto tag) {
    using T = typename decltype(tag)::type;
    for (std::size_t p = 0; p < n; ++p) {
      const T value = load<T>(buffer.data(), offset + p * stride);
      if constexpr (std::is_floating_point_v<T>)
        if (!std::isfinite(value))
          fail(f.filename, "holds " + to_string_exact(value) + " at voxel " +
                               voxel_string(f, p, n_axes) + ": fractions must be finite");
      values[p] = static_cast<float>(value);
    }
  });
  return values;
}

bool close(double a, double b) {
  return std::abs(a - b) <= 1e-5 * (1.0 + std::abs(a) + std::abs(b));
}

// Fraction files must describe the same voxels; a silent mismatch would mix materials.
template <int dim>
void require_same_grid(const ImageFile& first, const ImageFile& other, bool check_spacing) {
  const std::string files = "fraction files '" + first.filename + "' and '" + other.filename + "'";
  for (int d = 0; d < dim; ++d)
    if (first.size[d] != other.size[d])
      throw Error(files + " differ in size (" + join(first.size, " x ") + " vs " +
                  join(other.size, " x ") + ")");
  for (int d = 0; d < dim; ++d) {
    if (check_spacing && !close(first.spacing[d], other.spacing[d]))
      throw Error(files + " differ in spacing on axis " + std::to_string(d) + " (" +
                  to_string_exact(first.spacing[d]) + " vs " + to_string_exact(other.spacing[d]) +
                  ")");
    if (!close(first.origin[d], other.origin[d]))
      throw Error(files + " differ in origin on axis " + std::to_string(d) + " (" +
                  to_string_exact(first.origin[d]) + " vs " + to_string_exact(other.origin[d]) +
                  ")");
    for (int e = 0; e < dim; ++e)
      if (!close(first.direction[d][e], other.direction[d][e]))
        throw Error(files + " differ in direction");
  }
}

// Fractions are volume fractions: each in [0, 1], summing to 1 at every voxel, within tolerance.
template <int dim>
void check_fraction_sums(const std::vector<std::vector<float>>& channels,
                         const std::vector<std::string>& files, double tolerance,
                         const LabelVolume<dim>& volume) {
  const std::size_t n = volume.n_points();
  const auto where = [&](std::size_t p) {
    std::string s = "(";
    for (int d = 0; d < dim; ++d) {
      s += (d ? "," : "") + std::to_string(p % volume.size[d]);
      p /= volume.size[d];
    }
    return s + ")";
  };
  const auto name = [&](std::size_t m) {
    return files.size() == channels.size()
               ? "'" + files[m] + "'"
               : "channel " + std::to_string(m) + " of '" + files[0] + "'";
  };
  for (std::size_t p = 0; p < n; ++p) {
    double sum = 0;
    for (std::size_t m = 0; m < channels.size(); ++m) {
      const double f = channels[m][p];
      if (f < -tolerance || f > 1 + tolerance)
        throw Error("fractions: " + name(m) + " holds " + to_string_exact(f) + " at voxel " +
                    where(p) + ", outside [0, 1]: not a volume fraction");
      sum += f;
    }
    if (std::abs(sum - 1) > tolerance)
      throw Error("fractions: at voxel " + where(p) + " they sum to " + to_string_exact(sum) +
                  ", not 1 (tolerance " + to_string_exact(tolerance) +
                  ", --fraction-tolerance): give one fraction image per material, background "
                  "included");
  }
}

int image_dimension_impl(const std::string& filename) {
  const ImageFile f = open_image(filename);
  if (f.n_dims() == 1)
    fail(filename, "is a 1D image; labelmesh needs 2D or 3D");
  const unsigned int d = f.effective_dims();
  if (d == 2)
    return 2;
  if (d == 3 || d == 4) // 4D: a channel axis of fractions over a 3D grid
    return 3;
  fail(filename, "is a " + std::to_string(d) + "D image; labelmesh needs 2D or 3D");
}

template <int dim>
LabelVolume<dim> read_labels_impl(const std::string& filename, const ReadOptions& options) {
  check_spacing_option<dim>(options, "'" + filename + "'");
  ImageFile f = open_image(filename);
  require_scalar_pixels(f);
  require_axes<dim>(f);

  LabelVolume<dim> volume;
  set_geometry(f, options, volume);
  const std::vector<unsigned char> buffer =
      read_pixels(f, [&] { announce_geometry(options, volume); });
  with_component_type(f, [&](auto tag) {
    using T = typename decltype(tag)::type;
    convert_labels<T>(f, buffer.data(), dim, volume.labels);
  });
  apply_merge(volume.labels, options.merge);
  return volume;
}

template <int dim>
LabelVolume<dim> read_fractions_impl(const std::vector<std::string>& files,
                                     const std::vector<Label>& labels, const ReadOptions& options) {
  if (files.empty())
    throw Error("fractions: no files given");
  if (labels.empty())
    throw Error("fractions: no material labels given");
  for (std::size_t i = 0; i < labels.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (labels[i] == labels[j])
        throw Error("fractions: label " + std::to_string(labels[i]) + " is given twice");
  const std::size_t n_channels = labels.size();
  if (files.size() != 1 && files.size() != n_channels)
    throw Error("fractions: " + std::to_string(files.size()) + " files for " +
                std::to_string(n_channels) +
                " labels; give one file per label, or one multi-channel file");
  check_spacing_option<dim>(options, "fractions");

  LabelVolume<dim> volume;
  std::vector<std::vector<float>> channels;
  if (files.size() == 1 && n_channels > 1) {
    // Every channel in one file: interleaved components, or a trailing channel axis.
    ImageFile f = open_image(files[0]);
    using P = itk::IOPixelEnum;
    if (f.pixel == P::RGB || f.pixel == P::RGBA || f.pixel == P::COMPLEX)
      fail(f.filename, std::string("holds ") + (f.pixel == P::COMPLEX ? "complex" : "RGB colour") +
                           " pixels, not fractions");
    const bool interleaved = f.n_components > 1;
    if (interleaved)
      require_axes<dim>(f);
    else
      require_axes<dim>(f, 1);
    const std::size_t found = interleaved ? f.n_components : f.size[dim];
    if (found != n_channels)
      fail(f.filename, "holds " + std::to_string(found) + " channels, but " +
                           std::to_string(n_channels) + " labels were given");
    set_geometry(f, options, volume);
    const std::size_t n = volume.n_points();
    const std::vector<unsigned char> buffer =
        read_pixels(f, [&] { announce_geometry(options, volume); });
    for (std::size_t m = 0; m < n_channels; ++m)
      channels.push_back(interleaved ? convert_fraction(f, buffer, n, m, n_channels, dim)
                                     : convert_fraction(f, buffer, n, m * n, 1, dim));
  } else {
    // One scalar file per material, all on the grid of the first.
    std::optional<ImageFile> first;
    for (const std::string& filename : files) {
      ImageFile f = open_image(filename);
      using P = itk::IOPixelEnum;
      if (f.pixel == P::RGB || f.pixel == P::RGBA || f.pixel == P::COMPLEX || f.n_components > 1)
        fail(f.filename, "fraction files must hold one scalar value per voxel");
      require_axes<dim>(f);
      if (!first) {
        set_geometry(f, options, volume);
      } else {
        require_same_grid<dim>(*first, f, !options.spacing);
      }
      const bool is_first = !first;
      const std::vector<unsigned char> buffer = read_pixels(f, [&] {
        if (is_first)
          announce_geometry(options, volume);
      });
      channels.push_back(convert_fraction(f, buffer, volume.n_points(), 0, 1, dim));
      f.io = nullptr; // release the reader and its buffers before the next file
      if (!first)
        first = std::move(f);
    }
  }

  check_fraction_sums(channels, files, options.fraction_sum_tolerance, volume);

  // Materials merged into one label pool their fractions, so labels stays their argmax.
  for (std::size_t m = 0; m < n_channels; ++m) {
    const auto it = options.merge.find(labels[m]);
    const Label label = it == options.merge.end() ? labels[m] : it->second;
    const auto existing =
        std::find(volume.fraction_labels.begin(), volume.fraction_labels.end(), label);
    if (existing == volume.fraction_labels.end()) {
      volume.fraction_labels.push_back(label);
      volume.fractions.push_back(std::move(channels[m]));
    } else {
      std::vector<float>& sum = volume.fractions[existing - volume.fraction_labels.begin()];
      for (std::size_t p = 0; p < sum.size(); ++p)
        sum[p] += channels[m][p];
      std::vector<float>().swap(channels[m]);
    }
  }

  const std::size_t n = volume.n_points();
  volume.labels.resize(n);
  for (std::size_t p = 0; p < n; ++p) {
    std::size_t best = 0;
    for (std::size_t m = 1; m < volume.fractions.size(); ++m)
      if (volume.fractions[m][p] > volume.fractions[best][p])
        best = m;
    volume.labels[p] = volume.fraction_labels[best];
  }
  return volume;
}

// The last line of defence: whatever ITK or the allocator throws past the checks above still
// becomes a one-line Error.
// ITK's warnings (odd MRC header fields, oblique NIfTI frames) would go to stderr as multi-line
// dumps; they are silenced while reading.
template <typename F>
auto guarded(const std::string& what, F&& f) -> decltype(f()) {
  struct QuietITK {
    bool was = itk::Object::GetGlobalWarningDisplay();
    QuietITK() { itk::Object::GlobalWarningDisplayOff(); }
    ~QuietITK() { itk::Object::SetGlobalWarningDisplay(was); }
  } quiet;
  try {
    return f();
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw Error("cannot read " + what + ": not enough memory");
  } catch (const itk::ExceptionObject& e) {
    std::string description = e.GetDescription();
    std::replace(description.begin(), description.end(), '\n', ' ');
    throw Error("cannot read " + what + ": " + description);
  } catch (const std::exception& e) {
    std::string description = e.what();
    std::replace(description.begin(), description.end(), '\n', ' ');
    throw Error("cannot read " + what + ": " + description);
  }
}

} // namespace

std::vector<std::string> image_file_set(const std::string& filename) {
  std::vector<std::string> files{filename};
  const std::string name = lower(filename);
  for (const char* suffix : {".hdr", ".hdr.gz", ".img", ".img.gz"})
    if (ends_with(name, suffix)) {
      const std::string stem = filename.substr(0, filename.size() - std::strlen(suffix));
      for (const char* e : {".hdr", ".hdr.gz", ".img", ".img.gz"})
        if (stem + e != filename)
          files.push_back(stem + e);
      return files;
    }
  const std::string data = named_data_file(filename);
  if (!data.empty())
    files.push_back(data);
  return files;
}

int image_dimension(const std::string& filename) {
  return guarded("'" + filename + "'", [&] { return image_dimension_impl(filename); });
}

template <int dim>
LabelVolume<dim> read_label_volume(const std::string& filename, const ReadOptions& options) {
  return guarded("'" + filename + "'", [&] { return read_labels_impl<dim>(filename, options); });
}

template <int dim>
LabelVolume<dim> read_fraction_volume(const std::vector<std::string>& files,
                                      const std::vector<Label>& labels,
                                      const ReadOptions& options) {
  return guarded("fractions", [&] { return read_fractions_impl<dim>(files, labels, options); });
}

template LabelVolume<2> read_label_volume<2>(const std::string&, const ReadOptions&);
template LabelVolume<3> read_label_volume<3>(const std::string&, const ReadOptions&);
template LabelVolume<2> read_fraction_volume<2>(const std::vector<std::string>&,
                                                const std::vector<Label>&, const ReadOptions&);
template LabelVolume<3> read_fraction_volume<3>(const std::vector<std::string>&,
                                                const std::vector<Label>&, const ReadOptions&);

} // namespace labelmesh
