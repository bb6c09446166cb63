"""Open a rosbag2 recording (sqlite3 or MCAP), choose its topics, stream decoded blocks.

A bag is a folder with ``metadata.yaml`` and its storage files, or one ``.mcap`` / ``.db3`` file.
Without ``metadata.yaml`` the topics are read from the storage itself (MCAP schema and channel
records; the sqlite3 ``topics`` table) and the report says so. Two decoders give the same arrays:

``'fast'``
    Bulk: raw records in large blocks (an MCAP chunk, 65536 sqlite3 rows) decoded by the
    fixed-layout numpy gathers of :mod:`trc_monitor.storage.cdr`. This is the default.
``'rosbags'``
    The general path: rosbags' :class:`~rosbags.highlevel.AnyReader` deserializes each message.
    It also serves the layouts the fast path does not read (per-message or whole-file
    compression), and the tests check the fast path against it.
"""
from __future__ import annotations

import copy
import os
import sqlite3
import stat
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args, overload

import numpy as np

from trc_monitor.base.enums import Decoder
from trc_monitor.base.errors import BagError, InputError, TrcError
from trc_monitor.base.resources import load_yaml
from trc_monitor.base.validate import choice
from trc_monitor.storage.cdr import STATUS_TEXT, decode_imu_bulk, decode_odometry_bulk
from trc_monitor.storage.mcap_scan import McapScanner, type_key
from trc_monitor.storage.records import (
    CUSTOM_PARAMETERS,
    IMU_TYPE,
    ODOM_TYPE,
    ImuArrays,
    OdomArrays,
    RawBlock,
    ReadReport,
    Restart,
    TopicInfo,
)
from trc_monitor.storage.sqlite_pages import NotDirect, SqlitePages, streams_of

DECODERS: tuple[Decoder, ...] = get_args(Decoder)
SQLITE_ROWS = 65536
_ID_MAX = (1 << 63) - 1       # sqlite3's largest integer
#: what SQLite raises on a damaged file; Python's module raises UnicodeDecodeError where a
#: damaged schema or error text is not UTF-8
SQLITE_ERRORS = (sqlite3.Error, UnicodeDecodeError)
IMU, ODOM = 0, 1


@dataclass(frozen=True, kw_only=True)
class BagInfo:
    """What a bag holds.

    Its storage (``'mcap'`` or ``'sqlite3'``), files, topics, custom metadata and notes on what
    opening it met.
    """

    path: Path
    storage: str                      # 'mcap' or 'sqlite3'
    files: tuple[Path, ...]
    topics: tuple[TopicInfo, ...]
    custom: dict[str, str] = field(default_factory=dict)
    compression_mode: str = ''
    has_metadata: bool = True
    notes: tuple[str, ...] = ()

    def topic(self, name: str) -> TopicInfo | None:
        """The topic named ``name``, or None."""
        return next((t for t in self.topics if t.name == name), None)

    def listing(self) -> str:
        """The topics as one line of text (name, type and count)."""
        return ', '.join(f'{t.name} ({t.msgtype}' + ('' if t.count is None else f', {t.count}')
                         + ')' for t in self.topics) or 'none'


def _storage_of(p: Path) -> str:
    if p.suffix == '.mcap':
        return 'mcap'
    if p.suffix == '.db3':
        return 'sqlite3'
    raise BagError(f'{p}: not a bag file (.mcap or .db3)')


def _metadata(path: Path) -> dict[str, Any]:
    data = load_yaml(path / 'metadata.yaml', error=BagError)
    info = data.get('rosbag2_bagfile_information') if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise BagError(f'{path / "metadata.yaml"}: not a rosbag2 metadata file: no '
                       'rosbag2_bagfile_information mapping')
    return info


def _sqlite_topics(f: Path) -> list[TopicInfo]:
    try:
        con = sqlite3.connect(f'file:{f}?mode=ro', uri=True)
        try:
            try:
                rows = con.execute('SELECT t.name, t.type, t.serialization_format, '
                                   '(SELECT COUNT(*) FROM messages m WHERE m.topic_id = t.id) '
                                   'FROM topics t ORDER BY t.id').fetchall()
            except SQLITE_ERRORS:
                # a damaged page among the messages: the topics without their counts, and
                # the rows read as far as SQLite can (a damaged topics table is an error)
                rows = [(*r, None) for r in con.execute(
                    'SELECT name, type, serialization_format FROM topics ORDER BY id')]
        finally:
            con.close()
    except SQLITE_ERRORS as err:
        raise BagError(f'{f}: not a readable rosbag2 sqlite3 file: {err}') from err
    return [TopicInfo(name=n, msgtype=t, encoding=e, count=c) for n, t, e, c in rows]


def storage_file(folder: Path, name: object) -> Path:
    """The path policy for bags: a storage file named by metadata.yaml, or found in the folder.

    It must be a relative name that resolves (symlinks followed) to a regular file inside the
    bag folder; anything else (``/etc/passwd``, ``../other/x.mcap``, a FIFO, a device, a
    symlink loop) is a :class:`BagError`. Checked with ``stat``: a FIFO is never opened.
    """
    if not isinstance(name, str) or not name or '\0' in name or Path(name).is_absolute():
        raise BagError(f'{folder}: storage file {name!r} must be a relative file name inside '
                       'the bag folder')
    try:
        root = folder.resolve(strict=True)
        real = (folder / name).resolve(strict=True)
        mode = os.stat(real).st_mode
    except (OSError, RuntimeError) as err:       # missing, a symlink loop, unreadable
        raise BagError(f'{folder}: storage file {name!r} cannot be used: '
                       f'{getattr(err, "strerror", None) or err}') from err
    if not real.is_relative_to(root):
        raise BagError(f'{folder}: storage file {name!r} lies outside the bag folder')
    if not stat.S_ISREG(mode):
        raise BagError(f'{folder}: storage file {name!r} is not a regular file')
    return folder / name


def _regular_file(p: Path) -> bool:
    try:
        return stat.S_ISREG(os.stat(p).st_mode)
    except (OSError, RuntimeError):
        return False


def _meta_topics(p: Path, meta: dict[str, Any]) -> tuple[TopicInfo, ...]:
    """``topics_with_message_count`` checked field by field: a wrong type is one BagError."""
    where = f'{p / "metadata.yaml"}: topics_with_message_count'
    items = meta.get('topics_with_message_count', [])
    if items is None:
        items = []
    if not isinstance(items, list):
        raise BagError(f'{where} is {type(items).__name__}, not a list')
    out = []
    for k, t in enumerate(items):
        tm = t.get('topic_metadata') if isinstance(t, dict) else None
        if not isinstance(tm, dict) or not isinstance(tm.get('name'), str) \
                or not isinstance(tm.get('type'), str):
            raise BagError(f'{where}[{k}]: no topic_metadata with a name and a type')
        count = t.get('message_count', 0)
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise BagError(f'{where}[{k}]: message_count={count!r} is not a count')
        enc = tm.get('serialization_format', 'cdr')
        out.append(TopicInfo(name=tm['name'], msgtype=tm['type'],
                             encoding=enc if isinstance(enc, str) else str(enc), count=count))
    return tuple(out)


def _meta_custom(p: Path, meta: dict[str, Any]) -> dict[str, str]:
    custom = meta.get('custom_data') or {}
    if not isinstance(custom, dict):
        raise BagError(f'{p / "metadata.yaml"}: custom_data is {type(custom).__name__}, '
                       'not a mapping')
    out = {}
    for k, v in custom.items():
        if not isinstance(v, (str, int, float, bool)):
            raise BagError(f'{p / "metadata.yaml"}: custom_data {k!r} is '
                           f'{type(v).__name__}, not a text or a number')
        out[str(k)] = str(v)
    return out


def open_bag(path: str | Path) -> BagInfo:
    """What a bag holds: storage, files, topics (with counts when known), custom metadata."""
    p = Path(path)
    if not p.exists():
        raise BagError(f'{p}: no such bag (a folder with metadata.yaml, or a .mcap/.db3 file)')
    files: tuple[Path, ...]
    if not p.is_dir():
        if not _regular_file(p):
            raise BagError(f'{p}: not a regular file (a bag is a folder, or a .mcap/.db3 file)')
        files = (p,)
        storage = _storage_of(p)
        meta = None
        notes: tuple[str, ...] = ()
    elif (p / 'metadata.yaml').exists():
        meta = _metadata(p)
        storage = str(meta.get('storage_identifier', ''))
        names = meta.get('relative_file_paths', [])
        if not isinstance(names, list) or not names:
            raise BagError(f'{p}: metadata.yaml relative_file_paths={names!r} is not a list '
                           'of files')
        files = tuple(storage_file(p, f) for f in names)
        notes = ()
    else:
        found = sorted(p.glob('*.mcap')) + sorted(p.glob('*.db3'))
        files = tuple(f for f in found if _regular_file(f) and storage_file(p, f.name))
        skipped = [f.name for f in found if f not in files]
        if not files:
            raise BagError(f'{p}: no metadata.yaml and no .mcap or .db3 file in the folder'
                           + (f' (not regular files: {", ".join(skipped)})' if skipped else ''))
        storage = _storage_of(files[0])
        files = tuple(f for f in files if _storage_of(f) == storage)
        meta = None
        notes = (f'{p.name}: no metadata.yaml; topics read from the {storage} files',)
        if skipped:
            notes += (f'{p.name}: not regular files, not read: {", ".join(skipped)}',)
    if storage not in ('mcap', 'sqlite3'):
        raise BagError(f'{p}: storage {storage!r} is not supported (sqlite3, mcap)')
    custom: dict[str, str] = {}
    mode = ''
    if meta is not None:
        topics = _meta_topics(p, meta)
        custom = _meta_custom(p, meta)
        mode = str(meta.get('compression_mode', '') or '')
    elif storage == 'sqlite3':
        topics = tuple(_sqlite_topics(files[0]))
    else:
        scan = McapScanner(files[0], ReadReport())
        topics = tuple(scan.topics(scan.scan_channels()))
    return BagInfo(path=p, storage=storage, files=files, topics=topics, custom=custom,
                   compression_mode=mode.lower(), has_metadata=meta is not None, notes=notes)


def choose_topic(info: BagInfo, wanted: str | None, msgtype: str, what: str) -> str:
    """The topic named, checked for its type, or the one topic of ``msgtype``.

    A relative name (``imu/data``, the node's default) is the one a node in the root namespace
    resolves it to (``/imu/data``): a bag stores absolute names.
    """
    if wanted:
        if not wanted.startswith('/'):
            wanted = '/' + wanted
        t = info.topic(wanted)
        if t is None:
            raise BagError(f'{info.path}: no {what} topic {wanted!r}; the bag has: '
                           f'{info.listing()}')
        if t.msgtype != msgtype:
            raise BagError(f'{info.path}: topic {wanted!r} is {t.msgtype}, not {msgtype}')
        return wanted
    # one name once: a sqlite3 topics table may list a name twice (its rows are all read)
    found = list(dict.fromkeys(t.name for t in info.topics if t.msgtype == msgtype))
    if not found:
        raise BagError(f'{info.path}: no {msgtype} topic for the {what}; the bag has: '
                       f'{info.listing()}')
    if len(found) > 1:
        raise BagError(f'{info.path}: several {msgtype} topics ({", ".join(found)}); name '
                       f'the {what} topic')
    return found[0]


# -- the fast decoder ------------------------------------------------------------------------
def _stored_in_time_order(con: sqlite3.Connection) -> bool:
    """True when row ids are contiguous and timestamps never fall from one id to the next.

    Then reading in id order (a plain table scan) gives the order rosbag2 plays in,
    ``ORDER BY timestamp, id``, at a third of its cost.
    """
    lo, hi, n = con.execute('SELECT MIN(id), MAX(id), COUNT(*) FROM messages').fetchone()
    if not n or not isinstance(lo, int) or not isinstance(hi, int) or hi - lo + 1 != n:
        return False        # (a damaged schema can leave ids that are not integers)
    (falls,) = con.execute('SELECT COUNT(*) FROM messages a JOIN messages b ON b.id = a.id + 1 '
                           'WHERE b.timestamp < a.timestamp').fetchone()
    return bool(falls == 0)


#: a row the fast reader can use: bytes for data, an integer timestamp
_GOOD_ROW = "typeof(data) = 'blob' AND typeof(timestamp) = 'integer'"


#: how long a read waits for another connection's lock on a sqlite3 file (a writer's
#: transaction) before it gives up [s]: Python's default busy timeout, named
LOCK_WAIT_S = 5.0


def _sqlite_blocks(f: Path, topics: dict[str, int], report: ReadReport,
                   speculative: bool = False, pages: bool = True,
                   types: dict[str, str] | None = None) -> Iterator[RawBlock | Restart]:
    """The rows of ``topics`` in play order: from the pages where they serve, else by SQLite.

    Checked first (the page reader's first pass) unless ``speculative``: then in one pass, and
    a check that fails after rows were given ends the file with a :class:`Restart`. Without
    ``pages`` SQLite reads it.
    """
    if not _regular_file(f):
        raise BagError(f'{f}: not a regular file')
    try:
        con = sqlite3.connect(f'file:{f}?mode=ro', uri=True, timeout=LOCK_WAIT_S)
    except SQLITE_ERRORS as err:
        raise BagError(f'{f}: cannot open: {err}') from err
    try:
        want: dict[int, int] = {}
        listed: dict[str, list[int]] = {}
        for name, i, typ in con.execute('SELECT name, id, type FROM topics').fetchall():
            if name not in topics:
                continue
            expect = (types or {}).get(name)
            if expect and type_key(str(typ)) != type_key(expect):
                report.problem(f'{f.name}: topic {name!r} (id {i!r}) has the type {typ!r}, '
                               f'not {expect}; its rows are not read')
                continue
            want[i] = topics[name]
            listed.setdefault(name, []).append(i)
        for name, many in listed.items():
            if len(many) > 1:
                report.problem(f'{f.name}: topic {name!r} is listed {len(many)} times in the '
                               f"topics table (ids {', '.join(map(repr, many))}); the rows of "
                               'each are read')
        if not want or any(not isinstance(i, int) or i < 0 for i in want):
            return
        direct = _direct(f, con, not speculative) if pages else None
        if direct is not None and speculative:
            with direct:
                rows = 0
                try:
                    for b in direct.rows(want):
                        rows += int(b.lengths.size)
                        yield b
                    return
                except (NotDirect, OSError) as err:
                    if rows:            # rows given: void them, then SQLite from the start
                        yield Restart(reason=f'{f.name}: {_why(err)} after {rows} rows were '
                                      'used: the bag read again from the start, this file by '
                                      'SQLite and the others checked whole first')
                        return
                # nothing given yet: SQLite reads it, as a file refused at once
        elif direct is not None:
            with direct:
                if not direct.changed():        # still as checked: read from the pages
                    yield from direct.blocks(want, report)
                    return
        marks = ','.join('?' * len(want))
        try:
            (bad,) = con.execute(f'SELECT COUNT(*) FROM messages WHERE topic_id IN ({marks}) '
                                 f'AND NOT ({_GOOD_ROW})', list(want)).fetchone()
            ordered = _stored_in_time_order(con)
        except SQLITE_ERRORS as err:        # a damaged or cut file: read in id order
            report.problem(f'{f.name}: damaged ({err}); read in id order as far as it goes')
            bad, ordered = 0, True
        if bad:
            report.problem(f'{f.name}: {bad} rows skipped (NULL or non-blob data, or a '
                           'timestamp that is not an integer)')
        if ordered:
            yield from _sqlite_by_id(con, f, want, report)
        else:
            yield from _sqlite_sorted(con, f, want, report)
    except SQLITE_ERRORS as err:
        if isinstance(err, sqlite3.OperationalError) and 'locked' in str(err):
            raise BagError(f'{f}: locked by another connection (a writer in a transaction) for '
                           f'longer than {LOCK_WAIT_S:g} s; read it once the writer has '
                           'committed') from err
        raise BagError(f'{f}: not a readable rosbag2 sqlite3 file: {err}') from err
    finally:
        con.close()


def _why(err: BaseException) -> str:
    """A page reader's failure in words: the check's reason, or the read's error."""
    if isinstance(err, OSError):
        return f'a read error ({err.strerror or err})'
    return str(err)


def _direct(f: Path, con: sqlite3.Connection, check: bool = True) -> SqlitePages | None:
    """The file's pages, checked, when it is in the layout :mod:`.sqlite_pages` reads; else None.

    Anything else (WAL mode, overflow pages, rows out of time order, a tree SQLite would call
    damaged, a file changed while checked) is read by SQLite below. Without ``check`` only the
    header, the schema and the tree above the leaves are checked here; the leaves are checked
    as they are read (:meth:`SqlitePages.rows`).
    """
    try:
        pages = SqlitePages(f, con)
    except (NotDirect, OSError, *SQLITE_ERRORS):
        return None
    if not check:
        return pages
    try:
        pages.check()
    except (NotDirect, OSError):
        pages.close()
        return None
    except BaseException:
        pages.close()
        raise
    return pages


def _block(stream: list[int] | Any, log: Any, lens: Any, data: bytes,
           want: dict[int, int]) -> RawBlock:
    lens = np.asarray(lens, np.int64)
    offs = np.zeros(lens.size, np.int64)
    np.cumsum(lens[:-1], out=offs[1:])
    return RawBlock(stream=streams_of(np.asarray(stream, np.int64), want),
                    log_ns=np.asarray(log, np.int64), buf=np.frombuffer(data, np.uint8),
                    offsets=offs, lengths=lens)


def _sqlite_by_id(con: sqlite3.Connection, f: Path, want: dict[int, int],
                  report: ReadReport) -> Iterator[RawBlock]:
    """Rows in id order, a block at a time: the bytes joined inside SQLite, one blob a block."""
    try:
        lo, hi = con.execute('SELECT MIN(id), MAX(id) FROM messages').fetchone()
    except SQLITE_ERRORS as err:
        report.problem(f'{f.name}: unreadable ({err}); nothing read', stopped_at=0)
        return
    if lo is None:
        return
    if not isinstance(lo, int) or not isinstance(hi, int):
        report.problem(f'{f.name}: row ids that are not integers ({lo!r}, {hi!r}); nothing '
                       'read', stopped_at=0)
        return
    marks = ','.join('?' * len(want))
    where = f'id >= ? AND id <= ? AND topic_id IN ({marks}) AND {_GOOD_ROW}'
    a: int | None = lo
    while a is not None and a <= hi:
        top = min(a + SQLITE_ROWS - 1, _ID_MAX)        # the block's last id, inclusive
        args = [a, top, *want]
        try:
            # one pass over the block's rows: the (topic, timestamp, length) triples as one
            # text and the bytes as one blob, so no Python object is made per row
            text, data = con.execute(
                "SELECT group_concat(CAST(topic_id AS INTEGER) || ',' || timestamp || ',' || "
                "length(data), ','), CAST(group_concat(data, '') AS BLOB) FROM "
                f'(SELECT topic_id, timestamp, data FROM messages WHERE {where} ORDER BY id)',
                args).fetchone()
            if text is None:        # sparse ids: go on from the next row there is
                (a,) = ((None,) if top == _ID_MAX else con.execute(
                    'SELECT MIN(id) FROM messages WHERE id > ?', (top,)).fetchone())
                continue
        except SQLITE_ERRORS as err:
            # a damaged page inside the block: its rows one by one, as far as SQLite reads
            block, stop = _rows_until(con, where, args)
            if block is not None:
                yield _block(*block, want)
            report.problem(f'{f.name}: unreadable from row id {stop if stop is not None else a}'
                           f' ({err}); read up to there', stopped_at=a if stop is None else stop)
            return
        meta = _triples(text)
        if meta is None or int(meta[:, 2].sum()) != len(data):
            report.problem(f'{f.name}: rows from id {a} do not add up; read up to there',
                           stopped_at=a)
            return
        a = top + 1 if top < _ID_MAX else None
        yield _block(meta[:, 0], meta[:, 1], meta[:, 2], data, want)


def _rows_until(con: sqlite3.Connection, where: str, args: list[int]
                ) -> tuple[tuple[Any, Any, Any, bytes] | None, int | None]:
    """The rows of one block read one at a time up to the first SQLite cannot read: (topics,
    stamps, lengths, bytes) or None if none was read, and the id after the last row read
    (None when not even the first could be)."""
    topics: list[int] = []
    stamps: list[int] = []
    parts: list[bytes] = []
    last: int | None = None
    try:
        cur = con.execute(f'SELECT id, topic_id, timestamp, data FROM messages WHERE {where} '
                          'ORDER BY id', args)
        for rid, topic, stamp, data in cur:
            topics.append(int(topic))
            stamps.append(int(stamp))
            parts.append(bytes(data))
            last = int(rid)
    except SQLITE_ERRORS:
        pass
    stop = None if last is None else last + 1
    if not parts:
        return None, stop
    lens = np.array([len(x) for x in parts], np.int64)
    return (np.array(topics, np.int64), np.array(stamps, np.int64), lens, b''.join(parts)), stop


def _triples(text: str) -> Any:
    """``'t,s,n,t,s,n,...'`` as an (m, 3) int64 array, or None if it is not just integers."""
    with warnings.catch_warnings():    # at a non-integer numpy raises (older ones warn, stop)
        warnings.simplefilter('ignore', DeprecationWarning)
        try:
            values = np.fromstring(text, np.int64, sep=',')
        except ValueError:
            return None
    if values.size != text.count(',') + 1 or values.size % 3:
        return None
    return values.reshape(-1, 3)


def _sqlite_sorted(con: sqlite3.Connection, f: Path, want: dict[int, int],
                   report: ReadReport) -> Iterator[RawBlock]:
    """Rows in rosbag2's play order, ``ORDER BY timestamp, id``, fetched in blocks."""
    marks = ','.join('?' * len(want))
    cur = con.execute(f'SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN '
                      f'({marks}) AND {_GOOD_ROW} ORDER BY timestamp, id', list(want))
    read = 0
    while True:
        try:
            rows = cur.fetchmany(SQLITE_ROWS)
        except SQLITE_ERRORS as err:
            report.problem(f'{f.name}: unreadable after {read} messages ({err}); read up '
                           'to there', stopped_at=read)
            return
        if not rows:
            return
        read += len(rows)
        tid, log, data = zip(*rows)
        yield _block(tid, log, [len(d) for d in data], b''.join(data), want)


def _decode(block: RawBlock, names: tuple[str, str],
            report: ReadReport) -> tuple[ImuArrays, OdomArrays]:
    arrays: list[Any] = []
    for s, decode in ((IMU, decode_imu_bulk), (ODOM, decode_odometry_bulk)):
        sel = block.stream == s
        out = decode(block.buf, block.offsets[sel], block.lengths[sel])
        status, log = out[-1], block.log_ns[sel]
        bad = status != 0
        if bad.any():
            codes = sorted({int(c) for c in status[bad]})
            report.problem(f'{names[s]}: {int(bad.sum())} messages dropped ('
                           + ', '.join(STATUS_TEXT[c] for c in codes) + ')')
            report.count(report.bad_messages, names[s], int(bad.sum()))
            keep = ~bad
            arrays.append((log[keep],) + tuple(a[keep] for a in out[:-1]))
        else:
            arrays.append((log,) + tuple(out[:-1]))
    (il, ist, iacc), (ol, ost, ox, ov) = arrays
    return (ImuArrays(log_ns=il, stamp_ns=ist, accel_mps2=iacc),
            OdomArrays(log_ns=ol, stamp_ns=ost, pose_x_m=ox, speed_mps=ov))


def _fast(info: BagInfo, names: tuple[str, str], report: ReadReport,
          speculative: bool = False) -> Iterator[tuple[ImuArrays, OdomArrays] | Restart]:
    """Decoded blocks of every file; after a :class:`Restart`, every file again from the first:
    the one that gave it by SQLite (a file that changed, as a bag being recorded does, may change
    again), the others checked whole before their first row, so one restart at most."""
    topics = {names[0]: IMU, names[1]: ODOM}
    by_sqlite: int | None = None
    again = True
    while again:
        again = False
        for k, f in enumerate(info.files):
            if info.storage == 'mcap':
                # each block is decoded before the next is read: the chunk buffers are reused
                scanner = McapScanner(f, report, types={names[0]: IMU_TYPE,
                                                        names[1]: ODOM_TYPE})
                blocks: Iterator[RawBlock | Restart] = scanner.blocks(topics, reuse=True)
            else:       # (the same holds for the one-pass page reader's buffer)
                blocks = _sqlite_blocks(f, topics, report, speculative, pages=k != by_sqlite,
                                        types={names[0]: IMU_TYPE, names[1]: ODOM_TYPE})
            for b in blocks:
                if isinstance(b, Restart):
                    speculative, by_sqlite, again = False, k, True
                    yield b
                else:
                    yield _decode(b, names, report)
            if again:
                break


# -- the general decoder (rosbags) -----------------------------------------------------------
def _general(info: BagInfo, names: tuple[str, str],
             report: ReadReport) -> Iterator[tuple[ImuArrays, OdomArrays]]:
    from rosbags.highlevel import AnyReader, AnyReaderError
    if not info.has_metadata and info.path.is_dir():
        raise BagError(f'{info.path}: the rosbags decoder needs metadata.yaml; use the fast one')
    src = [info.path] if info.path.is_dir() else list(info.files)
    try:
        with AnyReader(src) as reader:
            conns = [c for c in reader.connections if c.topic in names]
            rows: tuple[list[Any], list[Any]] = ([], [])
            for conn, log, raw in _rosbags_messages(reader, conns, info.path, report):
                s = names.index(conn.topic)
                try:
                    m: Any = reader.deserialize(raw, conn.msgtype)
                except Exception as err:  # rosbags raises several kinds on bad bytes
                    report.problem(f'{conn.topic}: message at {log} ns dropped ({err})')
                    report.count(report.bad_messages, conn.topic, 1)
                    continue
                st = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                if s == IMU:
                    a = m.linear_acceleration
                    rows[0].append((log, st, a.x, a.y, a.z))
                else:
                    rows[1].append((log, st, m.pose.pose.position.x, m.twist.twist.linear.x))
                if len(rows[0]) + len(rows[1]) >= SQLITE_ROWS:
                    yield _arrays(rows)
                    rows = ([], [])
            yield _arrays(rows)
    except AnyReaderError as err:
        raise BagError(f'{info.path}: rosbags cannot read it: {err}') from err
    except TrcError:
        raise
    except Exception as err:  # noqa: BLE001 - rosbags' storage plugins raise their own kinds
        raise BagError(f'{info.path}: rosbags cannot read it: {type(err).__name__}: '
                       f'{err}') from err


def _rosbags_messages(reader: Any, conns: list[Any], path: Path,
                      report: ReadReport) -> Iterator[tuple[Any, int, bytes]]:
    """rosbags' messages until the end or the first error, which becomes a noted problem.

    On a damaged file rosbags' storage plugins raise what their libraries raise (zstd, apsw,
    a UTF-8 decode, ...): the messages before it are kept, as the fast reader keeps them.
    """
    n = 0
    it = iter(reader.messages(connections=conns))
    while True:
        try:
            item = next(it)
        except StopIteration:
            return
        except Exception as err:  # noqa: BLE001 - see above
            report.problem(f'{path.name}: rosbags stopped after {n} messages '
                           f'({type(err).__name__}: {err}); read up to there', stopped_at=n)
            return
        n += 1
        yield item


def _arrays(rows: tuple[list[Any], list[Any]]) -> tuple[ImuArrays, OdomArrays]:
    i = np.array(rows[0], dtype=object).reshape(-1, 5)
    o = np.array(rows[1], dtype=object).reshape(-1, 4)
    return (ImuArrays(log_ns=i[:, 0].astype(np.int64), stamp_ns=i[:, 1].astype(np.int64),
                      accel_mps2=i[:, 2:].astype(np.float64)),
            OdomArrays(log_ns=o[:, 0].astype(np.int64), stamp_ns=o[:, 1].astype(np.int64),
                       pose_x_m=o[:, 2].astype(np.float64),
                       speed_mps=o[:, 3].astype(np.float64)))


Pair = tuple[ImuArrays, OdomArrays]


@overload
def read_streams(info: BagInfo, imu_topic: str, odom_topic: str, *, decoder: Decoder = 'fast',
                 report: ReadReport, speculative: Literal[False] = False) -> Iterator[Pair]:
    ...


@overload
def read_streams(info: BagInfo, imu_topic: str, odom_topic: str, *, decoder: Decoder = 'fast',
                 report: ReadReport, speculative: Literal[True]) -> Iterator[Pair | Restart]:
    ...


@overload
def read_streams(info: BagInfo, imu_topic: str, odom_topic: str, *, decoder: Decoder = 'fast',
                 report: ReadReport, speculative: bool) -> Iterator[Pair | Restart]:
    ...


def read_streams(info: BagInfo, imu_topic: str, odom_topic: str, *, decoder: Decoder = 'fast',
                 report: ReadReport, speculative: bool = False) -> Iterator[Pair | Restart]:
    """Decoded IMU and odometry, block by block in file order; problems go to ``report``.

    With ``speculative`` a sqlite3 file's rows flow from its first block, its pages checked as
    they are read, and the stream may give a :class:`~.records.Restart`: the items before it
    are void and the stream starts again from the first file (the one that failed a check read
    by SQLite). ``report`` is then reset to what it was when the stream started, and the
    restart's reason noted in it. Without it (the default) no such item comes: a sqlite3 file
    is checked whole before its first row is given.
    """
    choice('decoder', decoder, DECODERS)
    names = (imu_topic, odom_topic)
    if decoder == 'fast' and info.compression_mode in ('message', 'file'):
        report.problem(f'{info.path.name}: compression_mode {info.compression_mode!r}; read with '
                       'the general (rosbags) decoder')
        decoder = 'rosbags'
    gen = (_fast(info, names, report, speculative) if decoder == 'fast'
           else _general(info, names, report))
    start = copy.deepcopy(report)         # what a restart resets it to
    restarts: list[str] = []
    last: dict[str, int | None] = {imu_topic: None, odom_topic: None}
    for item in gen:
        if isinstance(item, Restart):
            vars(report).update(vars(copy.deepcopy(start)))
            restarts.append(item.reason)
            for why in restarts:
                report.problem(why)
            last = {imu_topic: None, odom_topic: None}
            yield item
            continue
        imu, odom = item
        for name, arr in ((imu_topic, imu), (odom_topic, odom)):
            n = int(arr.log_ns.size)
            report.count(report.messages, name, n)
            if n:
                prev = last[name]
                back = int(np.count_nonzero(arr.log_ns[1:] < arr.log_ns[:-1]))
                back += int(prev is not None and arr.log_ns[0] < prev)
                report.count(report.log_backwards, name, back)
                last[name] = arr.log_ns[-1]
        yield imu, odom


def bag_values(info: BagInfo) -> dict[str, Any]:
    """Monitor parameters from the bag's ``trc_monitor.*`` custom metadata."""
    out: dict[str, Any] = {}
    for key, (name, kind) in CUSTOM_PARAMETERS.items():
        if key in info.custom:
            try:
                out[name] = kind(info.custom[key])
            except ValueError as err:
                raise InputError(f'{info.path}: custom_data {key}={info.custom[key]!r} is not '
                                 f'a {kind.__name__}') from err
    return out
