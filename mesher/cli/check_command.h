// `labelmesh check MESH [--json]`: reads a mesh file labelmesh wrote (.vtu, .msh, .mesh, .inp)
// and reports its cells, materials, validity, conformity and quality.
#pragma once

namespace labelmesh {

// argv[1] is "check". Prints the report to stdout and returns 0 if the mesh is valid and
// conforming; otherwise (after the report) throws Error("MESH: 3 inverted cells, ..."), as for
// an unreadable file or bad options.
int run_check_command(int argc, char** argv);

} // namespace labelmesh
