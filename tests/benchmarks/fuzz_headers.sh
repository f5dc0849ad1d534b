#!/usr/bin/env bash
# Coverage-guided fuzzing of the header readers with libFuzzer (clang 14 from Debian, with
# AddressSanitizer and UndefinedBehaviorSanitizer). Not part of the test run; the generated
# corpus of tests/fuzz covers CI. Usage: tests/benchmarks/fuzz_headers.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds=${1:-60}
out=build-fuzz
mkdir -p "$out/corpus"
clang++ -std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -I. -isystem /usr/include/eigen3 \
  -isystem /usr/include/ITK-5.2 tests/benchmarks/fuzz_headers.cc mesher/volume/read_nifti_header.cc \
  mesher/volume/read_mgh_header.cc mesher/volume/read_raw_voxels.cc \
  mesher/volume/read_header_checks.cc -lz -o "$out/fuzz_headers"
# Seeds: the bundled NIfTI maps' headers (selector byte 0: .nii.gz).
for f in examples/data/*/*.nii.gz; do
  { printf '\001'; head -c 4096 "$f"; } >"$out/corpus/$(basename "$f").seed"
done
"$out/fuzz_headers" -max_total_time="$seconds" -rss_limit_mb=1024 -timeout=10 "$out/corpus"
