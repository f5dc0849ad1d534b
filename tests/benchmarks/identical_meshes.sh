#!/usr/bin/env bash
# Meshes the bundled maps (tets, hexes, a 2D slice as triangles and quads) with one labelmesh
# binary and writes the SHA-256 of every mesh file: run it with the binary before and after a
# change that must not change any mesh, then compare the two lists.
#
#   tests/benchmarks/identical_meshes.sh BUILD/labelmesh OUT_DIR      # writes OUT_DIR/sha256.txt
#   diff OLD_DIR/sha256.txt NEW_DIR/sha256.txt                          # empty: byte-identical
#
# About 6 minutes on 2 cores.
set -euo pipefail
labelmesh=$(realpath "$1")
out=$2
data=$(dirname "$(realpath "$0")")/../../examples/data
mkdir -p "$out"
cd "$out"
run() { # name, then the arguments of labelmesh mesh
  local name=$1
  shift
  echo "== $name" >&2
  "$labelmesh" mesh "$@" --quiet --threads 2
}
run brodmann-tet "$data/brodmann/brodmann.nii.gz" --size 4 -o brodmann-tet.vtu
run brodmann-tet-msh "$data/brodmann/brodmann.nii.gz" --size 6 -o brodmann-tet.msh
run frog-tet "$data/frogtissue/frogtissue.mhd" --size 6 -o frog-tet.vtu
run mni-tet "$data/mni152_pveseg/mni152_pveseg.nii.gz" --size 4 -o mni-tet.vtu
run brodmann-raw "$data/brodmann/brodmann.nii.gz" --size 4 --no-improve -o brodmann-raw.vtu
run brodmann-hex "$data/brodmann/brodmann.nii.gz" --size 6 --elements hex -o brodmann-hex.vtu
run mni-hex "$data/mni152_pveseg/mni152_pveseg.nii.gz" --size 6 --elements hex -o mni-hex.inp
run frog-hex "$data/frogtissue/frogtissue.mhd" --size 8 --elements hex -o frog-hex.mesh
# A 2D slice: the middle axial slice of Brodmann as a 2D MetaImage.
python3 - "$data/brodmann/brodmann.nii.gz" <<'PY'
import gzip, struct, sys
raw = gzip.open(sys.argv[1]).read()
dims = struct.unpack('<8h', raw[40:56])
nx, ny, nz = dims[1], dims[2], dims[3]
datatype, bitpix = struct.unpack('<hh', raw[70:74])
offset = int(struct.unpack('<f', raw[108:112])[0])
bpp = bitpix // 8
z = nz // 2
sl = raw[offset + z * nx * ny * bpp: offset + (z + 1) * nx * ny * bpp]
types = {1: 'MET_UCHAR', 2: 'MET_UCHAR', 4: 'MET_SHORT', 8: 'MET_INT', 256: 'MET_CHAR', 512: 'MET_USHORT'}
open('slice.raw', 'wb').write(sl)
open('slice.mhd', 'w').write(
    f"ObjectType = Image\nNDims = 2\nDimSize = {nx} {ny}\nElementSpacing = 1 1\n"
    f"ElementType = {types[datatype]}\nElementByteOrderMSB = False\nElementDataFile = slice.raw\n")
PY
run slice-tri slice.mhd --size 2 -o slice-tri.vtu
run slice-quad slice.mhd --size 2 --elements quad -o slice-quad.vtu
sha256sum ./*.vtu ./*.msh ./*.inp ./*.mesh | sort -k2 >sha256.txt
cat sha256.txt
