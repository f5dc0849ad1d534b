#!/usr/bin/env bash
# Time and peak memory of refusing hostile input (issue 19), not part of the test run:
#  1. a 4 KB NIfTI whose header claims 1200^3 int32 (6.9 GB): refused before allocating;
#  2. a valid 1.5 MB .nii.gz of 1024^3 uint8 (a 512^3 box of label 1): read, then refused by the
#     memory estimate at the voxel size, naming the size that fits; then meshed at that size.
# Usage: tests/benchmarks/hostile_input_limits.sh [build/labelmesh]
set -euo pipefail
LABELMESH=$(realpath "${1:-build/labelmesh}")
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
python3 - "$W" <<'PY'
import gzip, struct, sys
def header(n, datatype, bitpix):
    h = bytearray(352)
    struct.pack_into('<i', h, 0, 348)
    struct.pack_into('<8h', h, 40, 3, n, n, n, 1, 1, 1, 1)
    struct.pack_into('<hh', h, 70, datatype, bitpix)
    struct.pack_into('<8f', h, 76, *([1.0] * 8))
    struct.pack_into('<ff', h, 108, 352.0, 1.0)
    h[344:348] = b'n+1\0'
    return bytes(h)
d = sys.argv[1]
open(d + '/claim.nii', 'wb').write(header(1200, 8, 32) + bytes(3744))
n = 1024
with gzip.open(d + '/big1024.nii.gz', 'wb', compresslevel=9) as f:
    f.write(header(n, 2, 8))
    inside = bytearray(n * n)
    for j in range(256, 768):
        inside[j * n + 256:j * n + 768] = b'\1' * 512
    for k in range(n):
        f.write(inside if 256 <= k < 768 else bytes(n * n))
PY
run() {
  echo "\$ labelmesh $*"
  /usr/bin/time -f "  -> %e s, peak %M KiB, exit %x" "$LABELMESH" "$@" 2>&1 | sed 's/^/  /' || true
}
cd "$W"
run mesh claim.nii -o claim.vtu --quiet
run mesh big1024.nii.gz -o big.vtu --quiet
run mesh big1024.nii.gz -o big.vtu --quiet --size 4 --no-improve
