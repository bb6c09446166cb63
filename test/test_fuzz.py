"""Mutation fuzzing of bag reading (issue 14): ``trc replay --json`` on damaged files.

Small bags are written in tmp_path with the real writers: rosbags' (MCAP with zstd chunks and
no CRC, and sqlite3, each with metadata.yaml) and the independent ``mcap`` library (plain, lz4
and zstd chunks, with and without CRCs). Each format gets mutants from one fixed seed: byte
flips, truncations, inserted and removed ranges, and length fields of record headers set to
hostile values (MCAP records at the top level and inside plain chunks; sqlite3 page headers
and the file header). metadata.yaml gets text mutations: wrong types, aliases, tags, cut lines.

Every mutant goes through the CLI function in process; the outcome must be exit 0 with
standard JSON (``json.loads`` with ``parse_constant`` refusing NaN and Infinity) or exit 2 with
one ``error:`` line; never an exception. A few dozen go through subprocesses with a timeout and
an address-space ceiling (``RLIMIT_AS``): no signal, hang or unbounded memory.

``TRC_FUZZ_COUNT`` (mutants per format, default 100) sets the length of the run::

    TRC_FUZZ_COUNT=2000 .venv/bin/python -m pytest test/test_fuzz.py -q
"""
import contextlib
import io
import json
import os
import random
import resource
import shutil
import struct
import subprocess
import sys
import textwrap

import pytest
from bag_data import sine_recording

from trc_monitor.cli import main
from trc_monitor.storage.records import IMU_TYPE, ODOM_TYPE
from trc_monitor.storage.writer import write_recording

COUNT = int(os.environ.get('TRC_FUZZ_COUNT', '100'))
SEED = 14
SUBPROCESS_MUTANTS = 24          # through subprocesses, in batches
BATCH = 6
TIMEOUT_S = 120.0
ADDRESS_SPACE = 6 << 30          # numba/LLVM reserve a lot of address space; RSS stays far lower
CUSTOM = {'trc_monitor.line': 'tehran_line1', 'trc_monitor.vehicle': 'tehran_metro',
          'trc_monitor.start_chainage_m': '0.0', 'trc_monitor.lateral_axis': 'none'}
MAGIC = b'\x89MCAP0\r\n'
HOSTILE_LENGTHS = (0, 1, 8, 21, 22, 0x7FFF_FFFF, 0xFFFF_FFFF, 1 << 34, (1 << 63) - 1,
                   (1 << 64) - 1)


def _mcap_library(path, rec, compression, crcs):
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_KILTED)
    with path.open('wb') as fh:
        w = Writer(fh, chunk_size=8000, compression=getattr(CompressionType, compression),
                   enable_crcs=crcs)
        imu = w.register_msgdef(IMU_TYPE, ts.generate_msgdef(IMU_TYPE, ros_version=2)[0])
        odo = w.register_msgdef(ODOM_TYPE, ts.generate_msgdef(ODOM_TYPE, ros_version=2)[0])
        stamps = sorted([(t, 0, k) for k, t in enumerate(rec.imu_stamp_ns.tolist())]
                        + [(t, 1, k) for k, t in enumerate(rec.odom_stamp_ns.tolist())])
        for t, s, k in stamps:
            head = {'stamp': {'sec': t // 10**9, 'nanosec': t % 10**9}, 'frame_id': 'imu'}
            if s == 0:
                a = rec.accel_mps2[k]
                w.write_message('/imu/data', imu, {'header': head, 'linear_acceleration': {
                    'x': a[0], 'y': a[1], 'z': a[2]}}, log_time=t, publish_time=t)
            else:
                w.write_message('/odom', odo, {
                    'header': head, 'pose': {'pose': {'position': {'x': rec.pose_x_m[k]}}},
                    'twist': {'twist': {'linear': {'x': rec.speed_mps[k]}}}}, log_time=t,
                    publish_time=t)
        w.finish()
    return path


@pytest.fixture(scope='module')
def seeds(tmp_path_factory):
    """The intact bags, one per format: (the file to mutate, the path to replay)."""
    root = tmp_path_factory.mktemp('fuzz')
    rec = sine_recording(6.0, fs=200.0, odom_hz=20.0, custom=CUSTOM)
    out = {}
    b = write_recording(root / 'zstd_nocrc', rec)
    out['mcap-zstd-nocrc'] = next(b.glob('*.mcap'))
    out['metadata'] = b / 'metadata.yaml'
    b = write_recording(root / 'sqlite3', rec, storage='sqlite3')
    out['sqlite3'] = next(b.glob('*.db3'))
    for comp, crc in (('NONE', False), ('NONE', True), ('LZ4', True), ('ZSTD', True),
                      ('LZ4', False)):
        name = f'mcap-{comp.lower()}-{"crc" if crc else "nocrc"}'
        out[name] = _mcap_library(root / f'{name}.mcap', rec, comp, crc)
    return out


# -- mutations ---------------------------------------------------------------------------
def mcap_headers(data):
    """Offsets of record length fields: top-level records, and records inside plain chunks."""
    out = []
    p = 8
    while p + 9 <= len(data):
        (n,) = struct.unpack_from('<Q', data, p + 1)
        out.append(p + 1)
        if data[p] == 0x06 and p + 9 + 28 <= len(data):        # a chunk: look inside if plain
            (klen,) = struct.unpack_from('<I', data, p + 9 + 28)
            kind = data[p + 9 + 32:p + 9 + 32 + klen]
            q = p + 9 + 32 + klen + 8
            end = min(p + 9 + n, len(data))
            while kind == b'' and q + 9 <= end:
                out.append(q + 1)
                (m,) = struct.unpack_from('<Q', data, q + 1)
                q += 9 + m
        if n > len(data):
            break
        p += 9 + n
    return out


def sqlite_headers(data):
    """The file header's page size and counts, and each page's cell count and first cell."""
    page = struct.unpack_from('>H', data, 16)[0] or 65536
    spots = [16, 28, 32, 36, 56]
    for start in range(0, len(data), page):
        h = 100 if start == 0 else 0
        spots += [start + h + 3, start + h + 5, start + h + 8]
    return [s for s in spots if s + 2 <= len(data)]


def mutate(data, rng, headers):
    b = bytearray(data)
    op = rng.randrange(6)
    if op == 0:                                         # byte flips
        for _ in range(rng.randint(1, 8)):
            i = rng.randrange(len(b))
            b[i] ^= rng.randint(1, 255)
    elif op == 1:                                       # cut short
        del b[rng.randrange(len(b)):]
    elif op == 2:                                       # insert a random range
        i = rng.randrange(len(b))
        b[i:i] = rng.randbytes(rng.randint(1, 64))
    elif op == 3:                                       # remove a range
        i = rng.randrange(len(b))
        del b[i:i + rng.randint(1, 256)]
    elif headers:                                       # a hostile length field
        i = rng.choice(headers)
        width = 8 if data[:8] == MAGIC else 2
        v = rng.choice(HOSTILE_LENGTHS) if op == 4 else rng.randrange(1 << (8 * width))
        fmt = '<Q' if width == 8 else '>H'
        b[i:i + width] = struct.pack(fmt, v % (1 << (8 * width)))
    return bytes(b)


YAML_BITS = ['message_count: many', 'custom_data: [1, 2]', 'topics_with_message_count: null',
             'relative_file_paths: [/etc/passwd]', "relative_file_paths: ['../x.mcap']",
             'x: &a [1, 2]', 'y: *a', '!!python/object/apply:os.system [id]',
             'storage_identifier: 7',
             'compression_mode: FILE', 'custom_data: {trc_monitor.start_chainage_m: nan}',
             'custom_data: {trc_monitor.vertical_axis: "+q"}', 'name: {a: b}', '- - -', '&x *x',
             'type: 12', "custom_data: {'trc_monitor.line': '$\\\\foo$'}"]


def mutate_yaml(text, rng):
    lines = text.splitlines()
    op = rng.randrange(5)
    i = rng.randrange(len(lines))
    if op == 0:                                         # one line replaced by a hostile one
        indent = lines[i][:len(lines[i]) - len(lines[i].lstrip())]
        lines[i] = indent + rng.choice(YAML_BITS)
    elif op == 1:                                       # a value replaced
        key, _, _ = lines[i].partition(':')
        lines[i] = f'{key}: {rng.choice(["null", "[]", "{}", "-1", "1e999", "~", "yes", "x"])}'
    elif op == 2:                                       # lines removed
        del lines[i:i + rng.randint(1, 6)]
    elif op == 3:                                       # indentation broken
        lines[i] = ' ' * rng.randint(0, 9) + lines[i].lstrip()
    else:                                               # bytes flipped
        raw = bytearray('\n'.join(lines).encode())
        for _ in range(rng.randint(1, 4)):
            raw[rng.randrange(len(raw))] = rng.randrange(256)
        return bytes(raw)
    return ('\n'.join(lines) + '\n').encode()


def mutants(fmt, path, count):
    rng = random.Random(f'{SEED}-{fmt}')
    data = path.read_bytes()
    if fmt == 'metadata':
        text = data.decode()
        return [mutate_yaml(text, rng) for _ in range(count)]
    headers = sqlite_headers(data) if fmt == 'sqlite3' else mcap_headers(data)
    return [mutate(data, rng, headers) for _ in range(count)]


def place(seed_file, blob, where):
    """Write one mutant: a copy of the bag folder (or the lone .mcap file) with ``blob``."""
    if seed_file.suffix == '.mcap' and not (seed_file.parent / 'metadata.yaml').exists():
        target = where / seed_file.name
        target.write_bytes(blob)
        return target
    folder = where / 'bag'
    if not folder.exists():
        shutil.copytree(seed_file.parent, folder)
    (folder / seed_file.name).write_bytes(blob)
    return folder


# -- the oracle ----------------------------------------------------------------------------
def _no_constant(name):
    raise ValueError(f'non-standard JSON constant {name}')


def check_outcome(code, out, err):
    """None when the outcome is allowed, else what is wrong."""
    if code == 0:
        try:
            doc = json.loads(out, parse_constant=_no_constant)
        except ValueError as e:
            return f'exit 0 without standard JSON: {e}'
        return None if isinstance(doc, dict) else 'exit 0, JSON is not an object'
    lines = err.strip().splitlines()
    if code == 2 and len(lines) == 1 and lines[0].startswith('error: '):
        return None
    return f'exit {code}, stderr {err[-600:]!r}'


def run_in_process(path):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(['replay', str(path), '--json'])
        except BaseException as e:       # a traceback: exactly what must not happen
            return f'{type(e).__name__}: {e}'
    return check_outcome(code, out.getvalue(), err.getvalue())


FORMATS = ['mcap-zstd-nocrc', 'mcap-none-nocrc', 'mcap-none-crc', 'mcap-lz4-crc',
           'mcap-lz4-nocrc', 'mcap-zstd-crc', 'sqlite3', 'metadata']


@pytest.mark.parametrize('fmt', FORMATS)
def test_mutants_in_process(seeds, tmp_path, fmt):
    assert run_in_process(place(seeds[fmt], seeds[fmt].read_bytes(), tmp_path)) is None
    failures = []
    for k, blob in enumerate(mutants(fmt, seeds[fmt], COUNT)):
        where = tmp_path / str(k)
        where.mkdir()
        bad = run_in_process(place(seeds[fmt], blob, where))
        if bad is not None:
            failures.append(f'{fmt} mutant {k} ({where}): {bad}')
        else:
            shutil.rmtree(where)
    assert not failures, '\n'.join(failures[:10]) + f'\n({len(failures)} of {COUNT})'


WORKER = textwrap.dedent("""
    import contextlib, io, json, sys
    from trc_monitor.cli import main
    for path in sys.argv[1:]:
        print(json.dumps({'start': path}), flush=True)
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(['replay', path, '--json'])
        print(json.dumps({'path': path, 'code': code, 'out': out.getvalue(),
                          'err': err.getvalue()}), flush=True)
""")


def _ceiling():
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))


def test_mutants_in_subprocesses_no_signal_hang_or_memory_blowup(seeds, tmp_path):
    rng = random.Random(SEED)
    paths = []
    per = SUBPROCESS_MUTANTS // len(FORMATS) + 1
    for fmt in FORMATS:
        for k, blob in enumerate(mutants(fmt, seeds[fmt], COUNT)[-per:]):
            where = tmp_path / f'{fmt}-{k}'
            where.mkdir()
            paths.append(str(place(seeds[fmt], blob, where)))
    rng.shuffle(paths)
    paths = paths[:SUBPROCESS_MUTANTS]
    failures = []
    for i in range(0, len(paths), BATCH):
        batch = paths[i:i + BATCH]
        try:
            r = subprocess.run([sys.executable, '-c', WORKER, *batch], capture_output=True,
                               text=True, timeout=TIMEOUT_S, preexec_fn=_ceiling)
        except subprocess.TimeoutExpired as e:
            started = [json.loads(x)['start'] for x in (e.stdout or b'').decode().splitlines()
                       if '"start"' in x]
            failures.append(f'hang (> {TIMEOUT_S:g} s) at {started[-1:] or batch}')
            continue
        done = [json.loads(x) for x in r.stdout.splitlines() if x.startswith('{"path"')]
        if r.returncode != 0:
            failures.append(f'worker exit {r.returncode} after {len(done)} of {batch}: '
                            f'{r.stderr[-600:]}')
        for d in done:
            bad = check_outcome(d['code'], d['out'], d['err'])
            if bad is not None:
                failures.append(f'{d["path"]}: {bad}')
    assert not failures, '\n'.join(failures[:10])
