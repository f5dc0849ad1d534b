#include "mesher/input/vtk_data_array.h"

#include "mesher/core/types.h"
#include "mesher/input/vtk_xml.h"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <limits>

namespace labelmesh::input {

namespace {

// Throws Error "<path>: <what>: <message>".
struct Fail {
  std::string prefix;
  [[noreturn]] void operator()(const std::string& message) const {
    throw Error(one_line(prefix + message));
  }
};

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v';
}

std::string printable(unsigned char c) {
  if (c >= 0x20 && c < 0x7f)
    return std::string(1, char(c));
  static const char hex[] = "0123456789abcdef";
  return std::string("\\x") + hex[c >> 4] + hex[c & 15];
}

// The bytes of a binary array: raw, or decoded from base64 as they are asked for. Base64 groups
// may carry padding anywhere, so a header and data encoded separately (VTK, deal.II) decode as
// well as one stream.
class ByteStream {
public:
  ByteStream(std::string_view data, bool base64, const Fail& fail)
      : data_(data), base64_(base64), fail_(fail) {}

  // No fewer than the bytes left: checked before anything is allocated for a count.
  std::uint64_t max_left() const {
    const std::uint64_t chars = data_.size() - pos_;
    return (base64_ ? chars / 4 * 3 : chars) + (pending_size_ - pending_at_);
  }

  void read(char* out, std::size_t n) {
    if (!base64_) {
      if (n > data_.size() - pos_)
        fail_("the data ends early (truncated?)");
      std::memcpy(out, data_.data() + pos_, n);
      pos_ += n;
      return;
    }
    while (n > 0) {
      if (pending_at_ == pending_size_)
        decode_group();
      const std::size_t k = std::min<std::size_t>(n, pending_size_ - pending_at_);
      std::memcpy(out, pending_.data() + pending_at_, k);
      pending_at_ += k;
      out += k;
      n -= k;
    }
  }

  std::uint64_t word(bool uint64, bool swap_bytes) {
    char b[8];
    read(b, uint64 ? 8 : 4);
    return vtk_header_word(b, uint64, swap_bytes);
  }

private:
  static constexpr int pad = 64, space = 65, bad = 66;

  static int digit(unsigned char c) {
    if (c >= 'A' && c <= 'Z')
      return c - 'A';
    if (c >= 'a' && c <= 'z')
      return c - 'a' + 26;
    if (c >= '0' && c <= '9')
      return c - '0' + 52;
    if (c == '+')
      return 62;
    if (c == '/')
      return 63;
    if (c == '=')
      return pad;
    return is_space(char(c)) ? space : bad;
  }

  // The next group of four characters into pending_ (1 to 3 bytes).
  void decode_group() {
    int v[4];
    for (int k = 0; k < 4;) {
      if (pos_ >= data_.size())
        fail_(k == 0 ? "the data ends early (truncated?)"
                     : "the base64 data ends inside a group of four characters (truncated?)");
      const unsigned char c = data_[pos_++];
      const int d = digit(c);
      if (d == space)
        continue;
      if (d == bad)
        fail_("bad base64: character '" + printable(c) + "'");
      v[k++] = d;
    }
    if (v[0] == pad || v[1] == pad || (v[2] == pad && v[3] != pad))
      fail_("bad base64: misplaced padding '='");
    pending_[0] = static_cast<char>(v[0] << 2 | v[1] >> 4);
    pending_size_ = 1;
    if (v[2] != pad) {
      pending_[1] = static_cast<char>((v[1] & 15) << 4 | v[2] >> 2);
      pending_size_ = 2;
    }
    if (v[3] != pad) {
      pending_[2] = static_cast<char>((v[2] & 3) << 6 | v[3]);
      pending_size_ = 3;
    }
    pending_at_ = 0;
  }

  std::string_view data_;
  bool base64_;
  const Fail& fail_;
  std::size_t pos_ = 0;
  std::array<char, 3> pending_{};
  std::size_t pending_size_ = 0, pending_at_ = 0;
};

std::vector<double> read_ascii(std::string_view text, std::uint64_t n, const Fail& fail) {
  // k values take at least 2k - 1 characters.
  if (n > (text.size() + 1) / 2)
    fail("its " + std::to_string(text.size()) + " characters cannot hold the " + std::to_string(n) +
         " values expected");
  std::vector<double> values;
  values.reserve(n);
  std::size_t pos = 0;
  const auto skip_space = [&] {
    while (pos < text.size() && is_space(text[pos]))
      ++pos;
  };
  for (std::uint64_t i = 0; i < n; ++i) {
    skip_space();
    if (pos == text.size())
      fail("holds " + std::to_string(i) + " values, " + std::to_string(n) + " expected");
    const std::size_t start = pos;
    while (pos < text.size() && !is_space(text[pos]))
      ++pos;
    const std::string word(text.substr(start, std::min<std::size_t>(pos - start, 64)));
    char* end = nullptr;
    const double x = std::strtod(word.c_str(), &end);
    if (pos - start > 64 || end != word.c_str() + word.size())
      fail("value " + std::to_string(i + 1) + " '" + word.substr(0, 40) + "' is not a number");
    values.push_back(x);
  }
  skip_space();
  if (pos != text.size())
    fail("holds more than the " + std::to_string(n) + " values expected");
  return values;
}

// One zlib stream of `compressed` bytes appended to out; it must inflate to exactly `size`
// bytes. out grows with what zlib delivers, never with what a header claims.
void inflate_block(std::string_view compressed, std::uint64_t size, std::string& out,
                   const std::string& block, const Fail& fail) {
  z_stream zs{};
  if (inflateInit(&zs) != Z_OK)
    fail("zlib cannot start");
  struct End {
    z_stream* zs;
    ~End() { inflateEnd(zs); }
  } end{&zs};
  const std::size_t start = out.size();
  std::size_t fed = 0;
  std::array<char, 1 << 16> buffer;
  for (int ret = Z_OK; ret != Z_STREAM_END;) {
    if (zs.avail_in == 0 && fed < compressed.size()) {
      const std::size_t chunk = std::min<std::size_t>(compressed.size() - fed, 1u << 30);
      zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(compressed.data() + fed));
      zs.avail_in = static_cast<uInt>(chunk);
      fed += chunk;
    }
    zs.next_out = reinterpret_cast<Bytef*>(buffer.data());
    zs.avail_out = static_cast<uInt>(buffer.size());
    ret = inflate(&zs, Z_NO_FLUSH);
    const std::size_t got = buffer.size() - zs.avail_out;
    if (ret == Z_BUF_ERROR ||
        (got == 0 && ret == Z_OK && zs.avail_in == 0 && fed == compressed.size()))
      fail(block + " ends before its zlib stream does (truncated or corrupt)");
    if (ret != Z_OK && ret != Z_STREAM_END)
      fail("corrupt zlib data in " + block + " (" + (zs.msg ? zs.msg : "error") + ")");
    if (out.size() - start + got > size)
      fail(block + " inflates to more than the " + std::to_string(size) +
           " bytes its header gives");
    out.append(buffer.data(), got);
  }
  if (out.size() - start != size)
    fail(block + " inflates to " + std::to_string(out.size() - start) +
         " bytes, its header gives " + std::to_string(size));
}

// VTK's compressed blocks: a header of nblocks, block size, last block size (0: full) and the
// compressed size of each block, then the blocks.
std::string read_compressed(ByteStream& bytes, std::uint64_t nbytes, const VtkBinaryLayout& layout,
                            const std::string& need, const Fail& fail) {
  const bool uint64 = layout.header_uint64, swap = *layout.swap_bytes;
  const std::uint64_t word = uint64 ? 8 : 4;
  const std::uint64_t n_blocks = bytes.word(uint64, swap);
  const std::uint64_t block_size = bytes.word(uint64, swap);
  const std::uint64_t last_size = bytes.word(uint64, swap);
  if (n_blocks > bytes.max_left() / word)
    fail("its compression header gives " + std::to_string(n_blocks) +
         " blocks, more than the file holds (truncated or corrupt)");
  if (n_blocks == 0 || block_size == 0 || last_size > block_size)
    fail("bad compression header (" + std::to_string(n_blocks) + " block(s) of " +
         std::to_string(block_size) + " bytes, the last of " + std::to_string(last_size) + ")");
  const std::uint64_t last = last_size == 0 ? block_size : last_size;
  // Uncompressed total (n_blocks - 1) * block_size + last == nbytes, without overflow.
  if (n_blocks - 1 > nbytes / block_size || last != nbytes - (n_blocks - 1) * block_size)
    fail("its compression header gives " + std::to_string(n_blocks) + " block(s) of " +
         std::to_string(block_size) + " bytes (the last " + std::to_string(last) + "), " + need);
  std::vector<std::uint64_t> compressed_sizes(n_blocks);
  std::uint64_t total = 0;
  for (auto& s : compressed_sizes) {
    s = bytes.word(uint64, swap);
    if (s > bytes.max_left() || (total += s) > bytes.max_left())
      fail("its compressed blocks are longer than the rest of the file (truncated?)");
  }
  std::string out, compressed;
  for (std::uint64_t b = 0; b < n_blocks; ++b) {
    compressed.resize(compressed_sizes[b]);
    bytes.read(compressed.data(), compressed.size());
    const std::string name =
        n_blocks == 1 ? "the compressed block" : "compressed block " + std::to_string(b + 1);
    inflate_block(compressed, b + 1 == n_blocks ? last : block_size, out, name, fail);
  }
  return out;
}

std::string read_uncompressed(ByteStream& bytes, std::uint64_t nbytes,
                              const VtkBinaryLayout& layout, const std::string& need,
                              const Fail& fail) {
  const std::uint64_t size = bytes.word(layout.header_uint64, *layout.swap_bytes);
  if (size != nbytes)
    fail("its header gives " + std::to_string(size) + " bytes, " + need);
  if (nbytes > bytes.max_left())
    fail("the data ends before its " + std::to_string(nbytes) + " bytes (truncated?)");
  std::string out(nbytes, '\0');
  bytes.read(out.data(), nbytes);
  return out;
}

} // namespace

std::vector<double> read_data_array(const std::string& path, const std::string& what,
                                    const VtkBinaryLayout& layout, std::string_view tag,
                                    std::string_view text, std::uint64_t n) {
  const Fail fail{path + ": " + what + ": "};
  const std::string type_name = attribute(tag, "type");
  const auto type = vtk_scalar(type_name);
  if (!type)
    fail("unknown type '" + type_name.substr(0, 40) + "'");
  // deal.II writes no data at all for an empty array, not even a header.
  if (n == 0)
    return {};
  const std::string format = attribute(tag, "format");
  if (format == "ascii")
    return read_ascii(text, n, fail);

  const std::uint64_t size = size_of(*type);
  if (n > std::numeric_limits<std::uint64_t>::max() / size)
    fail(std::to_string(n) + " values are too many");
  const std::uint64_t nbytes = n * size;
  const std::string need = std::to_string(n) + " values of " + type_name + " need " +
                           std::to_string(nbytes) + " (truncated, or a wrong count)";
  if (format != "binary" && format != "appended")
    fail("unknown format '" + format.substr(0, 40) + "' (not ascii, binary or appended)");
  if (!layout.swap_bytes)
    fail("binary data, but <VTKFile> gives no byte_order");
  std::string_view data = text;
  if (format == "appended") {
    if (layout.appended.data() == nullptr)
      fail("format=\"appended\", but the file has no <AppendedData>");
    const std::string offset_text = attribute(tag, "offset");
    std::uint64_t offset = 0;
    const auto [end, ec] =
        std::from_chars(offset_text.data(), offset_text.data() + offset_text.size(), offset);
    if (offset_text.empty() || ec != std::errc() || end != offset_text.data() + offset_text.size())
      fail("offset '" + offset_text.substr(0, 40) + "' is not a count");
    if (offset > layout.appended.size())
      fail("offset " + offset_text + " is beyond the end of the appended data (truncated?)");
    data = layout.appended.substr(offset);
  }
  ByteStream bytes(data, format == "binary" || layout.appended_base64, fail);
  const std::string raw = layout.zlib ? read_compressed(bytes, nbytes, layout, need, fail)
                                      : read_uncompressed(bytes, nbytes, layout, need, fail);
  std::vector<double> values(n);
  for (std::uint64_t i = 0; i < n; ++i)
    values[i] = vtk_element(*type, raw.data(), i, *layout.swap_bytes);
  return values;
}

} // namespace labelmesh::input
