// Reading back the meshes labelmesh writes: .vtu (VTK XML, raw appended binary), .msh (Gmsh 4.1
// ASCII), .mesh (Medit ASCII) and .inp (Abaqus), with triangles, tetrahedra, quadrilaterals or
// hexahedra. What `labelmesh check` reads, and what the tests compare written meshes against.
//
// A bad file (unknown format, truncated, counts that do not match the data, indices out of range,
// non-finite coordinates, mixed cell types) throws labelmesh::Error with one line naming the file;
// every count is checked against the size of the file before anything is allocated for it.
#pragma once

#include "mesher/elements/cube_mesh.h"
#include "mesher/elements/simplex_mesh.h"

#include <string>
#include <variant>

namespace labelmesh {

using AnyMesh = std::variant<SimplexMesh<2>, SimplexMesh<3>, CubeMesh<2>, CubeMesh<3>>;

struct MeshFile {
  AnyMesh mesh;       // cells in labelmesh's order (cubes: lexicographic, see cube_mesh.h)
  std::string format; // e.g. "Gmsh 4.1 (.msh)"
  // Whether the format stores boundary facets (with their ids): all but .vtu. Interface facets
  // are stored by none; rebuild_facets() (rebuild_facets.h) derives them from the cells.
  bool boundary_in_file = false;
};

// By extension (case-insensitive): .vtu, .msh, .mesh, .inp; anything else throws Error.
MeshFile read_mesh_file(const std::string& path);

} // namespace labelmesh
