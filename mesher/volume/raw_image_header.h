// The header of an image format that labelmesh reads itself rather than through ITK: NIfTI-1/2
// (ITK 5.2 aborts on NaN sforms, hangs on huge ones and refuses the sform of small voxels) and
// FreeSurfer MGH/MGZ (which Debian's ITK cannot read). Every field has been validated by the
// format's header reader before a RawImageHeader exists, so the voxel reader can trust it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace labelmesh {

// Voxel component types of the formats read natively.
enum class VoxelType { uint8, int8, uint16, int16, uint32, int32, uint64, int64, float32, float64 };

// Bytes of one component.
std::size_t voxel_type_size(VoxelType type);

struct RawImageHeader {
  std::string format; // for messages: "NIfTI-1", "NIfTI-2", "Analyze 7.5", "MGH"

  // Index axes as the file stores them (x fastest), trailing axes of size one included.
  std::vector<std::size_t> size;
  // Geometry in ITK's convention (LPS for NIfTI and MGH): voxel index i lies at
  // origin + sum_j direction[j] * spacing[j] * i[j]; direction[j] is a unit vector with as many
  // entries as there are axes.
  std::vector<double> spacing;
  std::vector<double> origin;
  std::vector<std::vector<double>> direction;

  VoxelType type = VoxelType::uint8;
  unsigned int n_components = 1; // interleaved components per voxel (RGB, vector images)
  bool big_endian = false;

  // Where the voxels are: bytes to skip in data_file, after gzip decompression if gzip is set.
  std::string data_file;
  bool gzip = false;
  std::uint64_t data_offset = 0;

  // Stored values v mean slope * v + intercept (NIfTI scl_slope / scl_inter); identity if 1, 0.
  double slope = 1;
  double intercept = 0;

  std::size_t n_voxels() const {
    std::size_t n = 1;
    for (const std::size_t s : size)
      n *= s;
    return n;
  }

  std::uint64_t data_bytes() const {
    return static_cast<std::uint64_t>(n_voxels()) * n_components * voxel_type_size(type);
  }
};

} // namespace labelmesh
