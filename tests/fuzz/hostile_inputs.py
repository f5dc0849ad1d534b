"""Deterministic corrupt and hostile inputs for every format labelmesh reads (issue 19, item 8).

generate(seed) returns a list of Case objects. Each starts from a small valid file of its format
(12^3 voxels, labels 1 and 2 touching inside a background box) and mutates one thing: a header
field set to 0, -1, huge, NaN or +/-Inf, a cut at some length, a size far beyond the file, a
degenerate content, random byte flips. Only the python3 standard library is used, so the harness
runs wherever the build does.

A case is: name, format family, files (relative name -> bytes, str or DIR), the command line
(after "labelmesh"; {in} and {out} stand for the input and output directories) and what is
expected:
  MUST_FAIL     one "labelmesh: error:" line, non-zero exit, no file left
  MAY_SUCCEED   the mutation may leave the file valid: a clean error or a non-empty mesh
  MUST_SUCCEED  the unmutated base of a format: if it does not mesh, the format's other cases
                test nothing
A corrupt image must fail with an error that names one of its files ("cannot read 'img.mha':
..."), not, say, "nothing to mesh" after a reader filled the missing voxels with zeros; cases
whose content is valid but empty (all background) are exempt.
str file contents get "@IN@" replaced by the input directory (deal.II resolves "include" lines
relative to the working directory, so the .prm cases name absolute paths).

Run as a script it writes every case to DIR/NAME/ with a cases.txt listing:
  python3 hostile_inputs.py DIR [--seed N]
"""
import gzip
import os
import random
import struct
import sys
import zlib

MUST_FAIL = 'must fail'
MAY_SUCCEED = 'may succeed'
MUST_SUCCEED = 'must succeed'
DIR = object()  # a files value: make a directory of that name


class Symlink:
    """A files value: a symbolic link to target (relative to the input directory)."""

    def __init__(self, target):
        self.target = target

NAN = float('nan')
INF = float('inf')
N = 12  # edge of the base images: big enough for a mesh, small enough to mesh in well under 1 s


class Case:
    def __init__(self, name, family, files, args, expect, output='{out}/m.vtu', names=()):
        self.name = name
        self.family = family
        self.files = files
        self.args = args
        self.expect = expect
        self.output = output  # the mesh a successful run must leave (None: no check)
        self.names = names    # a MUST_FAIL error line must quote one of these file names

    def write(self, in_dir):
        """Writes the input files into in_dir (which must exist)."""
        for rel, content in sorted(self.files.items(), key=lambda kv: kv[0]):
            path = os.path.join(in_dir, rel)
            if content is DIR:
                os.makedirs(path, exist_ok=True)
                continue
            if isinstance(content, Symlink):
                os.symlink(content.target, path)
                continue
            if isinstance(content, str):
                content = content.replace('@IN@', in_dir).encode('utf-8', 'surrogateescape')
            with open(path, 'wb') as f:
                f.write(content)


def label_voxels(n=N):
    """n^3 uint8 labels, x fastest: label 1 (x in 2..5) touching label 2 (x in 6..9) inside a
    cube of side n - 4, background 0 around it."""
    out = bytearray(n ** 3)
    for k in range(2, n - 2):
        for j in range(2, n - 2):
            for i in range(2, n - 2):
                out[(k * n + j) * n + i] = 1 if i < n // 2 else 2
    return bytes(out)


LABELS = label_voxels()


def pack_values(code, values, e='<'):
    return struct.pack('%s%d%s' % (e, len(values), code), *values)


def poke(buf, offset, code, value, e='<'):
    """A copy of buf with one field replaced."""
    b = bytearray(buf)
    struct.pack_into(e + code, b, offset, value)
    return bytes(b)


def cuts(data, lengths):
    """(length, data[:length]) for each length, in bounds and distinct."""
    seen = []
    for n in lengths:
        n = max(0, min(n, len(data) - 1))
        if n not in seen:
            seen.append(n)
    return [(n, data[:n]) for n in seen]


def flips(rng, data, lo, hi, count):
    """data with `count` random bytes in [lo, hi) XORed with a random non-zero value."""
    b = bytearray(data)
    for _ in range(count):
        b[rng.randrange(lo, hi)] ^= rng.randrange(1, 256)
    return bytes(b)


def gz(data):
    # mtime=0: the same bytes on every run
    return gzip.compress(data, compresslevel=6, mtime=0)


def gz_fails(data):
    """Whether python's gzip refuses data (a flipped byte may by chance keep the stream valid)."""
    try:
        gzip.decompress(data)
        return False
    except Exception:
        return True


def value_name(v):
    """A field value as a case name part: 0, m1, nan, inf, minf, 1e38, max16, 2pow40, 0p5."""
    if isinstance(v, float):
        if v != v:
            return 'nan'
        if abs(v) == INF:
            return 'inf' if v > 0 else 'minf'
        if v == 1e38:
            return '1e38'
        if v != int(v):
            return str(v).replace('.', 'p').replace('-', 'm')
        v = int(v)
    names = {32767: 'max16', -32768: 'min16', 65535: 'max16u', 2 ** 31 - 1: 'max32',
             -2 ** 31: 'min32', 2 ** 63 - 1: 'max64'}
    if v in names:
        return names[v]
    if abs(v) >= 2 ** 20 and abs(v) & (abs(v) - 1) == 0:
        return ('m' if v < 0 else '') + '2pow%d' % (abs(v).bit_length() - 1)
    return str(v).replace('-', 'm')


# --- NIfTI-1 / Analyze ---------------------------------------------------------------------

NIFTI1 = {  # field: (offset, struct code)
    'sizeof_hdr': (0, 'i'), 'dim0': (40, 'h'), 'dim1': (42, 'h'), 'dim2': (44, 'h'),
    'dim3': (46, 'h'), 'dim4': (48, 'h'), 'intent_code': (68, 'h'), 'datatype': (70, 'h'),
    'bitpix': (72, 'h'), 'qfac': (76, 'f'), 'pixdim1': (80, 'f'), 'pixdim2': (84, 'f'),
    'pixdim3': (88, 'f'), 'vox_offset': (108, 'f'), 'scl_slope': (112, 'f'),
    'scl_inter': (116, 'f'), 'cal_max': (124, 'f'), 'slice_duration': (132, 'f'),
    'qform_code': (252, 'h'), 'sform_code': (254, 'h'), 'quatern_b': (256, 'f'),
    'quatern_c': (260, 'f'), 'quatern_d': (264, 'f'), 'qoffset_x': (268, 'f'),
    'qoffset_z': (276, 'f'), 'srow_x0': (280, 'f'), 'srow_x3': (292, 'f'),
    'srow_y1': (300, 'f'), 'srow_z2': (320, 'f'), 'srow_z3': (324, 'f'),
}

WIDTH = {2: 1, 4: 2, 8: 4, 16: 4, 32: 8, 64: 8, 128: 3, 256: 1, 512: 2, 768: 4, 1024: 8,
         1280: 8}


def nifti1_header(dims=(N, N, N), datatype=2, bitpix=None, qform=1, sform=1, e='<',
                  magic=b'n+1\0', vox_offset=352.0, spacing=1.0):
    """A NIfTI-1 header with an identity qform and sform (either may be switched off)."""
    if bitpix is None:
        bitpix = 8 * WIDTH[datatype]
    h = bytearray(348)
    struct.pack_into(e + 'i', h, 0, 348)
    d = [len(dims)] + list(dims) + [1] * (7 - len(dims))
    struct.pack_into(e + '8h', h, 40, *d)
    struct.pack_into(e + 'hh', h, 70, datatype, bitpix)
    struct.pack_into(e + '8f', h, 76, 1.0, *([spacing] * 7))
    struct.pack_into(e + 'f', h, 108, vox_offset)
    struct.pack_into(e + 'f', h, 112, 1.0)  # scl_slope
    h[123] = 2  # xyzt_units: mm
    struct.pack_into(e + 'hh', h, 252, qform, sform)
    struct.pack_into(e + '12f', h, 280, spacing, 0, 0, 0, 0, spacing, 0, 0, 0, 0, spacing, 0)
    h[344:348] = magic
    return bytes(h)


def nifti1(data=LABELS, ext=True, **kw):
    """A whole .nii: header, the 4-byte extension flag, the voxels."""
    return nifti1_header(**kw) + (b'\0' * 4 if ext else b'') + data


def nifti_cases(rng, add):
    base = nifti1()
    q_only = nifti1(qform=1, sform=0)   # geometry from pixdim and the quaternion
    s_only = nifti1(qform=0, sform=1)   # geometry from the sform rows
    add('nifti_base', {'img.nii': base}, MUST_SUCCEED)
    add('nifti_big_endian', {'img.nii': nifti1(e='>')}, MAY_SUCCEED)

    def field(name, value, expect, start=base, tag=''):
        off, code = NIFTI1[name]
        add('nifti_%s%s_%s' % (tag, name, value_name(value)),
            {'img.nii': poke(start, off, code, value)}, expect)

    field('sizeof_hdr', 0, MUST_FAIL)
    for v in (0, 8):
        field('dim0', v, MUST_FAIL)
    field('dim1', 0, MUST_FAIL)
    field('dim3', 32767, MUST_FAIL)
    field('dim4', 0, MAY_SUCCEED)           # beyond dim0 = 3: ignored
    for v in (0, 1, 2304):                  # none, bit, RGBA
        field('datatype', v, MUST_FAIL)
    for dt in (16,):                        # wider voxels than the file holds
        add('nifti_datatype_%d_on_uint8_data' % dt,
            {'img.nii': nifti1(data=LABELS, datatype=dt)}, MUST_FAIL)
    field('bitpix', 16, MAY_SUCCEED)
    field('qfac', NAN, MAY_SUCCEED)
    field('pixdim1', NAN, MAY_SUCCEED)        # the sform gives the spacing too
    for v in (0.0, NAN):
        field('pixdim1', v, MUST_FAIL, q_only, 'qform_')
    field('pixdim1', -1.0, MAY_SUCCEED, q_only, 'qform_')
    field('pixdim2', NAN, MUST_FAIL, nifti1(qform=0, sform=0), 'noxform_')
    for v in (0.0, NAN, INF, 353.0, 4096.0):
        field('vox_offset', v, MUST_FAIL)
    field('vox_offset', 348.0, MAY_SUCCEED)   # overlaps the extension flag only
    for v in (NAN, 1e38):
        field('scl_slope', v, MAY_SUCCEED)
    field('scl_inter', 0.5, MAY_SUCCEED)
    field('qform_code', 32767, MAY_SUCCEED, q_only, 'qform_')
    for v in (NAN, INF):
        field('quatern_b', v, MUST_FAIL, q_only, 'qform_')
    field('qoffset_x', NAN, MUST_FAIL, q_only, 'qform_')
    for v in (NAN, -INF):
        field('srow_x0', v, MUST_FAIL, s_only, 'sform_')
    field('srow_x0', 1e38, MAY_SUCCEED, s_only, 'sform_')
    field('srow_x3', NAN, MUST_FAIL, s_only, 'sform_')
    field('srow_y1', INF, MUST_FAIL, s_only, 'sform_')
    field('srow_x0', NAN, MAY_SUCCEED, base, 'both_')     # a valid qform is there too
    add('nifti_magic_ni1', {'img.nii': nifti1(magic=b'ni1\0')}, MUST_FAIL)  # no .img beside it
    add('nifti_magic_n+2', {'img.nii': nifti1(magic=b'n+2\0')}, MAY_SUCCEED)
    add('nifti_sizeof_hdr_swapped_only',
        {'img.nii': poke(base, 0, 'i', 348, '>')}, MUST_FAIL)
    for n, data in cuts(base, (0, 347, 352, 1000, len(base) - 1)):
        add('nifti_cut_%d' % n, {'img.nii': data}, MUST_FAIL)
    # Sizes far beyond the file: must fail before allocating them.
    add('nifti_claims_1200cubed_int32',
        {'img.nii': nifti1(dims=(1200, 1200, 1200), datatype=8, data=LABELS * 2)}, MUST_FAIL)
    add('nifti_claims_32767sq_2d', {'img.nii': nifti1(dims=(32767, 32767, 1))}, MUST_FAIL)
    for i in range(3):
        add('nifti_flip_header_%d' % i, {'img.nii': flips(rng, base, 0, 348, 1 + i)},
            MAY_SUCCEED)

    # Degenerate content.
    def content(name, expect, **kw):
        add('nifti_' + name, {'img.nii': nifti1(**kw)}, expect)

    add('nifti_all_background', {'img.nii': nifti1(data=bytes(N ** 3))}, MUST_FAIL,
        names=False)
    one = bytearray(N ** 3)
    one[N ** 3 // 2 + N * N // 2] = 1
    content('one_voxel_label', MAY_SUCCEED, data=bytes(one))
    content('slab_12x12x1', MAY_SUCCEED, dims=(N, N, 1), data=LABELS[6 * N * N:7 * N * N])
    content('image_1d', MUST_FAIL, dims=(N,), data=b'\x01\x02' * (N // 2))
    content('checkerboard', MAY_SUCCEED,
            data=bytes(1 + (i + j + k) % 2 for k in range(N) for j in range(N) for i in range(N)))
    content('every_voxel_own_label', MAY_SUCCEED, datatype=4,
            data=pack_values('h', list(range(N ** 3))))
    floats = [float(v) for v in LABELS]
    content('float_integers', MAY_SUCCEED, datatype=16, data=pack_values('f', floats))
    for tag, bad in (('nan', NAN), ('minf', -INF), ('half', 1.5), ('1e30', 1e30)):
        vals = list(floats)
        vals[N ** 3 // 2 + 5] = bad
        content('float_voxel_' + tag, MUST_FAIL, datatype=16, data=pack_values('f', vals))
    content('int32_extremes', MAY_SUCCEED, datatype=8,
            data=pack_values('i', [(2 ** 31 - 1, -2 ** 31, 0)[v] for v in LABELS]))
    content('uint32_4e9', MUST_FAIL, datatype=768,
            data=pack_values('I', [4000000000 if v == 2 else v for v in LABELS]))
    content('rgb24', MUST_FAIL, datatype=128, data=LABELS * 3)
    content('4d_two_volumes', MUST_FAIL, dims=(N, N, N, 2), data=LABELS * 2)


def nifti_gz_cases(rng, add):
    base = nifti1()
    z = gz(base)
    add('niftigz_base', {'img.nii.gz': z}, MUST_SUCCEED)
    for n, data in cuts(z, (10, len(z) // 2, len(z) - 8, len(z) - 1)):
        add('niftigz_cut_%d' % n, {'img.nii.gz': data}, MUST_FAIL)
    add('niftigz_bad_crc', {'img.nii.gz': flips(rng, z, len(z) - 8, len(z) - 4, 1)}, MUST_FAIL)
    add('niftigz_bad_isize', {'img.nii.gz': z[:-4] + struct.pack('<I', len(base) + 1)},
        MUST_FAIL)
    for i in range(1):
        data = flips(rng, z, 12, len(z) - 10, 1)
        add('niftigz_flip_stream_%d' % i, {'img.nii.gz': data},
            MUST_FAIL if gz_fails(data) else MAY_SUCCEED)
    add('niftigz_trailing_garbage', {'img.nii.gz': z + b'garbage!' * 4}, MAY_SUCCEED)
    add('niftigz_two_members', {'img.nii.gz': gz(base[:352]) + gz(base[352:])}, MAY_SUCCEED)
    # 16 MB of background from 16 KB: fails (nothing to mesh) without much memory.
    add('niftigz_bomb_background', {'img.nii.gz': gz(nifti1(dims=(256,) * 3,
                                                            data=bytes(256 ** 3)))}, MUST_FAIL,
        names=False)
    add('niftigz_claims_1200cubed_int32',
        {'img.nii.gz': gz(nifti1(dims=(1200,) * 3, datatype=8, data=bytes(4096)))}, MUST_FAIL)


# --- NIfTI-2 -----------------------------------------------------------------------------

NIFTI2 = {'sizeof_hdr': (0, 'i'), 'datatype': (12, 'h'), 'bitpix': (14, 'h'),
          'dim0': (16, 'q'), 'dim1': (24, 'q'), 'dim3': (40, 'q'), 'pixdim1': (112, 'd'),
          'vox_offset': (168, 'q'), 'scl_slope': (176, 'd'), 'qform_code': (344, 'i'),
          'sform_code': (348, 'i'), 'quatern_b': (352, 'd'), 'qoffset_x': (376, 'd'),
          'srow_x0': (400, 'd'), 'srow_z3': (488, 'd')}


def nifti2(data=LABELS, dims=(N, N, N), datatype=2, qform=1, sform=1):
    h = bytearray(540)
    struct.pack_into('<i', h, 0, 540)
    h[4:12] = b'n+2\0\r\n\x1a\n'
    struct.pack_into('<hh', h, 12, datatype, 8 * WIDTH[datatype])
    struct.pack_into('<8q', h, 16, len(dims), *(list(dims) + [1] * (7 - len(dims))))
    struct.pack_into('<8d', h, 104, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
    struct.pack_into('<q', h, 168, 544)
    struct.pack_into('<d', h, 176, 1.0)
    struct.pack_into('<ii', h, 344, qform, sform)
    struct.pack_into('<12d', h, 400, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0)
    struct.pack_into('<i', h, 500, 2)  # xyzt_units
    return bytes(h) + b'\0' * 4 + data


def nifti2_cases(rng, add):
    base = nifti2()
    s_only = nifti2(qform=0, sform=1)
    add('nifti2_base', {'img.nii': base}, MUST_SUCCEED)

    def field(name, value, expect, start=base, tag=''):
        off, code = NIFTI2[name]
        add('nifti2_%s%s_%s' % (tag, name, value_name(value)),
            {'img.nii': poke(start, off, code, value)}, expect)

    field('sizeof_hdr', 0, MUST_FAIL)
    field('datatype', 0, MUST_FAIL)
    field('dim0', 2 ** 62, MUST_FAIL)
    for v in (2 ** 40, 2 ** 63 - 1):
        field('dim1', v, MUST_FAIL)
    for v in (0, -1, 2 ** 62):
        field('vox_offset', v, MUST_FAIL)
    field('srow_x0', NAN, MUST_FAIL, s_only, 'sform_')
    field('srow_z3', INF, MUST_FAIL, s_only, 'sform_')
    # 2^21 * 2^21 * 2^22 voxels: the product wraps to 0 in 64 bits.
    add('nifti2_dims_product_wraps',
        {'img.nii': nifti2(dims=(2 ** 21, 2 ** 21, 2 ** 22))}, MUST_FAIL)
    add('nifti2_claims_1200cubed_int32',
        {'img.nii': nifti2(dims=(1200,) * 3, datatype=8, data=bytes(4096))}, MUST_FAIL)
    for n, data in cuts(base, (100, 540, len(base) - 1)):
        add('nifti2_cut_%d' % n, {'img.nii': data}, MUST_FAIL)
    vals = [float(v) for v in LABELS]
    vals[100] = NAN
    add('nifti2_float_voxel_nan', {'img.nii': nifti2(data=pack_values('f', vals), datatype=16)},
        MUST_FAIL)
    for i in range(1):
        add('nifti2_flip_header_%d' % i, {'img.nii': flips(rng, base, 0, 540, 2)}, MAY_SUCCEED)


def analyze_cases(rng, add):
    # Analyze 7.5: a NIfTI-1-sized header without magic and the voxels in a .img beside it.
    hdr = nifti1_header(qform=0, sform=0, magic=b'\0\0\0\0', vox_offset=0.0)
    add('analyze_base', {'img.hdr': hdr, 'img.img': LABELS}, MUST_SUCCEED)
    add('analyze_named_by_img', {'img.hdr': hdr, 'img.img': LABELS}, MAY_SUCCEED,
        main='img.img')
    add('analyze_img_missing', {'img.hdr': hdr}, MUST_FAIL)
    add('analyze_img_is_directory', {'img.hdr': hdr, 'img.img': DIR}, MUST_FAIL)
    add('analyze_img_cut', {'img.hdr': hdr, 'img.img': LABELS[:1000]}, MUST_FAIL)
    add('analyze_img_longer', {'img.hdr': hdr, 'img.img': LABELS + b'\1' * 64}, MAY_SUCCEED)
    add('analyze_hdr_cut_200', {'img.hdr': hdr[:200], 'img.img': LABELS}, MUST_FAIL)
    add('analyze_dim1_0', {'img.hdr': poke(hdr, 42, 'h', 0), 'img.img': LABELS}, MUST_FAIL)
    add('analyze_pixdim1_nan', {'img.hdr': poke(hdr, 80, 'f', NAN), 'img.img': LABELS},
        MUST_FAIL)
    add('analyze_orient_255', {'img.hdr': hdr[:252] + b'\xff' + hdr[253:], 'img.img': LABELS},
        MAY_SUCCEED)
    add('analyze_img_gz', {'img.hdr': hdr, 'img.img.gz': gz(LABELS)}, MAY_SUCCEED)


# --- NRRD --------------------------------------------------------------------------------

NRRD_FIELDS = [('type', 'uint8'), ('dimension', '3'), ('sizes', '12 12 12'),
               ('spacings', '1 1 1'), ('endian', 'little'), ('encoding', 'raw')]


def nrrd_text(fields, magic='NRRD0004'):
    return (magic + '\n' + ''.join('%s: %s\n' % kv for kv in fields)).encode()


def nrrd(data=LABELS, change=None, drop=(), add_fields=(), magic='NRRD0004', fields=None):
    """An attached NRRD; change replaces field values, drop removes fields."""
    fs = [(k, (change or {}).get(k, v)) for k, v in (fields or NRRD_FIELDS) if k not in drop]
    return nrrd_text(fs + list(add_fields), magic) + b'\n' + data


SPACE_FIELDS = [('type', 'uint8'), ('dimension', '3'), ('space', 'left-posterior-superior'),
                ('sizes', '12 12 12'), ('space directions', '(1,0,0) (0,1,0) (0,0,1)'),
                ('space origin', '(0,0,0)'), ('endian', 'little'), ('encoding', 'raw')]


def nrrd_cases(rng, add):
    base = nrrd()
    add('nrrd_base', {'img.nrrd': base}, MUST_SUCCEED)
    add('nrrd_space_base', {'img.nrrd': nrrd(fields=SPACE_FIELDS)}, MUST_SUCCEED)

    def case(name, expect, **kw):
        add('nrrd_' + name, {'img.nrrd': nrrd(**kw)}, expect)

    for magic in ('NRRD0099', 'nrrd0004'):
        case('magic_' + magic, MUST_FAIL, magic=magic)
    for t in ('bogus', 'float'):
        case('type_' + t, MUST_FAIL, change={'type': t})
    for d in ('0', '2'):
        case('dimension_' + d.replace('-', 'm'), MUST_FAIL, change={'dimension': d})
    for tag, s in (('0', '0 12 12'), ('1200cubed', '1200 1200 1200'),
                   ('2pow64', '18446744073709551617 1 1')):
        case('sizes_' + tag, MUST_FAIL, change={'sizes': s})
    for tag, s, expect in (('0', '0 1 1', MUST_FAIL), ('nan', 'nan nan nan', MAY_SUCCEED),
                           ('m1', '-1 1 1', MAY_SUCCEED)):
        case('spacings_' + tag, expect, change={'spacings': s})
    for tag, s in (('nan', '(nan,0,0) (0,1,0) (0,0,1)'), ('zero', '(0,0,0) (0,1,0) (0,0,1)')):
        case('space_directions_' + tag, MUST_FAIL, fields=SPACE_FIELDS,
             change={'space directions': s})
    for tag, s in (('nan', '(nan,0,0)'),):
        case('space_origin_' + tag, MUST_FAIL, fields=SPACE_FIELDS, change={'space origin': s})
    # zlib's gzread passes data without a gzip header through unchanged, so a reader may
    # accept raw data under "encoding: gzip"
    case('encoding_gzip_on_raw_data', MAY_SUCCEED, change={'encoding': 'gzip'})
    case('encoding_ascii_on_raw_data', MUST_FAIL, change={'encoding': 'ascii'})
    case('byte_skip_m2', MUST_FAIL, add_fields=[('byte skip', '-2')])
    case('byte_skip_m1', MAY_SUCCEED, add_fields=[('byte skip', '-1')])
    case('data_file_missing', MUST_FAIL, add_fields=[('data file', 'missing.raw')])
    add('nrrd_no_blank_line', {'img.nrrd': nrrd_text(NRRD_FIELDS) + LABELS}, MUST_FAIL)
    add('nrrd_header_only', {'img.nrrd': nrrd(data=b'')}, MUST_FAIL)
    for n, data in cuts(base, (20, len(base) - 1)):
        add('nrrd_cut_%d' % n, {'img.nrrd': data}, MUST_FAIL)
    case('gzip_valid', MAY_SUCCEED, data=gz(LABELS), change={'encoding': 'gzip'})
    zd = gz(LABELS)
    case('gzip_cut', MUST_FAIL, data=zd[:len(zd) // 2], change={'encoding': 'gzip'})
    text = ' '.join(str(v) for v in LABELS).encode() + b'\n'
    case('ascii_valid', MAY_SUCCEED, data=text, change={'encoding': 'ascii'})
    case('ascii_too_few', MUST_FAIL, data=text[:len(text) // 2], change={'encoding': 'ascii'})
    vals = [float(v) for v in LABELS]
    vals[50] = NAN
    case('float_voxel_nan', MUST_FAIL, data=pack_values('f', vals), change={'type': 'float'})
    case('long_line', MAY_SUCCEED, add_fields=[('# comment', 'x' * 200000)])
    for i in range(2):
        hl = len(base) - len(LABELS)
        add('nrrd_flip_header_%d' % i, {'img.nrrd': flips(rng, base, 0, hl, 1 + i)}, MAY_SUCCEED)


def nhdr_cases(rng, add):
    def nhdr(data_file='img.raw', extra=()):
        return nrrd_text(NRRD_FIELDS + [('data file', data_file)] + list(extra))

    add('nhdr_base', {'img.nhdr': nhdr(), 'img.raw': LABELS}, MUST_SUCCEED)
    add('nhdr_raw_missing', {'img.nhdr': nhdr()}, MUST_FAIL)
    add('nhdr_raw_is_directory', {'img.nhdr': nhdr(), 'img.raw': DIR}, MUST_FAIL)
    add('nhdr_raw_cut', {'img.nhdr': nhdr(), 'img.raw': LABELS[:-1]}, MUST_FAIL)
    add('nhdr_data_file_is_itself', {'img.nhdr': nhdr('img.nhdr')}, MUST_FAIL)
    add('nhdr_data_file_dev_null', {'img.nhdr': nhdr('/dev/null')}, MUST_FAIL)
    # A pattern over two billion slice files that do not exist: must not try each one.
    add('nhdr_data_file_pattern_huge', {'img.nhdr': nhdr('s%03d.raw 0 2147483647 1 2')},
        MUST_FAIL)
    add('nhdr_data_file_list_missing', {'img.nhdr': nhdr('LIST') + b'a.raw\nb.raw\n'},
        MUST_FAIL)
    add('nhdr_byte_skip_m1_longer_raw',
        {'img.nhdr': nhdr(extra=[('byte skip', '-1')]), 'img.raw': b'\7' * 99 + LABELS},
        MAY_SUCCEED)
    add('nhdr_gzip_raw_cut', {'img.nhdr': nrrd_text(
        [(k, 'gzip' if k == 'encoding' else v) for k, v in NRRD_FIELDS] +
        [('data file', 'img.raw.gz')]), 'img.raw.gz': gz(LABELS)[:30]}, MUST_FAIL)


# --- MetaImage ---------------------------------------------------------------------------

META_FIELDS = [('ObjectType', 'Image'), ('NDims', '3'), ('BinaryData', 'True'),
               ('BinaryDataByteOrderMSB', 'False'), ('CompressedData', 'False'),
               ('TransformMatrix', '1 0 0 0 1 0 0 0 1'), ('Offset', '0 0 0'),
               ('ElementSpacing', '1 1 1'), ('DimSize', '12 12 12'),
               ('ElementType', 'MET_UCHAR'), ('ElementDataFile', 'LOCAL')]


def meta_text(change=None, drop=(), add_fields=()):
    fs = [(k, (change or {}).get(k, v)) for k, v in META_FIELDS if k not in drop]
    # ElementDataFile must stay the last field: extra fields go before it
    fs = fs[:-1] + list(add_fields) + fs[-1:] if fs[-1][0] == 'ElementDataFile' \
        else fs + list(add_fields)
    return ''.join('%s = %s\n' % kv for kv in fs).encode()


def mha(data=LABELS, **kw):
    return meta_text(**kw) + data


def mha_cases(rng, add):
    base = mha()
    add('mha_base', {'img.mha': base}, MUST_SUCCEED)

    def case(name, expect, **kw):
        add('mha_' + name, {'img.mha': mha(**kw)}, expect)

    for v in ('0', '-1'):
        case('ndims_' + v.replace('-', 'm'), MUST_FAIL, change={'NDims': v})
    for tag, s in (('0', '0 12 12'), ('1200cubed', '1200 1200 1200')):
        case('dimsize_' + tag, MUST_FAIL, change={'DimSize': s})
    for tag, s, expect in (('nan', 'nan 1 1', MUST_FAIL), ('0', '0 1 1', MUST_FAIL),
                           ('inf', '1 inf 1', MUST_FAIL)):
        case('spacing_' + tag, expect, change={'ElementSpacing': s})
    case('offset_nan', MUST_FAIL, change={'Offset': 'nan 0 0'})
    for t in ('MET_BOGUS', 'MET_FLOAT'):
        case('type_' + t, MUST_FAIL, change={'ElementType': t})
    case('channels_1000', MUST_FAIL, add_fields=[('ElementNumberOfChannels', '1000')])
    case('compressed_raw_data', MUST_FAIL, change={'CompressedData': 'True'})
    z = zlib.compress(LABELS)
    case('compressed_valid', MAY_SUCCEED, data=z, change={'CompressedData': 'True'},
         add_fields=[('CompressedDataSize', str(len(z)))])
    case('compressed_cut', MUST_FAIL, data=z[:len(z) // 2], change={'CompressedData': 'True'},
         add_fields=[('CompressedDataSize', str(len(z)))])
    case('compressed_too_few_voxels', MUST_FAIL, data=zlib.compress(LABELS[:999]),
         change={'CompressedData': 'True'})
    case('header_size_huge', MUST_FAIL, add_fields=[('HeaderSize', '100000')])
    case('data_file_missing', MUST_FAIL, change={'ElementDataFile': 'missing.raw'})
    case('data_file_pattern_huge', MUST_FAIL,
         change={'ElementDataFile': 's%03d.raw 0 2147483647 1'})
    case('data_file_is_itself', MAY_SUCCEED, change={'ElementDataFile': 'img.mha'})
    case('no_data_file_field', MUST_FAIL, drop=('ElementDataFile',))
    case('ascii_on_binary_data', MUST_FAIL, change={'BinaryData': 'False'})
    for n, data in cuts(base, (len(base) - len(LABELS), len(base) - 1)):
        add('mha_cut_%d' % n, {'img.mha': data}, MUST_FAIL)
    for i in range(2):
        hl = len(base) - len(LABELS)
        add('mha_flip_header_%d' % i, {'img.mha': flips(rng, base, 0, hl, 1 + i)}, MAY_SUCCEED)


def mhd_cases(rng, add):
    def mhd(**kw):
        kw.setdefault('change', {})
        kw['change'].setdefault('ElementDataFile', 'img.raw')
        return meta_text(**kw)

    add('mhd_base', {'img.mhd': mhd(), 'img.raw': LABELS}, MUST_SUCCEED)
    add('mhd_raw_missing', {'img.mhd': mhd()}, MUST_FAIL)
    add('mhd_raw_is_directory', {'img.mhd': mhd(), 'img.raw': DIR}, MUST_FAIL)
    add('mhd_raw_cut', {'img.mhd': mhd(), 'img.raw': LABELS[:-10]}, MUST_FAIL)
    add('mhd_raw_empty', {'img.mhd': mhd(), 'img.raw': b''}, MUST_FAIL)
    add('mhd_header_size_m1_longer_raw',
        {'img.mhd': mhd(add_fields=[('HeaderSize', '-1')]), 'img.raw': b'\5' * 77 + LABELS},
        MAY_SUCCEED)
    add('mhd_header_size_beyond_raw',
        {'img.mhd': mhd(add_fields=[('HeaderSize', '2000')]), 'img.raw': LABELS}, MUST_FAIL)
    add('mhd_data_file_list_missing',
        {'img.mhd': mhd(change={'ElementDataFile': 'LIST'}) + b'a.raw\nb.raw\n'}, MUST_FAIL)


# --- MRC ---------------------------------------------------------------------------------

MRC = {'nx': (0, 'i'), 'ny': (4, 'i'), 'nz': (8, 'i'), 'mode': (12, 'i'), 'mx': (28, 'i'),
       'cella_x': (40, 'f'), 'cella_z': (48, 'f'), 'cellb_alpha': (52, 'f'), 'mapc': (64, 'i'),
       'nsymbt': (92, 'i'), 'origin_x': (196, 'f')}


def mrc(data=LABELS, dims=(N, N, N), mode=0, e='<'):
    h = bytearray(1024)
    struct.pack_into(e + '4i', h, 0, dims[0], dims[1], dims[2], mode)
    struct.pack_into(e + '3i', h, 28, *dims)                     # mx my mz
    struct.pack_into(e + '6f', h, 40, dims[0], dims[1], dims[2], 90, 90, 90)  # 1 A voxels
    struct.pack_into(e + '3i', h, 64, 1, 2, 3)                   # mapc mapr maps
    struct.pack_into(e + '3f', h, 76, 0, 2, 1)                   # dmin dmax dmean
    struct.pack_into(e + 'i', h, 88, 1)                          # ispg
    struct.pack_into(e + 'i', h, 108, 20140)                     # nversion
    h[208:212] = b'MAP '
    h[212:214] = b'\x44\x44' if e == '<' else b'\x11\x11'
    return bytes(h) + data


def mrc_cases(rng, add):
    base = mrc()
    add('mrc_base', {'img.mrc': base}, MUST_SUCCEED)
    add('mrc_big_endian', {'img.mrc': mrc(e='>')}, MAY_SUCCEED)

    def field(name, value, expect):
        off, code = MRC[name]
        add('mrc_%s_%s' % (name, value_name(value)), {'img.mrc': poke(base, off, code, value)},
            expect)

    field('nx', 0, MUST_FAIL)
    field('ny', -1, MUST_FAIL)
    for v in (-1, 3, 1, 2):   # unknown, complex, or wider than the data
        field('mode', v, MUST_FAIL)
    field('mx', 0, MAY_SUCCEED)
    for v in (NAN, INF):
        field('cella_x', v, MUST_FAIL)
    for v in (0.0, -1.0):
        field('cella_z', v, MAY_SUCCEED)
    for v in (-1, 16, 2 ** 31 - 1):
        field('nsymbt', v, MUST_FAIL)
    add('mrc_machst_big_on_little', {'img.mrc': base[:212] + b'\x11\x11' + base[214:]},
        MAY_SUCCEED)
    for n, data in cuts(base, (10, 1023, 1024, len(base) - 1)):
        add('mrc_cut_%d' % n, {'img.mrc': data}, MUST_FAIL)
    floats = [float(v) for v in LABELS]
    for tag, bad in (('nan', NAN), ('half', 0.5)):
        vals = list(floats)
        vals[300] = bad
        add('mrc_float_voxel_' + tag, {'img.mrc': mrc(pack_values('f', vals), mode=2)},
            MUST_FAIL)
    add('mrc_claims_1200cubed_float', {'img.mrc': mrc(bytes(4096), (1200,) * 3, mode=2)},
        MUST_FAIL)
    for i in range(3):
        add('mrc_flip_header_%d' % i, {'img.mrc': flips(rng, base, 0, 224, 1 + i)}, MAY_SUCCEED)


# --- TIFF --------------------------------------------------------------------------------

TIFF_SIZES = {1: 1, 2: 1, 3: 2, 4: 4, 5: 8, 11: 4, 12: 8, 16: 8}
TIFF_CODES = {1: 'B', 2: 'B', 3: 'H', 4: 'I', 5: 'I', 11: 'f', 12: 'd', 16: 'Q'}


def tiff(pages=None, e='<', edit=None, chain=None, first=None, magic=None):
    """A multi-page uncompressed TIFF, one strip per page: header, the strips, then the page
    directories, then their out-of-line values. edit(p, tags) may change page p's tags
    ({tag: (type, values)}); chain(offsets) gives the next-page links; first the first one."""
    if pages is None:
        pages = [(N, N, LABELS[k * N * N:(k + 1) * N * N]) for k in range(N)]
    out = bytearray(b'II' if e == '<' else b'MM')
    out += struct.pack(e + 'H', 42 if magic is None else magic) + b'\0\0\0\0'
    strips = []
    for w, h, data in pages:
        strips.append(len(out))
        out += data
    if len(out) % 2:
        out += b'\0'
    dirs = []
    for p, (w, h, data) in enumerate(pages):
        tags = {256: (4, [w]), 257: (4, [h]), 258: (3, [8]), 259: (3, [1]), 262: (3, [1]),
                273: (4, [strips[p]]), 277: (3, [1]), 278: (4, [h]), 279: (4, [len(data)]),
                284: (3, [1]), 339: (3, [1])}
        if edit:
            edit(p, tags)
        dirs.append(tags)
    offsets = []
    pos = len(out)
    for tags in dirs:
        offsets.append(pos)
        pos += 2 + 12 * len(tags) + 4
    links = chain(offsets) if chain else offsets[1:] + [0]
    extra = bytearray()
    blob_start = pos
    for p, tags in enumerate(dirs):
        out += struct.pack(e + 'H', len(tags))
        for tag in sorted(tags):
            typ, values = tags[tag][:2]
            code = TIFF_CODES.get(typ, 'I')
            raw = struct.pack('%s%d%s' % (e, len(values), code), *values)
            count = len(values) // 2 if typ == 5 else len(values)
            if len(tags[tag]) > 2:
                count = tags[tag][2]     # a count that lies
            if len(raw) <= 4:
                field = raw.ljust(4, b'\0')
            else:
                field = struct.pack(e + 'I', blob_start + len(extra))
                extra += raw
            out += struct.pack(e + 'HHI', tag, typ, count) + field
        out += struct.pack(e + 'I', links[p])
    out += extra
    first_ifd = offsets[0] if first is None else first
    struct.pack_into(e + 'I', out, 4, first_ifd)
    return bytes(out)


def tiff_cases(rng, add):
    base = tiff()
    add('tiff_base', {'img.tif': base}, MUST_SUCCEED)
    add('tiff_big_endian', {'img.tif': tiff(e='>')}, MAY_SUCCEED)

    def tag_case(name, tag, typ, values, expect, page=None, count=None):
        def edit(p, tags):
            if page is None or p == page:
                if typ is None:
                    tags.pop(tag, None)
                else:
                    tags[tag] = (typ, values) if count is None else (typ, values, count)
        add('tiff_' + name, {'img.tif': tiff(edit=edit)}, expect)

    for v in (2 ** 31 - 1,):
        tag_case('width_%s' % value_name(v), 256, 4, [v], MUST_FAIL)
    tag_case('height_max32', 257, 4, [2 ** 31 - 1], MUST_FAIL)
    for v in (0, 16):
        tag_case('bits_per_sample_%s' % value_name(v), 258, 3, [v], MUST_FAIL)
    for v in (3,):
        tag_case('samples_per_pixel_%s' % value_name(v), 277, 3, [v], MUST_FAIL)
    for v in (5, 32773):             # LZW, PackBits: raw bytes do not decode
        tag_case('compression_%d' % v, 259, 3, [v], MUST_FAIL)
    tag_case('strip_offset_beyond', 273, 4, [2 ** 31 - 1], MUST_FAIL, page=5)
    tag_case('strip_bytes_huge', 279, 4, [2 ** 31 - 1], MUST_FAIL, page=7)
    tag_case('strip_offsets_table_beyond', 273, 4, [1] * 12, MUST_FAIL, page=2, count=2 ** 20)
    tag_case('no_strip_offsets', 273, None, None, MUST_FAIL, page=4)
    # invalid, but libtiff reads the bytes as they are: a reader may ignore it
    tag_case('sample_format_float_8bit', 339, 3, [3], MAY_SUCCEED)
    add('tiff_pages_loop', {'img.tif': tiff(chain=lambda o: o[1:] + [o[0]])}, MUST_FAIL)
    add('tiff_page_points_to_itself', {'img.tif': tiff(chain=lambda o: [o[0]] + o[2:] + [0])},
        MUST_FAIL)
    add('tiff_next_page_beyond', {'img.tif': tiff(chain=lambda o: o[1:-1] + [2 ** 31, 0])},
        MUST_FAIL)
    add('tiff_first_page_0', {'img.tif': tiff(first=0)}, MUST_FAIL)
    add('tiff_byte_order_bogus', {'img.tif': b'XX' + base[2:]}, MUST_FAIL)
    add('tiff_magic_bigtiff', {'img.tif': tiff(magic=43)}, MUST_FAIL)
    first = struct.unpack('<I', base[4:8])[0]
    add('tiff_entry_count_huge', {'img.tif': poke(base, first, 'H', 65535)}, MUST_FAIL)
    pages = [(N, N, LABELS[k * N * N:(k + 1) * N * N]) for k in range(N)]
    pages[6] = (N // 2, N // 2, LABELS[6 * N * N:6 * N * N + N * N // 4])
    add('tiff_pages_differ_in_size', {'img.tif': tiff(pages)}, MAY_SUCCEED)
    add('tiff_one_page', {'img.tif': tiff(pages[5:6])}, MAY_SUCCEED)
    for n, data in cuts(base, (7, 1000, len(LABELS) + 8, len(base) - 1)):
        add('tiff_cut_%d' % n, {'img.tif': data}, MUST_FAIL)
    for i in range(3):
        add('tiff_flip_directories_%d' % i,
            {'img.tif': flips(rng, base, len(LABELS) + 8, len(base), 1 + i)}, MAY_SUCCEED)


# --- legacy VTK --------------------------------------------------------------------------

VTK_LINES = [('version', '# vtk DataFile Version 3.0'), ('title', 'labels'),
             ('format', 'BINARY'), ('dataset', 'DATASET STRUCTURED_POINTS'),
             ('dimensions', 'DIMENSIONS 12 12 12'), ('spacing', 'SPACING 1 1 1'),
             ('origin', 'ORIGIN 0 0 0'), ('point_data', 'POINT_DATA 1728'),
             ('scalars', 'SCALARS labels unsigned_char 1'), ('lut', 'LOOKUP_TABLE default')]


def vtk(data=LABELS, change=None, drop=()):
    lines = [(change or {}).get(k, v) for k, v in VTK_LINES if k not in drop]
    return ('\n'.join(lines) + '\n').encode() + data


def vtk_cases(rng, add):
    base = vtk()
    text = (' '.join(str(v) for v in LABELS) + '\n').encode()
    add('vtk_base', {'img.vtk': base}, MUST_SUCCEED)
    add('vtk_ascii_base', {'img.vtk': vtk(text, {'format': 'ASCII'})}, MUST_SUCCEED)

    def case(name, expect, data=LABELS, **kw):
        add('vtk_' + name, {'img.vtk': vtk(data, **kw)}, expect)

    case('version_99', MAY_SUCCEED, change={'version': '# vtk DataFile Version 99.0'})
    case('version_garbage', MUST_FAIL, change={'version': 'hello world'})
    case('no_title_line', MUST_FAIL, drop=('title',))
    case('ascii_on_binary_data', MUST_FAIL, change={'format': 'ASCII'})
    case('format_bogus', MUST_FAIL, change={'format': 'BINARIES'})
    for ds in ('POLYDATA',):
        case('dataset_' + ds.lower(), MUST_FAIL, change={'dataset': 'DATASET ' + ds})
    for tag, s in (('0', '0 12 12'), ('1200cubed', '1200 1200 1200'), ('two', '12 12')):
        case('dimensions_' + tag, MUST_FAIL, change={'dimensions': 'DIMENSIONS ' + s})
    for tag, s, expect in (('nan', 'nan 1 1', MUST_FAIL), ('0', '0 1 1', MUST_FAIL),
                           ('inf', '1 1 inf', MUST_FAIL)):
        case('spacing_' + tag, expect, change={'spacing': 'SPACING ' + s})
    case('origin_nan', MUST_FAIL, change={'origin': 'ORIGIN nan 0 0'})
    for v in ('1728000000',):
        case('point_data_' + v, MAY_SUCCEED, change={'point_data': 'POINT_DATA ' + v})
    for tag, s in (('bogus', 'labels bogus 1'), ('float', 'labels float 1'),
                   ('components_1000', 'labels unsigned_char 1000')):
        case('scalars_' + tag, MUST_FAIL, change={'scalars': 'SCALARS ' + s})
    case('header_only', MUST_FAIL, data=b'')
    for n, data in cuts(base, (30, len(base) - 1)):
        add('vtk_cut_%d' % n, {'img.vtk': data}, MUST_FAIL)
    case('ascii_too_few', MUST_FAIL, data=text[:len(text) // 2], change={'format': 'ASCII'})
    case('ascii_nan_floats', MUST_FAIL, data=text.replace(b'2', b'nan'),
         change={'format': 'ASCII', 'scalars': 'SCALARS labels float 1'})
    case('ascii_halves', MUST_FAIL, data=text.replace(b'2', b'2.5'),
         change={'format': 'ASCII', 'scalars': 'SCALARS labels float 1'})
    for i in range(1):
        hl = len(base) - len(LABELS)
        add('vtk_flip_header_%d' % i, {'img.vtk': flips(rng, base, 0, hl, 1 + i)}, MAY_SUCCEED)


# --- FreeSurfer MGH / MGZ ----------------------------------------------------------------

MGH = {'version': (0, 'i'), 'width': (4, 'i'), 'height': (8, 'i'), 'depth': (12, 'i'),
       'nframes': (16, 'i'), 'type': (20, 'i'), 'dof': (24, 'i'), 'goodras': (28, 'h'),
       'xsize': (30, 'f'), 'zsize': (38, 'f'), 'mdc0': (42, 'f'), 'mdc4': (58, 'f'),
       'c_ras0': (78, 'f'), 'c_ras2': (86, 'f')}
MGH_TYPES = {0: 'B', 1: 'i', 3: 'f', 4: 'h'}


def mgh(data=LABELS, dims=(N, N, N), mtype=0, frames=1, goodras=1):
    """A FreeSurfer .mgh: 284-byte big-endian header, then big-endian voxels."""
    h = bytearray(284)
    struct.pack_into('>7i', h, 0, 1, dims[0], dims[1], dims[2], frames, mtype, 0)
    struct.pack_into('>h', h, 28, goodras)
    struct.pack_into('>3f', h, 30, 1.0, 1.0, 1.0)
    struct.pack_into('>9f', h, 42, 1, 0, 0, 0, 1, 0, 0, 0, 1)
    struct.pack_into('>3f', h, 78, 0, 0, 0)
    return bytes(h) + data


def mgh_cases(rng, add):
    base = mgh()
    add('mgh_base', {'img.mgh': base}, MUST_SUCCEED)
    no_ras = mgh(goodras=0)

    def field(name, value, expect, start=base, tag=''):
        off, code = MGH[name]
        add('mgh_%s%s_%s' % (tag, name, value_name(value)),
            {'img.mgh': poke(start, off, code, value, '>')}, expect)

    field('version', 0, MUST_FAIL)
    field('width', 0, MUST_FAIL)
    field('depth', -1, MUST_FAIL)
    for v in (0, 2):
        field('nframes', v, MUST_FAIL)
    for v in (-1, 99, 1, 3):   # unknown types, or wider than the data
        field('type', v, MUST_FAIL)
    field('goodras', 0, MAY_SUCCEED)
    for v in (0.0, NAN, INF):
        field('xsize', v, MUST_FAIL)
    field('mdc0', NAN, MUST_FAIL)
    field('mdc0', NAN, MAY_SUCCEED, no_ras, 'noras_')   # ignored without goodRASflag
    field('c_ras2', NAN, MUST_FAIL)
    for n, data in cuts(base, (0, 283, 284, len(base) - 1)):
        add('mgh_cut_%d' % n, {'img.mgh': data}, MUST_FAIL)
    tags = struct.pack('>4f', 2.0, 90.0, 3.0, 1.0)   # TR, flip angle, TE, TI after the data
    add('mgh_trailing_scan_parameters', {'img.mgh': base + tags}, MAY_SUCCEED)
    add('mgh_claims_1200cubed_int32', {'img.mgh': mgh(bytes(4096), (1200,) * 3, 1)}, MUST_FAIL)
    for mtype in (4,):
        add('mgh_type_%d_valid' % mtype,
            {'img.mgh': mgh(pack_values(MGH_TYPES[mtype], list(LABELS), '>'), mtype=mtype)},
            MAY_SUCCEED)
    floats = [float(v) for v in LABELS]
    for tag, bad in (('nan', NAN), ('half', 2.5)):
        vals = list(floats)
        vals[900] = bad
        add('mgh_float_voxel_' + tag, {'img.mgh': mgh(pack_values('f', vals, '>'), mtype=3)},
            MUST_FAIL)
    add('mgh_all_background', {'img.mgh': mgh(bytes(N ** 3))}, MUST_FAIL, names=False)
    add('mgh_4d_two_frames', {'img.mgh': mgh(LABELS * 2, frames=2)}, MUST_FAIL)
    for i in range(2):
        add('mgh_flip_header_%d' % i, {'img.mgh': flips(rng, base, 0, 90, 1 + i)}, MAY_SUCCEED)


def mgz_cases(rng, add):
    base = mgh()
    z = gz(base)
    add('mgz_base', {'img.mgz': z}, MUST_SUCCEED)
    for n, data in cuts(z, (len(z) // 2, len(z) - 4)):
        add('mgz_cut_%d' % n, {'img.mgz': data}, MUST_FAIL)
    add('mgz_bad_crc', {'img.mgz': flips(rng, z, len(z) - 8, len(z) - 4, 1)}, MUST_FAIL)
    add('mgz_width_0', {'img.mgz': gz(poke(base, 4, 'i', 0, '>'))}, MUST_FAIL)
    add('mgz_gzip_named_mgh', {'img.mgh': z}, MAY_SUCCEED)
    add('mgz_bomb_background', {'img.mgz': gz(mgh(bytes(256 ** 3), (256,) * 3))}, MUST_FAIL,
        names=False)
    add('mgz_claims_1200cubed_int32', {'img.mgz': gz(mgh(bytes(4096), (1200,) * 3, 1))},
        MUST_FAIL)


# --- deal.II parameter files -------------------------------------------------------------

def prm_cases(rng, add):
    img = {'img.nii': nifti1()}

    def case(name, text, expect, extra=None, prm='p.prm', image=True):
        files = dict(img)
        if text is not None:
            files[prm] = text
        files.update(extra or {})
        add('prm_' + name, files, expect,
            args=['mesh'] + (['{in}/img.nii'] if image else []) +
            ['-o', '{out}/m.vtu', '--parameters', '{in}/' + prm])

    case('valid', 'subsection Mesh\n  set Size = 1\nend\n', MUST_SUCCEED)
    case('empty', '', MAY_SUCCEED)
    case('binary_garbage', bytes(rng.randrange(256) for _ in range(2048)), MUST_FAIL)
    case('include_self', 'include @IN@/p.prm\n', MUST_FAIL)
    case('include_self_uppercase', 'INCLUDE @IN@/p.prm\n', MUST_FAIL)
    case('include_each_other', 'include @IN@/q.prm\n', MUST_FAIL,
         {'q.prm': 'include @IN@/p.prm\n'})
    case('include_missing', 'include @IN@/missing.prm\n', MUST_FAIL)
    case('include_relative_missing', 'include q.prm\n', MUST_FAIL)  # cwd is the output dir
    case('include_directory', 'include @IN@\n', MUST_FAIL)
    case('include_garbage', 'include @IN@/g.prm\n', MUST_FAIL,
         {'g.prm': bytes(rng.randrange(256) for _ in range(512))})
    case('include_valid', 'include @IN@/q.prm\n', MAY_SUCCEED,
         {'q.prm': 'subsection Mesh\n  set Size = 1\nend\n'})
    case('include_the_image', 'include @IN@/img.nii\n', MUST_FAIL)
    case('unknown_entry', 'subsection Mesh\n  set Frobnicate = 1\nend\n', MUST_FAIL)
    case('unknown_subsection', 'subsection Nowhere\n  set Size = 1\nend\n', MUST_FAIL)
    case('unterminated_subsection', 'subsection Mesh\n  set Size = 1\n', MUST_FAIL)
    case('end_at_top_level', 'end\n', MUST_FAIL)
    case('deep_nesting', 'subsection Mesh\n' * 5000 + 'end\n' * 5000, MUST_FAIL)
    case('set_without_equals', 'subsection Mesh\n  set Size 1\nend\n', MUST_FAIL)
    for tag, v in (('nan', 'nan'), ('m1', '-1')):
        case('size_' + tag, 'subsection Mesh\n  set Size = %s\nend\n' % v, MUST_FAIL)
    case('elements_bogus', 'subsection Mesh\n  set Elements = prisms\nend\n', MUST_FAIL)
    case('labels_absent', 'subsection Mesh\n  set Labels = 99\nend\n', MUST_FAIL)
    case('spacing_nan', 'subsection Input\n  set Spacing = nan,1,1\nend\n', MUST_FAIL)
    case('bool_maybe', 'subsection Input\n  set Mesh background = maybe\nend\n', MUST_FAIL)
    case('fraction_files_missing',
         'subsection Input\n  set Fraction files = @IN@/none.nii\n'
         '  set Fraction labels = 1\nend\n', MUST_FAIL, image=False)
    case('long_comment_line', '# ' + 'x' * 500000 + '\n', MAY_SUCCEED)
    case('crlf', 'subsection Mesh\r\n  set Size = 1\r\nend\r\n', MAY_SUCCEED)
    case('is_the_image', None, MUST_FAIL, prm='img.nii')
    add('prm_is_a_directory', dict(img), MUST_FAIL,
        args=['mesh', '{in}/img.nii', '-o', '{out}/m.vtu', '--parameters', '{in}'])


# --- soft segmentations ------------------------------------------------------------------

def fraction_images(scale=1.0):
    """Background, material 1 and material 2 fractions of the label image (sum 1 * scale)."""
    return [[scale * float(v == m) for v in LABELS] for m in (0, 1, 2)]


def fraction_cases(rng, add):
    def case(name, channels, expect, labels='0,1,2', dims=None):
        files = {}
        names = []
        for c, vals in enumerate(channels):
            files['f%d.nii' % c] = nifti1(data=pack_values('f', vals), datatype=16,
                                          dims=(dims or [(N, N, N)] * 3)[c])
            names.append('{in}/f%d.nii' % c)
        add('fractions_' + name, files, expect,
            args=['mesh', '--fractions', ','.join(names), '--fraction-labels', labels,
                  '-o', '{out}/m.vtu'])

    case('base', fraction_images(), MUST_SUCCEED)
    case('sum_below_one', fraction_images(0.3), MAY_SUCCEED)
    over = fraction_images()
    over[1] = [1.0 if v else 0.0 for v in LABELS]
    case('sum_above_one', over, MAY_SUCCEED)
    neg = fraction_images()
    neg[2] = [-v for v in neg[2]]
    case('negative', neg, MAY_SUCCEED)
    case('all_zero', [[0.0] * N ** 3] * 3, MAY_SUCCEED)
    for tag, bad in (('nan', NAN), ('inf', INF)):
        f = fraction_images()
        f[1][N ** 3 // 2] = bad
        case('voxel_' + tag, f, MUST_FAIL)
    small = fraction_images()
    small[2] = small[2][:N * N * (N - 1)]
    case('sizes_differ', small, MUST_FAIL, dims=[(N, N, N), (N, N, N), (N, N, N - 1)])
    case('label_count_mismatch', fraction_images(), MUST_FAIL, labels='1,2')
    f = fraction_images()
    files = {'f0.nii': nifti1(data=pack_values('f', f[0]), datatype=16),
             'f1.nii': nifti1(data=pack_values('f', f[1]), datatype=16)[:1000]}
    add('fractions_file_cut', files, MUST_FAIL,
        args=['mesh', '--fractions', '{in}/f0.nii,{in}/f1.nii', '--fraction-labels', '0,1',
              '-o', '{out}/m.vtu'])


# --- outputs that would overwrite an input ----------------------------------------------

def collision_cases(rng, add):
    img = nifti1()
    valid_prm = 'subsection Mesh\n  set Size = 1\nend\n'

    def case(name, files, args):
        add('collision_' + name, files, MUST_FAIL, args=['mesh'] + args)

    case('output_is_input', {'img.nii': img}, ['{in}/img.nii', '-o', '{in}/img.nii'])
    case('output_is_input_other_spelling', {'img.nii': img, 'p.vtu': valid_prm},
         ['{in}/img.nii', '-o', '{in}/../in/./p.vtu', '--parameters', '{in}/p.vtu'])
    case('output_is_prm', {'img.nii': img, 'p.vtu': valid_prm},
         ['{in}/img.nii', '-o', '{in}/p.vtu', '--parameters', '{in}/p.vtu'])
    # A name that resolves to the input: an atomic rename would only replace the link, any other
    # writer the input itself; refused either way.
    case('output_is_symlink_to_prm', {'img.nii': img, 'p.prm': valid_prm,
                                      'link.vtu': Symlink('p.prm')},
         ['{in}/img.nii', '-o', '{in}/link.vtu', '--parameters', '{in}/p.prm'])
    case('report_is_input', {'img.nii': img},
         ['{in}/img.nii', '-o', '{out}/m.vtu', '--report', '{in}/img.nii'])
    case('report_is_mesh', {'img.nii': img},
         ['{in}/img.nii', '-o', '{out}/m.vtu', '--report', '{out}/m.vtu'])
    case('report_is_prm', {'img.nii': img, 'p.json': valid_prm},
         ['{in}/img.nii', '-o', '{out}/m.vtu', '--parameters', '{in}/p.json',
          '--report', '{in}/p.json'])
    case('report_svg_is_prm', {'img.nii': img, 'r.svg': valid_prm},
         ['{in}/img.nii', '-o', '{out}/m.vtu', '--parameters', '{in}/r.svg',
          '--report', '{in}/r.json'])
    case('report_section_svg_is_prm', {'img.nii': img, 'r-section.svg': valid_prm},
         ['{in}/img.nii', '-o', '{out}/m.vtu', '--parameters', '{in}/r-section.svg',
          '--report', '{in}/r.json'])
    case('interface_file_is_prm', {'img.nii': img, 'P_1_2.stl': valid_prm},
         ['{in}/img.nii', '-o', '{out}/m.vtu', '--parameters', '{in}/P_1_2.stl',
          '--interfaces', '{in}/P.stl'])
    case('interface_file_is_report', {'img.nii': img},
         ['{in}/img.nii', '-o', '{out}/m.vtu', '--report', '{out}/P_1_2.stl',
          '--interfaces', '{out}/P.stl'])
    case('report_named_in_prm_is_input',
         {'img.nii': img, 'p.prm': 'subsection Output\n  set Report = @IN@/img.nii\nend\n'},
         ['{in}/img.nii', '-o', '{out}/m.vtu', '--parameters', '{in}/p.prm'])


IMAGE_FAMILIES = ('nifti', 'nifti_gz', 'nifti2', 'analyze', 'nrrd', 'nhdr', 'mha', 'mhd', 'mrc',
                  'tiff', 'vtk', 'mgh', 'mgz')
FAMILIES = [nifti_cases, nifti_gz_cases, nifti2_cases, analyze_cases, nrrd_cases, nhdr_cases,
            mha_cases, mhd_cases, mrc_cases, tiff_cases, vtk_cases, mgh_cases, mgz_cases,
            prm_cases, fraction_cases, collision_cases]


def generate(seed=19):
    """Every case, in a fixed order; the seed drives the random flips and garbage only."""
    rng = random.Random(seed)
    cases = []
    seen = set()
    for family in FAMILIES:
        fam = family.__name__[:-len('_cases')]

        def add(name, files, expect, args=None, main=None, names=None):
            assert name not in seen, 'two cases named ' + name
            seen.add(name)
            if names is None:
                names = sorted(files) if expect == MUST_FAIL and fam in IMAGE_FAMILIES else ()
            if args is None:
                first = main or sorted(k for k, v in files.items()
                                       if v is not DIR and not k.endswith(('.raw', '.img')))[0]
                args = ['mesh', '{in}/' + first, '-o', '{out}/m.vtu']
            cases.append(Case(name, fam, files, args, expect, names=names or ()))

        family(rng, add)
    return cases


def main(argv):
    import argparse
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('dir')
    p.add_argument('--seed', type=int, default=19)
    a = p.parse_args(argv)
    cases = generate(a.seed)
    os.makedirs(a.dir, exist_ok=True)
    with open(os.path.join(a.dir, 'cases.txt'), 'w') as listing:
        for c in cases:
            d = os.path.join(a.dir, c.name, 'in')
            os.makedirs(d, exist_ok=True)
            c.write(os.path.abspath(d))
            listing.write('%s\t%s\t%s\n' % (c.name, c.expect, ' '.join(c.args)))
    print('%d cases in %s' % (len(cases), a.dir))


if __name__ == '__main__':
    main(sys.argv[1:])
