// FreeSurfer MGH (.mgh) and MGZ (.mgz, .mgh.gz: the same, gzip-compressed) headers, read by
// labelmesh itself because Debian's ITK 5.2 has no MGH reader.
//
// The header is 284 big-endian bytes: int32 version (1), width, height, depth, nframes, type
// (0 MRI_UCHAR, 1 MRI_INT, 3 MRI_FLOAT, 4 MRI_SHORT; other types are refused), dof; int16
// goodRASflag; float32 xsize, ysize, zsize; float32 Mdc[9] = x_r x_a x_s y_r y_a y_s z_r z_a z_s
// (the RAS direction of each index axis); float32 c_ras[3]. The voxels follow at byte 284,
// big-endian, x fastest; what comes after them (scan parameters, tags) is ignored.
//
// Geometry, as nibabel's MGHHeader.get_affine() and FreeSurfer's vox2ras:
//   vox2ras = [ Mdc * D | P0 ],  D = diag(xsize, ysize, zsize),
//   P0 = c_ras - Mdc * D * (width / 2.0, height / 2.0, depth / 2.0)
// (so c_ras is the RAS position of index dims / 2, a voxel centre for even dims). As FreeSurfer
// does, goodRASflag <= 0 means the fields after it are unused: 1 mm voxels in the default
// conformed (LIA) orientation, Mdc columns x = (-1,0,0), y = (0,0,-1), z = (0,1,0), c_ras = 0.
// labelmesh uses ITK's LPS frame: origin = diag(-1,-1,1) * P0 and direction column j =
// diag(-1,-1,1) * Mdc column j.
//
// Every field is validated; the first bad one throws Error("cannot read '<file>': ...") naming it:
// version 1; width, height, depth and nframes at least 1, at most 2^31 voxels in all; nframes > 1
// becomes a fourth axis (size {w, h, d, nframes}, spacing 1), as in a 4D image; voxel sizes
// finite, positive and below 1e6; Mdc and c_ras finite and below 1e6 in magnitude; the Mdc
// columns of unit length and mutually orthogonal within 1e-3 (they are then made exactly
// orthonormal, by the polar decomposition R = U V^T of Mdc = U S V^T). Whether the file holds all
// the voxels the header claims is checked by read_raw_voxels.
#pragma once

#include "mesher/volume/raw_image_header.h"

#include <string>

namespace labelmesh {

RawImageHeader read_mgh_header(const std::string& filename);

} // namespace labelmesh
