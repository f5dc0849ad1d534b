#!/usr/bin/env bash
# The report of a finer run (Brodmann atlas at --size 2): quality figures, every material of the
# image, finite volume differences, conformity, phase timings and memory; and determinism: the
# .msh written with --threads 1 and --threads 2 is byte-identical.
# Usage: bash report.sh PATH/TO/labelmesh PATH/TO/examples/data
set -euo pipefail
source "$(dirname "$0")/lib.bash"

W=$TMP/work
mkdir -p "$W"

run_lm "$W" mesh "$BRODMANN" -o "$W/t1.msh" --size 2 --threads 1 --report "$W/r1.json"
if [[ $RC -ne 0 || ! -s $W/r1.json ]]; then
  fail "mesh brodmann at --size 2 with --report" "exit $RC: $(last_stderr)"
  finish
  exit 1
fi
pass "mesh brodmann at --size 2 with --report"
if grep -q 'conformity: ok' "$OUT"; then
  pass "text summary on stdout says conformity ok"
else
  fail "text summary on stdout says conformity ok" "$(head -c 500 "$OUT")"
fi

# report_check NAME PYTHON: PYTHON sees r (the report) and image (labels of the image).
report_check() {
  local name=$1 code=$2 out
  if out=$(lmpy - "$W/r1.json" "$BRODMANN" 2>&1 <<EOF
import math, sys
from lmtest import *
r = report(sys.argv[1])
image = nifti_labels(sys.argv[2])
def finite(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
$code
EOF
  ); then
    pass "$name"
  else
    fail "$name" "$out"
  fi
}

report_check "report: header, parameters and octree" '
if r["labelmesh_report"] != 1 or r["dimension"] != 3:
    fail("labelmesh_report %s, dimension %s" % (r.get("labelmesh_report"), r.get("dimension")))
if r["image"]["size"] != [181, 217, 181]:
    fail("image size %s" % r["image"]["size"])
if r["parameters"]["size"] != 2 or r["parameters"]["threads"] != 1:
    fail("parameters %s" % r["parameters"])
if r["octree"]["leaf_size"] != 2 or r["octree"]["leaf_level"] != 1:
    fail("octree %s" % r["octree"])
if r["mesh"]["cell_type"] != "tetrahedron" or r["mesh"]["cells"] <= 0:
    fail("mesh %s" % r["mesh"])
'

report_check "quality: min dihedral, min Liu-Joe and min volume > 0, nothing inverted" '
q = r["quality"]
f = q["figures"]
for name in ("min_dihedral", "liu_joe", "volume"):
    if name not in f or not finite(f[name]["min"]) or not f[name]["min"] > 0:
        fail("quality figure %s: %s" % (name, f.get(name, {}).get("min")))
if q["n_inverted"] != 0:
    fail("%d inverted cells" % q["n_inverted"])
if q["n_cells"] != r["mesh"]["cells"] or f["volume"]["count"] != r["mesh"]["cells"]:
    fail("quality counts %d cells, the mesh has %d" % (q["n_cells"], r["mesh"]["cells"]))
if not f["min_dihedral"]["max"] < 180 or not f["liu_joe"]["max"] <= 1:
    fail("implausible maxima: dihedral %s, liu_joe %s" % (f["min_dihedral"]["max"], f["liu_joe"]["max"]))
'

report_check "materials: every label of the image but 0, finite volume differences" '
labels = [m["label"] for m in r["materials"]]
if sorted(labels) != sorted(image - {0}):
    fail("report materials %s, image labels but 0 %s" % (sorted(labels), sorted(image - {0})))
for m in r["materials"]:
    if not finite(m["relative_volume_difference"]):
        fail("label %d: relative_volume_difference %s" % (m["label"], m["relative_volume_difference"]))
    if not (m["cells"] > 0 and m["voxels"] > 0 and finite(m["volume"]) and m["volume"] > 0):
        fail("label %d: %s" % (m["label"], m))
if sum(m["cells"] for m in r["materials"]) != r["mesh"]["cells"]:
    fail("material cells do not add up to mesh.cells")
total = sum(m["volume"] for m in r["materials"])
if abs(total - r["mesh"]["total_volume"]) > 1e-6 * total:
    fail("material volumes add up to %g, total_volume %g" % (total, r["mesh"]["total_volume"]))
'

report_check "conformity.ok is true with no defects" '
c = r.get("conformity")
if not c or c["ok"] is not True:
    fail("conformity %s" % c)
for k in ("non_positive_cells", "facets_shared_by_more_than_two_cells", "open_facets",
          "interface_mismatches", "duplicate_vertices"):
    if c[k] != 0:
        fail("conformity %s = %s" % (k, c[k]))
'

report_check "phases: each has seconds, cpu_seconds (one thread: at most its seconds) and peak_memory_mib" '
phases = r["phases"]
if len(phases) < 3:
    fail("only %d phases" % len(phases))
for p in phases:
    if not p.get("name") or not finite(p.get("seconds")) or p["seconds"] < 0:
        fail("phase %s: seconds" % p)
    # getrusage counts in ticks of the kernel: allow a few of them.
    if not finite(p.get("cpu_seconds")) or not 0 <= p["cpu_seconds"] <= p["seconds"] + 0.02:
        fail("phase %s: cpu_seconds on one thread" % p)
    if not finite(p.get("peak_memory_mib")) or not p["peak_memory_mib"] > 0:
        fail("phase %s: peak_memory_mib" % p)
if not finite(r["total_seconds"]) or not finite(r["peak_memory_mib"]) or r["peak_memory_mib"] <= 0:
    fail("total_seconds %s, peak_memory_mib %s" % (r["total_seconds"], r["peak_memory_mib"]))
'

if [[ -s $W/r1.svg ]]; then
  pass "report's .svg written"
else
  fail "report's .svg written" "$W/r1.svg missing or empty"
fi

# Determinism: the thread count does not change the mesh.
run_lm "$W" mesh "$BRODMANN" -o "$W/t2.msh" --size 2 --threads 2 --quiet
if [[ $RC -ne 0 ]]; then
  fail "mesh brodmann at --size 2 with --threads 2" "exit $RC: $(last_stderr)"
elif cmp -s "$W/t1.msh" "$W/t2.msh"; then
  pass "--threads 1 and --threads 2 write byte-identical .msh files"
else
  fail "--threads 1 and --threads 2 write byte-identical .msh files" \
    "$(cmp "$W/t1.msh" "$W/t2.msh" 2>&1 | head -n 1); sizes $(stat -c %s "$W/t1.msh" "$W/t2.msh" | tr '\n' ' ')"
fi

finish
