#!/usr/bin/env bash
# One parameter table: `labelmesh --print-parameters` is parameters/default.prm; every flag in
# --help is an entry of that file and every entry has a flag; the file holds the defaults (a run
# with it, and a run with every flag set to its default, give the same mesh bytes as a run with
# neither); a bad value names its flag or entry.
# Usage: bash parameter_table.sh PATH/TO/labelmesh PATH/TO/examples/data
set -euo pipefail
source "$(dirname "$0")/lib.bash"

W=$TMP/work
mkdir -p "$W"
DEFAULT_PRM=$(dirname "$(realpath "$0")")/../../parameters/default.prm

"$LABELMESH" --print-parameters >"$W/printed.prm"
if diff -u "$DEFAULT_PRM" "$W/printed.prm" >"$W/diff.txt"; then
  pass "--print-parameters equals parameters/default.prm"
else
  fail "--print-parameters equals parameters/default.prm" "$(head -n 20 "$W/diff.txt")"
fi

"$LABELMESH" --help >"$W/help.txt"
# The (subsection, entry) pairs of --help and of the .prm, and the command line that sets every
# flag with a value to its default.
if out=$(lmpy - "$W/help.txt" "$DEFAULT_PRM" "$W/all_flags.txt" 2>&1 <<'EOF'
import re, sys
help_text, prm_text = open(sys.argv[1]).read(), open(sys.argv[2]).read()
# --help: blocks "Title (.prm subsection "Title"):" then "  --flag [X]  text [Entry; default D]"
# with continuation lines indented by 30 spaces.
help_entries, flags, section, current = {}, {}, None, None
def close():
    if current is None:
        return
    flag, text = current
    m = re.search(r'\[([^\[\];]+)(?:; default ([^\]]*))?\]$', text.strip())
    assert m, f'no [entry] in the help of {flag}: {text!r}'
    help_entries[(section, m.group(1))] = flag
    flags[flag] = (m.group(2) or '').strip(), text.startswith(' X') or ' X ' in text[:3]
for line in help_text.splitlines():
    s = re.match(r'^(\S.*) \(\.prm subsection "(.*)"\):$', line)
    if s:
        close(); current = None; section = s.group(2); continue
    f = re.match(r'^  (--[a-z0-9-]+)( X)?(.*)$', line)
    if f and section and f.group(1) != '--parameters':
        close(); current = (f.group(1), (f.group(2) or '') + ' ' + f.group(3)); continue
    if current and line.startswith(' ' * 30):
        current = (current[0], current[1] + ' ' + line.strip())
close()
prm_entries, stack = set(), []
for line in prm_text.splitlines():
    line = line.strip()
    if line.startswith('subsection '):
        stack.append(line[len('subsection '):])
    elif line == 'end':
        stack.pop()
    elif line.startswith('set '):
        prm_entries.add((' / '.join(stack), line[4:].split('=')[0].strip()))
only_help = set(help_entries) - prm_entries
only_prm = prm_entries - set(help_entries)
assert not only_help, f'flags whose entry is not in default.prm: {sorted(only_help)}'
assert not only_prm, f'entries of default.prm without a flag: {sorted(only_prm)}'
assert len(prm_entries) > 60, f'only {len(prm_entries)} entries'
assert len(set(help_entries.values())) == len(help_entries), 'two entries share a flag'
# Every flag with a non-empty default, set to it (Booleans with an explicit value).
args = []
for flag, (default, _) in flags.items():
    if default and flag not in ('--threads',):
        args += [flag, default]
open(sys.argv[3], 'w').write('\n'.join(args) + '\n')
print(len(prm_entries), 'entries')
EOF
); then
  pass "every --help flag is a default.prm entry and back ($out)"
else
  fail "every --help flag is a default.prm entry and back" "$out"
fi

# The file and the flags at their defaults change nothing.
SMALL=(mesh "$BRODMANN" --size 12 --quiet --threads 2)
run_lm "$W" "${SMALL[@]}" -o "$W/plain.vtu"
[[ $RC -eq 0 ]] || fail "plain run" "$(last_stderr)"
run_lm "$W" "${SMALL[@]}" -o "$W/prm.vtu" --parameters "$DEFAULT_PRM"
[[ $RC -eq 0 ]] || fail "run with default.prm" "$(last_stderr)"
check "default.prm gives the same mesh bytes as no file" cmp "$W/plain.vtu" "$W/prm.vtu"
mapfile -t ALL <"$W/all_flags.txt"
# ALL first: the run's own --size, --threads and --quiet come after it and win.
run_lm "$W" mesh "${ALL[@]}" "${SMALL[@]:1}" -o "$W/flags.vtu"
if [[ $RC -eq 0 ]]; then
  check "every flag at its default gives the same mesh bytes" cmp "$W/plain.vtu" "$W/flags.vtu"
else
  fail "every flag at its default is accepted" "$(last_stderr)"
fi
# Hexes likewise (a coarse one: the improvement entries of both pipelines are in ALL).
run_lm "$W" "${SMALL[@]}" --size 16 --elements hex -o "$W/hex_plain.vtu"
run_lm "$W" mesh "${ALL[@]}" "${SMALL[@]:1}" --size 16 --elements hex -o "$W/hex_flags.vtu"
check "hexes: every flag at its default gives the same mesh bytes" \
  cmp "$W/hex_plain.vtu" "$W/hex_flags.vtu"

# A value that does not fit names the flag or the entry, in one line.
expect_error() { # name, expected text, args...
  local name=$1 text=$2
  shift 2
  run_lm "$W" "$@"
  if [[ $RC -eq 1 && $(wc -l <"$ERR") -eq 1 ]] && grep -qF -- "$text" "$ERR"; then
    pass "$name"
  else
    fail "$name" "exit $RC, stderr: $(head -c 400 "$ERR")"
  fi
}
expect_error "a bad number names its flag" "--hex-target-step" \
  "${SMALL[@]}" -o "$W/x.vtu" --hex-target-step 2
expect_error "a bad Boolean names its flag" "--flips" \
  "${SMALL[@]}" -o "$W/x.vtu" --flips=maybe
expect_error "--no- of a non-Boolean is unknown" "unknown option '--no-size'" \
  "${SMALL[@]}" -o "$W/x.vtu" --no-size
printf 'subsection Improvement\n  set Edge ratio threshold = 0.5\nend\n' >"$W/bad.prm"
expect_error "a bad value in the file names the entry" "Edge ratio threshold" \
  "${SMALL[@]}" -o "$W/x.vtu" --parameters "$W/bad.prm"
[[ ! -e $W/x.vtu ]] && pass "no mesh is left by a refused run" || fail "no mesh is left"

finish
