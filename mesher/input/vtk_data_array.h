// The values of one VTK XML <DataArray>, whatever way the file stores them: format="ascii",
// "binary" (base64 inline) or "appended" (raw or base64), uncompressed or zlib-compressed in
// VTK's blocks, either byte order, header_type UInt32 or UInt64. Not part of the public
// interface: read_vtu_field.h reads fields with it.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace labelmesh::input {

// How a file stores binary data: the attributes of <VTKFile> and of <AppendedData>.
struct VtkBinaryLayout {
  std::optional<bool> swap_bytes; // byte_order is not the host's; unset: no byte_order given
  bool header_uint64 = false;     // header_type="UInt64" (VTK's default is UInt32)
  bool zlib = false;              // compressor="vtkZLibDataCompressor"
  std::string_view appended;      // past the '_' of <AppendedData> to its end; data() == nullptr:
                                  // the file has no <AppendedData>
  bool appended_base64 = false;   // <AppendedData encoding="base64"> (else raw)
};

// The n values (tuples times components) of the array whose tag is `tag` and whose inline text
// (between the tag and </DataArray>) is `text`. Throws Error "path: <what>: ..." if the array
// does not hold exactly n values of its type; nothing is allocated for more values than the
// bytes (or, compressed, the inflated bytes) of the file hold.
std::vector<double> read_data_array(const std::string& path, const std::string& what,
                                    const VtkBinaryLayout& layout, std::string_view tag,
                                    std::string_view text, std::uint64_t n);

} // namespace labelmesh::input
