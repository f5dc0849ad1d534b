#!/usr/bin/env bash
# Anisotropic voxels against isotropic ones, adaptive with the defaults (tests/benchmarks/README.md,
# "Adaptive octree"): Brodmann at 1 x 1 x 1 mm, and the same atlas with every fifth slice kept
# (1 x 1 x 5 mm, as a clinical scan's slices); nested spheres (radii 0.25 and 0.4 of the box) at
# 128^3 and at 128 x 128 x 16 with 8:1 voxels. The derived maps are written here as NIfTI. One
# row each: tets, time, microseconds per tet (meshing, improvement, end to end), quality after
# improvement, volumes.
#
#   tests/benchmarks/anisotropic.sh BUILD/labelmesh OUT_DIR
set -euo pipefail
labelmesh=$(realpath "$1")
out=$2
data=$(dirname "$(realpath "$0")")/../../examples/data
mkdir -p "$out"
python3 - "$data/brodmann/brodmann.nii.gz" "$out/brodmann_5mm.nii" <<'PYEOF'
import gzip, struct, sys
b = gzip.open(sys.argv[1]).read()
header = bytearray(b[:352])
dims = struct.unpack('<8h', b[40:56])
assert struct.unpack('<hh', b[70:74]) == (2, 8), 'expects uint8 labels'
nx, ny, nz = dims[1:4]
offset = int(struct.unpack('<f', b[108:112])[0])
keep = list(range(2, nz, 5))  # every fifth slice
slab = nx * ny
voxels = b''.join(b[offset + k * slab: offset + (k + 1) * slab] for k in keep)
struct.pack_into('<h', header, 46, len(keep))
pixdim = list(struct.unpack('<8f', b[76:108]))
pixdim[3] *= 5
struct.pack_into('<8f', header, 76, *pixdim)
srow = list(struct.unpack('<12f', b[280:328]))
for row in range(3):  # the k column scaled, the origin moved to the first kept slice
    srow[4 * row + 3] += srow[4 * row + 2] * keep[0]
    srow[4 * row + 2] *= 5
struct.pack_into('<12f', header, 280, *srow)
open(sys.argv[2], 'wb').write(bytes(header) + voxels)
PYEOF
python3 - "$out" <<'PYEOF'
import struct, sys
def write(path, n, spacing):  # nested spheres: 2 inside r 0.25, 1 inside r 0.4 (of the box), 0
    header = bytearray(352)
    struct.pack_into('<i', header, 0, 348)
    struct.pack_into('<8h', header, 40, 3, n[0], n[1], n[2], 1, 1, 1, 1)
    struct.pack_into('<hh', header, 70, 2, 8)
    struct.pack_into('<8f', header, 76, 1, spacing[0], spacing[1], spacing[2], 0, 0, 0, 0)
    struct.pack_into('<f', header, 108, 352)
    struct.pack_into('<f', header, 112, 1)
    struct.pack_into('<hh', header, 252, 0, 1)
    srow = [spacing[0], 0, 0, 0, 0, spacing[1], 0, 0, 0, 0, spacing[2], 0]
    struct.pack_into('<12f', header, 280, *srow)
    header[344:348] = b'n+1\0'
    extent = [n[d] * spacing[d] for d in range(3)]
    voxels = bytearray(n[0] * n[1] * n[2])
    i = 0
    for k in range(n[2]):
        z = ((k + 0.5) * spacing[2] - extent[2] / 2) / extent[0]
        for j in range(n[1]):
            y = ((j + 0.5) * spacing[1] - extent[1] / 2) / extent[0]
            for x_index in range(n[0]):
                x = ((x_index + 0.5) * spacing[0] - extent[0] / 2) / extent[0]
                r2 = x * x + y * y + z * z
                voxels[i] = 2 if r2 < 0.0625 else 1 if r2 < 0.16 else 0
                i += 1
    open(path, 'wb').write(bytes(header) + bytes(voxels))
write(sys.argv[1] + '/spheres_iso.nii', (128, 128, 128), (1, 1, 1))
write(sys.argv[1] + '/spheres_8to1.nii', (128, 128, 16), (1, 1, 8))
PYEOF
for name in brodmann brodmann_5mm spheres_iso spheres_8to1; do
  input=$data/brodmann/brodmann.nii.gz
  [[ $name == brodmann ]] || input=$out/$name.nii
  echo "== $name" >&2
  "$labelmesh" mesh "$input" -o "$out/$name.vtu" --adaptive --report "$out/$name.json" \
    --threads 2 --quiet
done
python3 - "$out" <<'PYEOF'
import json, sys
print('| map | voxels (mm) | tets | meshing s | improvement s | total s | us/tet meshing | us/tet improvement | us/tet total | min dih | p01 dih | min LJ | max vol diff |')
print('|---|---|---|---|---|---|---|---|---|---|---|---|---|')
for name in ['brodmann', 'brodmann_5mm', 'spheres_iso', 'spheres_8to1']:
    r = json.load(open('%s/%s.json' % (sys.argv[1], name)))
    tets = r['mesh']['cells']
    improvement = sum(p['seconds'] for p in r['phases'] if p['name'].startswith('improvement'))
    meshing = sum(p['seconds'] for p in r['phases']
                  if p['name'] in ('octree', 'octree dual', 'hermite data', 'minimizers', 'elements',
                                   'volume matching'))
    q = r['quality']['figures']
    big = [m for m in r['materials'] if m['voxels'] > 1000]
    worst = max(big, key=lambda m: abs(m['relative_volume_difference']))
    print('| %s | %s | %s | %.1f | %.1f | %.1f | %.2f | %.2f | %.2f | %.2f | %.2f | %.3f | %+.2f%% (%d) |' % (
        name, ' x '.join('%g' % s for s in r['image']['spacing']), format(tets, ','), meshing,
        improvement, r['total_seconds'], 1e6 * meshing / tets, 1e6 * improvement / tets,
        1e6 * r['total_seconds'] / tets, q['min_dihedral']['min'], q['min_dihedral']['p01'],
        q['liu_joe']['min'], 100 * worst['relative_volume_difference'], worst['label']))
PYEOF
