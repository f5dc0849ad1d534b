// Reading segmented images (hard label maps and soft per-material fractions) through ITK.
//
// Formats: NIfTI (.nii, .nii.gz, .hdr/.img), NRRD (.nrrd, .nhdr, .seg.nrrd), MetaImage (.mha,
// .mhd), MRC/CCP4 (.mrc, .map), TIFF (.tif, .tiff; multi-page stacks are 3D), legacy VTK (.vtk),
// GIPL (.gipl, .gipl.gz), MINC (.mnc) and FreeSurfer MGH (.mgh, .mgz; read by labelmesh itself,
// see read_mgh_header.h).
// VTK XML (.vti) is not read by ITK 5.2 and is rejected with a clear message.
//
// Geometry is ITK's: origin, spacing and direction are copied from the file, so meshes of NIfTI
// images lie in LPS millimetres, the same frame ITK, ANTs and 3D Slicer's ITK backend use.
//
// Every problem with the input (missing file, unknown format, truncated data, pixel types that are
// no label map, non-integer labels, absurd sizes, bad options) throws labelmesh::Error with a
// one-line message naming the file; ITK's own exceptions never escape.
#pragma once

#include "mesher/core/types.h"
#include "mesher/volume/label_volume.h"

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace labelmesh {

struct ReadOptions {
  // Replaces the file's voxel size (TIFF often stores none or a wrong one). One value per axis of
  // the image that is returned, all positive.
  std::optional<std::vector<double>> spacing;

  // Applied once after reading: label a becomes merge[a] (not chained: {1->2, 2->3} maps 1 to 2).
  // For fractions, channels that end up with the same label are summed before the argmax.
  std::map<Label, Label> merge;

  // Fractions must lie in [-t, 1 + t] and sum to 1 within t at every voxel: anything else is not
  // a soft segmentation (an intensity image, a partial set of probability maps).
  double fraction_sum_tolerance = 0.01;

  // Called with the image's size and spacing once its header is read and validated, before the
  // voxels are: a caller can refuse a run that cannot fit without reading gigabytes first (it
  // throws Error to refuse).
  std::function<void(const std::vector<std::size_t>& size, const std::vector<double>& spacing)>
      before_reading_voxels;
};

// The files an image consists of: filename, and the data file a header names (MetaImage .mhd,
// detached NRRD .nhdr, the .img of an Analyze / NIfTI pair), whether or not they exist. Outputs
// must not overwrite any of them.
std::vector<std::string> image_file_set(const std::string& filename);

// 2 for a 2D image or a 3D image with exactly one slice, else 3 (trailing axes of size one, as in
// a NIfTI with a single time point, do not count). Reads only the header.
int image_dimension(const std::string& filename);

// A hard label map: one integer label per voxel. Integer pixel types of 8 to 64 bits, and float or
// double pixels that hold integers, are accepted; values must fit in a 32-bit Label.
// read_label_volume<2> accepts 2D images and one-slice 3D images (the third axis is dropped);
// read_label_volume<3> accepts 3D images (a one-slice 3D image stays a slab one voxel thick).
template <int dim>
LabelVolume<dim> read_label_volume(const std::string& filename, const ReadOptions& options = {});

// A soft segmentation: fractions[m] belongs to material labels[m], and labels[p] of the result is
// labels[argmax_m fractions[m][p]] (ties go to the lowest m). The input is either one scalar image
// per material (all on the same grid), or a single file holding every channel: a multi-component
// (vector) image, or an image with one more axis than dim whose last axis is the channel (a 4D
// NIfTI for dim 3). Values are stored as read (no rescaling), as float.
template <int dim>
LabelVolume<dim> read_fraction_volume(const std::vector<std::string>& files,
                                      const std::vector<Label>& labels,
                                      const ReadOptions& options = {});

} // namespace labelmesh
