#include "mesher/cli/parameter_file_check.h"

#include "mesher/core/types.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace labelmesh {
namespace {

namespace fs = std::filesystem;

constexpr std::uintmax_t max_bytes = std::uintmax_t(1) << 20;
constexpr int max_depth = 16;

// A short excerpt of bytes around a position, escaped so that it prints on one line.
std::string excerpt(const std::string& text, std::size_t at) {
  const std::size_t begin = at > 8 ? at - 8 : 0;
  std::string out;
  for (std::size_t i = begin; i < std::min(text.size(), begin + 24); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 32 && c < 127 && c != '"' && c != '\\')
      out += static_cast<char>(c);
    else {
      char hex[8];
      std::snprintf(hex, sizeof(hex), "\\x%02x", c);
      out += hex;
    }
  }
  return "\"" + out + "\"";
}

// Whether bytes [at, at + n) form one UTF-8 multi-byte character; n is set to its length.
bool utf8_character(const std::string& text, std::size_t at, std::size_t& n) {
  const auto c = static_cast<unsigned char>(text[at]);
  n = c >= 0xf0 && c < 0xf5 ? 4 : c >= 0xe0 ? 3 : c >= 0xc2 && c < 0xe0 ? 2 : 0;
  if (n == 0 || at + n > text.size())
    return false;
  for (std::size_t i = 1; i < n; ++i)
    if ((static_cast<unsigned char>(text[at + i]) & 0xc0) != 0x80)
      return false;
  return true;
}

// chain: canonical paths of the files being read, outermost first.
void check(const std::string& filename, const std::string& includer, int depth,
           std::vector<std::string>& chain, std::vector<std::string>& files) {
  const std::string what =
      includer.empty() ? "parameter file '" + filename + "'"
                       : "parameter file '" + filename + "' (included by '" + includer + "')";
  std::error_code ec;
  if (!fs::exists(filename, ec))
    throw Error(what + " does not exist");
  if (fs::is_directory(filename, ec))
    throw Error(what + " is a directory, not a parameter file");
  const std::uintmax_t size = fs::file_size(filename, ec);
  if (ec)
    throw Error(what + " cannot be read: " + ec.message());
  if (size > max_bytes)
    throw Error(what + " is " + std::to_string(size >> 20) +
                " MiB: too large for a parameter file (at most 1 MiB)");
  std::ifstream in(filename, std::ios::binary);
  if (!in)
    throw Error("cannot read " + what + " (permission denied?)");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    std::size_t n = 1;
    if (c >= 0x80 && utf8_character(text, i, n)) {
      i += n - 1;
      continue;
    }
    if ((c < 32 && c != '\n' && c != '\r' && c != '\t') || c == 127 || c >= 0x80)
      throw Error(what + " is not a text file (byte " + std::to_string(i) + ": " +
                  excerpt(text, i) + ")");
  }

  const std::string canonical = fs::weakly_canonical(filename, ec).string();
  if (std::find(chain.begin(), chain.end(), canonical) != chain.end())
    throw Error(what + " includes itself");
  if (depth >= max_depth)
    throw Error(what + ": INCLUDE nested more than " + std::to_string(max_depth) + " deep");
  files.push_back(filename);
  chain.push_back(canonical);
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    line.erase(0, line.find_first_not_of(" \t"));
    // deal.II accepts "include" and "INCLUDE" (any case) followed by blanks and a path.
    std::string keyword = line.substr(0, 7);
    std::transform(keyword.begin(), keyword.end(), keyword.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (keyword != "include" || (line.size() > 7 && line[7] != ' ' && line[7] != '\t'))
      continue;
    std::string included = line.substr(7);
    if (const auto comment = included.find('#'); comment != std::string::npos)
      included.erase(comment);
    included.erase(0, included.find_first_not_of(" \t"));
    included.erase(included.find_last_not_of(" \t\r") + 1);
    if (included.empty())
      throw Error(what + ": INCLUDE names no file");
    check(included, filename, depth + 1, chain, files);
  }
  chain.pop_back();
}

} // namespace

std::vector<std::string> check_parameter_file(const std::string& filename) {
  std::vector<std::string> chain, files;
  check(filename, "", 0, chain, files);
  return files;
}

} // namespace labelmesh
