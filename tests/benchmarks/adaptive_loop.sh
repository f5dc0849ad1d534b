#!/usr/bin/env bash
# The solution-adaptive remeshing loop on Kellogg's problem at the issue's size: a 64^3 quadrant
# image (extruded to z in [0, 2]), leaves of 8 voxels at cycle 0, P1, refined until the energy
# error is below that of the finest uniform mesh (1 voxel, about 2 M tets) or the DoF budget;
# the same image meshed uniformly at 8, 4, 2 and 1 voxels. Both published parameter sets
# (gamma = 0.1 and 0.5). Prints the tables examples/adaptive_poisson prints
# (tests/benchmarks/README.md, "Solution-adaptive remeshing loop").
#
#   tests/benchmarks/adaptive_loop.sh BUILD_DIR OUT_DIR [CYCLES]
set -euo pipefail
build=$(realpath "$1")
out=$2
cycles=${3:-16}
prm=$(dirname "$(realpath "$0")")/../../parameters/adaptive_poisson.prm
mkdir -p "$out"
cd "$out"
run() { # name gamma R sigma
  sed -e "s/set Gamma = .*/set Gamma = $2/" -e "s/set R     = .*/set R     = $3/" \
    -e "s/set Sigma = .*/set Sigma = $4/" -e "s/set Resolution = .*/set Resolution = 64/" \
    -e "s/set Length     = .*/set Length     = 2/" -e "s/set Cycles            = .*/set Cycles = $cycles/" \
    -e "s/set Maximum DoFs      = .*/set Maximum DoFs = 400000/" \
    -e "s/set Uniform sizes = .*/set Uniform sizes = 8, 4, 2, 1/" \
    -e "s/set Output            = .*/set Output = $1/" \
    -e "s/set Convergence table = .*/set Convergence table = $1.txt/" "$prm" >"$1.prm"
  echo "== $1" >&2
  /usr/bin/time -v "$build/examples/adaptive_poisson" "$1.prm" >"$1.log" 2>"$1.time"
  grep -E "Maximum resident|Elapsed" "$1.time" >>"$1.log"
  sed -n '/^Adaptive remeshing/,$p' "$1.log"
}
run kellogg_gamma01 0.1 161.4476387975881 -14.92256510455152
run kellogg_gamma05 0.5 5.8284271247461907 -2.3561944901923448
