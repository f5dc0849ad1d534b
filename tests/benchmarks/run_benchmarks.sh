#!/usr/bin/env bash
# Side-by-side benchmark: labelmesh against CGAL Mesh_3 (cgal_mesh3.cc) on the bundled real label
# maps, at a target size of one and two voxels. Not part of the ctest run.
#
#   tests/benchmarks/run_benchmarks.sh [options]
#
#   --quick            only brodmann at 2 mm
#   --cases LIST       comma-separated case names or data-set names (see --list)
#   --list             print the cases and exit
#   --no-cgal          run labelmesh only
#   --threads LIST     labelmesh thread counts, one row each (default: 1 and all cores)
#   --cgal-timeout S   give up on a CGAL run after S seconds (default: no limit)
#   --cgal-memory MIB  cap a CGAL run's address space at MIB MiB (ulimit -v; default: no cap)
#   --out DIR          where meshes, reports and logs go (default: /tmp/labelmesh-benchmarks)
#   --no-build         use the existing binaries
#   --table-only       run nothing; print the table of the results already in DIR
#
# Builds labelmesh (Release) in build-bench/ and cgal_mesh3 in build-cgal-bench/ at the top of
# the source tree, runs every case, then prints markdown tables (one row per case and mesher) and
# writes them to DIR/results.md as well. Reruns into the same DIR replace only the cases they run.
# The last table (improvement_table.py) has labelmesh's quality before and after the tet
# improvement and the wall and CPU time of each of its steps, beside CGAL's figures.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
data=$root/examples/data
lm_build=$root/build-bench
cgal_build=$root/build-cgal-bench

# name | image | size (world units) | note
all_cases=(
  "brodmann-1|$data/brodmann/brodmann.nii.gz|1|1 voxel"
  "brodmann-2|$data/brodmann/brodmann.nii.gz|2|2 voxels"
  "mni152-0.737|$data/mni152_pveseg/mni152_pveseg.nii.gz|0.737|1 voxel"
  "mni152-1.47|$data/mni152_pveseg/mni152_pveseg.nii.gz|1.47|2 voxels"
  "frog-1.5|$data/frogtissue/frogtissue.mhd|1.5|1 voxel in z, 1.5 in x and y"
  "frog-3|$data/frogtissue/frogtissue.mhd|3|2 voxels in z, 3 in x and y"
  "spheres-128|spheres:128|2|nested spheres of hard_label_maps.cc, 128^3, 2 voxels"
)

selected=""
run_cgal=1
build=1
table_only=0
threads="1,$(nproc)"
cgal_timeout=0
cgal_memory=0
out=/tmp/labelmesh-benchmarks
command_line="$0 $*"
while [[ $# -gt 0 ]]; do
  case $1 in
    --quick) selected=brodmann-2 ;;
    --cases) selected=$2; shift ;;
    --cases=*) selected=${1#--cases=} ;;
    --list) for c in "${all_cases[@]}"; do IFS='|' read -r n i s note <<<"$c"; echo "$n  ($s, $note)"; done; exit 0 ;;
    --no-cgal) run_cgal=0 ;;
    --threads) threads=$2; shift ;;
    --cgal-timeout) cgal_timeout=$2; shift ;;
    --cgal-memory) cgal_memory=$2; shift ;;
    --out) out=$2; shift ;;
    --no-build) build=0 ;;
    --table-only) table_only=1 ;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "${BASH_SOURCE[0]}"; exit 0 ;;
    *) echo "run_benchmarks.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
  shift
done

# Pick the cases: a token is a case name (brodmann-2) or a data set (brodmann: both sizes).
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
  echo "run_benchmarks.sh: no case matches '$selected' (see --list)" >&2
  exit 2
fi
threads=$(tr ',' '\n' <<<"$threads" | awk 'NF && !seen[$0]++' | paste -sd,)

mkdir -p "$out"
log() { echo "[$(date +%H:%M:%S)] $*" >&2; }

if [[ $table_only -eq 0 ]]; then
echo "$(date '+%Y-%m-%d %H:%M'), $(nproc) cores ($(sed -n 's/^model name[^:]*: //p' /proc/cpuinfo | head -1)), load average at the start $(cut -d' ' -f1-3 /proc/loadavg); $command_line" >>"$out/run-info.txt"
if [[ $build -eq 1 ]]; then
  log "building labelmesh (Release) in $lm_build"
  cmake -S "$root" -B "$lm_build" -G Ninja -DCMAKE_BUILD_TYPE=Release >"$out/build-labelmesh.log" 2>&1 &&
    ninja -C "$lm_build" labelmesh >>"$out/build-labelmesh.log" 2>&1 ||
    { echo "labelmesh build failed, see $out/build-labelmesh.log" >&2; exit 1; }
  if [[ $run_cgal -eq 1 ]]; then
    log "building cgal_mesh3 (Release) in $cgal_build"
    cmake -S "$here" -B "$cgal_build" -G Ninja -DCMAKE_BUILD_TYPE=Release >"$out/build-cgal.log" 2>&1 &&
      ninja -C "$cgal_build" cgal_mesh3 >>"$out/build-cgal.log" 2>&1 ||
      { echo "cgal_mesh3 build failed, see $out/build-cgal.log" >&2; exit 1; }
  fi
fi
labelmesh=$lm_build/labelmesh
cgal_mesh3=$cgal_build/cgal_mesh3
[[ -x $labelmesh ]] || { echo "no $labelmesh (drop --no-build)" >&2; exit 1; }
[[ $run_cgal -eq 0 || -x $cgal_mesh3 ]] || { echo "no $cgal_mesh3 (drop --no-build)" >&2; exit 1; }

# ITK's MetaImage reader trusts the header's CompressedDataSize and zero-fills the rest; the
# bundled frog header's is wrong (labelmesh inflates such data itself). Give cgal_mesh3 a copy
# of the header with the real size, so both meshers see the same voxels (checked below).
cgal_input() {
  local image=$1
  if [[ $image == *.mhd ]] && grep -q '^CompressedData *= *True' "$image"; then
    local dir file copy
    dir=$(cd "$(dirname "$image")" && pwd)
    file=$(sed -n 's/^ElementDataFile *= *//p' "$image")
    copy=$out/$(basename "$image" .mhd).fixed.mhd
    sed -e "s#^CompressedDataSize *=.*#CompressedDataSize = $(stat -c %s "$dir/$file")#" \
        -e "s#^ElementDataFile *=.*#ElementDataFile = $dir/$file#" "$image" >"$copy"
    echo "$copy"
  else
    echo "$image"
  fi
}

for c in "${cases[@]}"; do
  IFS='|' read -r name image size note <<<"$c"
  if [[ $image == spheres:* ]]; then # a phantom, written here
    n=${image#spheres:}
    c++ -O2 -std=c++17 "$here/hard_label_maps.cc" -o "$out/hard_label_maps"
    "$out/hard_label_maps" spheres "$n" "$out"
    image=$out/spheres_$n.nii
  fi
  IFS=',' read -ra tlist <<<"$threads"
  for t in "${tlist[@]}"; do
    log "$name: labelmesh --size $size --threads $t"
    rm -f "$out/lm-$name-t$t.json" "$out/lm-$name-t$t.time"
    # /usr/bin/time adds the process's CPU time (user + system): wall times on a busy machine
    # mean little, CPU times somewhat more.
    timer=()
    [[ -x /usr/bin/time ]] && timer=(/usr/bin/time -o "$out/lm-$name-t$t.time" -f "%U %S %e %M")
    if ! "${timer[@]}" "$labelmesh" mesh "$image" -o "$out/lm-$name.vtu" --size "$size" \
        --threads "$t" --report "$out/lm-$name-t$t.json" >"$out/lm-$name-t$t.log" 2>&1; then
      log "$name: labelmesh failed, see $out/lm-$name-t$t.log"
      rm -f "$out/lm-$name-t$t.json"
    fi
  done
  rm -f "$out/lm-$name.vtu"
  if [[ $run_cgal -eq 1 ]]; then
    log "$name: cgal_mesh3 $size$([[ $cgal_timeout == 0 ]] || echo " (timeout $cgal_timeout s)")"
    rm -f "$out/cgal-$name.json" "$out/cgal-$name.status"
    start=$SECONDS
    set +e
    (
      [[ $cgal_memory == 0 ]] || ulimit -v $((cgal_memory * 1024))
      limit=()
      [[ $cgal_timeout == 0 ]] || limit=(timeout "$cgal_timeout")
      exec "${limit[@]}" "$cgal_mesh3" "$(cgal_input "$image")" "$size"
    ) >"$out/cgal-$name.json" 2>"$out/cgal-$name.log"
    rc=$?
    set -e
    if [[ $rc -ne 0 ]]; then
      rm -f "$out/cgal-$name.json"
      after="after $((SECONDS - start)) s"
      if [[ $rc -eq 124 ]]; then status="timeout $after"
      elif [[ $cgal_memory != 0 ]] && grep -q "bad_alloc" "$out/cgal-$name.log"; then
        status="out of memory (cap $cgal_memory MiB) $after"
      elif [[ $rc -gt 128 ]]; then status="killed by signal $((rc - 128)) $after"
      else status="failed (exit $rc) $after"; fi
      echo "$status" >"$out/cgal-$name.status"
      log "$name: cgal_mesh3 $status, see $out/cgal-$name.log"
    fi
  fi
done
echo "finished $(date '+%Y-%m-%d %H:%M'), load average $(cut -d' ' -f1-3 /proc/loadavg)" >>"$out/run-info.txt"
fi # table_only

# The tables (python3, standard library only).
case_list=$(for c in "${cases[@]}"; do IFS='|' read -r n i s note <<<"$c"; echo "$n|$s"; done)
{
[[ -f $out/run-info.txt ]] && { cat "$out/run-info.txt"; echo; }
python3 - "$out" "$threads" "$run_cgal" "$case_list" <<'PY'
import json, math, os, re, sys

out, threads, run_cgal, case_list = sys.argv[1], sys.argv[2].split(","), sys.argv[3] == "1", sys.argv[4]
cases = [line.split("|") for line in case_list.splitlines() if line]

def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None

def fmt(x, digits=3):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, int):
        return f"{x:,}"
    if abs(x) >= 100:
        return f"{x:.0f}"
    return f"{x:.{digits}g}"

def ratio(a, b):
    return f"{a / b:.3g}" if a is not None and b else "-"

def h_eq(volume, cells):  # edge of the regular tet of the mean cell volume
    return (6 * math.sqrt(2) * volume / cells) ** (1 / 3) if cells else None

def mean_abs_rel(materials):
    big = [abs(m["relative_volume_difference"]) for m in materials if m["voxels"] > 1000]
    return sum(big) / len(big) if big else None

def worst_rel(materials):
    big = [m for m in materials if m["voxels"] > 1000]
    m = max(big, key=lambda m: abs(m["relative_volume_difference"]), default=None)
    return (m["relative_volume_difference"], m["label"]) if m else None

# labelmesh phases that are not meshing (input, reporting, checking, output)
LM_NOT_MESH = {"read", "statistics and quality", "conformity check", "write"}
LM_SHORT = {"read": "read", "hermite data": "hermite", "minimizers": "qef", "elements": "elements",
            "statistics and quality": "stats", "conformity check": "check", "write": "write"}

def labelmesh_row(r, time_file, t):
    phases = r["phases"]
    q = r["quality"]["figures"]
    cpu = None
    try:
        user, system = open(time_file).read().split()[:2]
        cpu = float(user) + float(system)
    except (OSError, ValueError):
        pass
    return dict(mesher=f"labelmesh ({t} thr)", tets=r["mesh"]["cells"], verts=r["mesh"]["vertices"],
                h=h_eq(r["mesh"]["total_volume"], r["mesh"]["cells"]), total=r["total_seconds"],
                mesh=sum(p["seconds"] for p in phases if p["name"] not in LM_NOT_MESH), cpu=cpu,
                phases=", ".join(f"{LM_SHORT.get(p['name'], p['name'])} {p['seconds']:.2f}" for p in phases),
                mem=r["peak_memory_mib"], min_dih=q["min_dihedral"]["min"], p01_dih=q["min_dihedral"]["p01"],
                min_lj=q["liu_joe"]["min"], p01_lj=q["liu_joe"]["p01"], max_er=q["edge_ratio"]["max"],
                vol=worst_rel(r["materials"]), mean_vol=mean_abs_rel(r["materials"]),
                voxels={m["label"]: m["voxels"] for m in r["materials"]})

def cgal_row(r):
    q = r["quality"]
    return dict(mesher="CGAL Mesh_3", tets=r["tets"], verts=r["vertices"], h=h_eq(r["total_volume"], r["tets"]),
                total=r["total_seconds"], cpu=r.get("cpu_seconds"),
                mesh=sum(p["seconds"] for p in r["phases"] if p["name"] not in ("read", "quality")),
                phases=", ".join(f"{p['name']} {p['seconds']:.2f}" for p in r["phases"] if p["name"] != "domain"),
                mem=r["peak_memory_mib"], min_dih=q["min_dihedral"], p01_dih=q["p01_dihedral"],
                min_lj=q["min_liu_joe"], p01_lj=q["p01_liu_joe"], max_er=q["max_edge_ratio"],
                vol=(r["max_relative_volume_difference"], r["max_relative_volume_difference_label"]),
                mean_vol=mean_abs_rel(r["materials"]),
                voxels={m["label"]: m["voxels"] for m in r["materials"]})

def cgal_failed(name):
    try:
        status = open(os.path.join(out, f"cgal-{name}.status")).read().strip()
    except OSError:
        status = "not run"
    # the phases it finished, from its progress lines
    done, peak = [], None
    try:
        for line in open(os.path.join(out, f"cgal-{name}.log")):
            m = re.match(r"cgal_mesh3: (\S+) done in (\S+) s \(peak (\S+) MiB\)", line)
            if m and m.group(1) != "domain":
                done.append(f"{m.group(1)} {float(m.group(2)):.2f}")
                peak = float(m.group(3))
    except OSError:
        pass
    return dict(mesher="CGAL Mesh_3", failed=status, phases=", ".join(done) + (", unfinished" if done else ""),
                mem=peak)

rows = []
warnings = []
for name, size in cases:
    cg = load(os.path.join(out, f"cgal-{name}.json")) if run_cgal else None
    cg = cgal_row(cg) if cg else None
    group = []
    for t in threads:
        r = load(os.path.join(out, f"lm-{name}-t{t}.json"))
        group.append(labelmesh_row(r, os.path.join(out, f"lm-{name}-t{t}.time"), t) if r
                     else dict(mesher=f"labelmesh ({t} thr)", failed="failed", phases="", mem=None))
    if run_cgal:
        group.append(cg if cg else cgal_failed(name))
    for row in group:
        row["case"], row["size"] = name, size
        if cg and row is not cg and "failed" not in row:
            row["ratios"] = (ratio(row["mesh"], cg["mesh"]), ratio(row["total"], cg["total"]),
                             ratio(row["cpu"], cg["cpu"]), ratio(row["tets"], cg["tets"]))
            if row["voxels"] != {k: v for k, v in cg["voxels"].items() if k in row["voxels"]}:
                warnings.append(f"{name}: labelmesh and cgal_mesh3 read different voxel counts")
    rows += group

def table(title, head, cells):
    print(f"{title}\n")
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join("---" for _ in head) + "|")
    for row in rows:
        print("| " + " | ".join(str(c) for c in [row["case"], row["size"], row["mesher"]] + cells(row)) + " |")
    print()

def size_time(row):
    ratios = row.get("ratios", ("", "", "", ""))
    if "failed" in row:
        return [row["failed"]] + [""] * 6 + [fmt(row["mem"])] + [""] * 4
    return [fmt(row["tets"]), fmt(row["verts"]), fmt(row["h"]), fmt(row["mesh"]), fmt(row["total"]),
            fmt(row["cpu"]), fmt(row["mem"]), *ratios]

def quality(row):
    if "failed" in row:
        return [row["failed"]] + [""] * 6
    vol = f"{100 * row['vol'][0]:+.2f}% ({row['vol'][1]})" if row["vol"] else "-"
    mean = f"{100 * row['mean_vol']:.2f}%" if row["mean_vol"] is not None else "-"
    return [fmt(row["min_dih"]), fmt(row["p01_dih"]), fmt(row["min_lj"]), fmt(row["p01_lj"]),
            fmt(row["max_er"]), vol, mean]

case_head = ["case", "S", "mesher"]
table("Size, time (s) and memory", case_head + ["tets", "vertices", "h_eq", "mesh s", "wall s", "CPU s",
      "peak MiB", "lm/CGAL mesh s", "lm/CGAL wall s", "lm/CGAL CPU s", "lm/CGAL tets"], size_time)
table("Quality and volumes", case_head + ["min dihedral", "p01 dihedral", "min Liu-Joe", "p01 Liu-Joe",
      "max edge ratio", "max vol diff (label)", "mean abs vol diff"], quality)
table("Phases (wall s)", case_head + ["phases"], lambda row: [row["phases"] or "-"])
for w in sorted(set(warnings)):
    print(f"WARNING: {w}\n")
PY
} | tee "$out/results.md"
# The tet improvement: labelmesh's quality before and after it and the time of each step, beside
# CGAL's final quality and phase times.
python3 "$here/improvement_table.py" "$out" "$threads" "$run_cgal" "$case_list" | tee -a "$out/results.md"
