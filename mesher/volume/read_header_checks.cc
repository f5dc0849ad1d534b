#include "mesher/volume/read_header_checks.h"

#include "mesher/core/types.h"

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

namespace fs = std::filesystem;

constexpr double max_coordinate = 1e9;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string trim(std::string s) {
  s.erase(0, s.find_first_not_of(" \t"));
  s.erase(s.find_last_not_of(" \t\r") + 1);
  return s;
}

std::string number(double x) {
  if (std::isnan(x))
    return "NaN";
  if (std::isinf(x))
    return x > 0 ? "inf" : "-inf";
  std::ostringstream s;
  s.imbue(std::locale::classic());
  s.precision(7);
  s << x;
  return s.str();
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

void check_nrrd(Checker& c, std::istream& in) {
  std::string line;
  for (int n = 0; n < 1000 && std::getline(in, line); ++n) {
    if (trim(line).empty())
      return; // end of the header
    if (line[0] == '#')
      continue;
    const auto colon = line.find(':');
    if (colon == std::string::npos)
      continue;
    const std::string key = lower(trim(line.substr(0, colon)));
    std::string value = line.substr(colon + 1);
    if (!value.empty() && value[0] == '=')
      continue; // key/value pairs ("key:=value") are free text
    if (key == "sizes")
      c.size("NRRD sizes", value);
    else if (key == "spacings") {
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
}

void check_metaimage(Checker& c, std::istream& in) {
  std::string line;
  for (int n = 0; n < 1000 && std::getline(in, line); ++n) {
    const auto eq = line.find('=');
    if (eq == std::string::npos)
      continue;
    const std::string key = trim(line.substr(0, eq));
    const std::string value = line.substr(eq + 1);
    if (key == "ElementDataFile")
      return; // always the last field
    if (key == "DimSize")
      c.size("MetaImage DimSize", value);
    else if (key == "ElementSpacing" || key == "ElementSize") {
      int axis = 0;
      for (const std::string& w : words(value))
        c.spacing("MetaImage " + key, axis++, parse_double(w));
    } else if (key == "Offset" || key == "Origin" || key == "Position" ||
               key == "TransformMatrix" || key == "Rotation" || key == "Orientation" ||
               key == "CenterOfRotation") {
      for (const std::string& w : words(value))
        c.coordinate("MetaImage " + key, parse_double(w));
    }
  }
}

void check_vtk(Checker& c, std::istream& in) {
  std::string line;
  for (int n = 0; n < 12 && std::getline(in, line); ++n) {
    const std::vector<std::string> w = words(line);
    if (w.empty())
      continue;
    const std::string key = lower(w[0]);
    if (key == "dimensions")
      c.size("VTK DIMENSIONS", line.substr(line.find_first_of(" \t")));
    else if (key == "spacing" || key == "aspect_ratio")
      for (std::size_t i = 1; i < w.size(); ++i)
        c.spacing("VTK " + w[0], int(i - 1), parse_double(w[i]));
    else if (key == "origin")
      for (std::size_t i = 1; i < w.size(); ++i)
        c.coordinate("VTK ORIGIN", parse_double(w[i]));
    else if (key == "point_data" || key == "cell_data")
      return;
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
    check_metaimage(c, in);
  else if (got >= 22 && std::memcmp(head, "# vtk DataFile Version", 22) == 0)
    check_vtk(c, in);
  return c.bad_spacing;
}

} // namespace labelmesh
