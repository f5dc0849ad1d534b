// `labelmesh mesh`: read, mesh with one pipeline (make_tet_mesh.h or make_hex_mesh.h), write the
// mesh, the report and its pictures, and the interface surfaces.
#pragma once

namespace labelmesh {

// argv[1] is "mesh". Throws Error for anything the user can fix.
int run_mesh_command(int argc, char** argv);

} // namespace labelmesh
