#!/usr/bin/env bash
# Speed and memory of the mesher itself (tests/benchmarks/README.md, "Speed, memory and threads"):
# every phase's time on 1 and 2 threads, its speed-up and its busy threads (processor seconds
# over seconds), the peak memory per element and per voxel, and the growth with the number of
# voxels (nested spheres from 64^3 to 512^3 at 2 voxels). Not part of the ctest run; CGAL Mesh_3 beside labelmesh is run_benchmarks.sh.
#
#   tests/benchmarks/speed_memory.sh [options]
#
#   --labelmesh PATH   the binary (default: build-bench/labelmesh, built in Release if missing)
#   --out DIR          meshes, reports, logs (default: /tmp/labelmesh-speed)
#   --cases LIST       brodmann-2, brodmann-1, spheres-128, mni152-0.737 (default: all but mni152)
#   --growth LIST      sphere sizes for the growth table (default: 64,128,256,512; none: skip)
#   --threads LIST     thread counts (default: 1,2)
#   --repeat N         run every case and thread count N times, in turn (default: 1); the
#                      tables give the fastest of the N for each phase and end to end, the
#                      largest peak memory. On a shared machine a single run of a
#                      memory-bound phase can be twice as slow as the next.
#   --warm MIB         touch and free MIB of memory before each run (warm_memory.cc), so that
#                      no run pays for memory the host took back (README: "Threads without
#                      false sharing"); default 0: off
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
data=$root/examples/data
labelmesh=$root/build-bench/labelmesh
out=/tmp/labelmesh-speed
cases=brodmann-2,brodmann-1,spheres-128
growth=64,128,256,512
threads=1,2
repeat=1
warm=0
command_line="$0 $*"
while [[ $# -gt 0 ]]; do
  case $1 in
    --labelmesh) labelmesh=$2; shift ;;
    --out) out=$2; shift ;;
    --cases) cases=$2; shift ;;
    --growth) growth=$2; shift ;;
    --threads) threads=$2; shift ;;
    --repeat) repeat=$2; shift ;;
    --warm) warm=$2; shift ;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "${BASH_SOURCE[0]}"; exit 0 ;;
    *) echo "speed_memory.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
  shift
done
mkdir -p "$out"
out=$(realpath "$out")
log() { echo "[$(date +%H:%M:%S)] $*" >&2; }

if [[ ! -x $labelmesh ]]; then
  log "building labelmesh (Release) in $root/build-bench"
  cmake -S "$root" -B "$root/build-bench" -G Ninja -DCMAKE_BUILD_TYPE=Release >"$out/build.log" 2>&1 &&
    ninja -C "$root/build-bench" labelmesh >>"$out/build.log" 2>&1 ||
    { echo "labelmesh build failed, see $out/build.log" >&2; exit 1; }
fi
c++ -O2 -std=c++17 "$here/hard_label_maps.cc" -o "$out/hard_label_maps"
[[ $warm -gt 0 ]] && c++ -O2 "$here/warm_memory.cc" -o "$out/warm_memory"

image_of() {
  case $1 in
    brodmann-*) echo "$data/brodmann/brodmann.nii.gz" ;;
    mni152-*) echo "$data/mni152_pveseg/mni152_pveseg.nii.gz" ;;
    spheres-*) local n=${1#spheres-}
      [[ -f $out/spheres_$n.nii ]] || "$out/hard_label_maps" spheres "$n" "$out"
      echo "$out/spheres_$n.nii" ;;
    *) echo "speed_memory.sh: unknown case $1" >&2; exit 2 ;;
  esac
}
size_of() {
  case $1 in
    brodmann-*|mni152-*) echo "${1#*-}" ;;
    spheres-*) echo 2 ;;
  esac
}

run() { # name image size threads repetition
  local name=$1 image=$2 size=$3 t=$4 r=$5
  log "$name: --size $size --threads $t (run $r of $repeat)"
  rm -f "$out/$name-t$t-r$r.json"
  [[ $warm -gt 0 ]] && "$out/warm_memory" "$warm"
  /usr/bin/time -o "$out/$name-t$t-r$r.time" -f "%U %S %e %M" "$labelmesh" mesh "$image" \
    -o "$out/$name.vtu" --size "$size" --threads "$t" --report "$out/$name-t$t-r$r.json" \
    >"$out/$name-t$t-r$r.log" 2>&1 || log "$name: labelmesh failed, see $out/$name-t$t-r$r.log"
  rm -f "$out/$name.vtu"
}

echo "$(date '+%Y-%m-%d %H:%M'), $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg); $command_line" >"$out/run-info.txt"
IFS=',' read -ra case_list <<<"$cases"
IFS=',' read -ra thread_list <<<"$threads"
for c in "${case_list[@]}"; do
  for r in $(seq "$repeat"); do
    for t in "${thread_list[@]}"; do
      run "$c" "$(image_of "$c")" "$(size_of "$c")" "$t" "$r"
    done
  done
done
growth_list=()
[[ $growth == none ]] || IFS=',' read -ra growth_list <<<"$growth"
for n in "${growth_list[@]}"; do
  run "growth-$n" "$(image_of "spheres-$n")" 2 "${thread_list[-1]}" 1
done

python3 - "$out" "$cases" "$threads" "${growth_list[*]:-}" "${thread_list[-1]}" "$repeat" <<'PY'
import json, sys
out, cases, threads, growth, last = sys.argv[1], sys.argv[2].split(","), sys.argv[3].split(","), sys.argv[4].split(), sys.argv[5]
repeat = int(sys.argv[6])

def load_one(path):
    try:
        return json.load(open(path))
    except (OSError, ValueError):
        return None

def load(name):
    """The report of case-tT over its runs: each phase's and the total's fastest time, the
    largest peak memory (None if any run failed)."""
    runs = [load_one(f"{out}/{name}-r{r}.json") for r in range(1, repeat + 1)]
    if not runs or any(r is None for r in runs):
        return None
    best = runs[0]
    for r in runs[1:]:
        fastest = {p["name"]: p for p in r["phases"]}
        for p in best["phases"]:
            q = fastest.get(p["name"])
            if q is not None and q["seconds"] < p["seconds"]:
                p["seconds"], p["cpu_seconds"] = q["seconds"], q.get("cpu_seconds")
        best["total_seconds"] = min(best["total_seconds"], r["total_seconds"])
        for key in ("peak_memory_mib", "peak_bytes_per_element", "peak_bytes_per_voxel"):
            best[key] = max(best[key], r[key])
    return best

def wall(name):  # end to end, process start to exit; the fastest run
    times = []
    for r in range(1, repeat + 1):
        try:
            times.append(float(open(f"{out}/{name}-r{r}.time").read().split()[2]))
        except (OSError, ValueError, IndexError):
            return None
    return min(times)

print(open(f"{out}/run-info.txt").read())
print("End to end (process wall time) and peak memory:\n")
print("| case | threads | tets | wall s | phases s | peak MiB | bytes per tet | bytes per voxel |")
print("|---|---|---|---|---|---|---|---|")
for c in cases:
    for t in threads:
        r = load(f"{c}-t{t}")
        if not r:
            print(f"| {c} | {t} | failed | | | | | |")
            continue
        print(f"| {c} | {t} | {r['mesh']['cells']:,} | {wall(f'{c}-t{t}'):.2f} | {r['total_seconds']:.2f} | "
              f"{r['peak_memory_mib']:.0f} | {r['peak_bytes_per_element']:.0f} | {r['peak_bytes_per_voxel']:.0f} |")
if len(threads) > 1:
    a, b = threads[0], threads[-1]
    for c in cases:
        ra, rb = load(f"{c}-t{a}"), load(f"{c}-t{b}")
        if not ra or not rb:
            continue
        # Busy threads: the phase's processor seconds over its seconds on b threads, how many
        # threads the code kept working. A speed-up below it means that each thread ran slower
        # beside the other (a shared core, cache or memory bus), not that the code waited.
        print(f"\n{c}: seconds per phase on {a} and {b} threads:\n")
        print(f"| phase | {a} thr | {b} thr | speed-up | busy threads on {b} |")
        print("|---|---|---|---|---|")
        pb = {p["name"]: p for p in rb["phases"]}
        busy = lambda p: f"{p['cpu_seconds'] / p['seconds']:.2f}" if p.get("cpu_seconds") is not None and p["seconds"] > 0 else ""
        for p in ra["phases"]:
            q = pb.get(p["name"])
            if q is not None:
                print(f"| {p['name']} | {p['seconds']:.3f} | {q['seconds']:.3f} | {p['seconds'] / q['seconds']:.2f} | {busy(q)} |")
        cpu = sum(p.get("cpu_seconds") or 0 for p in rb["phases"])
        print(f"| all phases | {ra['total_seconds']:.2f} | {rb['total_seconds']:.2f} | "
              f"{ra['total_seconds'] / rb['total_seconds']:.2f} | {cpu / rb['total_seconds']:.2f} |")
if growth:
    print(f"\nGrowth with voxels: nested spheres at 2 voxels, {last} threads:\n")
    print("| voxels | tets | wall s | microseconds per tet | peak MiB | bytes per tet |")
    print("|---|---|---|---|---|---|")
    for n in growth:
        r = load_one(f"{out}/growth-{n}-t{last}-r1.json")
        if not r:
            print(f"| {n}^3 | failed | | | | |")
            continue
        w, cells = float(open(f"{out}/growth-{n}-t{last}-r1.time").read().split()[2]), r["mesh"]["cells"]
        print(f"| {n}^3 | {cells:,} | {w:.2f} | {1e6 * w / cells:.2f} | {r['peak_memory_mib']:.0f} | "
              f"{r['peak_bytes_per_element']:.0f} |")
PY
