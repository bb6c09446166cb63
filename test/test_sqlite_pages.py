"""The sqlite3 page reader (storage/sqlite_pages.py) against SQLite's own reading of the file.

The oracle is SQLite: ``SELECT topic_id, timestamp, data FROM messages ORDER BY id`` on the
same file. Databases are written in tmp_path by the project's writer, by rosbags' Writer and
by the sqlite3 module with the rosbag2 schema (page sizes, integer widths, deleted rows), and
the layouts the page reader leaves to SQLite are each checked to be refused and read through
SQLite with the same arrays.
"""
import os
import random
import sqlite3
import struct

import numpy as np
import pytest
from bag_data import sine_recording

from trc_monitor.base.errors import BagError
from trc_monitor.storage import reader as rd
from trc_monitor.storage import sqlite_pages as sp
from trc_monitor.storage.reader import open_bag, read_streams
from trc_monitor.storage.records import ReadReport
from trc_monitor.storage.sqlite_pages import NotDirect, SqlitePages, streams_of, varints
from trc_monitor.storage.writer import write_recording

SCHEMA = ('CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, '
          'serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);'
          'CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, '
          'timestamp INTEGER NOT NULL, data BLOB NOT NULL);'
          'CREATE INDEX timestamp_idx ON messages (timestamp ASC);')


def make_db(path, rows, *, page_size=4096, schema=SCHEMA, journal='delete'):
    """A rosbag2-shaped database holding ``rows`` (topic_id, timestamp, data) in that order."""
    con = sqlite3.connect(path)
    con.execute(f'PRAGMA page_size = {page_size}')
    con.execute(f'PRAGMA journal_mode = {journal}')
    con.executescript(schema)
    con.executemany('INSERT INTO messages (id, topic_id, timestamp, data) VALUES (?, ?, ?, ?)',
                    [(k + 1, *r) for k, r in enumerate(rows)])
    con.commit()
    con.close()
    return path


def oracle(db):
    """SQLite's rows in id order: (topic_id, timestamp, data)."""
    con = sqlite3.connect(f'file:{db}?mode=ro', uri=True)
    con.text_factory = bytes
    try:
        return [(t, s, bytes(d)) for t, s, d in
                con.execute('SELECT topic_id, timestamp, data FROM messages ORDER BY id')]
    finally:
        con.close()


def direct(db, one_pass=False):
    """The page reader's rows of every topic id SQLite lists, or the reason it refuses.

    Checked first and then read (``check`` and ``blocks``), or in the one pass (``rows``),
    where a failed check is raised after the rows before it were given.
    """
    con = sqlite3.connect(f'file:{db}?mode=ro', uri=True)
    raw = sqlite3.connect(f'file:{db}?mode=ro', uri=True)
    raw.text_factory = bytes                # a mutant's text need not be UTF-8
    try:
        ids = {t for (t,) in raw.execute('SELECT DISTINCT topic_id FROM messages')
               if isinstance(t, int)}
        want = {t: k for k, t in enumerate(sorted(ids))} or {0: 0}
        back = {k: t for t, k in want.items()}
        with SqlitePages(db, con) as pages:
            rep = ReadReport(problems=[])
            if not one_pass:
                pages.check()
            rows = []
            for b in (pages.rows(want) if one_pass else pages.blocks(want, rep)):
                for s, log, at, n in zip(b.stream.tolist(), b.log_ns.tolist(),
                                         b.offsets.tolist(), b.lengths.tolist()):
                    rows.append((back[s], log, b.buf[at:at + n].tobytes()))
            assert rep.problems == []
            return rows
    finally:
        con.close()
        raw.close()


def blobs(n, size=40, seed=0):
    rng = random.Random(seed)
    return [rng.randbytes(size + rng.randrange(8)) for _ in range(n)]


# -- read as SQLite reads ------------------------------------------------------------------
def test_the_projects_bag_reads_as_sqlite_reads_it(tmp_path):
    bag = write_recording(tmp_path / 'b', sine_recording(6.0), storage='sqlite3')
    db = next(bag.glob('*.db3'))
    assert direct(db) == oracle(db)


def test_a_bag_by_rosbags_writer_reads_as_sqlite_reads_it(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_KILTED)
    data = blobs(3000, 300)
    with Writer(tmp_path / 'r', version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        c1 = w.add_connection('/imu/data', 'sensor_msgs/msg/Imu', typestore=ts)
        c2 = w.add_connection('/odom', 'nav_msgs/msg/Odometry', typestore=ts)
        for k, d in enumerate(data):
            w.write(c2 if k % 13 == 0 else c1, 1_000 + 7 * k, d)
    db = next((tmp_path / 'r').glob('*.db3'))
    got = direct(db)
    assert got == oracle(db) and len(got) == 3000


@pytest.mark.parametrize('head', [sp.HEAD, 12])
@pytest.mark.parametrize('page_size', [512, 1024, 65536])
def test_page_sizes_and_deep_trees(tmp_path, page_size, head, monkeypatch):
    """Also with the cells' headers parsed in place (``HEAD`` too short for any of them), and
    in one pass over blocks of 3 pages."""
    monkeypatch.setattr(sp, 'HEAD', head)
    n = 6000 if page_size < 4096 else 1500
    rows = [(1 + k % 3, 10 * k, d) for k, d in enumerate(blobs(n, 60))]
    db = make_db(tmp_path / 'p.db3', rows, page_size=page_size)
    with SqlitePages(db, sqlite3.connect(db)) as pages:
        depth_ok = pages.layout.leaves.size > 1
    assert depth_ok and direct(db) == oracle(db) == rows
    monkeypatch.setattr(sp, 'BLOCK_BYTES', 3 * page_size)
    assert direct(db, one_pass=True) == rows


@pytest.mark.parametrize('head', [sp.HEAD, 12])
def test_every_integer_width_and_the_constant_serial_types(tmp_path, head, monkeypatch):
    """Serial types 1-6 (1, 2, 3, 4, 6, 8 bytes) and 8, 9 (the constants 0 and 1)."""
    monkeypatch.setattr(sp, 'HEAD', head)
    stamps = [-2 ** 62, -70_000, -129, -1, 0, 1, 5, 127, 128, 40_000, 2 ** 23, 2 ** 31,
              2 ** 40, 2 ** 47 + 3, 2 ** 62]
    topics = [0, 1, 2, 300, 70_000, 2 ** 30, 2 ** 45, 0, 1, 5, 9, 0, 1, 2 ** 40, 3]
    rows = [(t, s, bytes([k]) * (k + 1)) for k, (t, s) in enumerate(zip(topics, stamps))]
    db = make_db(tmp_path / 'w.db3', rows)
    assert direct(db) == oracle(db) == rows


def test_deleted_rows_and_an_empty_table(tmp_path):
    rows = [(1, k, d) for k, d in enumerate(blobs(4000, 100))]
    db = make_db(tmp_path / 'd.db3', rows)
    con = sqlite3.connect(db)
    con.execute('DELETE FROM messages WHERE id % 7 = 0 OR id BETWEEN 1000 AND 2500')
    con.commit()
    con.close()
    got = direct(db)
    assert got == oracle(db) and 0 < len(got) < 4000
    empty = make_db(tmp_path / 'e.db3', [])
    assert direct(empty) == [] == oracle(empty)


# -- layouts left to SQLite ----------------------------------------------------------------
def refused(db):
    con = sqlite3.connect(f'file:{db}?mode=ro', uri=True)
    try:
        with SqlitePages(db, con) as pages:
            pages.check()
    except NotDirect as err:
        return str(err)
    finally:
        con.close()
    return None


def test_layouts_it_does_not_read_are_refused(tmp_path):
    ok = [(1, 10 * k, d) for k, d in enumerate(blobs(50))]
    cases = {
        'timestamps that fall': ok[:20] + [(1, 5, b'x')] + ok[20:],
        'a row that is not': ok[:30] + [(1, 400, b'x' * 5000)] + ok[31:],      # overflow
        'not (NULL, integer': ok[:10] + [(1, 95, 'text, not a blob')] + ok[11:],
    }
    for want, rows in cases.items():
        assert want in refused(make_db(tmp_path / f'{len(want)}.db3', rows))
    real = ok[:10] + [(1, 95.5, b'y')] + ok[11:]                # a REAL timestamp
    assert 'a row that is not' in refused(make_db(tmp_path / 'real.db3', real))
    assert 'rollback-journal' in refused(make_db(tmp_path / 'wal.db3', ok, journal='wal'))
    extra = SCHEMA.replace('data BLOB NOT NULL', 'data BLOB NOT NULL, more INTEGER')
    assert 'messages columns' in refused(make_db(tmp_path / 'x.db3', ok, schema=extra))
    norowid = SCHEMA.replace('data BLOB NOT NULL);', 'data BLOB NOT NULL) WITHOUT ROWID;')
    assert 'id is not the rowid' in refused(make_db(tmp_path / 'n.db3', ok, schema=norowid))
    desc = SCHEMA.replace('id INTEGER PRIMARY KEY, topic_id',
                          'id INTEGER PRIMARY KEY DESC, topic_id')
    assert 'id is not the rowid' in refused(make_db(tmp_path / 'desc.db3', ok, schema=desc))
    db = make_db(tmp_path / 'j.db3', ok)
    (tmp_path / 'j.db3-journal').write_bytes(b'')
    with pytest.raises(NotDirect, match='journal file is beside it'):
        SqlitePages(db, sqlite3.connect(db))


def _bag(tmp_path, rows):
    """A bag folder of one database with the Imu and Odometry topics (ids 1 and 2)."""
    bag = write_recording(tmp_path / 'src', sine_recording(1.0), storage='sqlite3')
    db = next(bag.glob('*.db3'))
    con = sqlite3.connect(db)
    con.execute('DELETE FROM messages')
    con.executemany('INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)', rows)
    con.commit()
    con.close()
    return bag


def _read(bag, monkeypatch=None):
    rep = ReadReport(problems=[])
    parts = list(read_streams(open_bag(bag), '/imu/data', '/odom', report=rep))
    imu = np.concatenate([p[0].log_ns for p in parts])
    odom = np.concatenate([p[1].log_ns for p in parts])
    acc = np.concatenate([p[0].accel_mps2 for p in parts])
    return imu, odom, acc, rep


def test_a_refused_file_is_read_by_sqlite_with_the_same_arrays(tmp_path, monkeypatch):
    """The reader's two routes give the same arrays, and a refused file goes the SQLite way."""
    bag = write_recording(tmp_path / 'b', sine_recording(4.0), storage='sqlite3')
    db = next(bag.glob('*.db3'))
    raw = oracle(db)
    fast = _read(bag)
    used = []
    real = rd._direct
    monkeypatch.setattr(rd, '_direct', lambda *a: used.append(real(*a)) or None)
    slow = _read(bag)
    assert used and used[0] is not None          # the page reader took the file
    for a, b in zip(fast[:3], slow[:3]):
        assert np.array_equal(a, b)
    assert fast[3].messages == slow[3].messages and fast[3].problems == slow[3].problems
    monkeypatch.undo()
    # stored out of time order: refused, then read by SQLite in time order
    swapped = raw[:100] + [raw[101], raw[100]] + raw[102:]
    back = _bag(tmp_path / 'o', swapped)
    assert 'timestamps that fall' in refused(next(back.glob('*.db3')))
    imu, odom, _, rep = _read(back)
    assert np.all(np.diff(imu) >= 0) and imu.size + odom.size == len(raw)


def _poke(db, at, value, width=2):
    data = bytearray(db.read_bytes())
    data[at:at + width] = value.to_bytes(width, 'big')
    db.write_bytes(bytes(data))


def test_trees_sqlite_calls_damaged_are_refused(tmp_path):
    """A leaf without cells below the root, an interior page without cells, pages past the
    header's page count: SQLite calls each file malformed, so the page reader refuses it
    (found by a hostile review: it had read them, where SQLite reads nothing)."""
    rows = [(1, 10 * k, d) for k, d in enumerate(blobs(1500, 60))]
    no_index = SCHEMA.replace('CREATE INDEX timestamp_idx ON messages (timestamp ASC);', '')
    seed = make_db(tmp_path / 'seed.db3', rows, page_size=512, schema=no_index)
    with SqlitePages(seed, sqlite3.connect(seed)) as pages:
        leaves = pages.layout.leaves.tolist()
    (root,) = sqlite3.connect(seed).execute(
        "SELECT rootpage FROM sqlite_master WHERE name = 'messages'").fetchone()
    pages_in_file = seed.stat().st_size // 512
    assert len(leaves) > 3 and leaves[-1] == pages_in_file
    cases = {'empty leaf': ((leaves[1] - 1) * 512 + 3, 0, 2),
             'empty interior root': ((root - 1) * 512 + 3, 0, 2),
             'header page count short': (28, pages_in_file - 1, 4)}
    for name, (at, value, width) in cases.items():
        db = tmp_path / f'{name}.db3'
        db.write_bytes(seed.read_bytes())
        _poke(db, at, value, width)
        with pytest.raises(sqlite3.DatabaseError, match='malformed'):
            oracle(db)
        assert refused(db) is not None, name


def test_an_interior_page_claiming_many_cells_is_refused_before_allocating(tmp_path):
    import tracemalloc
    rows = [(1, 10 * k, d) for k, d in enumerate(blobs(1500, 600))]
    db = make_db(tmp_path / 'i.db3', rows, page_size=65536)
    (root,) = sqlite3.connect(db).execute(
        "SELECT rootpage FROM sqlite_master WHERE name = 'messages'").fetchone()
    for cells, why in ((10_921, 'more tree pages than the file holds'),
                       (10_922, 'more cells than it holds')):       # (65536 - 8) // 6
        _poke(db, (root - 1) * 65536 + 3, cells)
        tracemalloc.start()
        reason = refused(db)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert why in reason and peak < 2 * sp.BLOCK_BYTES


def test_a_file_changed_after_its_check_is_read_by_sqlite(tmp_path, monkeypatch):
    """An UPDATE committed between the check and the read moves SQLite's change counter: the
    reader then leaves the file to SQLite and loses no row (found by a hostile review)."""
    bag = write_recording(tmp_path / 'b', sine_recording(3.0), storage='sqlite3')
    db = next(bag.glob('*.db3'))
    before = _read(bag)
    real = SqlitePages.check

    def check_then_write(self):
        n = real(self)
        con = sqlite3.connect(db)
        con.execute('UPDATE messages SET data = data || zeroblob(100) WHERE id = 7')
        con.commit()
        con.close()
        return n

    monkeypatch.setattr(SqlitePages, 'check', check_then_write)
    monkeypatch.setattr(SqlitePages, 'blocks', lambda *a: pytest.fail('read from the pages'))
    after = _read(bag)
    monkeypatch.setattr(rd, '_direct', lambda *a: None)
    by_sqlite = _read(bag)                    # the changed file, read by SQLite alone
    for a, b in zip(after[:3], by_sqlite[:3]):
        assert np.array_equal(a, b)
    assert after[3].problems == by_sqlite[3].problems
    assert after[0].size + after[1].size >= before[0].size + before[1].size - 1


def test_the_largest_row_id_is_read_on_both_routes(tmp_path, monkeypatch):
    """Row id 2**63 - 1 (SQLite's largest) was left out by the SQLite route's id ranges."""
    bag = write_recording(tmp_path / 'b', sine_recording(1.0), storage='sqlite3')
    db = next(bag.glob('*.db3'))
    con = sqlite3.connect(db)
    rows = con.execute('SELECT topic_id, timestamp, data FROM messages ORDER BY id').fetchall()
    con.execute('DELETE FROM messages')
    top = (1 << 63) - 1
    con.executemany('INSERT INTO messages (id, topic_id, timestamp, data) VALUES (?, ?, ?, ?)',
                    [(top - len(rows) + 1 + k, *r) for k, r in enumerate(rows)])
    con.commit()
    con.close()
    fast = _read(bag)
    monkeypatch.setattr(rd, '_direct', lambda *a: None)
    slow = _read(bag)
    assert fast[0].size + fast[1].size == len(rows) == slow[0].size + slow[1].size


def test_a_file_that_changes_between_the_passes_is_read_up_to_there(tmp_path):
    rows = [(1, 10 * k, d) for k, d in enumerate(blobs(3000, 200))]
    db = make_db(tmp_path / 'c.db3', rows)
    con = sqlite3.connect(f'file:{db}?mode=ro', uri=True)
    with SqlitePages(db, con) as pages:
        pages.check()
        os.truncate(db, os.path.getsize(db) // 2)
        rep = ReadReport(problems=[])
        got = [int(n) for b in pages.blocks({1: 0}, rep) for n in b.lengths]
    assert any('changed while read' in p for p in rep.problems) and rep.stopped_at is not None
    assert len(got) < len(rows)


# -- hostile files -------------------------------------------------------------------------
def _mutant(data, rng, page):
    b = bytearray(data)
    op = rng.randrange(5)
    if op == 0:
        for _ in range(rng.randint(1, 6)):
            i = rng.randrange(len(b))
            b[i] ^= rng.randint(1, 255)
    elif op == 1:
        del b[rng.randrange(100, len(b)):]
    elif op == 2:                       # a page header field: kind, cell count, right pointer
        p = rng.randrange(1, len(b) // page)
        at = p * page + rng.choice([0, 3, 4, 5, 8, 9, 10, 11])
        b[at] = rng.randrange(256)
    elif op == 3:                       # a cell pointer
        p = rng.randrange(1, len(b) // page)
        at = p * page + 8 + 2 * rng.randrange(6)
        b[at:at + 2] = struct.pack('>H', rng.randrange(1 << 16))
    else:                               # a byte of a cell's header (a varint, a serial type)
        p = rng.randrange(1, len(b) // page)
        (ptr,) = struct.unpack_from('>H', b, p * page + 8)
        at = p * page + (ptr % page) + rng.randrange(12)
        if at < len(b):
            b[at] = rng.randrange(256)
    return bytes(b)


@pytest.mark.parametrize('one_pass', [False, True])
def test_mutants_are_refused_or_read_as_sqlite_reads_them(tmp_path, one_pass, monkeypatch):
    """Flipped bytes, cut files and hostile header fields: never an exception; a file the page
    reader takes gives SQLite's rows whenever SQLite can read them. In one pass too, with
    blocks of 8 pages (so that a mutant fails in a late block as often as in the first)."""
    if one_pass:
        monkeypatch.setattr(sp, 'BLOCK_BYTES', 8 * 1024)
    rows = [(1 + k % 2, 100 * k, d) for k, d in enumerate(blobs(1500, 90))]
    seed = make_db(tmp_path / 'seed.db3', rows, page_size=1024).read_bytes()
    rng = random.Random(18)
    taken = refused_n = agreed = 0
    for k in range(150):
        db = tmp_path / f'm{k}.db3'
        db.write_bytes(_mutant(seed, rng, 1024))
        try:
            got = direct(db, one_pass)
        except (NotDirect, sqlite3.DatabaseError):
            refused_n += 1
            continue
        taken += 1
        try:
            want = oracle(db)
        except sqlite3.DatabaseError:
            continue
        assert got == want, f'mutant {k}'
        agreed += 1
    assert taken > 10 and refused_n > 10 and agreed > 10


def test_varints_against_a_plain_encoder():
    def encode(v):
        v %= 1 << 64
        if v >= 1 << 56:                # nine bytes: 8 x 7 bits, then 8 bits
            out = [v & 0xFF]
            v >>= 8
            for _ in range(8):
                out.append(0x80 | (v & 0x7F))
                v >>= 7
            return bytes(reversed(out))
        out = [v & 0x7F]
        v >>= 7
        while v:
            out.append(0x80 | (v & 0x7F))
            v >>= 7
        return bytes(reversed(out))

    rng = random.Random(5)
    values = [0, 1, 127, 128, 16_383, 16_384, 2 ** 56 - 1, 2 ** 56, 2 ** 63 - 1, -1, -2 ** 63]
    values += [rng.getrandbits(rng.randint(1, 64)) - (1 << 63) for _ in range(2000)]
    raw, at = b'', []
    for v in values:
        at.append(len(raw))
        raw += encode(v)
    got, size = varints(np.frombuffer(raw + bytes(9), np.uint8), np.array(at))
    assert got.tolist() == [((v + (1 << 63)) % (1 << 64)) - (1 << 63) for v in values]
    assert size.tolist() == [len(encode(v)) for v in values]


def test_topic_ids_map_to_streams_without_a_table_as_long_as_the_largest():
    topic = np.array([3, 2 ** 62, 7, -1, 3])
    assert streams_of(topic, {2 ** 62: 1, 3: 0}).tolist() == [0, 1, -1, -1, 0]


def test_lone_database_mutants_are_one_error_line_or_a_report(tmp_path):
    """A lone .db3 (no metadata.yaml: the topics come from SQLite) through ``trc replay``.

    Python's sqlite3 raises UnicodeDecodeError, not sqlite3.Error, where SQLite's message
    quotes a damaged schema that is not UTF-8 (found by these mutants): it must be the
    reader's error, not a traceback.
    """
    import contextlib
    import io
    import json

    from trc_monitor.cli import main
    bag = write_recording(tmp_path / 'b', sine_recording(3.0), storage='sqlite3')
    seed = next(bag.glob('*.db3')).read_bytes()
    rng = random.Random(512)
    lone = tmp_path / 'lone.db3'
    outcomes = set()
    for k in range(300):
        lone.write_bytes(_mutant(seed, rng, 4096))
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(['replay', str(lone), '--json'])
        lines = err.getvalue().strip().splitlines()
        if code == 0:
            assert isinstance(json.loads(out.getvalue()), dict), k
        else:
            assert code == 2 and len(lines) == 1 and lines[0].startswith('error: '), (k, lines)
        outcomes.add(code)
    assert outcomes == {0, 2}


def test_every_schema_byte_made_non_utf8_is_one_error_line_or_a_report(tmp_path):
    """Each byte of the lone database's schema text (page 1) set to 0x86 in turn."""
    import contextlib
    import io

    from trc_monitor.cli import main
    bag = write_recording(tmp_path / 'b', sine_recording(1.0), storage='sqlite3')
    seed = next(bag.glob('*.db3')).read_bytes()
    page = int.from_bytes(seed[16:18], 'big')
    first, last = seed[:page].index(b'CREATE'), page           # the schema cells: page 1's end
    lone = tmp_path / 'lone.db3'
    codes = []
    for at in range(first, last, 2):
        lone.write_bytes(seed[:at] + b'\x86' + seed[at + 1:])
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(['replay', str(lone), '--json'])
        lines = err.getvalue().strip().splitlines()
        assert code == 0 or (code == 2 and len(lines) == 1 and lines[0].startswith('error: ')), (
            at, lines[-3:])
        codes.append(code)
    assert 0 in codes and 2 in codes


def test_sqlites_id_ranges_reach_the_largest_id_over_a_gap(tmp_path):
    """Ids 1 and 2**63 - 1: the id-range reader (used for damaged files) reads both; it had
    looped for ever on the empty range just below the largest id."""
    top = (1 << 63) - 1
    db = make_db(tmp_path / 'g.db3', [])
    con = sqlite3.connect(db)
    con.executemany('INSERT INTO messages (id, topic_id, timestamp, data) VALUES (?, ?, ?, ?)',
                    [(1, 1, 10, b'a'), (top, 1, 20, b'bc')])
    con.commit()
    rep = ReadReport(problems=[])
    got = [(int(lg), int(n)) for b in rd._sqlite_by_id(con, db, {1: 0}, rep)
           for lg, n in zip(b.log_ns, b.lengths)]
    con.close()
    assert got == [(10, 1), (20, 2)] and rep.problems == []


# -- one pass: rows from the first block, a restart where a late check fails ----------------
CUSTOM = {'trc_monitor.line': 'tehran_line1', 'trc_monitor.vehicle': 'tehran_metro',
          'trc_monitor.start_chainage_m': '0.0'}
RESTART = 'the bag read again from the start'


@pytest.fixture(scope='module')
def long_bag(tmp_path_factory):
    """20 s of 640 Hz IMU and 50 Hz odometry, about 5 MB: 20 blocks of 256 KiB (the tests'
    BLOCK_BYTES)."""
    path = tmp_path_factory.mktemp('one') / 'sine'
    return write_recording(path, sine_recording(20.0, custom=CUSTOM), storage='sqlite3')


@pytest.fixture
def small_blocks(monkeypatch):
    """Blocks of 256 KiB, and reading ahead even where the test runner has threads."""
    from trc_monitor.storage import read_ahead as ahead
    monkeypatch.setattr(sp, 'BLOCK_BYTES', 256 << 10)
    monkeypatch.setattr(ahead, 'available', lambda: True)


def _copy(bag, tmp_path, sql=()):
    """A copy of ``bag`` with the statements ``sql`` committed to its database."""
    import shutil
    out = tmp_path / 'bag'
    shutil.copytree(bag, out)
    db = next(out.glob('*.db3'))
    con = sqlite3.connect(db)
    for q in sql:
        con.execute(q)
    con.commit()
    con.close()
    return out, db


def _records(done):
    """A replay's records and report (repr: NaN fields compare equal as text)."""
    from dataclasses import asdict
    res = done.result
    return repr(([asdict(x) for x in res.indices], [asdict(x) for x in res.segments],
                 [asdict(x) for x in res.alerts], [asdict(x) for x in res.blocks],
                 res.counters, res.iso2631)), asdict(res.report)


def _by_sqlite(bag, monkeypatch):
    """The replay of ``bag`` with every file read by SQLite from the start."""
    from trc_monitor.app.replay import replay_bag
    with monkeypatch.context() as m:
        m.setattr(rd, '_direct', lambda *a: None)
        return _records(replay_bag(bag, read_ahead=False))


def _restarted_as_sqlite(bag, monkeypatch, why):
    """Replays of ``bag``, serial and reading ahead, equal a replay read by SQLite from the
    start, record for record and count for count; their report adds one note, the restart's
    (a check that failed after rows were given: ``why``)."""
    from trc_monitor.app.replay import replay_bag
    want_records, want_report = _by_sqlite(bag, monkeypatch)
    for ahead_ in (False, True):
        got_records, got_report = _records(replay_bag(bag, read_ahead=ahead_))
        notes = [p for p in got_report['problems'] if RESTART in p]
        assert len(notes) == 1 and why in notes[0], (ahead_, got_report['problems'])
        assert int(notes[0].rsplit('after ', 1)[1].split()[0]) > 0          # rows were given
        got_report['problems'] = [p for p in got_report['problems'] if RESTART not in p]
        assert got_report == want_report, ahead_
        assert got_records == want_records, ahead_
    return want_report


def _ids(db):
    con = sqlite3.connect(db)
    try:
        return [i for (i,) in con.execute('SELECT id FROM messages ORDER BY id')]
    finally:
        con.close()


def test_damage_in_the_last_block_restarts_as_sqlite_reads_it(long_bag, tmp_path, monkeypatch,
                                                             small_blocks):
    """The last row's data made text: the page reader meets it in its last block, after every
    other row was given and used; SQLite's route skips the row with a note."""
    bag, _ = _copy(long_bag, tmp_path, ["UPDATE messages SET data = 'text, not a blob' "
                                        'WHERE id = (SELECT MAX(id) FROM messages)'])
    rep = _restarted_as_sqlite(bag, monkeypatch, 'a row that is not')
    assert any('1 rows skipped' in p for p in rep['problems'])


def test_an_overflow_row_in_a_middle_block_restarts_as_sqlite_reads_it(long_bag, tmp_path,
                                                                       monkeypatch,
                                                                       small_blocks):
    """A row of 6000 B (its payload on overflow pages) half way: SQLite reads it, and the
    decoder drops it (it is no Imu message)."""
    bag, db = _copy(long_bag, tmp_path)
    ids = _ids(db)
    con = sqlite3.connect(db)
    con.execute('UPDATE messages SET data = zeroblob(6000) WHERE id = ?', (ids[len(ids) // 2],))
    con.commit()
    con.close()
    _restarted_as_sqlite(bag, monkeypatch, 'a row that is not')


def _with_an_early_row(long_bag, tmp_path):
    """A copy of ``long_bag`` whose row 200 rows before the end is stamped 5 s early."""
    bag, db = _copy(long_bag, tmp_path)
    ids = _ids(db)
    con = sqlite3.connect(db)
    con.execute('UPDATE messages SET timestamp = timestamp - 5000000000 WHERE id = ?',
                (ids[-200],))
    con.commit()
    con.close()
    return bag


def test_a_timestamp_falling_in_a_late_block_restarts_in_play_order(long_bag, tmp_path,
                                                                    monkeypatch,
                                                                    small_blocks):
    """A row near the end stamped 5 s earlier: rowid order is no longer play order, which
    SQLite's route gives (ORDER BY timestamp, id); the page reader had used the rows up to
    there in rowid order."""
    bag = _with_an_early_row(long_bag, tmp_path)
    _restarted_as_sqlite(bag, monkeypatch, 'timestamps that fall')


def test_a_late_page_sqlite_calls_damaged_restarts_as_sqlite_reads_it(long_bag, tmp_path,
                                                                     monkeypatch,
                                                                     small_blocks):
    """A leaf page near the end without cells: SQLite calls the file malformed and its route
    reads in id order as far as it goes (its blocks of 1000 ids here, as a file of more than
    65536 rows), with a note; so must the replay."""
    monkeypatch.setattr(rd, 'SQLITE_ROWS', 1000)
    bag, db = _copy(long_bag, tmp_path)
    con = sqlite3.connect(f'file:{db}?mode=ro', uri=True)
    with SqlitePages(db, con) as pages:
        leaves, page = pages.layout.leaves.tolist(), pages.layout.page_bytes
    con.close()
    per = sp.BLOCK_BYTES // page
    assert len(leaves) > 3 * per                    # the damaged leaf is in a late block
    _poke(db, (leaves[-per - 2] - 1) * page + 3, 0)
    rep = _restarted_as_sqlite(bag, monkeypatch, 'a leaf page without cells')
    assert any('damaged' in p or 'unreadable' in p for p in rep['problems'])


def test_a_commit_between_blocks_restarts_with_the_file_as_committed(long_bag, tmp_path,
                                                                    monkeypatch,
                                                                    small_blocks):
    """Rows of the first block deleted (a commit) after 12 blocks (some 12 s, past the first
    8 s slice) were given: the change counter moves, the stream restarts, and the replay is the
    one of the file as it is now, without those rows (reading on would have kept them)."""
    from trc_monitor.app.replay import replay_bag
    bag, db = _copy(long_bag, tmp_path)
    real = SqlitePages.rows

    def commit_after_block_12(self, want):
        for k, b in enumerate(real(self, want)):
            yield b
            if k == 12:
                con = sqlite3.connect(db)
                con.execute('DELETE FROM messages WHERE id <= 300')
                con.commit()
                con.close()

    results = []
    for ahead_ in (False, True):
        fresh, fresh_db = _copy(long_bag, tmp_path / str(ahead_))
        db = fresh_db
        with monkeypatch.context() as m:
            m.setattr(SqlitePages, 'rows', commit_after_block_12)
            results.append((fresh, _records(replay_bag(fresh, read_ahead=ahead_))))
    for fresh, (got_records, got_report) in results:
        want_records, want_report = _by_sqlite(fresh, monkeypatch)     # as committed
        notes = [p for p in got_report['problems'] if RESTART in p]
        assert len(notes) == 1 and 'change counter moved' in notes[0]
        got_report['problems'] = [p for p in got_report['problems'] if RESTART not in p]
        assert (got_records, got_report) == (want_records, want_report)
    unchanged = _by_sqlite(bag, monkeypatch)
    assert unchanged[1]['messages'] != results[0][1][1]['messages']    # 300 rows fewer


def test_rows_flow_from_the_first_block(long_bag, small_blocks, monkeypatch):
    """The first decoded block comes before the last leaf page is read: no pass before it."""
    read = []
    real = SqlitePages._read

    def noting(self, nos, page, into=None):
        read.extend(nos.tolist())
        return real(self, nos, page, into)

    monkeypatch.setattr(SqlitePages, '_read', noting)
    db = next(long_bag.glob('*.db3'))
    with SqlitePages(db, sqlite3.connect(db)) as pages:
        last = int(pages.layout.leaves[-1])
    stream = read_streams(open_bag(long_bag), '/imu/data', '/odom', report=ReadReport(),
                          speculative=True)
    first = next(stream)
    assert first[0].log_ns.size > 0 and last not in read
    rest = list(stream)
    assert last in read and not any(isinstance(x, rd.Restart) for x in rest)


def test_without_speculative_reading_a_late_failure_is_no_restart(long_bag, tmp_path,
                                                                  small_blocks):
    """read_streams' default checks the whole file first: no Restart can reach a caller that
    did not ask for one, and the arrays are SQLite's in play order."""
    bag = _with_an_early_row(long_bag, tmp_path)
    items = list(read_streams(open_bag(bag), '/imu/data', '/odom', report=ReadReport()))
    assert all(isinstance(x, tuple) for x in items)
    logs = np.concatenate([x[0].log_ns for x in items])
    assert np.all(np.diff(logs) >= 0)


def test_a_file_refused_in_its_first_block_needs_no_restart(long_bag, tmp_path, monkeypatch,
                                                            small_blocks):
    """Nothing given before the failed check: read by SQLite at once, and the report is the
    SQLite route's, with no restart note."""
    from trc_monitor.app.replay import replay_bag
    bag, db = _copy(long_bag, tmp_path)
    ids = _ids(db)
    con = sqlite3.connect(db)
    con.execute('UPDATE messages SET timestamp = timestamp - 1000 WHERE id = ?', (ids[5],))
    con.commit()
    con.close()
    want = _by_sqlite(bag, monkeypatch)
    for ahead_ in (False, True):
        assert _records(replay_bag(bag, read_ahead=ahead_)) == want


def test_slices_drop_what_came_before_a_restart():
    """A Restart voids the blocks not yet cut and is passed on; the slices after it are those
    of the blocks after it alone."""
    from trc_monitor.app.replay import slices
    from trc_monitor.storage.records import ImuArrays, OdomArrays, Restart

    def pair(t0, n):
        log = np.arange(t0, t0 + n, dtype=np.int64) * 1_000_000
        return (ImuArrays(log_ns=log, stamp_ns=log, accel_mps2=np.zeros((n, 3))),
                OdomArrays(log_ns=log[:0], stamp_ns=log[:0], pose_x_m=np.zeros(0),
                           speed_mps=np.zeros(0)))

    after = [pair(0, 2500), pair(2500, 2500)]
    got = list(slices(iter([pair(0, 1500), pair(1500, 100), Restart(reason='x'), *after]),
                      1_000_000_000))
    alone = list(slices(iter(after), 1_000_000_000))
    assert isinstance(got[1], Restart) and len(got[0][0].log_ns) == 1000
    assert [s[0].log_ns.tolist() for s in got[2:]] == [s[0].log_ns.tolist() for s in alone]


def _split(long_bag, tmp_path, parts, falling):
    """``long_bag`` as a bag of ``parts`` files of consecutive ids; in each file of ``falling``
    a row 100 rows before its end stamped 3 s early (a late check fails there)."""
    import yaml
    bag, db = _copy(long_bag, tmp_path)
    ids = _ids(db)
    edges = [ids[len(ids) * k // parts] for k in range(1, parts)]
    files = [db] + [db.with_name(f'part{k}.db3') for k in range(1, parts)]
    for f in files[1:]:
        f.write_bytes(db.read_bytes())
    bounds = [ids[0] - 1, *edges, ids[-1]]
    for k, path in enumerate(files):
        lo, hi = bounds[k], bounds[k + 1]
        con = sqlite3.connect(path)
        con.execute('DELETE FROM messages WHERE NOT (id > ? AND id <= ?)', (lo, hi))
        con.commit()
        con.execute('VACUUM')
        if k in falling:
            mine = [i for (i,) in con.execute('SELECT id FROM messages ORDER BY id')]
            con.execute('UPDATE messages SET timestamp = timestamp - 3000000000 WHERE id = ?',
                        (mine[-100],))
            con.commit()
        con.close()
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())
    meta['rosbag2_bagfile_information']['relative_file_paths'] = [f.name for f in files]
    (bag / 'metadata.yaml').write_text(yaml.safe_dump(meta))
    return bag, [f.name for f in files]


def _noting_passes(monkeypatch):
    """The files read in one pass (``rows``) and checked whole first (``check``), in order."""
    seen = []
    rows, check = SqlitePages.rows, SqlitePages.check

    def noting_rows(self, want):
        seen.append(('rows', self.path.name))
        yield from rows(self, want)

    def noting_check(self):
        seen.append(('check', self.path.name))
        return check(self)

    monkeypatch.setattr(SqlitePages, 'rows', noting_rows)
    monkeypatch.setattr(SqlitePages, 'check', noting_check)
    return seen


def test_a_restart_in_a_second_file_reads_the_first_again(long_bag, tmp_path, monkeypatch,
                                                          small_blocks):
    """A bag of two files, the second failing a check late: the restart voids the first file's
    rows too, the stream reads it again (checked whole first, then from its pages) and the
    second by SQLite; the replay is the one that read both by SQLite."""
    bag, (first, second) = _split(long_bag, tmp_path, 2, {1})
    seen = _noting_passes(monkeypatch)
    _restarted_as_sqlite(bag, monkeypatch, 'timestamps that fall')
    # serial (the reading child's calls are its own)
    assert seen == [('rows', first), ('rows', second), ('check', first)]    # second: SQLite


def test_late_failures_in_many_files_restart_once(long_bag, tmp_path, monkeypatch,
                                                  small_blocks):
    """Four files, each failing a check late: one restart, at the first failure; from then on
    that file is read by SQLite and every other checked whole before its rows are used, so each
    later failure goes to SQLite at once (a restart per file would read the bag again per file:
    quadratic in the files)."""
    bag, names = _split(long_bag, tmp_path, 4, {0, 1, 2, 3})
    seen = _noting_passes(monkeypatch)
    _restarted_as_sqlite(bag, monkeypatch, 'timestamps that fall')
    assert seen == [('rows', names[0])] + [('check', n) for n in names[1:]]   # 0: SQLite


def test_a_writers_spilled_pages_are_not_read_as_rows(long_bag, tmp_path, monkeypatch,
                                                      small_blocks):
    """After the first block, a writer begins a transaction that rewrites two thirds of the
    rows with a page cache too small to hold them: SQLite spills the changed pages into the
    file before any commit, and the change counter stays. It rolls back 0.5 s later. The page
    reader takes SQLite's read lock for each block, so it waits for the rollback and reads the
    committed rows: the replay is the unchanged file's (without the lock it read 20 k rows of
    zeros that SQLite never returns)."""
    import hashlib
    import threading

    from trc_monitor.app.replay import replay_bag
    bag, db = _copy(long_bag, tmp_path)
    want = _by_sqlite(bag, monkeypatch)
    ids = _ids(db)
    spilled = []
    real = SqlitePages.rows

    def writer_after_the_first_block(self, want):
        for b in real(self, want):
            yield b
            if spilled:
                continue
            before = hashlib.sha256(db.read_bytes()).digest()
            w = sqlite3.connect(db, isolation_level=None, check_same_thread=False)
            w.execute('PRAGMA cache_size=5')
            w.execute('BEGIN')
            w.execute('UPDATE messages SET data = zeroblob(length(data)) WHERE id > ?',
                      (ids[len(ids) // 3],))
            spilled.append(hashlib.sha256(db.read_bytes()).digest() != before)
            threading.Timer(0.5, lambda w=w: (w.execute('ROLLBACK'), w.close())).start()

    monkeypatch.setattr(SqlitePages, 'rows', writer_after_the_first_block)
    got = _records(replay_bag(bag, read_ahead=False))
    assert spilled == [True]                   # the uncommitted pages were in the file
    assert got == want


def test_a_file_locked_longer_than_the_wait_is_one_error_naming_the_lock(long_bag, tmp_path,
                                                                        monkeypatch):
    """A writer holds SQLite's EXCLUSIVE lock (``BEGIN EXCLUSIVE``) past the busy timeout: the
    page reader cannot take its read lock, SQLite's route cannot either, and the replay ends
    in one error that says the file is locked, not that it is unreadable."""
    from trc_monitor.app.replay import replay_bag
    monkeypatch.setattr(rd, 'LOCK_WAIT_S', 0.2)
    bag, db = _copy(long_bag, tmp_path)
    w = sqlite3.connect(db, isolation_level=None)
    w.execute('BEGIN EXCLUSIVE')
    try:
        with pytest.raises(BagError, match='locked by another connection .* longer than 0.2 s'):
            replay_bag(bag, read_ahead=False)
    finally:
        w.execute('ROLLBACK')
        w.close()
