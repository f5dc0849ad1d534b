#!/usr/bin/env bash
# Adaptive meshes of every bundled map are the same bytes on 1 and 2 threads (octree, Hermite
# data, minimizers, repair, volume matching; the improvement has its own determinism tests).
# Usage: bash adaptive_threads.sh PATH/TO/labelmesh PATH/TO/examples/data
set -euo pipefail
source "$(dirname "$0")/lib.bash"

W=$TMP/work
mkdir -p "$W"
for map in brodmann/brodmann.nii.gz mni152_pveseg/mni152_pveseg.nii.gz frogtissue/frogtissue.mhd; do
  name=$(dirname "$map")
  ok=1
  for threads in 1 2; do
    run_lm "$W" mesh "$DATA/$map" -o "$name-$threads.vtu" --adaptive --no-improve --quiet \
      --threads "$threads"
    if [[ $RC -ne 0 ]]; then
      fail "$name on $threads threads" "exit $RC: $(last_stderr)"
      ok=0
    fi
  done
  [[ $ok -eq 1 ]] && check "$name: the same mesh on 1 and 2 threads" \
    cmp "$W/$name-1.vtu" "$W/$name-2.vtu"
  rm -f "$W/$name-1.vtu" "$W/$name-2.vtu"
done
finish
