// Output of interface surfaces (3D) and polylines (2D), for viewing and for CAD / surface tools.
#pragma once

#include "mesher/core/types.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace labelmesh {

// Whether write_surface() can write this file name (or bare extension such as ".stl").
bool is_supported_surface_extension(const std::string& filename_or_extension);

// Writes a triangle surface as binary .stl (single precision, per-facet normals), ASCII .ply
// (double precision) or .obj, chosen by extension, atomically. Any other extension throws Error.
void write_surface(const std::vector<Point<3>>& vertices,
                   const std::vector<std::array<std::uint32_t, 3>>& triangles,
                   const std::string& filename);

// Writes 2D polylines (each a list of vertex indices; closed ones repeat their first vertex) as
// .vtu (VTK_POLY_LINE cells, z = 0) or .obj ("l" lines), chosen by extension, atomically.
void write_polylines(const std::vector<Point<2>>& vertices,
                     const std::vector<std::vector<std::uint32_t>>& polylines,
                     const std::string& filename);

} // namespace labelmesh
