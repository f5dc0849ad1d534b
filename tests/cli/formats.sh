#!/usr/bin/env bash
# Every output format end to end on the Brodmann atlas at --size 4: .vtu .msh .mesh .inp agree
# with the report (cell and vertex counts, material labels), gmsh reads the .msh and .mesh back
# (when installed), --interfaces writes valid binary STL files, --report writes its .svg.
# Usage: bash formats.sh PATH/TO/labelmesh PATH/TO/examples/data
set -euo pipefail
source "$(dirname "$0")/lib.bash"

W=$TMP/work
mkdir -p "$W/if"

for ext in vtu msh mesh inp; do
  extra=()
  [[ $ext == vtu ]] && extra=(--interfaces "$W/if/P.stl")
  run_lm "$W" mesh "$BRODMANN" -o "$W/b.$ext" --size 4 --quiet --report "$W/r_$ext.json" "${extra[@]}"
  if [[ $RC -ne 0 ]]; then
    fail "mesh brodmann into .$ext" "exit $RC: $(last_stderr)"
  elif [[ ! -s $W/b.$ext || ! -s $W/r_$ext.json ]]; then
    fail "mesh brodmann into .$ext" "b.$ext or its report is missing or empty"
  else
    pass "mesh brodmann into .$ext (file and report non-empty)"
  fi
done

# check_format NAME EXT PYTHON: runs PYTHON with r (the report of that run), labels (its material
# labels), path (the mesh file); PYTHON calls fail(...) on a mismatch.
check_format() {
  local name=$1 ext=$2 code=$3
  if [[ ! -s $W/b.$ext ]]; then
    fail "$name" "b.$ext was not written"
    return
  fi
  local out
  if out=$(lmpy - "$W/b.$ext" "$W/r_$ext.json" "$BRODMANN" 2>&1 <<EOF
import sys
from lmtest import *
path, r = sys.argv[1], report(sys.argv[2])
labels = set(report_labels(r))
cells, vertices = r['mesh']['cells'], r['mesh']['vertices']
$code
EOF
  ); then
    pass "$name"
  else
    fail "$name" "$out"
  fi
}

check_format "report: materials are the image's labels but 0" vtu '
image = nifti_labels(sys.argv[3]) - {0}
if labels != image:
    fail("report labels %s, image labels %s" % (sorted(labels), sorted(image)))
if r["mesh"]["cell_type"] != "tetrahedron" or cells <= 0:
    fail("cell_type %s, %d cells" % (r["mesh"]["cell_type"], cells))
if sum(m["cells"] for m in r["materials"]) != cells:
    fail("material cells do not add up to mesh.cells")
'

check_format ".msh: tets, nodes and physical tags match the report" msh '
m = parse_msh41(path)
if m["elements"].get(4, 0) != cells:
    fail("%d tetrahedra in the .msh, report mesh.cells %d" % (m["elements"].get(4, 0), cells))
if m["nodes"] != vertices:
    fail("%d nodes, report says %d vertices" % (m["nodes"], vertices))
if m["elements"].get(2, 0) != r["mesh"]["boundary_facets"]:
    fail("%d triangles, report says %d boundary facets" % (m["elements"].get(2, 0), r["mesh"]["boundary_facets"]))
tags = set()
for (dim, tag), phys in m["entity_tags"].items():
    if dim == 3:
        if (dim, tag) in m["element_entities"] and len(phys) != 1:
            fail("volume entity %d has physical tags %s (want exactly one)" % (tag, phys))
        tags.update(phys)
if tags != labels:
    fail("volume physical tags %s, report labels %s" % (sorted(tags), sorted(labels)))
'

check_format ".mesh (Medit): tetrahedra, vertices and refs match the report" mesh '
m = parse_medit(path)
n, refs = m.get("Tetrahedra", (0, set()))
if n != cells:
    fail("%d tetrahedra, report mesh.cells %d" % (n, cells))
if m["Vertices"][0] != vertices:
    fail("%d vertices, report says %d" % (m["Vertices"][0], vertices))
if refs != labels:
    fail("tetrahedron refs %s, report labels %s" % (sorted(refs), sorted(labels)))
if m.get("Triangles", (0,))[0] != r["mesh"]["boundary_facets"]:
    fail("%d boundary triangles, report says %d" % (m.get("Triangles", (0,))[0], r["mesh"]["boundary_facets"]))
'

check_format ".inp (Abaqus): elements, nodes and element sets match the report" inp '
nodes, elsets, types = parse_inp(path)
if sum(elsets.values()) != cells:
    fail("%d elements, report mesh.cells %d" % (sum(elsets.values()), cells))
if nodes != vertices:
    fail("%d nodes, report says %d vertices" % (nodes, vertices))
if types != {"C3D4"}:
    fail("element types %s" % types)
want = {"MAT_%d" % l for l in labels}
if set(elsets) != want:
    fail("element sets %s, want %s" % (sorted(elsets), sorted(want)))
'

check_format ".vtu: points, tetrahedra and MaterialID match the report" vtu '
n_points, n_cells, a = parse_vtu(path)
if n_cells != cells or n_points != vertices:
    fail("%d points / %d cells, report %d / %d" % (n_points, n_cells, vertices, cells))
if set(a["types"]) != {10} or len(a["types"]) != cells:
    fail("cell types %s" % set(a["types"]))
if len(a["connectivity"]) != 4 * cells or a["offsets"][-1] != 4 * cells:
    fail("connectivity is not 4 per cell")
if max(a["connectivity"]) >= n_points or min(a["connectivity"]) < 0:
    fail("connectivity index out of range")
if set(a["MaterialID"]) != labels:
    fail("MaterialID values %s, report labels %s" % (sorted(set(a["MaterialID"])), sorted(labels)))
'

# The four runs made the same mesh.
if lmpy - "$W" <<'EOF'; then
import sys
from lmtest import report
d = sys.argv[1]
counts = {ext: (report('%s/r_%s.json' % (d, ext))['mesh']['cells'],
                report('%s/r_%s.json' % (d, ext))['mesh']['vertices']) for ext in ('vtu', 'msh', 'mesh', 'inp')}
if len(set(counts.values())) != 1:
    print(counts)
    sys.exit(1)
EOF
  pass "all formats hold the same mesh"
else
  fail "all formats hold the same mesh" "cell/vertex counts differ between the runs"
fi

# gmsh reads the files back.
if command -v gmsh >/dev/null; then
  for ext in msh mesh; do
    name="gmsh reads b.$ext and finds as many tetrahedra as the report"
    if [[ ! -s $W/b.$ext ]]; then
      fail "$name" "b.$ext missing"
      continue
    fi
    rc=0
    (cd "$W" && gmsh "b.$ext" -0 -o "g_$ext.msh" -format msh22) >"$W/gmsh_$ext.log" 2>&1 || rc=$?
    if [[ $rc -ne 0 ]] || grep -q '^Error' "$W/gmsh_$ext.log"; then
      fail "$name" "gmsh exit $rc: $(grep -m3 '^Error' "$W/gmsh_$ext.log" || tail -n 3 "$W/gmsh_$ext.log")"
      continue
    fi
    if out=$(lmpy - "$W/g_$ext.msh" "$W/r_$ext.json" 2>&1 <<'EOF'
import sys
from lmtest import parse_msh22_counts, report
n = parse_msh22_counts(sys.argv[1]).get(4, 0)
want = report(sys.argv[2])['mesh']['cells']
if n != want:
    print('gmsh wrote %d tetrahedra, report mesh.cells %d' % (n, want))
    sys.exit(1)
EOF
    ); then
      pass "$name"
    else
      fail "$name" "$out"
    fi
  done
else
  echo "SKIP: gmsh is not on PATH"
fi

# --interfaces P.stl: one valid binary STL per material pair of the report.
if out=$(lmpy - "$W/if" "$W/r_vtu.json" 2>&1 <<'EOF'
import os, re, sys
from lmtest import *
d, r = sys.argv[1], report(sys.argv[2])
labels = set(report_labels(r))
files = sorted(os.listdir(d))
pairs = set()
total = 0
for f in files:
    m = re.fullmatch(r'P_(-?\d+)_(-?\d+)\.stl', f)
    if not m:
        fail('unexpected file %s' % f)
    a, b = int(m.group(1)), int(m.group(2))
    if not a < b or a not in labels or b not in labels:
        fail('%s: pair (%d, %d) is not two materials of the report in order' % (f, a, b))
    total += check_binary_stl(os.path.join(d, f))
    pairs.add((a, b))
want = {tuple(i['materials']) for i in r['interfaces']}
if not pairs:
    fail('no interface files written')
if pairs != want:
    fail('interface files for %s, report interfaces %s' % (sorted(pairs - want), sorted(want - pairs)))
if total != r['mesh']['interface_facets']:
    fail('%d triangles in the STL files, report interface_facets %d' % (total, r['mesh']['interface_facets']))
print('%d interface files' % len(files))
EOF
); then
  pass "--interfaces: $out, valid binary STL, pairs and triangles match the report"
else
  fail "--interfaces writes P_A_B.stl files" "$out"
fi

# A FreeSurfer .mgz (read by labelmesh itself): int32 labels 2, 3, 17 in the conformed (LIA)
# orientation with c_ras (10, -20, 5). The label-3 ball is centred at voxel (12, 11, 13), which
# the vox2ras puts at RAS (10, -19, 6), LPS (-10, 19, 6): the mesh must be centred there.
lmpy - "$W/aseg.mgz" <<'EOF'
import gzip, struct, sys
n = 24
hdr = struct.pack('>7ih', 1, n, n, n, 1, 1, 0, 1)  # version, dims, MRI_INT, dof, goodRASflag
hdr += struct.pack('>15f', 1, 1, 1, -1, 0, 0, 0, 0, -1, 0, 1, 0, 10, -20, 5)  # sizes, Mdc, c_ras
hdr += bytes(284 - len(hdr))
vals = []
for k in range(n):
    for j in range(n):
        for i in range(n):
            r2 = (i - 12) ** 2 + (j - 11) ** 2 + (k - 13) ** 2
            h2 = (i - 15) ** 2 + (j - 12) ** 2 + (k - 12) ** 2
            vals.append(17 if h2 < 9 else 2 if r2 < 36 else 3 if r2 < 81 else 0)
with gzip.open(sys.argv[1], 'wb') as f:
    f.write(hdr + struct.pack('>%di' % len(vals), *vals))
EOF
run_lm "$W" mesh aseg.mgz -o aseg.vtu --quiet
if [[ $RC -ne 0 ]]; then
  fail "mesh a FreeSurfer .mgz" "exit $RC: $(last_stderr)"
elif out=$(lmpy - "$W/aseg.vtu" 2>&1 <<'EOF'
import sys
from lmtest import *
n_points, n_cells, a = parse_vtu(sys.argv[1])
if set(a['MaterialID']) != {2, 3, 17}:
    fail('MaterialID values %s, want [2, 3, 17]' % sorted(set(a['MaterialID'])))
p = a['Points']
for axis, want in enumerate((-10, 19, 6)):
    c = p[axis::3]
    mid = (min(c) + max(c)) / 2
    if abs(mid - want) > 0.6:
        fail('mesh centred at %.2f on axis %d, want %g (LPS of the vox2ras)' % (mid, axis, want))
print('%d tetrahedra' % n_cells)
EOF
); then
  pass "mesh a FreeSurfer .mgz: $out, labels 2 3 17, centred where its vox2ras puts it (LPS)"
else
  fail "mesh a FreeSurfer .mgz" "$out"
fi

# Voxels ITK 5.2 refuses (issue 19): a 64^3 map of the unit cube and a micro-CT-like map at
# 0.01 mm, with sform and qform as image tools write them. Each meshes, and the meshed volume of
# the ball is its voxel count times the voxel volume (within 0.5%, as every other map).
for case in "unit_cube 64 0.015625" "micro_ct 48 0.01"; do
  read -r name n h <<<"$case"
  lmpy - "$W/$name.nii.gz" "$n" "$h" >/dev/null <<'EOF'
import gzip, struct, sys
path, n, h = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
hd = bytearray(352)
struct.pack_into('<i', hd, 0, 348)
struct.pack_into('<8h', hd, 40, 3, n, n, n, 1, 1, 1, 1)
struct.pack_into('<hh', hd, 70, 2, 8)
struct.pack_into('<8f', hd, 76, 1.0, h, h, h, 1, 1, 1, 1)
struct.pack_into('<ff', hd, 108, 352.0, 1.0)
struct.pack_into('<hh', hd, 252, 1, 1)                              # qform and sform codes
struct.pack_into('<6f', hd, 256, 0, 0, 0, h / 2, h / 2, h / 2)      # identity quaternion, offset
struct.pack_into('<12f', hd, 280, h, 0, 0, h / 2, 0, h, 0, h / 2, 0, 0, h, h / 2)
hd[344:348] = b'n+1\0'
r = n * 0.3
vals = bytes(1 if (i - n / 2 + 0.5) ** 2 + (j - n / 2 + 0.5) ** 2 + (k - n / 2 + 0.5) ** 2 < r * r
             else 0 for k in range(n) for j in range(n) for i in range(n))
with gzip.open(path, 'wb') as f:
    f.write(bytes(hd) + vals)
EOF
  run_lm "$W" mesh "$name.nii.gz" -o "$name.vtu" --quiet --report "$name.json"
  if [[ $RC -ne 0 ]]; then
    fail "mesh $name (${h} voxels)" "exit $RC: $(last_stderr)"
  elif out=$(lmpy - "$W/$name.json" "$h" 2>&1 <<'EOF'
import sys
from lmtest import *
r, h = report(sys.argv[1]), float(sys.argv[2])
if abs(r['image']['spacing'][0] - h) > 1e-6 * h:
    fail('spacing %r, want %g' % (r['image']['spacing'], h))
m = [m for m in r['materials'] if m['label'] == 1][0]
want = m['voxel_volume']
if abs(m['volume'] - want) > 5e-3 * want:
    fail('ball volume %g, voxels give %g' % (m['volume'], want))
print('%d cells, ball %.4g of %.4g' % (r['mesh']['cells'], m['volume'], want))
EOF
  ); then
    pass "mesh $name (${h} voxels): $out"
  else
    fail "mesh $name (${h} voxels)" "$out"
  fi
done

# --report R.json also writes R.svg.
for ext in vtu msh mesh inp; do
  svg=$W/r_$ext.svg
  if [[ -s $svg ]] && grep -q '<svg' "$svg" && grep -q '</svg>' "$svg"; then
    pass "report r_$ext.json has its r_$ext.svg"
  else
    fail "report r_$ext.json has its r_$ext.svg" "missing, empty or not SVG"
  fi
done

if find "$W" -name '*.tmp*' | grep -q .; then
  fail "no temporary files left" "$(find "$W" -name '*.tmp*' | head -3 | tr '\n' ' ')"
else
  pass "no temporary files left"
fi

finish
