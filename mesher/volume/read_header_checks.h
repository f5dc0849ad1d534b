// Checks of image headers that ITK 5.2 reads but cannot be trusted with: fields it crashes on
// (an MRC extended header of negative size is a double free) or silently replaces (a NaN NRRD or
// MetaImage spacing becomes 1, a NaN origin 0, a zero MRC cell a unit voxel).
#pragma once

#include <string>

namespace labelmesh {

// Looks at the header of an MRC/CCP4, NRRD, MetaImage or legacy VTK file before ITK does (other
// files pass untouched). Throws Error("cannot read '<file>': <field and value>") for a field no
// option can repair. Returns a description of an unusable voxel size (e.g. "NRRD spacing NaN on
// axis 0"), which only a spacing override can repair, or "" if the voxel size is sound.
std::string check_header_before_itk(const std::string& filename);

} // namespace labelmesh
