#!/usr/bin/env bash
# Tet quality floors on maps the improvement was not tuned on (tests/benchmarks/README.md,
# "Tet quality on unseen maps"): the hard maps of hard_label_maps.cc (96^3) and the bundled maps,
# each at the voxel size and at 2 voxels with the defaults; one row per mesh with the floors
# (min dihedral >= 10, 1st percentile >= 25, min Liu-Joe >= 0.1), the improvement's time and,
# where a floor is missed, the report's count and reasons. MNI152 at the voxel size (65 M tets,
# 11 GB, 20 min) only with --full.
#
#   tests/benchmarks/unseen_maps.sh BUILD/labelmesh OUT_DIR [--full]
set -euo pipefail
labelmesh=$(realpath "$1")
out=$(mkdir -p "$2" && realpath "$2")
full=${3:-}
here=$(dirname "$(realpath "$0")")
data=$here/../../examples/data
c++ -O2 -std=c++17 "$here/hard_label_maps.cc" -o "$out/hard_label_maps"
"$out/hard_label_maps" 96 "$out" >&2
maps=("$out/voronoi400.nii" "$out/sheets.nii" "$out/islands.nii" "$out/junctions.nii"
  "$data/brodmann/brodmann.nii.gz" "$data/frogtissue/frogtissue.mhd"
  "$data/mni152_pveseg/mni152_pveseg.nii.gz")
for map in "${maps[@]}"; do
  name=$(basename "$map"); name=${name%%.*}
  for size in 1 2; do
    [[ $name == mni152_pveseg && $size == 1 && $full != --full ]] && continue
    echo "== $name at $size voxel(s)" >&2
    "$labelmesh" mesh "$map" -o "$out/$name-$size.vtu" --size "$size" \
      --report "$out/$name-$size.json" --quiet || echo "labelmesh failed on $name" >&2
  done
done
python3 - "$out" <<'PYEOF'
import glob, json, os, sys
print('| map | voxels per element | tets | min dih | p01 dih | min LJ | improvement s | misses |')
print('|---|---|---|---|---|---|---|---|')
for path in sorted(glob.glob(os.path.join(sys.argv[1], '*.json'))):
    r = json.load(open(path))
    name = os.path.basename(path)[:-5]
    q = r['quality']['figures']
    imp = r.get('improvement', {})
    misses = '; '.join('%s: %d (%s)' % (m['target'], m['elements'],
                       ', '.join('%s %d' % (k, v) for k, v in m['reasons'].items()))
                       for m in imp.get('misses', [])) or '-'
    print('| %s | %s | %d | %.2f | %.2f | %.3f | %.1f | %s |' % (
        name.rsplit('-', 1)[0], name.rsplit('-', 1)[1], r['mesh']['cells'],
        q['min_dihedral']['min'], q['min_dihedral']['p01'], q['liu_joe']['min'],
        imp.get('seconds', 0), misses))
PYEOF
