// NIfTI-1, NIfTI-2 and Analyze 7.5 headers, read and validated by labelmesh itself.
//
// ITK 5.2's NIfTI reader cannot be handed an unchecked header: it aborts on NaN or infinite sform,
// qform or pixdim entries, never returns from its SVD on an entry of 1e38, refuses the sform of
// voxels smaller than about 1/40 ("ITK only supports orthonormal direction cosines"), and reads
// the voxels of a header with vox_offset 0 or a bad magic from the wrong place. So every field is
// checked here and the geometry is computed here, the way ITK computes it for good headers:
//  - spacing from pixdim[1..] (from the sform's column lengths if pixdim is missing);
//  - both codes unknown (Analyze, or NIfTI without orientation): origin 0, identity direction;
//  - the sform when its code is set and its columns are orthogonal (to a tolerance relative to
//    their length, so micrometre voxels pass), unless a qform is set, the sform code is not
//    scanner-anatomical and the two disagree; else the qform (quaternion, qfac = sign pixdim[0]);
//    a sheared sform with no qform is replaced by its nearest rotation (ITK's permissive mode);
//  - NIfTI's RAS millimetres become ITK's LPS: x and y of the origin and directions flip.
#pragma once

#include "mesher/volume/raw_image_header.h"

#include <string>

namespace labelmesh {

// Whether labelmesh reads filename as NIfTI / Analyze (by its extension: .nii, .nii.gz, .hdr,
// .hdr.gz, .img, .img.gz).
bool is_nifti_file_name(const std::string& filename);

// The validated header of filename (a .nii, or the .hdr of a .hdr/.img pair, either name given).
// Throws Error("cannot read '<file>': <the field at fault>") for anything a reader cannot trust.
RawImageHeader read_nifti_header(const std::string& filename);

} // namespace labelmesh
