#!/usr/bin/env bash
# --parameters F.prm (deal.II ParameterHandler syntax) takes effect and flags override it; the
# shipped parameters/*.prm parse; a 2D label image (64x64x1, and a true 2D NIfTI) gives a
# conforming triangle mesh.
# Usage: bash parameters.sh PATH/TO/labelmesh PATH/TO/examples/data
set -euo pipefail
source "$(dirname "$0")/lib.bash"

W=$TMP/work
mkdir -p "$W"

# json_check NAME REPORT PYTHON: PYTHON sees r (the report); it calls fail(...) on a mismatch.
json_check() {
  local name=$1 file=$2 code=$3 out
  if [[ ! -s $file ]]; then
    fail "$name" "report $file was not written (last run: exit $RC, $(last_stderr))"
    return
  fi
  if out=$(lmpy - "$file" 2>&1 <<EOF
import sys
from lmtest import *
r = report(sys.argv[1])
$code
EOF
  ); then
    pass "$name"
  else
    fail "$name" "$out"
  fi
}

# run_ok NAME ARGS...: the run must succeed.
run_ok() {
  local name=$1
  shift
  run_lm "$W" "$@"
  if [[ $RC -eq 0 ]]; then
    pass "$name"
  else
    fail "$name" "exit $RC: $(last_stderr)"
  fi
}

# --- a parameter file takes effect, flags override it ----------------------------------------
cat >"$W/a.prm" <<EOF
# labelmesh test parameters
subsection Mesh
  set Size = 4
  set Threads = 1
  set Indicator smoothing passes = 2
  set Cell margin = 0.05
end
subsection Output
  set Report = $W/a.json
end
EOF
run_ok "mesh with a.prm" mesh "$BRODMANN" -o "$W/a.vtu" --quiet --parameters "$W/a.prm"
json_check "a.prm: Size = 4 gives leaf_level 2 / leaf_size 4, and the other entries apply" "$W/a.json" '
o, p = r["octree"], r["parameters"]
if (o["leaf_level"], o["leaf_size"]) != (2, 4) or p["size"] != 4:
    fail("octree %s, parameters.size %s" % (o, p["size"]))
if p["threads"] != 1 or p["indicator_smoothing_passes"] != 2 or abs(p["cell_margin"] - 0.05) > 1e-12:
    fail("parameters %s" % p)
'
rm -f "$W/a.json"
run_ok "mesh with a.prm and overriding flags" mesh "$BRODMANN" -o "$W/a8.vtu" --quiet \
  --size 8 --threads 2 --smoothing 0 --parameters "$W/a.prm" --report "$W/a8.json"
json_check "flags override a.prm: --size 8 gives leaf_level 3 / leaf_size 8" "$W/a8.json" '
o, p = r["octree"], r["parameters"]
if (o["leaf_level"], o["leaf_size"]) != (3, 8) or p["size"] != 8:
    fail("octree %s, parameters.size %s" % (o, p["size"]))
if p["threads"] != 2 or p["indicator_smoothing_passes"] != 0:
    fail("threads/smoothing not overridden: %s" % p)
if abs(p["cell_margin"] - 0.05) > 1e-12:
    fail("cell margin from the file lost: %s" % p)
'
if [[ -e $W/a.json ]]; then
  fail "--report overrides the file's Report" "a.json was written too"
else
  pass "--report overrides the file's Report"
fi

cat >"$W/b.prm" <<'EOF'
subsection Mesh
  set Labels = 1,2
end
subsection Mesh
  set Size = 8
end
subsection Output
  set Check conformity = false
end
EOF
run_ok "mesh with b.prm (Labels = 1,2)" mesh "$BRODMANN" -o "$W/b.vtu" --quiet \
  --parameters "$W/b.prm" --report "$W/b.json"
json_check "b.prm: only labels 1 and 2 meshed, no conformity check" "$W/b.json" '
if report_labels(r) != [1, 2]:
    fail("materials %s" % report_labels(r))
if "conformity" in r:
    fail("Check conformity = false, but the report has a conformity check")
'
run_ok "mesh with b.prm and --labels 3" mesh "$BRODMANN" -o "$W/b3.vtu" --quiet \
  --parameters "$W/b.prm" --labels 3 --report "$W/b3.json"
json_check "--labels 3 overrides the file's Labels" "$W/b3.json" '
if report_labels(r) != [3]:
    fail("materials %s" % report_labels(r))
'

# --- the hex improvement section --------------------------------------------------------------
cat >"$W/h.prm" <<'EOF2'
subsection Mesh
  set Elements = hex
  set Size = 8
  set One piece blocks = false
end
subsection Hex improvement
  set Optimization = false
  set Flow iterations = 2
  set Shortfall moves = false
end
EOF2
run_ok "mesh with h.prm (hex, no optimization)" mesh "$BRODMANN" -o "$W/h.vtu" --quiet \
  --parameters "$W/h.prm" --report "$W/h.json"
json_check "h.prm: hexes, pillowing and flow but no optimization step" "$W/h.json" '
steps = [s["step"] for s in r["hex_improvement"]["steps"]]
if r["mesh"]["cell_type"] != "hexahedron" or steps != ["input", "pillowing", "geometric flow"]:
    fail("cell type %s, steps %s" % (r["mesh"]["cell_type"], steps))
p = r["hex_improvement"]["parameters"]
if p["optimization"] or p["flow_iterations"] != 2 or p["shortfall_moves"]:
    fail("the report does not hold h.prm: %s" % p)
if r["parameters"]["one_piece_blocks"]:
    fail("the report does not hold h.prm: one_piece_blocks %s" % r["parameters"])
'
run_ok "mesh with h.prm and --hex-optimization true" mesh "$BRODMANN" -o "$W/h2.vtu" \
  --parameters "$W/h.prm" --hex-optimization true --hex-pillowing false --report "$W/h2.json"
# Without --quiet a long hex run shows its progress: each step's quality, each optimization round
# and local sweep.
if grep -q '^labelmesh:   geometric flow .* s  cells [0-9]*  scaled Jacobian min ' "$ERR" &&
  grep -q '^labelmesh:   optimization cycle 1, global round 1: worst scaled Jacobian ' "$ERR" &&
  grep -q '^labelmesh:   optimization cycle 1, local sweep 1: [0-9]* bad cells, ' "$ERR"; then
  pass "hex improvement progress: steps, global rounds, local sweeps"
else
  fail "hex improvement progress: steps, global rounds, local sweeps" "$(last_stderr)"
fi
json_check "flags override the Hex improvement section" "$W/h2.json" '
steps = [s["step"] for s in r["hex_improvement"]["steps"]]
if steps != ["input", "geometric flow", "optimization"]:
    fail("steps %s" % steps)
'

# --- the shipped parameter files parse ---------------------------------------------------------
PRM_DIR=$DATA/../../parameters
if [[ -f $PRM_DIR/default.prm ]]; then
  run_ok "parameters/default.prm parses (with --size 8)" mesh "$BRODMANN" -o "$W/d.vtu" --quiet \
    --parameters "$PRM_DIR/default.prm" --size 8 --report "$W/d.json"
  json_check "parameters/default.prm holds the defaults" "$W/d.json" '
p = r["parameters"]
want = {"mesh_background": False, "indicator_smoothing_passes": 1,
        "smoothed_interface_positions": False, "qef_truncation": 0.1, "cell_margin": 0.02,
        "min_relative_volume": 0.02, "one_piece_blocks": True}
bad = {k: p[k] for k in want if p[k] != want[k]}
if bad or "conformity" not in r:
    fail("differs from the defaults: %s" % bad)
'
else
  echo "SKIP: no parameters/default.prm next to the data"
fi
if [[ -f $PRM_DIR/brodmann.prm ]]; then
  # Its Report is relative to the working directory.
  run_ok "parameters/brodmann.prm parses (with --size 8)" mesh "$BRODMANN" -o "$W/br.vtu" --quiet \
    --parameters "$PRM_DIR/brodmann.prm" --size 8
  report_name=$(sed -n 's/^ *set Report *= *//p' "$PRM_DIR/brodmann.prm" | head -n 1)
  if [[ -n $report_name && -s $W/$report_name ]]; then
    pass "parameters/brodmann.prm's Report ($report_name) is written in the working directory"
  elif [[ -n $report_name ]]; then
    fail "parameters/brodmann.prm's Report is written" "$W/$report_name missing"
  fi
fi

# --- 2D ----------------------------------------------------------------------------------------
lmpy - "$W" <<'EOF'
import sys
from lmtest import *
d = sys.argv[1]
labels = disc_and_square(64)
write_uint8(d + '/slice.nii', (64, 64, 1), labels)  # a 3D image with one slice
write_uint8(d + '/flat.nii', (64, 64), labels)      # dim[0] = 2
EOF
check_2d='
if r["dimension"] != 2 or r["mesh"]["cell_type"] != "triangle" or r["mesh"]["cells"] <= 0:
    fail("dimension %s, cell_type %s, %s cells" % (r["dimension"], r["mesh"]["cell_type"], r["mesh"]["cells"]))
if r["image"]["size"] != [64, 64]:
    fail("image size %s" % r["image"]["size"])
if not r.get("conformity", {}).get("ok"):
    fail("conformity %s" % r.get("conformity"))
if report_labels(r) != [1, 2]:
    fail("materials %s" % report_labels(r))
if [i["materials"] for i in r["interfaces"]] != [[1, 2]]:
    fail("interfaces %s" % r["interfaces"])
for m in r["materials"]:
    if abs(m["relative_volume_difference"]) > 0.05:
        fail("label %d: area differs from the pixels by %.1f%%" % (m["label"], 100 * m["relative_volume_difference"]))
'
run_ok "2D: mesh slice.nii (64x64x1)" mesh "$W/slice.nii" -o "$W/slice.vtu" --quiet --report "$W/slice.json"
json_check "2D: slice.nii gives conforming triangles with both materials" "$W/slice.json" "$check_2d"
run_ok "2D: mesh flat.nii (dim[0] = 2)" mesh "$W/flat.nii" -o "$W/flat.vtu" --quiet --report "$W/flat.json"
json_check "2D: flat.nii gives conforming triangles with both materials" "$W/flat.json" "$check_2d"
if [[ -s $W/slice.vtu ]] && cmp -s "$W/slice.vtu" "$W/flat.vtu"; then
  pass "2D: 64x64x1 and 64x64 images give the same mesh"
else
  fail "2D: 64x64x1 and 64x64 images give the same mesh" "slice.vtu and flat.vtu differ"
fi
if [[ -s $W/slice.vtu ]] && out=$(lmpy - "$W/slice.vtu" "$W/slice.json" 2>&1 <<'EOF'
import sys
from lmtest import *
n_points, n_cells, a = parse_vtu(sys.argv[1])
r = report(sys.argv[2])
if n_cells != r['mesh']['cells'] or set(a['types']) != {5} or set(a['MaterialID']) != {1, 2}:
    fail('%d cells (report %d), types %s, MaterialID %s' % (n_cells, r['mesh']['cells'], set(a['types']), set(a['MaterialID'])))
EOF
); then
  pass "2D: slice.vtu holds VTK triangles with MaterialID 1 and 2"
else
  fail "2D: slice.vtu holds VTK triangles with MaterialID 1 and 2" "${out:-slice.vtu missing}"
fi

# 2D from a parameter file, into .msh, with interface polylines.
cat >"$W/tri.prm" <<EOF
subsection Mesh
  set Elements = tri
end
subsection Output
  set Report = $W/tri.json
  set Interfaces = $W/tri_if.obj
end
EOF
run_ok "2D: mesh slice.nii with tri.prm into .msh" mesh "$W/slice.nii" -o "$W/slice.msh" --quiet \
  --parameters "$W/tri.prm"
json_check "2D: tri.prm's report and .msh agree (triangles, physical tags 1 and 2)" "$W/tri.json" "
$check_2d
m = parse_msh41('$W/slice.msh')
if m['elements'].get(2, 0) != r['mesh']['cells'] or 4 in m['elements']:
    fail('.msh elements %s, report cells %d' % (m['elements'], r['mesh']['cells']))
tags = {t for (dim, tag), phys in m['entity_tags'].items() if dim == 2 for t in phys}
if tags != {1, 2}:
    fail('surface physical tags %s' % tags)
"
if [[ -s $W/tri_if_1_2.obj ]] && grep -q '^l ' "$W/tri_if_1_2.obj"; then
  pass "2D: Interfaces from the file writes tri_if_1_2.obj polylines"
else
  fail "2D: Interfaces from the file writes tri_if_1_2.obj polylines" "$(find "$W" -name "tri_if*" | tr "\n" " ")"
fi
run_lm "$W" mesh "$W/slice.nii" -o "$W/slice_tet.vtu" --quiet --elements tet
if [[ $RC -ne 0 && $RC -lt 128 && $(wc -l <"$ERR") -eq 1 ]] && grep -q '^labelmesh: error: ' "$ERR" &&
  [[ ! -e $W/slice_tet.vtu ]]; then
  pass "2D: --elements tet on a one-slice image is a clean error"
else
  fail "2D: --elements tet on a one-slice image is a clean error" "exit $RC: $(last_stderr)"
fi

if find "$W" -name '*.tmp*' | grep -q .; then
  fail "no temporary files left" "$(find "$W" -name '*.tmp*' | head -3 | tr '\n' ' ')"
else
  pass "no temporary files left"
fi

finish
