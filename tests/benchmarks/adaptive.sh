#!/usr/bin/env bash
# The adaptive octree on the bundled maps: tets, time, peak memory, quality after improvement,
# volume error and label pieces kept, one row per map (tests/benchmarks/README.md, "Adaptive
# octree"). Optional: --flatness T adds --interface-flatness T; --no-improve skips the
# improvement (sizes and volumes only).
#
#   tests/benchmarks/adaptive.sh BUILD/labelmesh OUT_DIR [--flatness T] [--no-improve]
set -euo pipefail
labelmesh=$(realpath "$1")
out=$2
shift 2
extra=()
while [[ $# -gt 0 ]]; do
  case $1 in
  --flatness) extra+=(--interface-flatness "$2"); shift 2 ;;
  --no-improve) extra+=(--no-improve); shift ;;
  *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
data=$(dirname "$(realpath "$0")")/../../examples/data
mkdir -p "$out"
for map in brodmann/brodmann.nii.gz mni152_pveseg/mni152_pveseg.nii.gz frogtissue/frogtissue.mhd; do
  name=$(dirname "$map")
  echo "== $name" >&2
  "$labelmesh" mesh "$data/$map" -o "$out/$name.vtu" --adaptive --report "$out/$name.json" \
    --threads 2 --quiet "${extra[@]}"
done
python3 - "$out" <<'PYEOF'
import json, sys
print('| map | tets | built per level | total s | peak MiB | min dih | p01 dih | min LJ | max vol diff | pieces kept |')
print('|---|---|---|---|---|---|---|---|---|---|')
for name in ['brodmann', 'mni152_pveseg', 'frogtissue']:
    r = json.load(open('%s/%s.json' % (sys.argv[1], name)))
    q = r['quality']['figures']
    big = [m for m in r['materials'] if m['voxels'] > 1000]
    worst = max(big, key=lambda m: abs(m['relative_volume_difference']))
    kept = sum(m.get('pieces_in_mesh', 0) for m in r['materials'])
    pieces = sum(m.get('pieces_in_image', 0) for m in r['materials'])
    print('| %s | %s | %s | %.1f | %d | %.2f | %.2f | %.3f | %+.2f%% (%d) | %d of %d |' % (
        name, format(r['mesh']['cells'], ','), r['octree'].get('cells_built_per_level'),
        r['total_seconds'], r['peak_memory_mib'], q['min_dihedral']['min'],
        q['min_dihedral']['p01'], q['liu_joe']['min'],
        100 * worst['relative_volume_difference'], worst['label'], kept, pieces))
PYEOF
