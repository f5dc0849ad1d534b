#include "mesher/volume/read_header_checks.h"
#include "mesher/volume/header_text.h"

#include "mesher/core/types.h"
#include "mesher/volume/read_meta_header.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

namespace labelmesh {
namespace {

using namespace header_text;

namespace fs = std::filesystem;

constexpr double max_coordinate = 1e9;

std::string trim(std::string s) {
  s.erase(0, s.find_first_not_of(" \t"));
  s.erase(s.find_last_not_of(" \t\r") + 1);
  return s;
}

// A floating-point number as a header spells it ("nan", "inf", "1e38" included); NaN if none.
double parse_double(const std::string& text) {
  const std::string t = lower(trim(text));
  if (t == "nan" || t == "-nan")
    return std::nan("");
  if (t == "inf" || t == "+inf" || t == "infinity")
    return HUGE_VAL;
  if (t == "-inf" || t == "-infinity")
    return -HUGE_VAL;
  std::istringstream in(t);
  in.imbue(std::locale::classic());
  double x;
  if (!(in >> x))
    return std::nan("");
  return x;
}

std::vector<std::string> words(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string w;
  while (in >> w)
    out.push_back(w);
  return out;
}

class Checker {
public:
  explicit Checker(std::string filename) : filename_(std::move(filename)) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw Error("cannot read '" + filename_ + "': " + what);
  }

  // An origin or direction entry: anything not finite and plausible is an error.
  void coordinate(const std::string& field, double x) const {
    if (!std::isfinite(x) || std::abs(x) > max_coordinate)
      fail(field + " " + number(x) + " is not a coordinate");
  }

  // A voxel size: remembered as the reason a spacing override is needed.
  void spacing(const std::string& field, int axis, double x) {
    if (bad_spacing.empty() && (!(x > 0) || !std::isfinite(x) || x > max_coordinate))
      bad_spacing = "invalid voxel spacing " + number(x) + " on axis " + std::to_string(axis) +
                    " (" + field + ")";
  }

  // Positive integer sizes, as a header's text spells them.
  void size(const std::string& field, const std::string& text) const {
    for (const std::string& w : words(text)) {
      const double x = parse_double(w);
      // Zero: the reader says "image is empty" with the sizes; here only what ITK cannot hold.
      if (!(x >= 0) || x != std::floor(x) || x > 1e12)
        fail(field + " '" + trim(text) + "' is not a list of positive sizes");
    }
  }

  std::string bad_spacing;
  const std::string& filename() const { return filename_; }

private:
  std::string filename_;
};

// ITK reads MRC by content, so a file of any name is checked if it carries the MRC stamp.
void check_mrc(Checker& c, const unsigned char* h, std::uintmax_t file_size) {
  const bool stamp = std::memcmp(h + 208, "MAP ", 4) == 0;
  bool big = h[212] == 0x11;
  const auto int32 = [&](std::size_t at) {
    unsigned char b[4];
    std::memcpy(b, h + at, 4);
    if (big)
      std::reverse(b, b + 4);
    std::int32_t v;
    std::memcpy(&v, b, 4);
    return v;
  };
  const auto float32 = [&](std::size_t at) {
    unsigned char b[4];
    std::memcpy(b, h + at, 4);
    if (big)
      std::reverse(b, b + 4);
    float v;
    std::memcpy(&v, b, 4);
    return static_cast<double>(v);
  };
  if (!stamp && (int32(0) <= 0 || int32(0) > (1 << 24))) {
    big = !big; // old files without a machine stamp: the plausible byte order
  }
  for (int a = 0; a < 3; ++a)
    if (int32(4 * a) < 1)
      c.fail("MRC N" + std::string(1, "XYZ"[a]) + " is " + std::to_string(int32(4 * a)) +
             ": image is empty");
  const std::int32_t nsymbt = int32(92);
  if (nsymbt < 0 || static_cast<std::uintmax_t>(nsymbt) > file_size)
    c.fail("MRC NSYMBT (extended header bytes) is " + std::to_string(nsymbt) +
           ", not a size within the file's " + std::to_string(file_size) + " bytes");
  for (int a = 0; a < 3; ++a) {
    const std::string axis(1, "XYZ"[a]);
    const std::int32_t m = int32(28 + 4 * a);
    const double cell = float32(40 + 4 * a);
    if (m < 1)
      c.spacing("MRC M" + axis + " " + std::to_string(m), a, 0.0);
    else
      c.spacing("MRC cell " + axis + " " + number(cell) + " over M" + axis + " " +
                    std::to_string(m),
                a, cell / m);
    c.coordinate("MRC origin " + axis, float32(196 + 4 * a));
  }
}

// Whether ASCII voxel data holds at least n finite numbers; fails naming the first bad token.
void check_ascii_values(Checker& c, std::istream& in, std::uint64_t n, const std::string& what) {
  std::string token;
  for (std::uint64_t i = 0; i < n; ++i) {
    if (!(in >> token))
      c.fail("file is truncated or corrupt (" + what + " holds " + std::to_string(i) + " of " +
             std::to_string(n) + " values)");
    const double x = parse_double(token);
    if (!std::isfinite(x)) {
      std::string shown = token.substr(0, 16);
      for (char& ch : shown)
        if (static_cast<unsigned char>(ch) < 32 || static_cast<unsigned char>(ch) > 126)
          ch = '?';
      c.fail(what + " holds '" + shown + "' at value " + std::to_string(i) +
             ", not a finite number");
    }
  }
}

// The product of sizes as a header spells them (after size() has checked them).
std::uint64_t product(const std::string& text) {
  std::uint64_t n = 1;
  for (const std::string& w : words(text))
    n = std::min<std::uint64_t>(n * static_cast<std::uint64_t>(parse_double(w)), 1ull << 40);
  return n;
}

// A data file pattern "FORMAT MIN MAX STEP [SUBDIM]": ITK would open every file it names.
void check_file_pattern(Checker& c, const std::string& field, const std::string& value,
                        std::uint64_t slices) {
  const std::vector<std::string> w = words(value);
  if (w.size() < 4)
    return;
  const double lo = parse_double(w[1]), hi = parse_double(w[2]), step = parse_double(w[3]);
  if (!std::isfinite(lo) || !std::isfinite(hi) || !std::isfinite(step) || step == 0 ||
      (hi - lo) / step < 0 || (hi - lo) / step + 1 > double(slices))
    c.fail(field + " '" + trim(value) + "' names more data files than the image has slices (" +
           std::to_string(slices) + ")");
}

void check_nrrd(Checker& c, std::istream& in) {
  std::string line, sizes, encoding, data_file;
  bool header_ended = false;
  for (int n = 0; n < 1000 && std::getline(in, line); ++n) {
    if (trim(line).empty()) {
      header_ended = true;
      break;
    }
    if (line[0] == '#')
      continue;
    const auto colon = line.find(':');
    if (colon == std::string::npos)
      continue;
    const std::string key = lower(trim(line.substr(0, colon)));
    std::string value = line.substr(colon + 1);
    if (!value.empty() && value[0] == '=')
      continue; // key/value pairs ("key:=value") are free text
    if (key == "sizes") {
      c.size("NRRD sizes", value);
      sizes = value;
    } else if (key == "encoding")
      encoding = lower(trim(value));
    else if (key == "data file" || key == "datafile")
      data_file = trim(value);
    else if (key == "byte skip" || key == "byteskip" || key == "line skip" || key == "lineskip") {
      const double skip = parse_double(value);
      if (!(skip >= (key[0] == 'b' ? -1 : 0)) || skip != std::floor(skip) || skip > 1e15)
        c.fail("NRRD " + key + " " + trim(value) + " is not a number of " +
               (key[0] == 'b' ? "bytes (or -1)" : "lines"));
    } else if (key == "spacings") {
      int axis = 0;
      for (const std::string& w : words(value))
        c.spacing("NRRD spacings", axis++, parse_double(w));
    } else if (key == "space origin") {
      std::replace(value.begin(), value.end(), '(', ' ');
      std::replace(value.begin(), value.end(), ')', ' ');
      std::replace(value.begin(), value.end(), ',', ' ');
      for (const std::string& w : words(value))
        c.coordinate("NRRD space origin", parse_double(w));
    } else if (key == "space directions") {
      int axis = 0;
      std::size_t at = 0;
      while ((at = value.find('(', at)) != std::string::npos) {
        const auto end = value.find(')', at);
        if (end == std::string::npos)
          c.fail("NRRD space directions '" + trim(value) + "' are cut");
        std::string vector = value.substr(at + 1, end - at - 1);
        std::replace(vector.begin(), vector.end(), ',', ' ');
        double length = 0;
        for (const std::string& w : words(vector)) {
          const double x = parse_double(w);
          c.coordinate("NRRD space direction of axis " + std::to_string(axis), x);
          length += x * x;
        }
        c.spacing("NRRD space directions", axis, std::sqrt(length));
        ++axis;
        at = end;
      }
    }
  }
  const std::vector<std::string> size_words = words(sizes);
  if (!data_file.empty() && data_file.rfind("LIST", 0) != 0 && !size_words.empty())
    check_file_pattern(c, "NRRD data file", data_file,
                       static_cast<std::uint64_t>(parse_double(size_words.back())));
  // Attached ASCII data: ITK's NRRD reader aborts on bytes that are no numbers.
  const bool ascii = encoding == "ascii" || encoding == "text" || encoding == "txt";
  if (ascii && header_ended && data_file.empty() && !sizes.empty())
    check_ascii_values(c, in, product(sizes), "its ASCII data");
}

void check_metaimage(Checker& c, const std::string& filename, std::istream& in,
                     std::uintmax_t file_size) {
  std::string dims, channels = "1";
  bool ascii = false;
  double header_size = 0;
  for_each_meta_field(in, [&](const std::string& key, const std::string& value) {
    if (key == "NDims") {
      const double d = parse_double(value);
      if (!(d >= 1 && d <= 16) || d != std::floor(d))
        c.fail("MetaImage NDims '" + value + "' is not a number of axes (1 to 16)");
    } else if (key == "DimSize") {
      c.size("MetaImage DimSize", value);
      dims = value;
    } else if (key == "ElementNumberOfChannels")
      channels = value;
    else if (key == "BinaryData")
      ascii = !value.empty() && (value[0] == 'F' || value[0] == 'f' || value[0] == '0');
    else if (key == "HeaderSize") {
      header_size = parse_double(value);
      if (!(header_size >= -1) || header_size != std::floor(header_size) || header_size > 1e15)
        c.fail("MetaImage HeaderSize " + value + " is not a number of bytes (or -1)");
    } else if (key == "ElementSpacing" || key == "ElementSize") {
      int axis = 0;
      for (const std::string& w : words(value))
        c.spacing("MetaImage " + key, axis++, parse_double(w));
    } else if (key == "Offset" || key == "Origin" || key == "Position" ||
               key == "TransformMatrix" || key == "Rotation" || key == "Orientation" ||
               key == "CenterOfRotation") {
      for (const std::string& w : words(value))
        c.coordinate("MetaImage " + key, parse_double(w));
    } else if (key == "ElementDataFile") { // always the last field
      const std::vector<std::string> dim_words = words(dims);
      const std::uint64_t slices =
          dim_words.empty() ? 1 : static_cast<std::uint64_t>(parse_double(dim_words.back()));
      const fs::path folder = fs::path(filename).parent_path();
      if (value.rfind("LIST", 0) == 0) {
        // One file name per line follows; ITK reads a missing one as zeros.
        std::string name;
        for (std::uint64_t k = 0; k < slices && std::getline(in, name); ++k) {
          name = trim(name);
          if (name.empty())
            continue;
          const fs::path data = fs::path(name).is_relative() ? folder / name : fs::path(name);
          std::error_code ec;
          if (!fs::exists(data, ec))
            c.fail("its data file '" + name + "' (from the LIST) does not exist");
        }
      } else if (value.find('%') != std::string::npos) {
        check_file_pattern(c, "MetaImage ElementDataFile", value, slices);
      } else if (value == "LOCAL") {
        if (header_size > 0 && static_cast<std::uintmax_t>(header_size) > file_size)
          c.fail("MetaImage HeaderSize " + std::to_string(std::uint64_t(header_size)) +
                 " is beyond the end of the file (" + std::to_string(file_size) + " bytes)");
        if (ascii && !dims.empty())
          check_ascii_values(c, in, product(dims) * product(channels), "its ASCII data");
      } else {
        const fs::path data = fs::path(value).is_relative() ? folder / value : fs::path(value);
        std::error_code ec;
        const std::uintmax_t data_size = fs::file_size(data, ec);
        if (!ec && header_size > 0 && static_cast<std::uintmax_t>(header_size) > data_size)
          c.fail("MetaImage HeaderSize " + std::to_string(std::uint64_t(header_size)) +
                 " is beyond the end of its data file (" + std::to_string(data_size) + " bytes)");
        if (!ec && ascii && !dims.empty()) {
          std::ifstream values(data, std::ios::binary);
          check_ascii_values(c, values, product(dims) * product(channels), "its ASCII data");
        }
      }
      return false;
    }
    return true;
  });
}

// Legacy VTK structured points: ITK reads files without the VTK header line, and ASCII data
// with too few or non-numeric values, without complaint.
void check_vtk(Checker& c, std::istream& in) {
  std::string line;
  std::getline(in, line);
  if (line.rfind("# vtk DataFile Version", 0) != 0)
    c.fail("not a legacy VTK file (its first line is not '# vtk DataFile Version ...')");
  std::getline(in, line); // title
  std::getline(in, line);
  const bool ascii = lower(trim(line)) == "ascii";
  std::uint64_t n = 0, components = 1;
  for (int k = 0; k < 20 && std::getline(in, line); ++k) {
    const std::vector<std::string> w = words(line);
    if (w.empty())
      continue;
    const std::string key = lower(w[0]);
    if (key == "dimensions") {
      c.size("VTK DIMENSIONS", line.substr(line.find_first_of(" \t")));
      n = product(line.substr(line.find_first_of(" \t")));
    } else if (key == "spacing" || key == "aspect_ratio")
      for (std::size_t i = 1; i < w.size(); ++i)
        c.spacing("VTK " + w[0], int(i - 1), parse_double(w[i]));
    else if (key == "origin")
      for (std::size_t i = 1; i < w.size(); ++i)
        c.coordinate("VTK ORIGIN", parse_double(w[i]));
    else if (key == "scalars" && w.size() >= 4)
      components = static_cast<std::uint64_t>(std::max(1.0, parse_double(w[3])));
    else if (key == "color_scalars" || key == "vectors")
      components = key == "vectors" ? 3 : components;
    else if (key == "lookup_table") {
      if (ascii && n > 0)
        check_ascii_values(c, in, n * components, "its ASCII data");
      return;
    }
  }
}

} // namespace

std::string check_header_before_itk(const std::string& filename) {
  Checker c(filename);
  std::error_code ec;
  const std::uintmax_t file_size = fs::file_size(filename, ec);
  std::ifstream in(filename, std::ios::binary);
  if (ec || !in)
    return "";
  unsigned char head[1024] = {};
  in.read(reinterpret_cast<char*>(head), sizeof(head));
  const std::size_t got = static_cast<std::size_t>(in.gcount());
  in.clear();
  in.seekg(0);

  const std::string name = lower(filename);
  const bool mrc_name = ends_with(name, ".mrc") || ends_with(name, ".map") ||
                        ends_with(name, ".ccp4") || ends_with(name, ".rec");
  if (got >= 1024 && (mrc_name || std::memcmp(head + 208, "MAP ", 4) == 0))
    check_mrc(c, head, file_size);
  else if (got >= 4 && std::memcmp(head, "NRRD", 4) == 0)
    check_nrrd(c, in);
  else if (ends_with(name, ".mha") || ends_with(name, ".mhd"))
    check_metaimage(c, filename, in, file_size);
  else if (ends_with(name, ".vtk") ||
           (got >= 22 && std::memcmp(head, "# vtk DataFile Version", 22) == 0))
    check_vtk(c, in);
  return c.bad_spacing;
}

} // namespace labelmesh
