#include "mesher/input/vtk_xml.h"

#include "mesher/core/types.h"

#include <algorithm>
#include <cstring>

namespace labelmesh::input {

namespace {

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

bool starts_with(std::string_view s, std::size_t at, std::string_view prefix) {
  return s.size() - at >= prefix.size() && s.compare(at, prefix.size(), prefix) == 0;
}

template <typename T>
T load(const char* p, bool swap_bytes) {
  char b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (swap_bytes)
    std::reverse(b, b + sizeof(T));
  T x;
  std::memcpy(&x, b, sizeof(T));
  return x;
}

} // namespace

std::string one_line(std::string message) {
  for (char& c : message)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      c = '?';
  return message;
}

std::string attribute(std::string_view tag, std::string_view name) {
  std::size_t i = tag.empty() || tag[0] != '<' ? 0 : 1;
  while (i < tag.size() && !is_space(tag[i]) && tag[i] != '>' && tag[i] != '/')
    ++i; // the tag's own name
  while (i < tag.size()) {
    while (i < tag.size() && is_space(tag[i]))
      ++i;
    const std::size_t key_start = i;
    while (i < tag.size() && !is_space(tag[i]) && tag[i] != '=' && tag[i] != '>' && tag[i] != '/')
      ++i;
    const std::string_view key = tag.substr(key_start, i - key_start);
    while (i < tag.size() && is_space(tag[i]))
      ++i;
    if (key.empty() || i >= tag.size() || tag[i] != '=')
      return ""; // '>', '/>' or something that is no attribute: no more attributes
    ++i;
    while (i < tag.size() && is_space(tag[i]))
      ++i;
    if (i >= tag.size() || (tag[i] != '"' && tag[i] != '\''))
      return "";
    const char quote = tag[i++];
    const std::size_t end = tag.find(quote, i);
    if (end == std::string_view::npos)
      return "";
    if (key == name)
      return std::string(tag.substr(i, end - i));
    i = end + 1;
  }
  return "";
}

void XmlScanner::fail(const std::string& what) const {
  throw Error(one_line(path_ + ": " + what));
}

bool XmlScanner::next(XmlTag& tag) {
  for (;;) {
    const std::size_t lt = text_.find('<', pos_);
    if (lt == std::string_view::npos) {
      pos_ = text_.size();
      return false;
    }
    if (starts_with(text_, lt, "<!--")) {
      const std::size_t end = text_.find("-->", lt + 4);
      if (end == std::string_view::npos)
        fail("the file ends inside a comment <!-- (truncated?)");
      pos_ = end + 3;
      continue;
    }
    if (starts_with(text_, lt, "<?") || starts_with(text_, lt, "<!")) {
      const std::size_t end = text_.find('>', lt);
      if (end == std::string_view::npos)
        fail("the file ends inside <" + std::string(text_.substr(lt + 1, 20)) + " (truncated?)");
      pos_ = end + 1;
      continue;
    }
    // '>' inside a quoted attribute value does not end the tag.
    std::size_t i = lt + 1;
    char quote = 0;
    while (i < text_.size() && (quote || text_[i] != '>')) {
      if (quote && text_[i] == quote)
        quote = 0;
      else if (!quote && (text_[i] == '"' || text_[i] == '\''))
        quote = text_[i];
      ++i;
    }
    std::size_t name_start = lt + 1;
    tag.closing = name_start < text_.size() && text_[name_start] == '/';
    if (tag.closing)
      ++name_start;
    std::size_t name_end = name_start;
    while (name_end < i && !is_space(text_[name_end]) && text_[name_end] != '/' &&
           text_[name_end] != '>')
      ++name_end;
    tag.name = text_.substr(name_start, name_end - name_start);
    if (i >= text_.size())
      fail("the file ends inside the tag <" + std::string(tag.name.substr(0, 40)) +
           " (truncated?)");
    tag.text = text_.substr(lt, i + 1 - lt);
    tag.self_closing = text_[i - 1] == '/';
    tag.end = pos_ = i + 1;
    return true;
  }
}

std::string_view XmlScanner::content_until(std::string_view name) {
  const std::string closing = "</" + std::string(name);
  const std::size_t end = text_.find(closing, pos_);
  if (end == std::string_view::npos)
    fail("the file ends before " + closing + "> (truncated?)");
  const std::string_view content = text_.substr(pos_, end - pos_);
  pos_ = end;
  XmlTag closing_tag;
  next(closing_tag);
  return content;
}

std::optional<VtkScalar> vtk_scalar(std::string_view name) {
  static constexpr std::pair<std::string_view, VtkScalar> names[] = {
      {"Int8", VtkScalar::Int8},       {"UInt8", VtkScalar::UInt8},
      {"Int16", VtkScalar::Int16},     {"UInt16", VtkScalar::UInt16},
      {"Int32", VtkScalar::Int32},     {"UInt32", VtkScalar::UInt32},
      {"Int64", VtkScalar::Int64},     {"UInt64", VtkScalar::UInt64},
      {"Float32", VtkScalar::Float32}, {"Float64", VtkScalar::Float64}};
  for (const auto& [n, type] : names)
    if (n == name)
      return type;
  return std::nullopt;
}

std::size_t size_of(VtkScalar type) {
  switch (type) {
  case VtkScalar::Int8:
  case VtkScalar::UInt8:
    return 1;
  case VtkScalar::Int16:
  case VtkScalar::UInt16:
    return 2;
  case VtkScalar::Int32:
  case VtkScalar::UInt32:
  case VtkScalar::Float32:
    return 4;
  default:
    return 8;
  }
}

double vtk_element(VtkScalar type, const char* data, std::size_t i, bool swap_bytes) {
  const char* p = data + i * size_of(type);
  switch (type) {
  case VtkScalar::Int8:
    return load<std::int8_t>(p, false);
  case VtkScalar::UInt8:
    return load<std::uint8_t>(p, false);
  case VtkScalar::Int16:
    return load<std::int16_t>(p, swap_bytes);
  case VtkScalar::UInt16:
    return load<std::uint16_t>(p, swap_bytes);
  case VtkScalar::Int32:
    return load<std::int32_t>(p, swap_bytes);
  case VtkScalar::UInt32:
    return load<std::uint32_t>(p, swap_bytes);
  case VtkScalar::Int64:
    return double(load<std::int64_t>(p, swap_bytes));
  case VtkScalar::UInt64:
    return double(load<std::uint64_t>(p, swap_bytes));
  case VtkScalar::Float32:
    return load<float>(p, swap_bytes);
  case VtkScalar::Float64:
    return load<double>(p, swap_bytes);
  }
  return 0.0;
}

std::uint64_t vtk_header_word(const char* data, bool uint64, bool swap_bytes) {
  return uint64 ? load<std::uint64_t>(data, swap_bytes) : load<std::uint32_t>(data, swap_bytes);
}

bool host_is_little_endian() {
  const std::uint16_t one = 1;
  unsigned char first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

} // namespace labelmesh::input
