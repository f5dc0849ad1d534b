// Reading the voxels a validated RawImageHeader describes: exactly data_bytes() bytes from
// data_offset of data_file, through gzip where it is compressed.
#pragma once

#include "mesher/volume/raw_image_header.h"

#include <vector>

namespace labelmesh {

// The voxel bytes in host byte order. Memory grows with what the file actually holds, not with
// what the header claims: an uncompressed file shorter than the claim is refused before anything
// is allocated, a compressed one as soon as its stream ends (or, where the claim exceeds what
// zlib can expand the file to, at once). Decompression stops at the claimed size. Throws
// Error("cannot read '<file>': file is truncated or corrupt (...)") when the data is short.
std::vector<unsigned char> read_raw_voxels(const RawImageHeader& header);

// The cheap part of that promise, without reading: an uncompressed file must be long enough, a
// compressed one no smaller than zlib could expand to the claim. Throws the same Error.
void check_raw_voxels_present(const RawImageHeader& header);

} // namespace labelmesh
