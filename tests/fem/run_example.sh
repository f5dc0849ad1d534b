#!/usr/bin/env bash
# Runs a tutorial program in its own directory and checks that it exits with 0 and writes its
# output: run_example.sh DIR EXPECTED_FILE COMMAND [ARGS...]
set -u
dir=$1 expected=$2
shift 2
mkdir -p "$dir" && cd "$dir" || exit 1
rm -f "$expected"
"$@"
rc=$?
if [[ $rc -ne 0 ]]; then
  echo "run_example: '$*' exited with $rc" >&2
  exit 1
fi
if [[ ! -s $expected ]]; then
  echo "run_example: '$*' did not write $expected" >&2
  exit 1
fi
echo "run_example: wrote $expected ($(stat -c %s "$expected") bytes)"
