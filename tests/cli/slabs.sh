#!/usr/bin/env bash
# Improvement in slabs (--slabs, the serial run of what meshing per MPI rank makes): the same
# bytes on 1 and 2 threads, a mesh of its own (not the whole-mesh improvement's), the quality
# floors met, and one report of the whole mesh; --slabs refused where it does not apply.
# Usage: bash slabs.sh PATH/TO/labelmesh PATH/TO/examples/data
set -euo pipefail
source "$(dirname "$0")/lib.bash"

W=$TMP/work
mkdir -p "$W"
ok=1
for threads in 1 2; do
  run_lm "$W" mesh "$BRODMANN" -o "$W/s$threads.vtu" --size 3 --slabs 2 --threads "$threads" \
    --quiet --report "$W/s$threads.json"
  if [[ $RC -ne 0 ]]; then
    fail "brodmann --size 3 --slabs 2 on $threads threads" "exit $RC: $(last_stderr)"
    ok=0
  fi
done
run_lm "$W" mesh "$BRODMANN" -o "$W/whole.vtu" --size 3 --quiet
[[ $RC -eq 0 ]] || { fail "brodmann --size 3" "exit $RC: $(last_stderr)"; ok=0; }
if [[ $ok -eq 1 ]]; then
  check "--slabs 2: the same mesh on 1 and 2 threads" cmp "$W/s1.vtu" "$W/s2.vtu"
  if cmp -s "$W/s1.vtu" "$W/whole.vtu"; then
    fail "--slabs 2 gives its own mesh" "the same bytes as the whole-mesh improvement"
  else
    pass "--slabs 2 gives its own mesh"
  fi
  check "--slabs 2: one report of the whole mesh, the floors met" lmpy - "$W/s1.json" <<'PY'
import sys
from lmtest import *
r = report(sys.argv[1])
i = r["improvement"]
if i["parameters"]["slabs"] != 2:
    fail("improvement parameters: slabs %r" % i["parameters"]["slabs"])
names = [s["name"] for s in i["steps"]]
for part in ("slab 1: ", "slab 2: ", "band 1: "):
    if not any(n.startswith(part) for n in names):
        fail("no step of %r in %r" % (part, names))
cells = r["mesh"]["cells"]
if i["after"]["cells"] != cells:
    fail("after: %r cells, the mesh has %r" % (i["after"]["cells"], cells))
worst = r["quality"]["figures"]["min_dihedral"]["min"]
if abs(i["after"]["min_dihedral"] - worst) > 1e-3:
    fail("after: min dihedral %r, the mesh's %r" % (i["after"]["min_dihedral"], worst))
if worst < 10 or r["quality"]["figures"]["min_dihedral"]["p01"] < 25:
    fail("quality floors missed: %r" % r["quality"]["figures"]["min_dihedral"])
if i["targets_met"] != (len(i["misses"]) == 0):
    fail("targets_met %r with %d misses" % (i["targets_met"], len(i["misses"])))
PY
fi

run_lm "$W" mesh "$BRODMANN" -o "$W/h.vtu" --size 3 --elements hex --slabs 2
expect_last_error "--slabs with --elements hex" "tetrahedra"
[[ ! -e $W/h.vtu ]] || fail "--slabs with hex writes no file" "$W/h.vtu exists"
run_lm "$W" mesh "$BRODMANN" -o "$W/a.vtu" --size 3 --adaptive --slabs 2 --quiet
expect_last_error "--slabs with --adaptive" "uniform leaves"
run_lm "$W" mesh "$BRODMANN" -o "$W/m.vtu" --size 3 --slabs 1000 --quiet
expect_last_error "--slabs more than the layers" "slabs"
finish
