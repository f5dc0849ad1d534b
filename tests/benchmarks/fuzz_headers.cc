// libFuzzer target for the header readers labelmesh runs before (or instead of) ITK: NIfTI,
// MGH, and the MRC / NRRD / MetaImage / VTK checks. Built and run by fuzz_headers.sh, not in CI.
// The first input byte picks the format; the rest is the file. Any labelmesh::Error is a clean
// refusal; a crash, a sanitizer report, a hang or an allocation beyond -rss_limit_mb is a bug.
#include "mesher/core/types.h"
#include "mesher/volume/read_header_checks.h"
#include "mesher/volume/read_mgh_header.h"
#include "mesher/volume/read_nifti_header.h"
#include "mesher/volume/read_raw_voxels.h"

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>

#include <unistd.h>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1)
    return 0;
  static const char* const names[] = {".nii", ".nii.gz", ".mgh", ".mgz",
                                      ".mrc", ".nrrd",   ".mha", ".vtk"};
  const int format = data[0] % 8;
  const std::string path = "/tmp/labelmesh-fuzz-" + std::to_string(::getpid()) + names[format];
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  try {
    if (format < 2)
      labelmesh::read_raw_voxels(labelmesh::read_nifti_header(path));
    else if (format < 4)
      labelmesh::read_raw_voxels(labelmesh::read_mgh_header(path));
    else
      labelmesh::check_header_before_itk(path);
  } catch (const labelmesh::Error&) {
  }
  std::remove(path.c_str());
  return 0;
}
