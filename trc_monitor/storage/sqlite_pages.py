"""The ``messages`` table of a rosbag2 sqlite3 file read from its pages, without SQLite's VM.

SQLite hands a caller one row at a time; for a bag of small messages that costs more than the
reading (about 1.7 s for 1.3 M rows of 350 B, against 0.1 s to read the 545 MB). This reader
parses the table's b-tree pages itself, a block of leaf pages at a time, with numpy, following
the file format (https://www.sqlite.org/fileformat2.html: the database header, b-tree pages,
cells, varints and the record format). It serves only the layout it can read exactly; any file
it does not is left to SQLite (:mod:`trc_monitor.storage.reader`), which gives the same rows:

* the database header: the magic string, a page size that is a power of two from 512 to
  65536, a rollback journal (not WAL: in WAL mode the newest rows may be in the ``-wal`` file)
  and no ``-journal`` or ``-wal`` file next to the database;
* ``messages`` is a rowid table with the columns ``id INTEGER PRIMARY KEY, topic_id,
  timestamp, data`` in that order, ``id`` the rowid itself (no primary-key index: rosbag2's
  schema and rosbags' Writer's);
* the tree's pages are in the file and within the header's page count, interior table pages
  (0x05) above leaf pages (0x0D), each level of one kind, no page twice, no page without cells
  below the root and no interior page without cells (SQLite calls those damaged), at most
  ``(page size - 8) / 6`` cells on a page, at most :data:`MAX_DEPTH` levels;
* every cell lies inside its page, its payload is whole on the page (no overflow pages), and
  its record has exactly the four columns: a NULL for ``id`` (the rowid stands for it),
  integers for ``topic_id`` and ``timestamp`` and a blob for ``data``;
* the rowids rise and the timestamps never fall from one row to the next in rowid order (then
  rowid order is rosbag2's play order, ``ORDER BY timestamp, id``).

Two ways to read, with the same checks and the same rows for a file that passes them all:

* checked first (:meth:`SqlitePages.check`, then :meth:`SqlitePages.blocks`): a first pass
  over all leaf pages (the cells' headers only), so that a file that fails a check is handed
  to SQLite before one row is used; the second pass reads the same pages again and gathers
  the wanted rows. The file change counter (header offset 24, which SQLite moves at every
  commit) is compared after the check and before every block: a file changed after its check
  goes to SQLite, one changed while read is read up to there with a noted problem.
* in one pass (:meth:`SqlitePages.rows`): each block is checked and gathered together, so
  rows flow from the first block and each page is read once. A check, or the change counter
  compared before each block is given, can then fail at a block after the rows of the blocks
  before it were given. The caller must void them: :mod:`trc_monitor.storage.reader` ends the
  stream with a :class:`~trc_monitor.storage.records.Restart`, and the stream starts again
  from its beginning, the file that failed read by SQLite and every other checked whole first
  (the two passes above; a file that fails goes to SQLite, as a file refused at once does), so
  a bag restarts once at most,
  however many files fail (the reason noted once). A failure before any row was given needs
  no restart. Going on through SQLite
  from the last row given instead would be exact only where SQLite's rows after it, in play
  order, are the ones the pages would have given next: not when the failure is a timestamp
  that falls (that row plays before rows already used), nor where the SQLite route's choice
  of order and its skipped-row counts are taken over the whole file, nor after a commit (the
  counter says that the file changed, not where). Proving it costs queries over the whole
  file, the cost the one pass saves; a restart costs one more reading of the files before the
  failure and the check of each file after it, and its outcome is the checked-first route's by
  construction.
  ``replay`` reads this way; ``read_streams`` without ``speculative`` checks first.

Each block's pages are read, and the change counter compared, under SQLite's SHARED lock (a
read transaction on the connection, :meth:`SqlitePages._shared`): a writer's uncommitted pages,
which SQLite may spill into the file before its commit without moving the counter, cannot be
there then. Reading uses ``os.preadv`` into buffers (never a memory map, which a file cut short
while mapped would turn into a crash). Memory is one block of :data:`BLOCK_BYTES` of pages at a
time (one buffer for all in one pass), plus 8 bytes per leaf page for the list of leaves (0.2 %
of a file of 4 KiB pages), and the cells' arrays: their count is checked before they are
allocated, at most ``(page size - 8) / 6`` per page (about 700 k for a block, some 60 MB of
arrays, at worst) and, on an interior page, no more than the pages left in the file.
"""
from __future__ import annotations

import os
import sqlite3
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trc_monitor.storage.cdr import gather
from trc_monitor.storage.records import RawBlock, ReadReport

MAGIC = b'SQLite format 3\x00'
BLOCK_BYTES = 4 << 20         # leaf pages read and parsed together
MAX_DEPTH = 40                # b-tree levels; a real tree of 2**32 pages has under 10
LEAF, INTERIOR = 0x0D, 0x05   # table b-tree page kinds
#: bytes of an integer of each serial type (types 8 and 9 are the constants 0 and 1)
_INT_BYTES = np.array([-1, 1, 2, 3, 4, 6, 8, -1, 0, 0] + [-1] * 246, np.int64)
_COLUMNS = (('id', 'INTEGER', 1), ('topic_id', None, 0), ('timestamp', None, 0),
            ('data', None, 0))
_PAD = 64                     # zero bytes after a block: a cell's header reads end inside
HEAD = 40                     # bytes of each cell parsed together (see SqlitePages._cells)


def streams_of(topic: NDArray[np.int64], want: dict[int, int]) -> NDArray[np.int64]:
    """The stream of each row's topic id (``want``: topic id to stream), -1 if not wanted."""
    ids = np.array(sorted(want), np.int64)
    vals = np.array([want[i] for i in ids.tolist()], np.int64)
    at = np.minimum(np.searchsorted(ids, topic), ids.size - 1)
    return np.where(ids[at] == topic, vals[at], -1)


def _max_cells(page_bytes: int) -> int:
    """The most cells SQLite accepts on a page (each takes at least 6 bytes with its pointer)."""
    return (page_bytes - 8) // 6


class NotDirect(Exception):
    """The file is not in the layout read here; SQLite reads it instead (the reason given)."""


@dataclass(frozen=True)
class _Layout:
    page_bytes: int
    usable: int               # page size less the reserved bytes at the end of each page
    pages: int                # pages in the file
    leaves: NDArray[np.int64]  # the table's leaf page numbers, in rowid order


def _u16(b: NDArray[np.uint8], at: NDArray[np.int64]) -> NDArray[np.int64]:
    return gather(b, '>u2', at).astype(np.int64)


def _u32(b: NDArray[np.uint8], at: NDArray[np.int64]) -> NDArray[np.int64]:
    return gather(b, '>u4', at).astype(np.int64)


_HIGH = np.uint64(0x8080808080808080)        # each byte's high bit: another byte follows
_LOW7 = np.uint64(0x7F7F7F7F7F7F7F7F)        # each byte's seven bits of value
_RANK = np.uint64(0x0102030405060708)        # byte i from the top holds i + 1
#: three steps that pack eight 7-bit groups, one a byte, into 56 bits: pairs of groups into
#: 16-bit lanes, pairs of those into 32-bit lanes, then the two halves
_PACK = tuple((np.uint64(keep), np.uint64(move), np.uint64(by)) for keep, move, by in (
    (0x007F007F007F007F, 0x7F007F007F007F00, 1),
    (0x00003FFF00003FFF, 0x3FFF00003FFF0000, 2),
    (0x000000000FFFFFFF, 0x0FFFFFFF00000000, 4)))


def _pack(v: NDArray[np.uint64]) -> NDArray[np.uint64]:
    for keep, move, by in _PACK:
        v = (v & keep) | ((v & move) >> by)
    return v


def varints(b: NDArray[np.uint8], at: NDArray[np.int64]) -> tuple[NDArray[np.int64],
                                                                   NDArray[np.int64]]:
    """SQLite varints at the offsets ``at`` of ``b``: their values and byte counts.

    A varint is 1 to 9 bytes, big-endian, 7 bits from each byte whose high bit says another
    follows; a ninth byte gives all 8 bits. ``b`` must extend 9 bytes past every offset.
    The 8 bytes at each offset are read as one big-endian word. The count is one more than the
    index of the first byte whose high bit is clear: byte-swapped, that byte's high bit is the
    word's lowest set bit of those, isolated as ``x & -x`` (``2 ** (8 i + 7)``), and a multiply
    by :data:`_RANK` moves ``i + 1`` into the top byte. The value is the word's first ``count``
    bytes with their high bits cleared, their groups packed together (:func:`_pack`); no branch
    on the count but for nine-byte varints, which are rare.
    """
    word = gather(b, '>u8', at).astype(np.uint64)
    ends = ~word & _HIGH                           # the high bits of the bytes that end one
    first = ends.byteswap()                        # the varint's first byte lowest
    low = first & (~first + np.uint64(1))
    count = ((low >> np.uint64(7)) * _RANK) >> np.uint64(56)       # 0 where nine bytes
    nine = ends == 0
    # (a shift by 64 where nine bytes gives 0 in numpy; those are set below)
    value = _pack((word >> (np.uint64(64) - (count << np.uint64(3)))) & _LOW7)
    size = count.astype(np.int64)
    if nine.any():
        value[nine] = (_pack(word[nine] & _LOW7) << np.uint64(8)) | b[at[nine] + 8].astype(
            np.uint64)
        size[nine] = 9
    return value.view(np.int64), size


def _integers(b: NDArray[np.uint8], at: NDArray[np.int64],
              nbytes: NDArray[np.int64], types: NDArray[np.int64]) -> NDArray[np.int64]:
    """Big-endian two's-complement integers of ``nbytes`` (0-8) bytes at ``at``."""
    raw = gather(b, '>i8', at).astype(np.int64)
    if (nbytes == 8).all():
        return raw
    out = np.where(nbytes > 0, raw >> np.minimum(8 * (8 - nbytes), 63), 0)
    return np.where(types == 9, 1, out)       # type 8 is 0 (above), type 9 is 1


def _record(b: NDArray[np.uint8], at: NDArray[np.int64]) -> dict[str, NDArray[Any]]:
    """The table-leaf cells at ``at`` of ``b``: rowid, the record's fields and checks.

    Offsets are from each cell's start: ``rec`` the record, ``end`` the end of the timestamp
    (where the data begins). ``bad`` marks a cell that is not (NULL, integer, integer, blob)
    with a header that adds up; the caller checks the payload against the page.
    """
    plen, n1 = varints(b, at)
    rowid, n2 = varints(b, at + n1)
    rec = n1 + n2
    hlen, n3 = varints(b, at + rec)
    types = at + rec + n3
    t_id = b[types].astype(np.int64)
    t_topic = b[types + 1].astype(np.int64)
    t_log = b[types + 2].astype(np.int64)
    t_data, n4 = varints(b, types + 3)
    w_topic, w_log = _INT_BYTES[t_topic], _INT_BYTES[t_log]
    length = (t_data - 12) // 2
    bad = ((t_id != 0) | (w_topic < 0) | (w_log < 0) | (t_data < 12) | (t_data % 2 == 1)
           | (hlen != n3 + 3 + n4) | (plen != hlen + w_topic + w_log + length))
    body = rec + hlen
    end = body + np.maximum(w_topic, 0) + np.maximum(w_log, 0)
    if bad.any():           # no integers read where the header is not the one expected
        zero = np.zeros(at.size, np.int64)
        return {'bad': bad, 'plen': plen, 'rec': rec, 'end': np.where(bad, 0, end),
                'rowid': rowid, 'topic': zero, 'log': zero, 'length': length}
    topic = _integers(b, at + body, w_topic, t_topic)
    log = _integers(b, at + body + w_topic, w_log, t_log)
    return {'bad': bad, 'plen': plen, 'rec': rec, 'end': end, 'rowid': rowid, 'topic': topic,
            'log': log, 'length': length}


class SqlitePages:
    """The ``messages`` table of one rosbag2 sqlite3 file, read from its pages.

    Raises :class:`NotDirect` (from the constructor or :meth:`check`) when the file is not in
    the layout described in the module's docstring.
    """

    def __init__(self, path: Path, con: sqlite3.Connection) -> None:
        self.path = path
        for side in ('-journal', '-wal'):
            if Path(f'{path}{side}').exists():
                raise NotDirect(f'a {side[1:]} file is beside it')
        self._fd = os.open(path, os.O_RDONLY)
        self._con = con
        try:
            with self._shared():
                self.layout = self._layout(con)
        except BaseException:
            os.close(self._fd)
            raise

    @contextmanager
    def _shared(self) -> Iterator[None]:
        """SQLite's SHARED lock on the file, held while pages are read (a read transaction).

        A writer's transaction may spill its changed pages into the database file before it
        commits (a small page cache; rosbag2's in-memory journal leaves no file beside it), and
        the change counter moves only at the commit: without a lock such pages would be read
        as rows. A writer writes the file only under its EXCLUSIVE lock, which it cannot take
        while this is held; while it holds one, taking this waits for its commit or rollback
        (the connection's busy timeout, ``reader.LOCK_WAIT_S``), and a file still locked after
        that is left to SQLite (:class:`NotDirect`). Held for one block's read (a few ms), so a
        live writer's commits wait no longer than for a SELECT of SQLite's own.
        """
        con = self._con
        began = not con.in_transaction
        try:
            if began:
                con.execute('BEGIN')
            con.execute('SELECT count(*) FROM sqlite_master').fetchall()   # takes SHARED
        except sqlite3.Error as err:
            if began and con.in_transaction:
                con.rollback()
            raise NotDirect(f'no read lock on the file ({err})') from err
        try:
            yield
        finally:
            if began and con.in_transaction:
                con.rollback()              # a read transaction: nothing to keep

    def close(self) -> None:
        """Close the file."""
        os.close(self._fd)

    def __enter__(self) -> SqlitePages:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- the tree --------------------------------------------------------------------------
    def _layout(self, con: sqlite3.Connection) -> _Layout:
        head = os.pread(self._fd, 100, 0)
        if len(head) < 100 or head[:16] != MAGIC:
            raise NotDirect('no SQLite header')
        size = int.from_bytes(head[16:18], 'big')
        page = 65536 if size == 1 else size
        if page < 512 or page & (page - 1):
            raise NotDirect(f'page size {page}')
        if head[18] != 1 or head[19] != 1:
            raise NotDirect('not in rollback-journal mode')
        usable = page - head[20]
        if usable < 480:
            raise NotDirect(f'usable page size {usable}')
        pages = os.fstat(self._fd).st_size // page
        if head[24:28] == head[92:96]:             # the header's page count is valid: SQLite
            pages = min(pages, int.from_bytes(head[28:32], 'big'))    # reads no page past it
        try:
            info = con.execute('PRAGMA table_info(messages)').fetchall()
            pk_index = [r for r in con.execute('PRAGMA index_list(messages)').fetchall()
                        if r[3] == 'pk']
        except UnicodeDecodeError as err:           # a schema whose text is not UTF-8
            raise NotDirect(f'schema text: {err}') from err
        if pk_index:        # e.g. INTEGER PRIMARY KEY DESC: not the rowid, an index of its own
            raise NotDirect('id is not the rowid')
        self._pages = pages
        self.stamp = head[24:28]                    # the file change counter
        cols = [(r[1], str(r[2]).upper(), r[5]) for r in info]
        if len(cols) != len(_COLUMNS) or any(
                name != want[0] or (want[1] is not None and kind != want[1]) or pk != want[2]
                for (name, kind, pk), want in zip(cols, _COLUMNS)):
            raise NotDirect(f'messages columns {cols}')
        rows = con.execute("SELECT rootpage FROM sqlite_master WHERE type = 'table' AND "
                           "name = 'messages'").fetchall()
        if len(rows) != 1 or not isinstance(rows[0][0], int) or not 2 <= rows[0][0] <= pages:
            raise NotDirect(f'messages root page {rows}')
        level = np.array([rows[0][0]], np.int64)
        seen = 1
        for _ in range(MAX_DEPTH):
            # a level is leaves when its first page is one (each leaf's kind is checked when
            # its cells are read)
            first = os.pread(self._fd, 1, (int(level[0]) - 1) * page)
            if first == bytes([LEAF]):
                return _Layout(page_bytes=page, usable=usable, pages=pages, leaves=level)
            per = max(1, BLOCK_BYTES // page)     # an interior level read a block at a time
            parts = []
            for a in range(0, level.size, per):
                nos = level[a:a + per]
                buf = self._read(nos, page)
                base = np.arange(nos.size, dtype=np.int64) * page
                if not (buf[base] == INTERIOR).all():
                    raise NotDirect('a tree level of mixed or unknown page kinds')
                parts.append(self._children(buf, base, page, usable, pages - seen))
                seen += parts[-1].size
            level = np.concatenate(parts)
            order = np.sort(level)
            if (order[1:] == order[:-1]).any():
                raise NotDirect('an interior page points twice to a page')
        raise NotDirect(f'a tree deeper than {MAX_DEPTH} levels')

    def _children(self, buf: NDArray[np.uint8], base: NDArray[np.int64], page: int,
                  usable: int, pages: int) -> NDArray[np.int64]:
        """The child page numbers of interior pages, in order (the cells', then the right one).

        ``pages`` is how many pages the children may be at most (each is a page of its own),
        checked before anything is allocated for them.
        """
        ncell = _u16(buf, base + 3)
        if (ncell > _max_cells(page)).any() or (12 + 2 * ncell > usable).any():
            raise NotDirect('an interior page with more cells than it holds')
        if (ncell == 0).any():
            raise NotDirect('an interior page without cells')      # SQLite: corrupt
        if int(ncell.sum()) + ncell.size > pages:
            raise NotDirect('more tree pages than the file holds')
        per = ncell + 1
        start = np.zeros(per.size, np.int64)
        np.cumsum(per[:-1], out=start[1:])
        page_of = np.repeat(np.arange(per.size), per)
        j = np.arange(page_of.size) - start[page_of]
        pb, n = base[page_of], ncell[page_of]
        left = j < n
        child = _u32(buf, pb + 8)                 # the right-most child, where j == n
        ptr = _u16(buf, pb[left] + 12 + 2 * j[left])
        if ((ptr < 12 + 2 * n[left]) | (ptr + 4 > usable)).any():
            raise NotDirect('an interior cell outside its page')
        child[left] = _u32(buf, pb[left] + ptr)
        if ((child < 2) | (child > self._pages)).any():
            raise NotDirect('an interior page points outside the file')
        return child

    def _read(self, page_nos: NDArray[np.int64], page: int,
              into: NDArray[np.uint8] | None = None) -> NDArray[np.uint8]:
        """The pages ``page_nos`` (1-based) side by side, and :data:`_PAD` zero bytes.

        Read into ``into`` (its first bytes) when it is given and large enough.
        """
        size = page_nos.size * page + _PAD
        if into is not None and into.size >= size:
            out = into[:size]
            out[-_PAD:] = 0
        else:
            out = np.zeros(size, np.uint8)
        view = out.data
        breaks = np.flatnonzero(np.diff(page_nos) != 1) + 1
        starts = np.r_[0, breaks]
        ends = np.r_[breaks, page_nos.size]
        for a, e in zip(starts.tolist(), ends.tolist()):
            want = (e - a) * page
            got = os.preadv(self._fd, [view[a * page:e * page]], (int(page_nos[a]) - 1) * page)
            if got != want:
                raise NotDirect(f'page {int(page_nos[a])} is beyond the end of the file')
        return out

    # -- the cells -------------------------------------------------------------------------
    def _cells(self, buf: NDArray[np.uint8], count: int) -> dict[str, NDArray[np.int64]]:
        """Every cell of ``count`` leaf pages in ``buf``, checked: rowid, topic, log, data."""
        lay = self.layout
        base = np.arange(count, dtype=np.int64) * lay.page_bytes
        if not (buf[base] == LEAF).all():
            raise NotDirect('a leaf level of mixed or unknown page kinds')
        ncell = _u16(buf, base + 3)
        if (ncell > _max_cells(lay.page_bytes)).any() or (8 + 2 * ncell > lay.usable).any():
            raise NotDirect('a leaf page with more cells than it holds')
        if lay.leaves.size > 1 and (ncell == 0).any():
            raise NotDirect('a leaf page without cells below the root')   # SQLite: corrupt
        page_of = np.repeat(np.arange(count), ncell)
        start = np.zeros(count, np.int64)
        np.cumsum(ncell[:-1], out=start[1:])
        j = np.arange(page_of.size) - start[page_of]
        pb = base[page_of]
        ptr = _u16(buf, pb + 8 + 2 * j)
        end = pb + lay.usable
        if ((ptr < 8 + 2 * ncell[page_of]) | (ptr >= lay.usable)).any():
            raise NotDirect('a cell outside its page')
        cell = pb + ptr
        # the cells' first HEAD bytes side by side: the record headers of most rows lie inside
        # them, and parsing a small compact array is several times faster than parsing the
        # scattered cells; a block with a longer header is parsed in place instead
        head = np.zeros(cell.size * HEAD + _PAD, np.uint8)
        head[:cell.size * HEAD] = gather(buf, f'V{HEAD}', cell).view(np.uint8)
        f = _record(head, np.arange(cell.size, dtype=np.int64) * HEAD)
        if (f['end'] > HEAD).any() or f['bad'].any():
            f = _record(buf, cell)
        bad = f['bad'] | (f['plen'] > lay.usable - 35) | (cell + f['rec'] + f['plen'] > end)
        if bad.any():
            k = int(np.argmax(bad))
            raise NotDirect(f'a row that is not (NULL, integer, integer, blob) whole on its '
                            f'page (cell {k} of the block)')
        return {'rowid': f['rowid'], 'topic': f['topic'], 'log': f['log'],
                'data': cell + f['end'], 'length': f['length']}

    def _blocks(self, reuse: bool = False
                ) -> Iterator[tuple[NDArray[np.uint8], dict[str, NDArray[np.int64]]]]:
        """Each block of leaf pages and its cells; one buffer for all when ``reuse``."""
        lay = self.layout
        per = max(1, BLOCK_BYTES // lay.page_bytes)
        last_row, last_log = -(1 << 63), -(1 << 63)
        into = np.zeros(per * lay.page_bytes + _PAD, np.uint8) if reuse else None
        for a in range(0, lay.leaves.size, per):
            nos = lay.leaves[a:a + per]
            with self._shared():      # committed pages only, of the version opened
                buf = self._read(nos, lay.page_bytes, into)
                if self.changed():
                    raise NotDirect('the change counter moved (a commit)')
            cells = self._cells(buf, nos.size)
            r, g = cells['rowid'], cells['log']
            if r.size:
                if r[0] <= last_row or (r.size > 1 and (np.diff(r) <= 0).any()):
                    raise NotDirect('rowids that do not rise')
                if g[0] < last_log or (g.size > 1 and (np.diff(g) < 0).any()):
                    raise NotDirect('timestamps that fall in rowid order')
                last_row, last_log = int(r[-1]), int(g[-1])
            yield buf, cells

    def changed(self) -> bool:
        """True when the file's change counter is no longer the one it had when opened.

        SQLite adds one to it at every commit that changes a database in rollback-journal mode.
        """
        return os.pread(self._fd, 4, 24) != self.stamp

    def check(self) -> int:
        """The first pass: every leaf page parsed and checked; the number of rows."""
        n = sum(cells['rowid'].size for _, cells in self._blocks(reuse=True))
        if self.changed():
            raise NotDirect('the file changed while it was checked')
        return n

    def _wanted(self, buf: NDArray[np.uint8], cells: dict[str, NDArray[np.int64]],
                want: dict[int, int]) -> RawBlock | None:
        """The block's rows of the topics ``want``, or None if it has none of them."""
        stream = streams_of(cells['topic'], want)
        keep = stream >= 0
        if not keep.any():
            return None
        if keep.all():
            return RawBlock(stream=stream, log_ns=cells['log'], buf=buf, offsets=cells['data'],
                            lengths=cells['length'])
        return RawBlock(stream=stream[keep], log_ns=cells['log'][keep], buf=buf,
                        offsets=cells['data'][keep], lengths=cells['length'][keep])

    def rows(self, want: dict[int, int]) -> Iterator[RawBlock]:
        """The one pass: each block checked, then its rows of the topics ``want``, in order.

        Raises :class:`NotDirect` (or the ``OSError`` of a read) at the first block that fails a
        check or that was read while the change counter moved, after the blocks before it were
        given: the caller must then void them (:class:`~.records.Restart`). One buffer serves
        every block: a block's bytes are valid until the next block is asked for.
        """
        for buf, cells in self._blocks(reuse=True):
            if self.changed():
                raise NotDirect('the change counter moved (a commit)')
            block = self._wanted(buf, cells, want)
            if block is not None:
                yield block

    def blocks(self, want: dict[int, int], report: ReadReport) -> Iterator[RawBlock]:
        """The second pass: the rows of the topics ``want`` (topic id to stream), in order.

        Call :meth:`check` first. A file that changes between the passes so that a check now
        fails is read up to there, with a noted problem.
        """
        done = 0
        try:
            for buf, cells in self._blocks():
                if self.changed():
                    raise NotDirect('the change counter moved (a commit)')
                done += int(cells['rowid'].size)
                block = self._wanted(buf, cells, want)
                if block is not None:
                    yield block
        except NotDirect as err:
            report.problem(f'{self.path.name}: changed while read ({err}); read up to row '
                           f'{done}', stopped_at=done)
