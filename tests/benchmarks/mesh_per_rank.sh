#!/usr/bin/env bash
# Meshing per MPI rank (tests/benchmarks/README.md, "Meshing per rank"): time, peak memory and
# quality of each rank for the bundled Brodmann atlas, meshed serially (to_dealii into a serial
# Triangulation) and per rank on 1 and 2 ranks (mesh_per_rank into a
# parallel::fullydistributed::Triangulation), raw and improved (in 2 slabs: the same mesh on 1
# and 2 ranks). One thread per rank. Not part of the ctest run.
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
  "${mpirun[@]}" -np 2 "$binary" "$image" "$size" 1
  "${mpirun[@]}" -np 1 "$binary" "$image" "$size" 1 --serial-improved
  "${mpirun[@]}" -np 1 "$binary" "$image" "$size" 1 --slabs 2
  "${mpirun[@]}" -np 2 "$binary" "$image" "$size" 1 --slabs 2
done
