#!/usr/bin/env bash
# Hex benchmark: labelmesh --elements hex on the bundled real label maps, with the time and the
# quality before and after every improvement step (input, pillowing, geometric flow, Ceres
# optimization, late pillowing) and the phases of the whole run. Not part of the ctest run.
#
#   tests/benchmarks/run_hex_benchmarks.sh [options]
#
#   --quick            only brodmann at 2 mm
#   --cases LIST       comma-separated case names or data-set names (see --list)
#   --list             print the cases and exit
#   --threads N        labelmesh threads (default: all cores)
#   --out DIR          where meshes, reports and logs go (default: /tmp/labelmesh-hex-benchmarks)
#   --no-build         use the existing binary
#   --table-only       run nothing; print the tables of the results already in DIR
#
# Builds labelmesh (Release) in build-bench/ at the top of the source tree, then prints one
# markdown table per case (one row per step) to stdout and DIR/results.md.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
data=$root/examples/data
lm_build=$root/build-bench

# name | image | size (world units) | note
all_cases=(
  "brodmann-1|$data/brodmann/brodmann.nii.gz|1|1 voxel"
  "brodmann-2|$data/brodmann/brodmann.nii.gz|2|2 voxels"
  "mni152-0.737|$data/mni152_pveseg/mni152_pveseg.nii.gz|0.737|1 voxel"
  "mni152-1.47|$data/mni152_pveseg/mni152_pveseg.nii.gz|1.47|2 voxels"
  "frog-1.5|$data/frogtissue/frogtissue.mhd|1.5|1 voxel in z, 1.5 in x and y"
  "frog-3|$data/frogtissue/frogtissue.mhd|3|2 voxels in z, 3 in x and y"
)

selected=""
build=1
table_only=0
threads=$(nproc)
out=/tmp/labelmesh-hex-benchmarks
command_line="$0 $*"
while [[ $# -gt 0 ]]; do
  case $1 in
    --quick) selected=brodmann-2 ;;
    --cases) selected=$2; shift ;;
    --cases=*) selected=${1#--cases=} ;;
    --list) for c in "${all_cases[@]}"; do IFS='|' read -r n i s note <<<"$c"; echo "$n  ($s, $note)"; done; exit 0 ;;
    --threads) threads=$2; shift ;;
    --out) out=$2; shift ;;
    --no-build) build=0 ;;
    --table-only) table_only=1 ;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "${BASH_SOURCE[0]}"; exit 0 ;;
    *) echo "run_hex_benchmarks.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
  shift
done

cases=()
for c in "${all_cases[@]}"; do
  name=${c%%|*}
  if [[ -z $selected ]]; then cases+=("$c"); continue; fi
  IFS=',' read -ra tokens <<<"$selected"
  for t in "${tokens[@]}"; do
    if [[ $t == "$name" || $t == "${name%-*}" ]]; then cases+=("$c"); break; fi
  done
done
if [[ ${#cases[@]} -eq 0 ]]; then
  echo "run_hex_benchmarks.sh: no case matches '$selected' (see --list)" >&2
  exit 2
fi

mkdir -p "$out"
log() { echo "[$(date +%H:%M:%S)] $*" >&2; }

if [[ $table_only -eq 0 ]]; then
  echo "$(date '+%Y-%m-%d %H:%M'), $(nproc) cores, load average at the start $(cut -d' ' -f1-3 /proc/loadavg); $command_line" >"$out/run-info.txt"
  if [[ $build -eq 1 ]]; then
    log "building labelmesh (Release) in $lm_build"
    cmake -S "$root" -B "$lm_build" -G Ninja -DCMAKE_BUILD_TYPE=Release >"$out/build-labelmesh.log" 2>&1 &&
      ninja -C "$lm_build" labelmesh >>"$out/build-labelmesh.log" 2>&1 ||
      { echo "labelmesh build failed, see $out/build-labelmesh.log" >&2; exit 1; }
  fi
  labelmesh=$lm_build/labelmesh
  [[ -x $labelmesh ]] || { echo "no $labelmesh (drop --no-build)" >&2; exit 1; }
  for c in "${cases[@]}"; do
    IFS='|' read -r name image size note <<<"$c"
    log "$name: labelmesh --elements hex --size $size --threads $threads"
    rm -f "$out/hex-$name.json"
    if ! "$labelmesh" mesh "$image" -o "$out/hex-$name.vtu" --elements hex --size "$size" \
        --threads "$threads" --report "$out/hex-$name.json" >"$out/hex-$name.log" 2>&1; then
      log "$name: labelmesh failed, see $out/hex-$name.log"
      rm -f "$out/hex-$name.json"
    fi
    rm -f "$out/hex-$name.vtu"
  done
  echo "finished $(date '+%Y-%m-%d %H:%M'), load average $(cut -d' ' -f1-3 /proc/loadavg)" >>"$out/run-info.txt"
fi

case_list=$(for c in "${cases[@]}"; do IFS='|' read -r n i s note <<<"$c"; echo "$n|$s|$note"; done)
{
[[ -f $out/run-info.txt ]] && { cat "$out/run-info.txt"; echo; }
python3 - "$out" "$case_list" <<'PY'
import json, math, os, sys

out, case_list = sys.argv[1], sys.argv[2]
def fmt(x, digits=3):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, int):
        return f"{x:,}"
    return f"{x:.{digits}g}"

for line in case_list.splitlines():
    name, size, note = line.split("|")
    try:
        r = json.load(open(os.path.join(out, f"hex-{name}.json")))
    except (OSError, ValueError):
        print(f"### {name} (size {size}, {note}): failed or not run\n")
        continue
    print(f"### {name} (size {size}, {note})\n")
    print("phases (s): " + ", ".join(f"{p['name']} {p['seconds']:.2f}" for p in r["phases"]) +
          f"; total {r['total_seconds']:.1f} s, peak {r['peak_memory_mib']:.0f} MiB\n")
    print("| step | s | hexes | inverted | min SJ | p01 SJ | mean SJ | max cond | p99 cond | max Oddy | 2 boundary faces | doublets | max vol change |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    hi = r.get("hex_improvement", {})
    for s in hi.get("steps", []):
        print(f"| {s['step']} | {fmt(s['seconds'])} | {fmt(s['cells'])} | {fmt(s['inverted'])} | "
              f"{fmt(s['min_scaled_jacobian'])} | {fmt(s['p01_scaled_jacobian'])} | {fmt(s['mean_scaled_jacobian'])} | "
              f"{fmt(s['max_condition'])} | {fmt(s['p99_condition'])} | {fmt(s['max_oddy'])} | "
              f"{fmt(s['cells_with_two_boundary_faces'])} | {fmt(s['doublets'])} | {100 * s['max_volume_change']:.3g}% |")
    big = [m for m in r["materials"] if m["voxels"] > 1000]
    worst = max(big, key=lambda m: abs(m["relative_volume_difference"])) if big else None
    if worst:
        print(f"\nlargest volume difference to the voxels (regions over 1000 voxels): "
              f"{100 * worst['relative_volume_difference']:.3g}% (label {worst['label']})")
    if "cells_below_0_2" in hi:
        reasons = ", ".join(f"{n} {why}" for why, n in hi["below_0_2_by_reason"].items())
        print(f"cells below scaled Jacobian 0.2: {hi['cells_below_0_2']} ({reasons}); below 0.5: {hi['cells_below_0_5']}")
    p = hi.get("pillowing")
    if p:
        print(f"pillowing: {p['regions_pillowed']} of {p['regions_needing']} regions needing a sheet pillowed, "
              f"{p['regions_skipped_invalid']} skipped (invalid), {p['regions_skipped_nonmanifold']} (non-manifold), "
              f"{p.get('cells_left_out', 0)} cells left out of shrink sets, {p['new_cells']} new hexes")
    print()
PY
} | tee "$out/results.md"
