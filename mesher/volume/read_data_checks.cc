// Checks that a file holds the voxel data its header promises (read_data_checks.h): apart from
// read_label_volume.cc, which only opens, checks, reads and converts.
#include "mesher/volume/read_data_checks.h"
#include "mesher/volume/header_text.h"

#include "mesher/volume/read_meta_header.h"

// ITK's headers pull in its bundled Eigen 3.3, which shares Eigen's include guards and namespace.
// Including all of the system Eigen first makes ITK's copy a no-op (as in read_label_volume.cc).
#include <Eigen/Dense>

#include <itkImageIOBase.h>
#include <itkVTKImageIO.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <tuple>
#include <vector>

namespace labelmesh {

using namespace header_text;

namespace fs = std::filesystem;

std::string named_data_file(const std::string& filename) {
  const std::string name = lower(filename);
  const bool meta = ends_with(name, ".mhd") || ends_with(name, ".mha");
  const bool nrrd = ends_with(name, ".nhdr") || ends_with(name, ".nrrd");
  if (!meta && !nrrd)
    return "";
  std::ifstream in(filename);
  std::string line;
  for (int n = 0; n < 200 && std::getline(in, line); ++n) {
    std::string value;
    if (meta && line.rfind("ElementDataFile", 0) == 0) {
      const auto eq = line.find('=');
      if (eq == std::string::npos)
        return "";
      value = line.substr(eq + 1);
    } else if (nrrd && (line.rfind("data file:", 0) == 0 || line.rfind("datafile:", 0) == 0)) {
      value = line.substr(line.find(':') + 1);
    } else {
      if (nrrd && line.empty())
        return ""; // end of the NRRD header
      continue;
    }
    value.erase(0, value.find_first_not_of(" \t"));
    value.erase(value.find_last_not_of(" \t\r") + 1);
    if (value.empty() || value == "LOCAL" || value.rfind("LIST", 0) == 0 ||
        value.find_first_of("% ") != std::string::npos)
      return "";
    fs::path data(value);
    if (data.is_relative())
      data = fs::path(filename).parent_path() / data;
    return data.string();
  }
  return "";
}

namespace {

std::uintmax_t file_size_or_zero(const fs::path& path) {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  return ec ? 0 : size;
}

template <typename T>
T load_endian(const unsigned char* p, bool big) {
  unsigned char bytes[sizeof(T)];
  std::memcpy(bytes, p, sizeof(T));
  if (big != host_is_big_endian())
    std::reverse(bytes, bytes + sizeof(T));
  T value;
  std::memcpy(&value, bytes, sizeof(T));
  return value;
}

// Walks a TIFF's page directories and strips: a cut file loses pages and strips, which ITK 5.2
// and libtiff only warn about (a stack would come back with fewer slices).
std::string check_tiff_complete(const std::string& filename) {
  std::ifstream in(filename, std::ios::binary);
  const std::uintmax_t size = file_size_or_zero(filename);
  // Whether [pos, pos + n) lies inside the file, without overflow on corrupt values.
  const auto inside = [&](std::uintmax_t pos, std::uintmax_t n) {
    return pos <= size && n <= size - pos;
  };
  const auto bytes_at = [&](std::uintmax_t pos, std::size_t n, unsigned char* out) {
    if (!inside(pos, n))
      return false;
    in.seekg(static_cast<std::streamoff>(pos));
    return static_cast<bool>(
        in.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(n)));
  };
  unsigned char head[16];
  if (!bytes_at(0, 8, head))
    return truncated_message;
  const bool big = head[0] == 'M';
  const auto magic = load_endian<std::uint16_t>(head + 2, big);
  const bool big_tiff = magic == 43;
  if (big_tiff && !bytes_at(0, 16, head))
    return truncated_message;
  const std::size_t count_size = big_tiff ? 8 : 2, entry_size = big_tiff ? 20 : 12,
                    offset_size = big_tiff ? 8 : 4;
  const auto read_uint = [&](const unsigned char* p, std::size_t width) -> std::uintmax_t {
    switch (width) {
    case 2:
      return load_endian<std::uint16_t>(p, big);
    case 4:
      return load_endian<std::uint32_t>(p, big);
    default:
      return load_endian<std::uint64_t>(p, big);
    }
  };
  std::uintmax_t ifd = read_uint(head + (big_tiff ? 8 : 4), offset_size);
  std::vector<std::uintmax_t> seen;
  while (ifd != 0) {
    if (std::find(seen.begin(), seen.end(), ifd) != seen.end() || seen.size() > 100000)
      return truncated_message + " (its page directories loop)";
    seen.push_back(ifd);
    unsigned char count_bytes[8];
    if (!bytes_at(ifd, count_size, count_bytes))
      return truncated_message + " (page " + std::to_string(seen.size()) + " is missing)";
    const std::uintmax_t n_entries = read_uint(count_bytes, count_size);
    if (n_entries > size / entry_size)
      return truncated_message + " (page " + std::to_string(seen.size()) + " is cut)";
    std::vector<unsigned char> entries(n_entries * entry_size + offset_size);
    if (!bytes_at(ifd + count_size, entries.size(), entries.data()))
      return truncated_message + " (page " + std::to_string(seen.size()) + " is cut)";
    // Offsets and byte counts of the strips (or tiles) of this page.
    std::vector<std::uintmax_t> arrays[2];
    // Width, height, bits per sample, samples per pixel, compression, tile width and height.
    std::uintmax_t layout[7] = {0, 0, 1, 1, 1, 0, 0};
    for (std::uintmax_t e = 0; e < n_entries; ++e) {
      const unsigned char* entry = entries.data() + e * entry_size;
      const auto tag = load_endian<std::uint16_t>(entry, big);
      const auto type = load_endian<std::uint16_t>(entry + 2, big);
      const std::uintmax_t count = read_uint(entry + 4, offset_size);
      // Bytes per value of the TIFF field types 1..18; 0 for unknown types.
      static constexpr std::size_t type_sizes[19] = {0, 1, 1, 2, 4, 8, 1, 1, 2, 4,
                                                     8, 4, 8, 4, 0, 0, 8, 8, 8};
      const std::size_t width = type < 19 ? type_sizes[type] : 0;
      // Any value stored out of line (resolution, strip tables, ...) must lie inside the file.
      if (width > 0 && (count > size ||
                        (count * width > offset_size &&
                         !inside(read_uint(entry + 4 + offset_size, offset_size), count * width))))
        return truncated_message + " (page " + std::to_string(seen.size()) + " is cut)";
      static constexpr std::uint16_t layout_tags[7] = {256, 257, 258, 277, 259, 322, 323};
      for (int k = 0; k < 7; ++k)
        if (tag == layout_tags[k] && count >= 1 && (width == 2 || width == 4) &&
            (k == 2 || count == 1)) // bits per sample: one value per sample, the first counts
          layout[k] = count * width <= offset_size ? read_uint(entry + 4 + offset_size, width)
                                                   : 0; // out of line: not checked
      const int which = (tag == 273 || tag == 324) ? 0 : (tag == 279 || tag == 325) ? 1 : -1;
      if (which < 0)
        continue;
      if ((width != 2 && width != 4 && width != 8) || count > (std::uintmax_t(1) << 24))
        return "";
      std::vector<unsigned char> values(count * width);
      if (values.size() <= offset_size)
        std::memcpy(values.data(), entry + 4 + offset_size, values.size());
      else if (!bytes_at(read_uint(entry + 4 + offset_size, offset_size), values.size(),
                         values.data()))
        return truncated_message;
      for (std::uintmax_t i = 0; i < count; ++i)
        arrays[which].push_back(read_uint(values.data() + i * width, width));
    }
    std::uintmax_t stored = 0;
    for (std::size_t i = 0; i < std::min(arrays[0].size(), arrays[1].size()); ++i) {
      if (!inside(arrays[0][i], arrays[1][i]))
        return truncated_message + " (page " + std::to_string(seen.size()) + " is cut)";
      stored += arrays[1][i];
    }
    // Uncompressed strips must hold the whole page (libtiff only warns, and ITK fills zeros).
    const auto [w, h, bits, samples, compression, tile_w, tile_h] =
        std::tuple(layout[0], layout[1], layout[2], layout[3], layout[4], layout[5], layout[6]);
    if (compression == 1 && tile_w == 0 && w > 0 && h > 0 && bits > 0 && samples > 0 &&
        w < (std::uintmax_t(1) << 32) && bits * samples <= 1024) {
      const std::uintmax_t row = (w * bits * samples + 7) / 8;
      if (h > size / std::max<std::uintmax_t>(1, row) + 1 || row * h > stored)
        return truncated_message + " (page " + std::to_string(seen.size()) + " of " +
               std::to_string(w) + " x " + std::to_string(h) + " pixels needs " +
               std::to_string(row) + " x " + std::to_string(h) + " bytes, its strips hold " +
               std::to_string(stored) + ")";
    }
    (void)tile_h;
    ifd = read_uint(entries.data() + n_entries * entry_size, offset_size);
  }
  return "";
}

} // namespace

std::string check_tiff_structure(const std::string& filename) {
  // ITK's TIFF reader follows looping page chains forever and sizes buffers by the header.
  unsigned char magic[4] = {};
  std::ifstream(filename, std::ios::binary).read(reinterpret_cast<char*>(magic), 4);
  if ((magic[0] == 'I' && magic[1] == 'I' && (magic[2] == 42 || magic[2] == 43)) ||
      (magic[0] == 'M' && magic[1] == 'M' && (magic[3] == 42 || magic[3] == 43)))
    return check_tiff_complete(filename);
  return "";
}

std::string check_data_complete(const std::string& filename, const itk::ImageIOBase& io,
                                std::uintmax_t bytes) {
  const std::string reader = io.GetNameOfClass();
  const auto cut = [&](std::uintmax_t have, std::uintmax_t need) {
    return have >= need ? std::string()
                        : truncated_message + " (" + std::to_string(have) + " of " +
                              std::to_string(need) + " bytes present)";
  };
  if (reader == "TIFFImageIO")
    return check_tiff_complete(filename);
  if (reader == "NrrdImageIO") {
    // Raw NRRD data (attached after the blank line, or in one detached file) must be all there
    // before the reader allocates for it; compressed encodings are checked by ITK's reader.
    std::ifstream in(filename, std::ios::binary);
    std::string line, encoding = "raw";
    std::uintmax_t header_bytes = 0;
    bool ended = false, detached = false;
    for (int n = 0; n < 1000 && std::getline(in, line); ++n) {
      header_bytes += line.size() + 1;
      if (line.empty() || line == "\r") {
        ended = true;
        break;
      }
      detached = detached || lower(line).rfind("data file:", 0) == 0 ||
                 lower(line).rfind("datafile:", 0) == 0;
      if (lower(line).rfind("encoding:", 0) == 0) {
        encoding = lower(line.substr(9));
        encoding.erase(0, encoding.find_first_not_of(" \t"));
        encoding.erase(encoding.find_last_not_of(" \t\r") + 1);
      }
    }
    const std::string data = named_data_file(filename);
    if (encoding != "raw")
      return "";
    if (!data.empty())
      return cut(file_size_or_zero(data), bytes);
    if (ended && !detached)
      return cut(file_size_or_zero(filename) - std::min(header_bytes, file_size_or_zero(filename)),
                 bytes);
  }
  if (reader == "MetaImageIO") {
    const std::optional<MetaHeader> h = read_meta_header(filename);
    const std::optional<fs::path> path = h ? meta_data_path(filename, *h) : std::nullopt;
    if (!h || h->compressed || !path || h->header_size < 0)
      return "";
    if (!fs::exists(*path))
      return "its data file '" + h->data_file + "' does not exist";
    const std::uintmax_t start =
        h->data_file == "LOCAL"
            ? static_cast<std::uintmax_t>(std::max<std::streamoff>(0, h->local_offset))
            : static_cast<std::uintmax_t>(h->header_size);
    return cut(file_size_or_zero(*path), start + bytes);
  }
  if (reader == "MRCImageIO") {
    // 1024 header bytes, then nsymbt (at byte 92) bytes of extended header, then the voxels.
    unsigned char h[96];
    std::ifstream in(filename, std::ios::binary);
    if (!in.read(reinterpret_cast<char*>(h), sizeof(h)))
      return truncated_message;
    const bool big = io.GetByteOrder() == itk::IOByteOrderEnum::BigEndian;
    const auto extended = load_endian<std::int32_t>(h + 92, big);
    return cut(file_size_or_zero(filename),
               1024 + static_cast<std::uintmax_t>(std::max(0, extended)) + bytes);
  }
  if (reader == "VTKImageIO" && io.GetFileType() == itk::IOFileEnum::Binary) {
    const auto* vtk = dynamic_cast<const itk::VTKImageIO*>(&io);
    if (vtk && vtk->GetHeaderSize() > 0)
      return cut(file_size_or_zero(filename), vtk->GetHeaderSize() + bytes);
  }
  return "";
}

} // namespace labelmesh
