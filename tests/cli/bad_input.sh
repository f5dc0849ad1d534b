#!/usr/bin/env bash
# Bad input end to end: every failure must exit non-zero with exactly one line
# "labelmesh: error: ..." on stderr (with --quiet; without it, progress lines may precede the
# error, which must be the last and only error line), never crash, and leave no output file and no
# temporary file behind. A successful run must leave no temporary file either.
# Usage: bash bad_input.sh PATH/TO/labelmesh PATH/TO/examples/data
set -euo pipefail
source "$(dirname "$0")/lib.bash"

IN=$TMP/in
mkdir -p "$IN"

# --- generated inputs ------------------------------------------------------------------------
lmpy - "$IN" <<'EOF'
import random, struct, sys
from lmtest import *
d = sys.argv[1]
rng = random.Random(1234)
open(d + '/garbage.nii', 'wb').write(bytes(rng.randrange(256) for _ in range(4096)))
# Non-integer floats: not a label map.
write_float32(d + '/float.nii', (8, 8, 8), [0.5 + (i % 3) for i in range(512)])
# Integer-valued floats but one NaN voxel: still not a label map.
write_float32(d + '/float_nan.nii', (8, 8, 8), [1.0] * 100 + [float('nan')] + [1.0] * 411)
# RGB24 pixels.
write_nifti(d + '/rgb.nii', (8, 8, 8), 128, 24, bytes((i * 37) % 256 for i in range(3 * 512)))
# Only background.
write_uint8(d + '/zeros.nii', (16, 16, 16), [0] * 16 ** 3)
# One voxel, and an 8x8x1 slab (a 2D image for labelmesh).
write_uint8(d + '/one_voxel.nii', (1, 1, 1), [1])
write_uint8(d + '/slab.nii', (8, 8, 1), [1] * 64)
# A header with a zero extent: corrupt.
write_nifti(d + '/zero_extent.nii', (0, 8, 8), 2, 8, b'')
# Two touching materials in a small box: quick to mesh.
write_uint8(d + '/blobs.nii', (24, 24, 24),
            [1 if (x - 8) ** 2 + (y - 12) ** 2 + (z - 12) ** 2 < 36 else 2 if 12 <= x < 20 and 6 <= y < 18 else 0
             for z in range(24) for y in range(24) for x in range(24)])
# Negative labels: fine for .vtu, but gmsh physical tags must be positive.
write_nifti(d + '/negative.nii', (8, 8, 8), 4, 16,
            struct.pack('<512h', *[(-5 if i % 8 < 4 else 3) for i in range(512)]))
EOF
half=$(($(stat -c %s "$BRODMANN") / 2))
head -c "$half" "$BRODMANN" >"$IN/truncated.nii.gz"
printf 'subsection Mesh\n  set Sise = 4\nend\n' >"$IN/unknown_entry.prm"
printf 'subsection Mesh\n  set Size = 4\n' >"$IN/missing_end.prm"
printf 'this is not a parameter file\n' >"$IN/garbage.prm"

# --- the checks ------------------------------------------------------------------------------
CASE=0
# new_case: a fresh, empty output directory $O (also the working directory of the runs).
new_case() {
  CASE=$((CASE + 1))
  O=$TMP/case$CASE
  mkdir -p "$O"
}

listing() { (cd "$1" && find . -mindepth 1 | LC_ALL=C sort); }

# Problems of the last run as a failed run; appends to $problems.
check_failed_run() {
  local quiet=$1 before=$2
  problems=""
  if [[ $RC -eq 0 ]]; then
    problems+=" exit code 0;"
  elif [[ $RC -ge 128 ]]; then
    problems+=" killed by signal $((RC - 128));"
  fi
  if grep -qiE 'terminate called|core dumped|segmentation fault|aborted|what\(\):' "$ERR"; then
    problems+=" crash message on stderr;"
  fi
  local n_lines n_errors
  n_lines=$(wc -l <"$ERR")
  n_errors=$(grep -c '^labelmesh: error: ' "$ERR" || true)
  if [[ $quiet == yes ]]; then
    if [[ $n_lines -ne 1 || $n_errors -ne 1 ]]; then
      problems+=" stderr has $n_lines lines (want exactly one 'labelmesh: error:' line);"
    fi
  else
    if [[ $n_errors -ne 1 ]] || ! tail -n 1 "$ERR" | grep -q '^labelmesh: error: '; then
      problems+=" stderr does not end in exactly one 'labelmesh: error:' line;"
    fi
    if grep -qv '^labelmesh: ' "$ERR"; then
      problems+=" stderr has lines that are neither progress nor the error;"
    fi
  fi
  if [[ -s $OUT ]] && [[ $quiet == yes ]]; then
    problems+=" stdout is not empty;"
  fi
  local after
  after=$(listing "$O")
  if [[ $after != "$before" ]]; then
    problems+=" files left in the output directory: $(comm -13 <(echo "$before") <(echo "$after") | tr '\n' ' ');"
  fi
  if find "$O" "$IN" -name '*.tmp*' | grep -q .; then
    problems+=" temporary files left: $(find "$O" "$IN" -name '*.tmp*' | tr '\n' ' ');"
  fi
  if find "$O" "$IN" -name 'core*' | grep -q .; then
    problems+=" core file;"
  fi
}

# expect_error [-v] NAME [MESSAGE_REGEX] -- ARGS...: the run must fail cleanly with --quiet, and
# with -v also without it (for failures after progress output has started); the error line must
# match MESSAGE_REGEX (extended regex) if given.
expect_error() {
  local verbose=no
  if [[ $1 == -v ]]; then
    verbose=yes
    shift
  fi
  local name=$1 regex=""
  shift
  if [[ $1 != -- ]]; then
    regex=$1
    shift
  fi
  shift # --
  local before all=""
  before=$(listing "$O")
  local cmd=$1
  shift
  run_lm "$O" "$cmd" --quiet "$@"
  check_failed_run yes "$before"
  all+=$problems
  if [[ -n $regex ]] && ! grep -m1 '^labelmesh: error: ' "$ERR" | grep -qE -- "$regex"; then
    all+=" error message does not match /$regex/;"
  fi
  local quiet_err verbose_err=""
  quiet_err=$(last_stderr)
  if [[ $verbose == yes ]]; then
    run_lm "$O" "$cmd" "$@"
    check_failed_run no "$before"
    [[ -z $problems ]] || all+=" (without --quiet)$problems"
    verbose_err="; without --quiet: [$(last_stderr)]"
  fi
  if [[ -z $all ]]; then
    pass "$name"
  else
    fail "$name" "${all# } stderr with --quiet: [$quiet_err]$verbose_err"
  fi
}

# expect_error_or_mesh NAME OUTPUT -- ARGS...: a clean error (as above), or success with a
# non-empty OUTPUT whose report (ARGS must include --report $O/r.json) says conforming.
expect_error_or_mesh() {
  local name=$1 output=$2
  shift 3
  local before
  before=$(listing "$O")
  run_lm "$O" "$@" --quiet
  if [[ $RC -eq 0 ]]; then
    if [[ -s $output ]] && lmpy -c "
import sys; from lmtest import report
r = report('$O/r.json'); sys.exit(0 if r['mesh']['cells'] > 0 and r['conformity']['ok'] else 1)" &&
      ! find "$O" -name '*.tmp*' | grep -q .; then
      pass "$name (meshed)"
    else
      fail "$name" "exit 0 but no valid mesh or report, or temporary files left"
    fi
    return
  fi
  check_failed_run yes "$before"
  if [[ -z $problems ]]; then
    pass "$name (clean error)"
  else
    fail "$name" "${problems# } stderr: [$(last_stderr)]"
  fi
}

# Input files.
new_case
expect_error "missing input" "missing\.nii" -- mesh "$IN/missing.nii" -o "$O/x.vtu"
new_case
expect_error -v "truncated .nii.gz" "truncated" -- mesh "$IN/truncated.nii.gz" -o "$O/x.vtu"
new_case
expect_error -v "garbage bytes named .nii" "garbage\.nii" -- mesh "$IN/garbage.nii" -o "$O/x.vtu"
new_case
expect_error -v "NIfTI header with a zero extent" "zero_extent\.nii" -- \
  mesh "$IN/zero_extent.nii" -o "$O/x.vtu"
new_case
expect_error -v "float NIfTI with non-integer values" "non-integer" -- \
  mesh "$IN/float.nii" -o "$O/x.vtu"
new_case
expect_error -v "float NIfTI with a NaN voxel" "float_nan\.nii" -- \
  mesh "$IN/float_nan.nii" -o "$O/x.vtu"
new_case
expect_error -v "RGB NIfTI" "RGB" -- mesh "$IN/rgb.nii" -o "$O/x.vtu"
new_case
expect_error -v "background only" "background" -- mesh "$IN/zeros.nii" -o "$O/x.vtu"
new_case
expect_error "a directory as input" -- mesh "$DATA" -o "$O/x.vtu"
new_case
expect_error_or_mesh "1x1x1 voxel" "$O/x.vtu" -- \
  mesh "$IN/one_voxel.nii" -o "$O/x.vtu" --report "$O/r.json"
new_case
expect_error_or_mesh "8x8x1 slab" "$O/x.vtu" -- mesh "$IN/slab.nii" -o "$O/x.vtu" --report "$O/r.json"
new_case
expect_error "8x8x1 slab with --elements tet" "tet" -- \
  mesh "$IN/slab.nii" -o "$O/x.vtu" --elements tet

# Options.
new_case
expect_error -v "--size 1e9" "size" -- mesh "$BRODMANN" -o "$O/x.vtu" --size 1e9
new_case
expect_error "--size -3" "size" -- mesh "$BRODMANN" -o "$O/x.vtu" --size -3
new_case
expect_error "--size abc" "size" -- mesh "$BRODMANN" -o "$O/x.vtu" --size abc
new_case
expect_error "--size nan" "size" -- mesh "$BRODMANN" -o "$O/x.vtu" --size nan
new_case
expect_error "--threads 1025" "threads" -- mesh "$BRODMANN" -o "$O/x.vtu" --threads 1025
new_case
expect_error "--threads -1" "threads" -- mesh "$BRODMANN" -o "$O/x.vtu" --threads -1
new_case
expect_error "unknown option" "frobnicate" -- mesh "$BRODMANN" -o "$O/x.vtu" --frobnicate
new_case
expect_error "--hex-shortfall-moves maybe" "true or false" -- \
  mesh "$BRODMANN" -o "$O/x.vtu" --elements hex --hex-shortfall-moves maybe
new_case
expect_error "--hex-one-piece-blocks 2" "true or false" -- \
  mesh "$BRODMANN" -o "$O/x.vtu" --elements hex --hex-one-piece-blocks 2
new_case
expect_error "--min-size -1" "min-size" -- mesh "$BRODMANN" -o "$O/x.vtu" --min-size -1
new_case
expect_error "--max-size below --min-size" "max-size" -- \
  mesh "$BRODMANN" -o "$O/x.vtu" --min-size 4 --max-size 2
new_case
expect_error "--size with --adaptive" "size" -- mesh "$BRODMANN" -o "$O/x.vtu" --size 2 --adaptive
new_case
expect_error "--size-per-label without a size" "17" -- \
  mesh "$BRODMANN" -o "$O/x.vtu" --size-per-label 17
new_case
expect_error "--size-per-label with a zero size" "positive" -- \
  mesh "$BRODMANN" -o "$O/x.vtu" --size-per-label 17:0
new_case
expect_error "--size-box with five coordinates" "size-box" -- \
  mesh "$BRODMANN" -o "$O/x.vtu" --size-box "0,0,0,1,1:2"
new_case
expect_error "--size-function that does not parse" "size-function" -- \
  mesh "$BRODMANN" -o "$O/x.vtu" --size-function "1 + ("
new_case
expect_error "--grading 0" "grading" -- mesh "$BRODMANN" -o "$O/x.vtu" --grading 0
new_case
expect_error "--min-component-voxels -2" "min-component-voxels" -- \
  mesh "$BRODMANN" -o "$O/x.vtu" --min-component-voxels -2
new_case
expect_error "--adaptive with hexahedra" "adaptive" -- \
  mesh "$BRODMANN" -o "$O/x.vtu" --adaptive --elements hex
new_case
expect_error "option without its value" "output" -- mesh "$BRODMANN" -o
new_case
expect_error "no output given" "output" -- mesh "$BRODMANN"
new_case
expect_error "unknown output extension .xyz" "xyz" -- mesh "$BRODMANN" -o "$O/x.xyz"
new_case
expect_error "unwritable output /proc/x.vtu" "/proc/x\.vtu" -- mesh "$BRODMANN" -o /proc/x.vtu
new_case
expect_error "output in a missing directory" "nodir" -- mesh "$BRODMANN" -o "$O/nodir/x.vtu"
new_case
mkdir "$O/dir.vtu"
expect_error -v "output is a directory" "dir\.vtu" -- mesh "$IN/blobs.nii" -o "$O/dir.vtu"
new_case
expect_error "report in a missing directory" "nodir" -- \
  mesh "$BRODMANN" -o "$O/x.vtu" --report "$O/nodir/r.json"
new_case
mkdir "$O/r.json"
expect_error -v "report path is a directory (no mesh left behind)" "r\.json" -- \
  mesh "$IN/blobs.nii" -o "$O/x.vtu" --report "$O/r.json"
new_case
expect_error -v "interfaces in a missing directory (no mesh left behind)" "nodir" -- \
  mesh "$IN/blobs.nii" -o "$O/x.vtu" --interfaces "$O/nodir/p.stl"
new_case
expect_error -v "interfaces with an unknown extension (no mesh left behind)" "xyz" -- \
  mesh "$IN/blobs.nii" -o "$O/x.vtu" --interfaces "$O/p.xyz"
new_case
expect_error -v "--labels with a label not in the image" "99" -- \
  mesh "$BRODMANN" -o "$O/x.vtu" --size 4 --labels 1,99
new_case
expect_error "--elements tri on a 3D image" "tri" -- mesh "$BRODMANN" -o "$O/x.vtu" --elements tri
new_case
expect_error -v "negative labels into .msh" "negative" -- mesh "$IN/negative.nii" -o "$O/x.msh"
new_case
expect_error "--parameters: missing file" "nofile\.prm" -- \
  mesh "$BRODMANN" -o "$O/x.vtu" --parameters "$IN/nofile.prm"
# A malformed parameter file: name the file, and no deal.II internals (source file names, stack
# frames) in the message.
for prm in unknown_entry missing_end garbage; do
  new_case
  expect_error "--parameters: malformed ($prm.prm)" "$prm\\.prm" -- \
    mesh "$BRODMANN" -o "$O/x.vtu" --parameters "$IN/$prm.prm"
  run_lm "$O" mesh "$BRODMANN" -o "$O/x.vtu" --quiet --parameters "$IN/$prm.prm"
  if grep -qE 'parameter_handler\.cc|dealii::|#[0-9]+ |in function' "$ERR"; then
    fail "--parameters: readable message for $prm.prm" "deal.II internals in: $(last_stderr)"
  else
    pass "--parameters: readable message for $prm.prm"
  fi
done
new_case
expect_error -v "unknown command" "frobnicate" -- frobnicate "$BRODMANN"

# Outputs that would destroy an input or another output (issue 19): refused before anything is
# read or written, and the input's bytes stay as they were.
protect_case() {
  local name=$1 victim=$2
  shift 2
  local sum
  sum=$(md5sum <"$victim")
  expect_error "$name" "$@"
  if [[ $(md5sum <"$victim") != "$sum" ]]; then
    fail "$name: input unchanged" "the bytes of $victim changed"
  fi
}
new_case
cp "$IN/blobs.nii" "$O/img.vtu"
protect_case "-o naming the input" "$O/img.vtu" "input file" -- mesh "$O/img.vtu" -o "$O/img.vtu"
new_case
cp "$IN/blobs.nii" "$O/in.nii"
ln "$O/in.nii" "$O/hard.vtu"
protect_case "-o a hard link to the input" "$O/in.nii" "input file" -- \
  mesh "$O/in.nii" -o "$O/hard.vtu"
new_case
cp "$IN/blobs.nii" "$O/in.nii"
protect_case "--report naming the input" "$O/in.nii" "input file" -- \
  mesh "$O/in.nii" -o "$O/x.vtu" --report "$O/in.nii"
new_case
expect_error "--report naming the mesh output" "same file" -- \
  mesh "$IN/blobs.nii" -o "$O/x.vtu" --report "$O/x.vtu"
new_case
expect_error "--interfaces files hitting the report" "interface" -- \
  mesh "$IN/blobs.nii" -o "$O/x.vtu" --report "$O/p_1_2.stl" --interfaces "$O/p.stl"
new_case
cp "$IN/blobs.nii" "$O/p_1_2.stl"
protect_case "--interfaces files hitting the input" "$O/p_1_2.stl" "interface" -- \
  mesh "$O/p_1_2.stl" -o "$O/x.vtu" --interfaces "$O/p.stl"
new_case
printf 'subsection Mesh\n  set Size = 4\nend\n' >"$O/run.prm"
protect_case "--report naming the parameter file" "$O/run.prm" "input file" -- \
  mesh "$IN/blobs.nii" -o "$O/run.prm.vtu" --report "$O/run.prm" --parameters "$O/run.prm"

# Parameter files deal.II cannot be handed as they are.
new_case
printf 'INCLUDE %s\n' "$IN/self.prm" >"$IN/self.prm"
expect_error "--parameters: a file that includes itself" "includes itself" -- \
  mesh "$IN/blobs.nii" -o "$O/x.vtu" --parameters "$IN/self.prm"
new_case
head -c 300 /dev/urandom >"$IN/binary.prm"
printf 'set Size = 2\n\x00\x01\xff' >>"$IN/binary.prm"
expect_error "--parameters: binary garbage" "not a text file" -- \
  mesh "$IN/blobs.nii" -o "$O/x.vtu" --parameters "$IN/binary.prm"
new_case
expect_error "--parameters: a directory" "directory" -- \
  mesh "$IN/blobs.nii" -o "$O/x.vtu" --parameters "$IN"

# No empty mesh with exit 0: a label smaller than the leaf size vanishes, and it is named.
new_case
lmpy - "$IN" <<'PYEOF'
import sys
from lmtest import *
# One voxel of label 7 in a 32^3 box: at 16-voxel leaves it has no cell.
write_uint8(sys.argv[1] + '/speck.nii', (32, 32, 32),
            [7 if (x, y, z) == (5, 5, 5) else 0 for z in range(32) for y in range(32) for x in range(32)])
PYEOF
expect_error -v "an empty mesh names the vanished label" "empty.*7 \(1 voxel\)" -- \
  mesh "$IN/speck.nii" -o "$O/x.vtu" --size 16

# Memory: a run that cannot fit is refused before it allocates, naming what it needs and the
# size that would fit (LABELMESH_MEMORY_LIMIT stands in for a smaller machine).
new_case
export LABELMESH_MEMORY_LIMIT=400M
expect_error "meshing that does not fit in memory" "needs about .* --size [0-9.]+ needs about" -- \
  mesh "$BRODMANN" -o "$O/x.vtu" --size 1
unset LABELMESH_MEMORY_LIMIT
# A valid 1024^3 map (1 MB of gzip) at the voxel size: refused from its header alone, before a
# gigabyte of voxels is read (the line says what the estimate assumes).
new_case
lmpy - "$IN/big1024.nii.gz" <<'PYEOF'
import gzip, struct, sys
h = bytearray(352)
struct.pack_into('<i', h, 0, 348)
struct.pack_into('<8h', h, 40, 3, 1024, 1024, 1024, 1, 1, 1, 1)
struct.pack_into('<hh', h, 70, 2, 8)
struct.pack_into('<8f', h, 76, *([1.0] * 8))
struct.pack_into('<ff', h, 108, 352.0, 1.0)
h[344:348] = b'n+1\0'
with gzip.open(sys.argv[1], 'wb', compresslevel=1) as f:
    f.write(bytes(h))
    zero = bytes(1024 * 1024)
    for k in range(1024):
        f.write(zero)
PYEOF
export LABELMESH_MEMORY_LIMIT=8G
expect_error "a 1024^3 map that cannot be meshed at the voxel size" \
  "a tenth of the image .* --size [0-9.]+ needs about" -- mesh "$IN/big1024.nii.gz" -o "$O/x.vtu"
unset LABELMESH_MEMORY_LIMIT

# A time limit stops a run cleanly: one line, status 124, nothing left behind.
new_case
run_lm "$O" mesh "$BRODMANN" -o "$O/x.vtu" --size 2 --quiet --time-limit 0.5 --report "$O/r.json"
if [[ $RC -eq 124 && $(wc -l <"$ERR") -eq 1 ]] && grep -q 'time limit' "$ERR" &&
  [[ -z $(listing "$O") ]]; then
  pass "--time-limit stops cleanly"
else
  fail "--time-limit stops cleanly" "exit $RC, files: $(listing "$O" | tr '\n' ' '), stderr: [$(last_stderr)]"
fi

# SIGTERM while writing: the temporaries go with the process.
new_case
(cd "$O" && exec "$LABELMESH" mesh "$BRODMANN" -o "$O/x.vtu" --size 2 --report "$O/r.json") \
  >/dev/null 2>"$TMP/sigterm.err" &
pid=$!
for _ in $(seq 1 200); do
  if grep -q 'labelmesh: write' "$TMP/sigterm.err" 2>/dev/null || ! kill -0 $pid 2>/dev/null; then
    break
  fi
  sleep 0.05
done
kill -TERM $pid 2>/dev/null || true
RC=0
wait $pid || RC=$?
if find "$O" -name '*.tmp*' | grep -q .; then
  fail "SIGTERM leaves no temporary file" "$(find "$O" -name '*.tmp*' | tr '\n' ' ')"
elif [[ $RC -eq 0 ]]; then
  pass "SIGTERM leaves no temporary file (the run finished first)"
elif [[ -n $(listing "$O") ]]; then
  fail "SIGTERM leaves no output" "exit $RC, files: $(listing "$O" | tr '\n' ' ')"
else
  pass "SIGTERM leaves no temporary file and no output (exit $RC)"
fi

# A successful run leaves its outputs and nothing else.
new_case
run_lm "$O" mesh "$BRODMANN" -o "$O/ok.vtu" --size 4 --quiet --report "$O/ok.json" \
  --interfaces "$O/if.stl"
if [[ $RC -ne 0 ]]; then
  fail "successful run" "exit $RC: $(last_stderr)"
elif find "$O" -name '*.tmp*' | grep -q .; then
  fail "successful run leaves no temporary files" "$(find "$O" -name '*.tmp*' | tr '\n' ' ')"
elif [[ ! -s $O/ok.vtu || ! -s $O/ok.json || ! -s $O/ok.svg ]] || ! ls "$O"/if_*.stl >/dev/null; then
  fail "successful run writes mesh, report, svg and interfaces" "$(find "$O" -maxdepth 1 | head | tr "\n" " ")"
else
  pass "successful run leaves no temporary files"
fi

finish
