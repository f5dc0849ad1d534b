// One scalar field per cell from a VTK XML unstructured grid of an earlier run (labelmesh's own
// .vtu, deal.II's DataOut::write_vtu and write_pvtu_record, or any VTK writer): what the adaptive
// octree's --size-field FILE:NAME refines by. Cells may be of any VTK type and order (quadratic
// tetrahedra, Lagrange cells): a cell is its points, as the offsets give them.
//
// Reads format="ascii", "binary" (base64) and "appended" (raw or base64), zlib-compressed or not,
// Int8 to UInt64, Float32 and Float64, either byte order, header_type UInt32 or UInt64. A bad
// file throws labelmesh::Error with one line naming it (truncated, bad base64, corrupt zlib data,
// counts that do not fit the file, non-finite coordinates or values, missing pieces); counts are
// checked against the bytes a file holds before anything is allocated for them.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace labelmesh {

// One scalar per cell of a VTK XML unstructured grid, with each cell's world bounding box.
struct VtuCellField {
  std::string name;
  // Bounding box of each cell's points (z = 0 in 2D files).
  std::vector<std::array<double, 3>> lower, upper;
  std::vector<double> values; // one per cell
  // The field was point data: per cell the mean of its points (as the connectivity lists them).
  bool from_point_data = false;
};

// path: .vtu, or .pvtu (its <Piece Source=...> files, relative to the .pvtu's directory, all read
// and concatenated in the order listed). `name` is looked up in CellData first, then in PointData;
// the field must have one component.
VtuCellField read_vtu_cell_field(const std::string& path, const std::string& name);

} // namespace labelmesh
