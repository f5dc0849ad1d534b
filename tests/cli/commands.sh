#!/usr/bin/env bash
# `labelmesh info` and `labelmesh check` end to end: info on the Brodmann atlas gives its 41
# labels and the voxel counts of examples/data/README.md; every mesh labelmesh writes (tet, hex,
# tri, quad in .vtu .msh .mesh .inp) passes check; truncated and corrupted files, inverted cells
# and unknown formats fail with exit 1 and exactly one "labelmesh: error:" line, never a crash.
# Usage: bash commands.sh PATH/TO/labelmesh PATH/TO/examples/data
set -euo pipefail
source "$(dirname "$0")/lib.bash"

W=$TMP/work
mkdir -p "$W"

# --- info ------------------------------------------------------------------------------------
run_lm "$W" info "$BRODMANN"
if [[ $RC -ne 0 ]]; then
  fail "info brodmann" "exit $RC: $(last_stderr)"
elif ! grep -q '^labels  *41 ' "$OUT"; then
  fail "info brodmann: 41 labels" "$(grep '^labels' "$OUT" || echo 'no labels line')"
elif ! grep -Eq '^ +19 +82758 ' "$OUT"; then
  fail "info brodmann: label 19 has 82758 voxels" "$(grep -E '^ +19 ' "$OUT" || echo 'no row')"
else
  pass "info brodmann: 41 labels, label 19 has 82758 voxels"
fi

run_lm "$W" info "$BRODMANN" --json
check "info --json brodmann: README counts, geometry, pieces" lmpy - "$OUT" <<'EOF'
import json, sys
from lmtest import fail
r = json.load(open(sys.argv[1]))
if r['labels'] != 41 or r['dimension'] != 3 or r['size'] != [181, 217, 181]:
    fail('labels %s, dimension %s, size %s' % (r['labels'], r['dimension'], r['size']))
counts = {m['label']: m['voxels'] for m in r['per_label']}
expected = {0: 5757018, 1: 3079, 19: 82758, 37: 81365, 48: 158164}
for label, n in expected.items():
    if counts.get(label) != n:
        fail('label %d: %s voxels, README says %d' % (label, counts.get(label), n))
if sum(counts.values()) != 181 * 217 * 181:
    fail('voxel counts do not add up')
for m in r['per_label']:
    if m['components'] < 1 or m['volume'] != m['voxels']:
        fail('label %d: %d components, volume %s' % (m['label'], m['components'], m['volume']))
    for (lo, hi), n in zip(m['box'], r['size']):
        if not 0 <= lo <= hi < n:
            fail('label %d: box %s outside the image' % (m['label'], m['box']))
if [len(row) for row in r['direction']] != [3, 3, 3] or len(r['extent']) != 3:
    fail('direction or extent malformed')
EOF

lmpy - "$W" <<'EOF'
import sys
from lmtest import *
d = sys.argv[1]
write_uint8(d + '/square2d.nii', (64, 64), disc_and_square())
# Two touching materials and a separate island of material 1 in a small box.
write_uint8(d + '/blobs.nii', (24, 24, 24),
            [1 if (x - 8) ** 2 + (y - 12) ** 2 + (z - 12) ** 2 < 36 or (x >= 21 and y >= 21 and z >= 21)
             else 2 if 12 <= x < 20 and 6 <= y < 18 else 0
             for z in range(24) for y in range(24) for x in range(24)])
EOF
run_lm "$W" info "$W/blobs.nii" --json
check "info --json: label 1 in two pieces, label 2 in one" lmpy - "$OUT" <<'EOF'
import json, sys
from lmtest import fail
r = json.load(open(sys.argv[1]))
pieces = {m['label']: m['components'] for m in r['per_label']}
if r['labels'] != 2 or pieces.get(1) != 2 or pieces.get(2) != 1:
    fail('labels %s, pieces %s' % (r['labels'], pieces))
EOF
run_lm "$W" info "$W/square2d.nii"
if [[ $RC -eq 0 ]] && grep -q '^dimension   2' "$OUT" && grep -q '^labels  *2 ' "$OUT"; then
  pass "info on a 2D image: dimension 2, 2 labels"
else
  fail "info on a 2D image" "exit $RC: $(head -c 600 "$OUT") $(last_stderr)"
fi
run_lm "$W" info "$W/missing.nii"
expect_last_error "info on a missing file" "missing.nii"
run_lm "$W" info "$BRODMANN" --bogus 1
expect_last_error "info with an unknown option" "unknown option"

# --- check every format and element type -----------------------------------------------------
made=()
# mesh_into IMAGE ELEMENTS EXT [OPTIONS...]: meshes IMAGE into $W/ELEMENTS.EXT, adding it to made.
mesh_into() {
  local image=$1 elements=$2 ext=$3
  shift 3
  run_lm "$W" mesh "$image" -o "$W/$elements.$ext" --elements "$elements" --quiet "$@"
  if [[ $RC -ne 0 ]]; then
    fail "mesh $(basename "$image") --elements $elements into .$ext" "exit $RC: $(last_stderr)"
  else
    made+=("$W/$elements.$ext")
  fi
}
for ext in vtu msh mesh inp; do
  mesh_into "$W/blobs.nii" tet "$ext"
  # Hex improvement takes seconds: the improved mesh once, raw ones for the other formats.
  if [[ $ext == msh ]]; then
    mesh_into "$W/blobs.nii" hex "$ext"
  else
    mesh_into "$W/blobs.nii" hex "$ext" --no-improve
  fi
  mesh_into "$W/square2d.nii" tri "$ext"
  mesh_into "$W/square2d.nii" quad "$ext"
done
for mesh in "${made[@]}"; do
  name=$(basename "$mesh")
  run_lm "$W" check "$mesh"
  if [[ $RC -ne 0 ]]; then
    fail "check $name" "exit $RC: $(last_stderr)"
  elif ! grep -q '^conformity  ok' "$OUT" || [[ -s $ERR ]]; then
    fail "check $name" "no 'conformity  ok' line, or stderr output: $(head -c 400 "$OUT")"
  else
    pass "check $name: exit 0, conforming"
  fi
  run_lm "$W" check "$mesh" --json
  if ! lmpy - "$OUT" "$name" >"$TMP/json.out" 2>&1 <<'EOF'; then
import json, sys
from lmtest import fail
r = json.load(open(sys.argv[1]))
kind = {'tet': 'tetrahedron', 'hex': 'hexahedron', 'tri': 'triangle', 'quad': 'quadrilateral'}
want = kind[sys.argv[2].split('.')[0]]
if not r['ok'] or r['problems'] or r['cell_type'] != want:
    fail('ok %s, problems %s, cell_type %s (expected %s)' % (r['ok'], r['problems'], r['cell_type'], want))
if sum(m['cells'] for m in r['materials']) != r['cells'] or sorted(m['label'] for m in r['materials']) != [1, 2]:
    fail('materials %s do not match %d cells' % (r['materials'], r['cells']))
if r['validity']['inverted_cells'] or r['validity']['zero_volume_cells']:
    fail('validity %s' % r['validity'])
EOF
    fail "check --json $name" "$(cat "$TMP/json.out")"
  else
    pass "check --json $name: ok, cell type, materials"
  fi
done

# --- broken files ----------------------------------------------------------------------------
B=$TMP/broken
mkdir -p "$B"
for ext in vtu msh mesh inp; do
  for elements in tet hex; do
    src=$W/$elements.$ext
    [[ -f $src ]] || continue
    head -c $(($(stat -c %s "$src") / 2)) "$src" >"$B/cut_$elements.$ext"
    run_lm "$B" check "$B/cut_$elements.$ext"
    expect_last_error "check truncated $elements.$ext" "cut_$elements.$ext"
  done
done
# A cell's vertex index beyond the vertex count, written into each format.
lmpy - "$W" "$B" <<'EOF'
import re, struct, sys
d, b = sys.argv[1], sys.argv[2]
s = open(d + '/tet.msh').read()
i = s.index('$Elements\n')
lines = s[i:].split('\n')
p = lines[3].split(); p[1] = '987654'; lines[3] = ' '.join(p)
open(b + '/index.msh', 'w').write(s[:i] + '\n'.join(lines))
s = open(d + '/tet.mesh').read().split('\n')
k = s.index('Tetrahedra')
p = s[k + 2].split(); p[0] = '987654'; s[k + 2] = ' '.join(p)
open(b + '/index.mesh', 'w').write('\n'.join(s))
s = open(d + '/hex.inp').read().split('\n')
k = next(i for i, l in enumerate(s) if l.startswith('*ELEMENT'))
p = s[k + 1].split(', '); p[2] = '987654'; s[k + 1] = ', '.join(p)
open(b + '/index.inp', 'w').write('\n'.join(s))
raw = bytearray(open(d + '/tet.vtu', 'rb').read())
base = raw.index(b'_', raw.index(b'<AppendedData')) + 1
offset = int(re.search(rb'Name="connectivity" format="appended" offset="(\d+)"', raw).group(1))
struct.pack_into('<i', raw, base + offset + 8 + 4 * 5, 987654)
open(b + '/index.vtu', 'wb').write(raw)
# Coordinates that are not numbers, and a vertex count larger than the file.
s = open(d + '/tri.mesh').read().split('\n')
k = s.index('Vertices')
p = s[k + 2].split(); p[0] = 'nan'; s[k + 2] = ' '.join(p)
open(b + '/nan.mesh', 'w').write('\n'.join(s))
s = open(d + '/quad.msh').read().replace('$Nodes\n1 ', '$Nodes\n1 99', 1)
open(b + '/count.msh', 'w').write(s)
# Inverted cells: two vertices of three tetrahedra swapped.
s = open(d + '/tet.mesh').read().split('\n')
k = s.index('Tetrahedra')
for j in range(3):
    p = s[k + 2 + j].split(); p[0], p[1] = p[1], p[0]; s[k + 2 + j] = ' '.join(p)
open(b + '/inverted.mesh', 'w').write('\n'.join(s))
open(b + '/mesh.stl', 'w').write('solid x\nendsolid x\n')
open(b + '/garbage.inp', 'wb').write(bytes(range(256)) * 4)
EOF
for f in index.msh index.mesh index.inp index.vtu; do
  run_lm "$B" check "$B/$f"
  expect_last_error "check $f (a cell index out of range)" "987654"
done
run_lm "$B" check "$B/nan.mesh"
expect_last_error "check nan.mesh (NaN coordinate)" "not a finite number"
run_lm "$B" check "$B/count.msh"
expect_last_error "check count.msh (node count larger than the file)" "nodes"
run_lm "$B" check "$B/inverted.mesh"
expect_last_error "check inverted.mesh" "inverted.mesh: 3 inverted cells"
run_lm "$B" check "$B/mesh.stl"
expect_last_error "check mesh.stl (unknown format)" "unknown mesh format"
run_lm "$B" check "$B/garbage.inp"
expect_last_error "check garbage.inp" "garbage.inp"
run_lm "$B" check "$B/missing.vtu"
expect_last_error "check a missing file" "missing.vtu"
run_lm "$B" check
expect_last_error "check without a file" "no mesh file"

finish
