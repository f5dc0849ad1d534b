// Shared by the mesh readers of mesher/input/: the format-neutral result of one reader (RawMesh),
// and a bounds-checked scanner of a file held in memory (TextReader) whose every error names the
// file and line. Not part of the public interface: use read_mesh.h.
#pragma once

#include "mesher/core/types.h"
#include "mesher/elements/simplex_mesh.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace labelmesh::input {

// What one file holds, as the file holds it; read_mesh.cc validates it and builds the mesh.
struct RawMesh {
  std::string format;                // e.g. "Gmsh 4.1 (.msh)"
  int dim = 0;                       // 2 or 3
  bool cube = false;                 // quadrilaterals / hexahedra
  std::vector<double> coordinates;   // 3 per vertex (z = 0 in 2D)
  std::vector<std::uint32_t> cells;  // vertices_per_cell() per cell, 0-based, the file's order
  std::vector<Label> materials;      // per cell
  bool has_boundary = false;         // the format stores boundary facets
  std::vector<std::uint32_t> facets; // vertices_per_facet() per boundary facet, 0-based
  std::vector<BoundaryId> facet_ids;
  // Abaqus names a boundary facet by its cell: facet_cells[f] owns facet f, whose orientation
  // is then taken from that cell (outward) rather than from the order of its vertices.
  std::vector<std::uint32_t> facet_cells;

  int vertices_per_cell() const { return cube ? 1 << dim : dim + 1; }
  int vertices_per_facet() const { return cube ? 1 << (dim - 1) : dim; }
  std::size_t n_vertices() const { return coordinates.size() / 3; }
};

// The whole file; throws Error naming it if it cannot be opened or read (or is a directory).
std::string read_whole_file(const std::string& path);

RawMesh read_vtu(const std::string& path, const std::string& bytes);
RawMesh read_msh(const std::string& path, const std::string& bytes);
RawMesh read_medit(const std::string& path, const std::string& bytes);
RawMesh read_abaqus(const std::string& path, const std::string& bytes);

// A cursor over a file's text. Words are separated by white space (and, with comma_separated,
// commas); nothing ever reads past the end, and every count is checked against the bytes left
// before anything is allocated for it.
class TextReader {
public:
  TextReader(const std::string& path, std::string_view text, char comment = '\0')
      : path_(path), text_(text), comment_(comment) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw Error(path_ + ": " + what + " (line " + std::to_string(line_) + ")");
  }

  bool at_end() {
    skip_space();
    return pos_ >= text_.size();
  }

  std::size_t bytes_left() const { return text_.size() - pos_; }

  // The next word; at the end of the file: "file ends in <what> (truncated?)".
  std::string_view word(const std::string& what) {
    if (at_end())
      fail("the file ends in " + what + " (truncated?)");
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_]))
      ++pos_;
    return text_.substr(start, pos_ - start);
  }

  // The rest of the current line (without the newline), then moves past it.
  std::string_view line() {
    const std::size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != '\n')
      ++pos_;
    std::string_view l = text_.substr(start, pos_ - start);
    if (pos_ < text_.size()) {
      ++pos_;
      ++line_;
    }
    if (!l.empty() && l.back() == '\r')
      l.remove_suffix(1);
    return l;
  }

  std::int64_t integer(const std::string& what) { return to_integer(word(what), what); }
  double real(const std::string& what) { return to_real(word(what), what); }

  // A count of items, each at least `words` words long (so at least 2 * words bytes).
  std::size_t count(const std::string& what, std::size_t words) {
    const std::int64_t n = integer(what);
    if (n < 0)
      fail(what + " is negative (" + std::to_string(n) + ")");
    if (std::uint64_t(n) > bytes_left() / (2 * words))
      fail(what + " is " + std::to_string(n) + ", more than the " + std::to_string(bytes_left()) +
           " bytes left in the file can hold (truncated, or a wrong count)");
    return static_cast<std::size_t>(n);
  }

  // A 1-based index below or at `n`, returned 0-based.
  std::uint32_t index(const std::string& what, std::size_t n) {
    const std::int64_t i = integer(what);
    if (i < 1 || std::uint64_t(i) > n)
      fail(what + " " + std::to_string(i) + " is out of range (1.." + std::to_string(n) + ")");
    return static_cast<std::uint32_t>(i - 1);
  }

  void expect(std::string_view keyword) {
    const std::string_view w = word(std::string(keyword));
    if (w != keyword)
      fail("expected " + std::string(keyword) + ", found '" + std::string(w.substr(0, 40)) + "'");
  }

  std::int64_t to_integer(std::string_view w, const std::string& what) const {
    std::int64_t x = 0;
    const auto [end, ec] = std::from_chars(w.data(), w.data() + w.size(), x);
    if (ec != std::errc() || end != w.data() + w.size())
      fail(what + ": '" + std::string(w.substr(0, 40)) + "' is not an integer");
    return x;
  }

  double to_real(std::string_view w, const std::string& what) const {
    // from_chars for double needs GCC 11; strtod needs a terminated copy.
    const std::string s(w.substr(0, 64));
    char* end = nullptr;
    const double x = std::strtod(s.c_str(), &end);
    if (s.empty() || w.size() > 64 || end != s.c_str() + s.size())
      fail(what + ": '" + s.substr(0, 40) + "' is not a number");
    if (!std::isfinite(x))
      fail(what + " is " + s + ", not a finite number");
    return x;
  }

private:
  bool is_space(char c) const {
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v';
  }
  void skip_space() {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '\n')
        ++line_;
      if (comment_ && c == comment_) {
        while (pos_ < text_.size() && text_[pos_] != '\n')
          ++pos_;
        continue;
      }
      if (!is_space(c))
        return;
      ++pos_;
    }
  }

  std::string path_;
  std::string_view text_;
  char comment_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1;
};

} // namespace labelmesh::input
