// What the VTK XML readers share (read_vtu.cc, read_vtu_field.cc): the tags of a file's XML part,
// their attributes, and the scalar types of VTK's DataArrays. Not part of the public interface.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace labelmesh::input {

// `message` with control characters (a newline in a name read from a file) shown as '?', so an
// Error stays one line.
std::string one_line(std::string message);

// The value of attribute `name` in one tag's text (`<Piece NumberOfPoints="8" ...>`, single or
// double quotes), "" if the tag has no such attribute.
std::string attribute(std::string_view tag, std::string_view name);

struct XmlTag {
  std::string_view name;     // e.g. "DataArray"
  std::string_view text;     // from '<' to '>', both included
  bool closing = false;      // </name>
  bool self_closing = false; // <name ... />
  std::size_t end = 0;       // offset just past the '>'

  std::string attribute(std::string_view key) const { return input::attribute(text, key); }
};

// The tags of an XML text one after the other; comments, <?...?> and <!...> are skipped. Text
// between tags is skipped too unless the caller takes it (content_until). Never reads past the
// end: a tag cut short throws Error "path: the file ends inside ... (truncated?)".
class XmlScanner {
public:
  XmlScanner(const std::string& path, std::string_view text) : path_(path), text_(text) {}

  // The next tag into `tag`; false at the end of the text.
  bool next(XmlTag& tag);
  // The text from here to the closing tag </name>, which is consumed.
  std::string_view content_until(std::string_view name);

private:
  [[noreturn]] void fail(const std::string& what) const;

  std::string path_;
  std::string_view text_;
  std::size_t pos_ = 0;
};

// The scalar types of a DataArray's type="..." attribute.
enum class VtkScalar { Int8, UInt8, Int16, UInt16, Int32, UInt32, Int64, UInt64, Float32, Float64 };

// The type named `name` ("Float32", ...), nothing for an unknown name.
std::optional<VtkScalar> vtk_scalar(std::string_view name);
std::size_t size_of(VtkScalar type);

// Element i of a packed array of `type` as double (exact for integers up to 2^53); swap_bytes:
// the data is in the other byte order than the host's.
double vtk_element(VtkScalar type, const char* data, std::size_t i, bool swap_bytes = false);

// One word of a binary block header (header_type UInt64 or UInt32).
std::uint64_t vtk_header_word(const char* data, bool uint64, bool swap_bytes = false);

bool host_is_little_endian();

} // namespace labelmesh::input
