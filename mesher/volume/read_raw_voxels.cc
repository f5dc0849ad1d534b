#include "mesher/volume/read_raw_voxels.h"
#include "mesher/volume/header_text.h"

#include "mesher/core/types.h"

#include <itk_zlib.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

namespace labelmesh {

std::size_t voxel_type_size(VoxelType type) {
  switch (type) {
  case VoxelType::uint8:
  case VoxelType::int8:
    return 1;
  case VoxelType::uint16:
  case VoxelType::int16:
    return 2;
  case VoxelType::uint32:
  case VoxelType::int32:
  case VoxelType::float32:
    return 4;
  case VoxelType::uint64:
  case VoxelType::int64:
  case VoxelType::float64:
    return 8;
  }
  return 0;
}

namespace {

using namespace header_text;

[[noreturn]] void fail(const RawImageHeader& h, const std::string& what) {
  throw Error("cannot read '" + h.data_file + "': file is truncated or corrupt (" + what + ")");
}

void to_host_order(const RawImageHeader& h, std::vector<unsigned char>& bytes) {
  const std::size_t width = voxel_type_size(h.type);
  if (width > 1 && h.big_endian != host_is_big_endian())
    for (std::size_t i = 0; i + width <= bytes.size(); i += width)
      std::reverse(bytes.begin() + i, bytes.begin() + i + width);
}

// zlib's deflate expands at most about 1032:1; a claim beyond that cannot be in the file.
constexpr std::uint64_t max_inflation = 1100;

std::vector<unsigned char> read_plain(const RawImageHeader& h, std::uint64_t file_size) {
  const std::uint64_t need = h.data_bytes();
  if (h.data_offset > file_size || need > file_size - h.data_offset)
    fail(h, std::to_string(file_size > h.data_offset ? file_size - h.data_offset : 0) + " of " +
                std::to_string(need) + " voxel bytes present");
  std::ifstream in(h.data_file, std::ios::binary);
  in.seekg(static_cast<std::streamoff>(h.data_offset));
  std::vector<unsigned char> bytes(need);
  if (!in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(need)))
    fail(h, "cannot read its voxels");
  return bytes;
}

std::vector<unsigned char> read_gzip(const RawImageHeader& h, std::uint64_t file_size) {
  const std::uint64_t need = h.data_bytes();
  if ((need + h.data_offset) / max_inflation > file_size)
    fail(h, "the header claims " + std::to_string(need) + " voxel bytes, more than its " +
                std::to_string(file_size) + " compressed bytes can hold");
  gzFile gz = gzopen(h.data_file.c_str(), "rb");
  if (!gz)
    throw Error("cannot read '" + h.data_file + "': cannot open it");
  gzbuffer(gz, 1 << 20);
  // Skip the header by reading (gzseek would do the same, but hides a short stream).
  std::vector<unsigned char> bytes;
  constexpr std::size_t chunk = std::size_t(1) << 26;
  std::uint64_t skipped = 0;
  std::vector<unsigned char> scratch(
      std::min<std::uint64_t>(chunk, std::max<std::uint64_t>(1, h.data_offset)));
  while (skipped < h.data_offset) {
    const auto n =
        static_cast<unsigned>(std::min<std::uint64_t>(scratch.size(), h.data_offset - skipped));
    const int got = gzread(gz, scratch.data(), n);
    if (got <= 0) {
      gzclose(gz);
      fail(h, "its compressed stream ends inside the header");
    }
    skipped += static_cast<std::uint64_t>(got);
  }
  // Grow with the data actually inflated, never beyond the claim or what zlib could expand the
  // file to; reserved once, so that growing never holds two copies.
  bytes.reserve(static_cast<std::size_t>(std::min(need, max_inflation * file_size)));
  while (bytes.size() < need) {
    const std::size_t start = bytes.size();
    const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(chunk, need - start));
    bytes.resize(start + n);
    std::size_t done = 0;
    while (done < n) {
      const int got = gzread(gz, bytes.data() + start + done, static_cast<unsigned>(n - done));
      if (got <= 0) {
        int code = Z_OK;
        gzerror(gz, &code);
        gzclose(gz);
        fail(h, got < 0 || (code != Z_OK && code != Z_BUF_ERROR)
                    ? std::string("its compressed data is damaged")
                    : std::to_string(start + done) + " of " + std::to_string(need) +
                          " voxel bytes present");
      }
      done += static_cast<std::size_t>(got);
    }
  }
  // The rest of the stream is read too (into scratch, not kept): a lost or wrong checksum, or a
  // cut trailer, means the file is damaged even where the voxels came out whole.
  std::vector<unsigned char> rest(std::size_t(1) << 20);
  int got = 0;
  while ((got = gzread(gz, rest.data(), static_cast<unsigned>(rest.size()))) > 0) {
  }
  int code = Z_OK;
  gzerror(gz, &code);
  gzclose(gz);
  if (got < 0 || code != Z_OK)
    fail(h, "its compressed stream is cut or damaged after the voxels");
  return bytes;
}

} // namespace

void check_raw_voxels_present(const RawImageHeader& header) {
  std::error_code ec;
  const std::uint64_t file_size = std::filesystem::file_size(header.data_file, ec);
  if (ec)
    throw Error("cannot read '" + header.data_file + "': " + ec.message());
  const std::uint64_t need = header.data_bytes();
  if (header.gzip && (need + header.data_offset) / max_inflation > file_size)
    fail(header, "the header claims " + std::to_string(need) + " voxel bytes, more than its " +
                     std::to_string(file_size) + " compressed bytes can hold");
  if (!header.gzip && (header.data_offset > file_size || need > file_size - header.data_offset))
    fail(header,
         std::to_string(file_size > header.data_offset ? file_size - header.data_offset : 0) +
             " of " + std::to_string(need) + " voxel bytes present");
}

std::vector<unsigned char> read_raw_voxels(const RawImageHeader& header) {
  std::error_code ec;
  const std::uint64_t file_size = std::filesystem::file_size(header.data_file, ec);
  if (ec)
    throw Error("cannot read '" + header.data_file + "': " + ec.message());
  std::vector<unsigned char> bytes =
      header.gzip ? read_gzip(header, file_size) : read_plain(header, file_size);
  to_host_order(header, bytes);
  return bytes;
}

} // namespace labelmesh
