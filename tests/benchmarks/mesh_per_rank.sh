#!/usr/bin/env bash
# Meshing per MPI rank (tests/benchmarks/README.md, "Meshing per rank"): time and peak memory of
# each rank for the bundled Brodmann atlas, meshed serially (mesh_simplices + to_dealii into a
# serial Triangulation) and per rank on 1 and 2 ranks (mesh_per_rank into a
# parallel::fullydistributed::Triangulation). Raw elements: the improvement is not per rank yet.
# Not part of the ctest run.
#
#   tests/benchmarks/mesh_per_rank.sh [BUILD_DIR] [SIZES]     (defaults: build, "2 1")
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
build=${1:-$root/build}
sizes=${2:-2 1}
binary=$build/tests/benchmark_mesh_per_rank
image=$root/examples/data/brodmann/brodmann.nii.gz
[[ -x $binary ]] || ninja -C "$build" tests/benchmark_mesh_per_rank
mpirun=(mpirun --allow-run-as-root --oversubscribe)
for size in $sizes; do
  "${mpirun[@]}" -np 1 "$binary" "$image" "$size" 1 --serial
  "${mpirun[@]}" -np 1 "$binary" "$image" "$size" 1
  "${mpirun[@]}" -np 2 "$binary" "$image" "$size" 1
done
