// The MetaImage (.mha, .mhd) header as labelmesh reads it before ITK does: one parser of its
// "Key = Value" lines for the header checks (read_header_checks.cc) and for the few fields that
// say where the voxel data is (reading compressed data, checking raw data is all there).
#pragma once

#include <filesystem>
#include <istream>
#include <optional>
#include <string>

namespace labelmesh {

// Calls field(key, value) for each "Key = Value" line of the header in `in` (both trimmed of
// blanks), up to 1000 lines, while it returns true. Lines without '=' are passed over.
template <typename Field>
void for_each_meta_field(std::istream& in, Field&& field) {
  const auto trim = [](std::string s) {
    s.erase(0, s.find_first_not_of(" \t"));
    s.erase(s.find_last_not_of(" \t\r") + 1);
    return s;
  };
  std::string line;
  for (int n = 0; n < 1000 && std::getline(in, line); ++n) {
    const auto eq = line.find('=');
    if (eq == std::string::npos)
      continue;
    if (!field(trim(line.substr(0, eq)), trim(line.substr(eq + 1))))
      return;
  }
}

// The few MetaImage header fields that say where the voxel data is.
struct MetaHeader {
  bool compressed = false;
  std::string data_file;           // "LOCAL", a file name, or a list or pattern
  std::streamoff local_offset = 0; // where LOCAL data starts
  long long header_size = 0;       // bytes to skip in a separate data file (-1: data at its end)
};

// The header of a MetaImage file up to its ElementDataFile (always the last field); nullopt if it
// has none.
std::optional<MetaHeader> read_meta_header(const std::string& filename);

// A single data file named by the MetaImage header h of filename (not a list or a file-name
// pattern): filename itself for LOCAL data.
std::optional<std::filesystem::path> meta_data_path(const std::string& filename,
                                                    const MetaHeader& h);

} // namespace labelmesh
