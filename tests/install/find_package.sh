#!/usr/bin/env bash
# install.find_package: installs this build into a fresh prefix inside the build directory, checks
# the installed layout (headers, libraries, CLI, parameters, CMake package; no bundled maps; no
# path into the source or build tree in the package files), then configures, builds and runs the
# out-of-tree project consumer/ against it with find_package(labelmesh).
# Usage: bash find_package.sh CMAKE GENERATOR SOURCE_DIR BUILD_DIR WORK_DIR LABEL_MAP
#   CMAKE the cmake binary, GENERATOR the build's generator, WORK_DIR a scratch directory (emptied)
set -euo pipefail
if [[ $# -ne 6 ]]; then
  echo "usage: bash $0 CMAKE GENERATOR SOURCE_DIR BUILD_DIR WORK_DIR LABEL_MAP" >&2
  exit 2
fi
CMAKE=$1 GENERATOR=$2
SOURCE=$(realpath "$3") BUILD=$(realpath "$4") WORK=$5 MAP=$(realpath "$6")
HERE=$(cd "$(dirname "$0")" && pwd)
PREFIX=$WORK/prefix

# ccache: paths relative to the source tree, so other checkouts' compiles hit (as .ci/setup).
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$SOURCE} CCACHE_NOHASHDIR=${CCACHE_NOHASHDIR:-true}

FAILED=0
fail() {
  FAILED=$((FAILED + 1))
  echo "FAIL: $1"
}
elapsed() { echo "$(($(date +%s%N) / 1000000 - START_MS)) ms"; }

rm -rf "$WORK"
mkdir -p "$WORK"
START_MS=$(($(date +%s%N) / 1000000))

echo "== cmake --install $BUILD --prefix $PREFIX"
"$CMAKE" --install "$BUILD" --prefix "$PREFIX" > "$WORK/install.log"
echo "installed $(grep -c '^-- Installing' "$WORK/install.log") files ($(elapsed))"

for f in include/labelmesh/mesher/elements/simplex_builder.h \
  include/labelmesh/mesher/volume/phantoms.h include/labelmesh/mesher/volume/read_label_volume.h \
  include/labelmesh/mesher/dealii/to_dealii.h include/labelmesh/fem/poisson.h \
  lib/liblabelmesh_core.a lib/liblabelmesh_io.a lib/liblabelmesh_dealii.a lib/liblabelmesh_fem.a \
  bin/labelmesh share/labelmesh/parameters/default.prm \
  lib/cmake/labelmesh/labelmeshConfig.cmake lib/cmake/labelmesh/labelmeshConfigVersion.cmake \
  lib/cmake/labelmesh/labelmeshTargets.cmake lib/cmake/labelmesh/labelmeshDealII.cmake; do
  [[ -e $PREFIX/$f ]] || fail "not installed: $f"
done
"$PREFIX/bin/labelmesh" --help > /dev/null || fail "the installed bin/labelmesh --help failed"
n_prm=$(find "$PREFIX/share/labelmesh/parameters" -name '*.prm' | wc -l)
[[ $n_prm -eq $(find "$SOURCE/parameters" -maxdepth 1 -name '*.prm' | wc -l) ]] ||
  fail "share/labelmesh/parameters holds $n_prm .prm files, not all of parameters/"
big=$(find "$PREFIX" \( -name '*.nii*' -o -name '*.nrrd' -o -name '*.mha' -o -name '*.mrc' \
  -o -path '*/examples/*' -o -path '*/cli/*' \) -print | head -5)
[[ -z $big ]] || fail "installed what should not be: $big"
# The package files must not point back into the source or the build tree (the prefix is inside
# the build tree here, so a hard-coded prefix would show up as well).
if hits=$(grep -rlF -e "$SOURCE" -e "$BUILD" "$PREFIX/lib/cmake/labelmesh"); then
  fail "package files name the source or build tree: $hits"
  grep -rnF -e "$SOURCE" -e "$BUILD" "$PREFIX/lib/cmake/labelmesh" | cut -c1-300
fi
TARGETS=$PREFIX/lib/cmake/labelmesh/labelmeshTargets.cmake
for name in core io dealii fem; do
  grep -q "add_library(labelmesh::$name STATIC IMPORTED)" "$TARGETS" ||
    fail "labelmeshTargets.cmake does not define labelmesh::$name"
done

echo "== configure consumer/ against the prefix ($(elapsed))"
# CMAKE_FIND_USE_PACKAGE_REGISTRY off: only the prefix can provide labelmesh.
if ! "$CMAKE" -S "$HERE/consumer" -B "$WORK/consumer-build" -G "$GENERATOR" \
  -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$PREFIX" -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF \
  > "$WORK/configure.log" 2>&1; then
  cat "$WORK/configure.log"
  fail "configuring the consumer failed"
  exit 1
fi
CACHE=$WORK/consumer-build/CMakeCache.txt
grep -q "labelmesh_DIR:PATH=$PREFIX/lib/cmake/labelmesh" "$CACHE" ||
  fail "labelmesh was not found in the prefix: $(grep labelmesh_DIR "$CACHE")"

echo "== build consumer ($(elapsed))"
if ! "$CMAKE" --build "$WORK/consumer-build" -j 2 > "$WORK/build.log" 2>&1; then
  cat "$WORK/build.log"
  fail "building the consumer failed"
  exit 1
fi

echo "== run consumer ($(elapsed))"
"$WORK/consumer-build/consumer" "$MAP" || fail "the consumer failed (exit $?)"

echo "done in $(elapsed), $FAILED failure(s)"
[[ $FAILED -eq 0 ]]
