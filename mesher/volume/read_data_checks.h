// Whether an image file holds what its header promises, checked before ITK reads it: ITK 5.2 and
// libtiff read a cut file without complaint (the rest of the buffer stays zero, a TIFF stack loses
// slices) and follow looping TIFF page chains forever. The header fields themselves are checked in
// read_header_checks.h; these checks compare the header with the file's size and structure.
#pragma once

#include <cstdint>
#include <string>

namespace itk {
class ImageIOBase;
}

namespace labelmesh {

// What a file too short for its header is called (more detail follows in parentheses).
inline const std::string truncated_message = "file is truncated or corrupt";

// The separate data file a MetaImage or detached NRRD header names (relative to the header), or
// "" if the voxels are in the header's own file or in a list or pattern of files.
std::string named_data_file(const std::string& filename);

// If filename starts like a TIFF (or BigTIFF), walks its page directories and strips: what is
// wrong with them (cut or looping), or "" (also for files that are no TIFF).
std::string check_tiff_structure(const std::string& filename);

// Whether the file holds the bytes of voxel data its header promises, for the readers of ITK 5.2
// that do not check (TIFF, raw NRRD, uncompressed MetaImage, MRC, binary VTK), given io with the
// header read. Returns what is wrong, or "".
std::string check_data_complete(const std::string& filename, const itk::ImageIOBase& io,
                                std::uintmax_t bytes);

} // namespace labelmesh
