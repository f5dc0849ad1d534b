# Shared helpers of the CLI end-to-end tests (sourced by tests/cli/*.sh; not a test itself: ctest
# registers only *.sh). Every script is called as `bash SCRIPT LABELMESH DATA_DIR`.
#
# Provides: $LABELMESH, $DATA, $BRODMANN, $TMP (removed on exit), pass/fail/check/finish, run_lm
# (runs the tool, keeps rc, stdout and stderr), expect_last_error (that run failed with one line),
# lmpy (python3 with the lmtest module below: NIfTI writer and reader, parsers of the mesh formats).

if [[ $# -lt 2 ]]; then
  echo "usage: bash $0 PATH/TO/labelmesh PATH/TO/examples/data" >&2
  exit 2
fi
LABELMESH=$(realpath "$1")
DATA=$(realpath "$2")
BRODMANN=$DATA/brodmann/brodmann.nii.gz
if [[ ! -x $LABELMESH ]]; then
  echo "FAIL: labelmesh binary '$1' is not executable" >&2
  exit 1
fi
if [[ ! -f $BRODMANN ]]; then
  echo "FAIL: example data '$BRODMANN' is missing" >&2
  exit 1
fi

TMP=$(mktemp -d "${TMPDIR:-/tmp}/labelmesh-cli.XXXXXX")
trap 'rm -rf "$TMP"' EXIT

PASSED=0
FAILED=0
pass() {
  PASSED=$((PASSED + 1))
  echo "PASS: $1"
}
fail() {
  FAILED=$((FAILED + 1))
  echo "FAIL: $1${2:+: $2}"
}
# check NAME COMMAND...: passes if COMMAND succeeds; its output is shown on failure.
check() {
  local name=$1 out
  shift
  if out=$("$@" 2>&1); then
    pass "$name"
  else
    fail "$name" "$out"
  fi
}
finish() {
  echo "$PASSED passed, $FAILED failed"
  [[ $FAILED -eq 0 ]]
}

# run_lm DIR ARGS...: runs labelmesh ARGS with DIR as working directory (so a core file would
# land there); sets RC, OUT (stdout file) and ERR (stderr file).
RUN_COUNT=0
run_lm() {
  local dir=$1
  shift
  RUN_COUNT=$((RUN_COUNT + 1))
  OUT=$TMP/run$RUN_COUNT.stdout
  ERR=$TMP/run$RUN_COUNT.stderr
  RC=0
  (cd "$dir" && exec "$LABELMESH" "$@") >"$OUT" 2>"$ERR" || RC=$?
}

# The last run's stderr for failure messages: long outputs are cut to their first and last lines.
last_stderr() {
  local n
  n=$(wc -l <"$ERR")
  if [[ $n -le 4 ]]; then
    head -c 2000 "$ERR"
  else
    head -n 2 "$ERR" | cut -c1-300
    echo "... ($((n - 3)) more lines) ..."
    tail -n 1 "$ERR" | cut -c1-300
  fi
}

# expect_last_error NAME PATTERN: the last run_lm failed with exit 1 and one error line matching
# PATTERN.
expect_last_error() {
  local name=$1 pattern=$2 lines
  lines=$(wc -l <"$ERR")
  if [[ $RC -ne 1 ]]; then
    fail "$name" "exit $RC (expected 1): $(last_stderr)"
  elif [[ $lines -ne 1 ]] || ! grep -q '^labelmesh: error: ' "$ERR"; then
    fail "$name" "expected one 'labelmesh: error:' line, got $lines: $(last_stderr)"
  elif ! grep -q -- "$pattern" "$ERR"; then
    fail "$name" "error does not mention '$pattern': $(last_stderr)"
  else
    pass "$name ($(cut -c1-120 "$ERR"))"
  fi
}

lmpy() { PYTHONPATH=$TMP python3 "$@"; }

cat >"$TMP/lmtest.py" <<'PYEOF'
"""Helpers of the labelmesh CLI tests: tiny NIfTI-1 files, readers of the mesh formats."""
import gzip, json, math, struct, sys

def fail(message):
    print(message)
    sys.exit(1)

def write_nifti(path, dims, datatype, bitpix, data, spacing=1.0):
    """A minimal NIfTI-1 .nii: 348-byte header, 4 bytes of extension flag, raw data."""
    h = bytearray(348)
    struct.pack_into('<i', h, 0, 348)
    d = [len(dims)] + list(dims) + [1] * (7 - len(dims))
    struct.pack_into('<8h', h, 40, *d)
    struct.pack_into('<hh', h, 70, datatype, bitpix)
    struct.pack_into('<8f', h, 76, 1.0, *([spacing] * 7))
    struct.pack_into('<f', h, 108, 352.0)  # vox_offset
    struct.pack_into('<f', h, 112, 1.0)    # scl_slope
    h[344:348] = b'n+1\0'
    with open(path, 'wb') as f:
        f.write(bytes(h) + b'\0\0\0\0' + bytes(data))

def write_uint8(path, dims, values):
    write_nifti(path, dims, 2, 8, bytes(values))

def write_float32(path, dims, values):
    write_nifti(path, dims, 16, 32, struct.pack('<%df' % len(values), *values))

def disc_and_square(n=64):
    """n x n labels, x fastest: a disc of label 1 touching a square of label 2, background 0."""
    out = bytearray(n * n)
    for j in range(n):
        for i in range(n):
            if (i - 20) ** 2 + (j - 32) ** 2 < 12 ** 2:
                out[j * n + i] = 1
            elif 28 <= i < 50 and 22 <= j < 42:
                out[j * n + i] = 2
    return out

_FORMATS = {2: 'B', 4: 'h', 8: 'i', 256: 'b', 512: 'H', 768: 'I'}

def nifti_labels(path):
    """The set of values of an integer NIfTI-1 file (.nii or .nii.gz)."""
    raw = (gzip.open if path.endswith('.gz') else open)(path, 'rb').read()
    dims = struct.unpack('<8h', raw[40:56])
    datatype, = struct.unpack('<h', raw[70:72])
    offset = int(struct.unpack('<f', raw[108:112])[0])
    n = 1
    for k in range(1, dims[0] + 1):
        n *= dims[k]
    code = _FORMATS[datatype]
    if code == 'B':
        return set(raw[offset:offset + n])
    return set(struct.unpack('<%d%s' % (n, code), raw[offset:offset + n * struct.calcsize(code)]))

def report(path):
    with open(path) as f:
        return json.load(f)

def report_labels(r):
    return sorted(m['label'] for m in r['materials'])

def parse_msh41(path):
    """Gmsh 4.1 ASCII: node count, elements by type, physical tags of the entities by dim."""
    with open(path) as f:
        lines = f.read().split('\n')
    i = 0
    result = {'nodes': 0, 'elements': {}, 'entity_tags': {}, 'element_entities': set()}
    def section(name):
        nonlocal i
        while i < len(lines) and lines[i] != name:
            i += 1
        if i == len(lines):
            fail('%s: no %s section' % (path, name))
        i += 1
    section('$MeshFormat')
    if not lines[i].startswith('4.1 0 '):
        fail('%s: not an ASCII MSH 4.1 file: %r' % (path, lines[i]))
    section('$Entities')
    counts = [int(x) for x in lines[i].split()]
    i += 1
    for dim in range(4):
        for _ in range(counts[dim]):
            w = lines[i].split()
            i += 1
            tag = int(w[0])
            # points: tag x y z numPhysical tags...; others: tag box(6) numPhysical tags... nBound ...
            k = 4 if dim == 0 else 7
            n_phys = int(w[k])
            result['entity_tags'][(dim, tag)] = [int(x) for x in w[k + 1:k + 1 + n_phys]]
    section('$Nodes')
    n_blocks, n_nodes = [int(x) for x in lines[i].split()[:2]]
    result['nodes'] = n_nodes
    section('$Elements')
    n_blocks, n_elements = [int(x) for x in lines[i].split()[:2]]
    i += 1
    total = 0
    for _ in range(n_blocks):
        dim, tag, etype, n = [int(x) for x in lines[i].split()]
        i += 1
        if (dim, tag) not in result['entity_tags']:
            fail('%s: element block on undeclared entity (%d, %d)' % (path, dim, tag))
        result['element_entities'].add((dim, tag))
        result['elements'][etype] = result['elements'].get(etype, 0) + n
        if i + n >= len(lines):
            fail('%s: element block of %d elements is cut' % (path, n))
        for line in lines[i:i + n]:
            for v in line.split()[1:]:
                if not 1 <= int(v) <= n_nodes:
                    fail('%s: node index %s out of range' % (path, v))
        i += n
        total += n
    if total != n_elements:
        fail('%s: header says %d elements, blocks hold %d' % (path, n_elements, total))
    if lines[i] != '$EndElements':
        fail('%s: $Elements not closed (%r)' % (path, lines[i]))
    return result

def parse_msh22_counts(path):
    """Gmsh 2.2 ASCII: number of elements of each type."""
    counts = {}
    with open(path) as f:
        it = iter(f)
        for line in it:
            if line.strip() == '$Elements':
                n = int(next(it))
                for _ in range(n):
                    t = int(next(it).split()[1])
                    counts[t] = counts.get(t, 0) + 1
                break
    return counts

def parse_medit(path):
    """Medit .mesh: {keyword: (count, set of refs)} for Vertices, Tetrahedra, Triangles, Edges."""
    with open(path) as f:
        words = f.read().split('\n')
    out = {}
    i = 0
    sizes = {'Vertices': None, 'Tetrahedra': 5, 'Triangles': 4, 'Edges': 3}
    dim = None
    while i < len(words):
        w = words[i].strip()
        i += 1
        if w.startswith('Dimension'):
            parts = w.split()
            dim = int(parts[1]) if len(parts) > 1 else int(words[i].strip())
        elif w in sizes:
            n = int(words[i].strip())
            i += 1
            width = sizes[w] if sizes[w] else dim + 1
            refs = set()
            for line in words[i:i + n]:
                p = line.split()
                if len(p) != width:
                    fail('%s: %s line has %d fields, expected %d: %r' % (path, w, len(p), width, line))
                refs.add(int(p[-1]))
            out[w] = (n, refs)
            i += n
    return out

def parse_inp(path):
    """Abaqus .inp: node count, element count by ELSET, element types."""
    nodes = 0
    elsets = {}
    types = set()
    mode = None
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            if line.startswith('*'):
                key = line.upper()
                mode = None
                if key.startswith('*NODE'):
                    mode = 'node'
                elif key.startswith('*ELEMENT,') or key.startswith('*ELEMENT '):
                    fields = dict(kv.split('=', 1) for kv in
                                  (p.strip() for p in key.split(',')[1:]) if '=' in kv)
                    types.add(fields.get('TYPE'))
                    mode = fields.get('ELSET', '?')
                    elsets.setdefault(mode, 0)
                continue
            if mode == 'node':
                nodes += 1
            elif mode is not None:
                elsets[mode] += 1
    return nodes, elsets, types

def parse_vtu(path):
    """VTU with raw appended data (UInt64 headers): points, cells, cell types, MaterialID set."""
    import re
    raw = open(path, 'rb').read()
    start = raw.index(b'<AppendedData encoding="raw">')
    base = raw.index(b'_', start) + 1
    xml = raw[:start].decode()
    piece = re.search(r'NumberOfPoints="(\d+)" NumberOfCells="(\d+)"', xml)
    n_points, n_cells = int(piece.group(1)), int(piece.group(2))
    arrays = {}
    for m in re.finditer(r'<DataArray type="(\w+)" Name="(\w+)"[^>]*offset="(\d+)"', xml):
        dtype, name, offset = m.group(1), m.group(2), int(m.group(3))
        size, = struct.unpack('<Q', raw[base + offset:base + offset + 8])
        code = {'Float64': 'd', 'Float32': 'f', 'Int32': 'i', 'Int64': 'q', 'UInt8': 'B',
                'UInt32': 'I', 'UInt64': 'Q'}[dtype]
        data = raw[base + offset + 8:base + offset + 8 + size]
        if len(data) != size:
            fail('%s: array %s is cut (%d of %d bytes)' % (path, name, len(data), size))
        arrays[name] = struct.unpack('<%d%s' % (size // struct.calcsize(code), code), data)
    return n_points, n_cells, arrays

def check_binary_stl(path):
    """A binary STL: 80-byte header, uint32 count, 50 bytes per triangle. Returns the count."""
    raw = open(path, 'rb').read()
    if len(raw) < 84:
        fail('%s: %d bytes, shorter than an STL header' % (path, len(raw)))
    n, = struct.unpack('<I', raw[80:84])
    if len(raw) != 84 + 50 * n:
        fail('%s: %d triangles need %d bytes, file has %d' % (path, n, 84 + 50 * n, len(raw)))
    if n == 0:
        fail('%s: no triangles' % path)
    for k in range(n):
        vals = struct.unpack('<12f', raw[84 + 50 * k:84 + 50 * k + 48])
        if not all(math.isfinite(v) for v in vals):
            fail('%s: triangle %d has a non-finite coordinate' % (path, k))
    return n
PYEOF
