// The one MetaImage header parser's field reader (read_meta_header.h).
#include "mesher/volume/read_meta_header.h"

#include <cstdlib>
#include <fstream>

namespace labelmesh {

namespace fs = std::filesystem;

std::optional<MetaHeader> read_meta_header(const std::string& filename) {
  std::ifstream in(filename, std::ios::binary);
  MetaHeader h;
  bool complete = false;
  for_each_meta_field(in, [&](const std::string& key, const std::string& value) {
    if (key == "CompressedData") {
      h.compressed = !value.empty() && (value[0] == 'T' || value[0] == 't' || value[0] == '1');
    } else if (key == "HeaderSize") {
      h.header_size = std::atoll(value.c_str());
    } else if (key == "ElementDataFile") { // always the last field
      h.data_file = value;
      h.local_offset = in.tellg();
      complete = true;
      return false;
    }
    return true;
  });
  if (!complete)
    return std::nullopt;
  return h;
}

std::optional<fs::path> meta_data_path(const std::string& filename, const MetaHeader& h) {
  if (h.data_file.empty() || h.data_file.rfind("LIST", 0) == 0 ||
      h.data_file.find_first_of("% ") != std::string::npos)
    return std::nullopt;
  if (h.data_file == "LOCAL")
    return fs::path(filename);
  fs::path path = h.data_file;
  return path.is_relative() ? fs::path(filename).parent_path() / path : path;
}

} // namespace labelmesh
