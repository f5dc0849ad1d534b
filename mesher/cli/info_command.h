// `labelmesh info IMAGE [--json]`: what an image holds before it is meshed (geometry, labels,
// voxel counts and volumes, face-connected pieces, bounding boxes).
#pragma once

namespace labelmesh {

// argv[1] is "info". Prints to stdout and returns 0; throws Error for bad options or input.
int run_info_command(int argc, char** argv);

} // namespace labelmesh
