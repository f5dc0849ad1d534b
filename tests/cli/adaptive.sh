#!/usr/bin/env bash
# The adaptive octree from the command line: on the Brodmann atlas the mesh is conforming, keeps
# every piece of every label and reports its levels; a size field read from a .vtu refines where
# it asks; bad size fields fail with one line, and the size field file is never overwritten.
# Usage: bash adaptive.sh PATH/TO/labelmesh PATH/TO/examples/data
set -euo pipefail
source "$(dirname "$0")/lib.bash"

W=$TMP/work
mkdir -p "$W"

# --- Brodmann at the voxel size, adaptive ------------------------------------------------------
run_lm "$W" mesh "$BRODMANN" -o a.vtu --adaptive --no-improve --quiet --report a.json
if [[ $RC -ne 0 ]]; then
  fail "adaptive brodmann" "exit $RC: $(last_stderr)"
else
  check "adaptive brodmann: conforming, levels, volumes within 1%, every piece kept" \
    lmpy - "$W/a.json" <<'PYEOF'
import json, sys
from lmtest import fail
r = json.load(open(sys.argv[1]))
o = r['octree']
if not o.get('adaptive') or len(o['leaves_per_level']) < 3 or min(o['leaves_per_level']) <= 0:
    fail('octree %s' % o)
if not r['conformity']['ok'] or r['quality']['n_inverted'] != 0:
    fail('conformity %s' % r['conformity'])
for m in r['materials']:
    if m['voxels'] > 1000 and abs(m['relative_volume_difference']) > 0.01:
        fail('label %d: volume off by %.4f' % (m['label'], m['relative_volume_difference']))
    if m['pieces_in_mesh'] != m['pieces_in_image'] or m['pieces_in_image'] < 1:
        fail('label %d: %d of %d pieces' % (m['label'], m['pieces_in_mesh'], m['pieces_in_image']))
if len(r['materials']) != 41:
    fail('%d materials' % len(r['materials']))
PYEOF
fi

# --- Memory: the adaptive estimate counts the interfaces --------------------------------------
# Brodmann's adaptive mesh peaks at about 1 GB: refused on a 500 MB machine before any meshing.
export LABELMESH_MEMORY_LIMIT=500M
run_lm "$W" mesh "$BRODMANN" -o m.vtu --adaptive --quiet
expect_last_error "adaptive run that cannot fit" "adaptive meshing"
if [[ -e $W/m.vtu ]]; then fail "refused run left m.vtu"; else pass "refused run left no file"; fi
unset LABELMESH_MEMORY_LIMIT

# --- A size field from a .vtu ----------------------------------------------------------------
# One tetrahedron whose box holds the whole brain, asking for the finest leaves (2 mm) there.
cat >"$W/field.vtu" <<'VTUEOF'
<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian">
  <UnstructuredGrid>
    <Piece NumberOfPoints="4" NumberOfCells="1">
      <Points>
        <DataArray type="Float64" NumberOfComponents="3" format="ascii">
          -300 -300 -300  300 -300 -300  -300 300 -300  -300 -300 300
        </DataArray>
      </Points>
      <Cells>
        <DataArray type="Int32" Name="connectivity" format="ascii">0 1 2 3</DataArray>
        <DataArray type="Int32" Name="offsets" format="ascii">4</DataArray>
        <DataArray type="UInt8" Name="types" format="ascii">10</DataArray>
      </Cells>
      <CellData>
        <DataArray type="Float64" Name="target_size" format="ascii">2</DataArray>
        <DataArray type="Float64" Name="zero" format="ascii">0</DataArray>
      </CellData>
    </Piece>
  </UnstructuredGrid>
</VTKFile>
VTUEOF
cp "$W/field.vtu" "$W/field.copy"
run_lm "$W" mesh "$BRODMANN" -o plain.vtu --min-size 2 --no-improve --quiet --report plain.json
run_lm "$W" mesh "$BRODMANN" -o field.mesh.vtu --min-size 2 --size-field field.vtu:target_size \
  --no-improve --quiet --report field.json
if [[ $RC -ne 0 ]]; then
  fail "size field" "exit $RC: $(last_stderr)"
else
  check "size field: every leaf at the size it asks for, coarser leaves without it" \
    lmpy - "$W/plain.json" "$W/field.json" <<'PYEOF'
import json, sys
from lmtest import fail
plain, field = (json.load(open(f))['octree']['leaves_per_level'] for f in sys.argv[1:3])
if len(plain) < 2 or sum(plain[1:]) == 0:
    fail('without the field no coarse leaves: %s' % plain)
if sum(field[1:]) != 0:
    fail('with the field coarse leaves remain: %s' % field)
PYEOF
fi

run_lm "$W" mesh "$BRODMANN" -o x.vtu --size-field field.vtu:missing --quiet
expect_last_error "size field: a missing array is named with those the file has" "target_size"
run_lm "$W" mesh "$BRODMANN" -o x.vtu --size-field field.vtu:zero --quiet
expect_last_error "size field: a zero size" "positive"
run_lm "$W" mesh "$BRODMANN" -o x.vtu --size-field nofile.vtu:target_size --quiet
expect_last_error "size field: a missing file" "nofile\.vtu"
run_lm "$W" mesh "$BRODMANN" -o x.vtu --size-field field.vtu --quiet
expect_last_error "size field: no array name" "FILE:NAME"
run_lm "$W" mesh "$BRODMANN" -o field.vtu --size-field field.vtu:target_size --quiet
expect_last_error "size field: the output would overwrite it" "field\.vtu"
check "size field: the file is unchanged" cmp "$W/field.vtu" "$W/field.copy"

finish
