"""A streaming reader of MCAP files for bulk decoding: chunk by chunk, never the whole file.

The file is walked record by record from the start (MCAP specification, records: opcode uint8,
length uint64, content), so a file cut short is read up to its last whole record and the place
where it stopped is reported. Chunks (opcode 0x06) are decompressed one at a time (``''``,
``'zstd'`` or ``'lz4'``) and their CRC is checked when it is set; a zstd chunk that is one
frame of its declared size goes in one pass (``zstandard``), any other through
``compression.zstd`` (:func:`_zstd_one_pass`). Schema (0x03) and Channel (0x04) records are
read wherever they are, at the top level or inside chunks, so no summary section is needed.

The Message records (0x05) of the wanted channels (log time, and where the serialized bytes
lie) are found in one of two ways:

* **indexed**: the MessageIndex records (0x07) that follow a chunk give every message's offset
  in it. They are not trusted: at every offset there must be a Message record of the indexed
  channel that fits in the chunk, no two may overlap, and the bytes between them must be whole
  records that are not messages (a message missing from the index would be there). Then the
  fields are gathered for all messages at once with numpy, and only the few records between
  them (schemas, channels) are read one by one.
* **walked**: a chunk without an index, or whose index fails a check, is walked record by
  record in the compiled loop of :mod:`trc_monitor.storage.mcap_walk` (numba, imported only
  then).
"""
from __future__ import annotations

import struct
import sys
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from io import BufferedReader
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trc_monitor.base.errors import BagError
from trc_monitor.storage.cdr import gather
from trc_monitor.storage.records import RawBlock, ReadReport, TopicInfo

#: a record's content: bytes, or a view of a reused chunk buffer
Content = bytes | memoryview
MAGIC = b'\x89MCAP0\r\n'
OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_DATA_END = 0x02, 3, 4, 5, 6, 0x0F
OP_MESSAGE_INDEX = 0x07
MAX_RECORD = 1 << 34          # a length beyond 16 GiB is corruption, not data
MAX_GAPS = 1024               # non-message runs in an indexed chunk before walking it instead
#: the largest uncompressed size a compressed chunk may declare [bytes]: rosbag2 and the mcap
#: writers make chunks of 1-4 MiB by default; memory stays one chunk deep below this bound
MAX_CHUNK_BYTES = 1 << 30
#: The fixed fields of a Message record: opcode, length, then its content's channel id,
#: sequence, log and publish times (31 bytes; the serialized message follows).
MESSAGE = np.dtype([('op', 'u1'), ('length', '<i8'), ('channel', '<u2'), ('sequence', '<u4'),
                    ('log_time', '<i8'), ('publish_time', '<i8')])


def _decompress(kind: str, data: memoryview, size: int) -> Content:
    """The chunk's records; an uncompressed chunk is a view of the record read (no copy).

    A compressed chunk is decoded to at most ``size`` + 1 bytes, ``size`` being the
    uncompressed size its record declares (at most :data:`MAX_CHUNK_BYTES`): a frame that holds
    more (a decompression bomb: zeros compress about 30 000 to 1 in zstd) or declares more in
    its own header is stopped there, and the caller finds the size wrong and skips the chunk.
    ValueError for a compression that is not supported or a frame that does not decode.
    """
    if kind == '':
        return data
    if size > MAX_CHUNK_BYTES:
        raise ValueError(f'it declares {size} bytes uncompressed, beyond the bound of '
                         f'{MAX_CHUNK_BYTES} (MAX_CHUNK_BYTES)')
    if kind == 'zstd':                 # imported only for a zstd chunk
        got = _zstd_one_pass(data, size)
        if got is not None:
            return got
        if sys.version_info >= (3, 14):
            from compression import zstd
        else:  # the same module, from PyPI
            from backports import zstd
        try:
            return _frames(zstd.ZstdDecompressor, data, size + 1, 'zstd')
        except zstd.ZstdError as err:
            raise ValueError(str(err)) from err
    if kind == 'lz4':
        import lz4.frame
        try:
            return _frames(lz4.frame.LZ4FrameDecompressor, data, size + 1, 'lz4')
        except (RuntimeError, MemoryError) as err:     # MemoryError: a size its header claims
            raise ValueError(f'lz4: {err or type(err).__name__}') from err
    raise ValueError(f'chunk compression {kind!r} is not supported (none, zstd, lz4)')


#: the first piece of a frame handed to a decompressor [bytes]; doubled while the frame goes on
FRAME_PIECE = 256
FRAME_PIECE_MAX = 1 << 20


def _frames(make: Callable[[], Any], data: memoryview, most: int, name: str) -> bytes:
    """The frames of ``data`` one after another (as ``zstd.decompress`` reads them), never more
    than ``most`` bytes out; a frame cut short is a ValueError. ``make()`` gives a decompressor
    for one frame (``ZstdDecompressor``, ``LZ4FrameDecompressor``: ``decompress(data,
    max_length)``, ``eof``, ``needs_input``, ``unused_data``).

    The first frame gets the whole chunk (the usual chunk is one frame: one call, no copy of
    its output); each later one is handed over in pieces from 256 bytes, doubling up to 1 MiB,
    so what is left after it (``unused_data``, a copy) is at most one piece: a chunk of 100 000
    empty frames, which makes no output for the size bound to stop, took 7 s a MiB when the
    rest of the chunk was copied after every frame; now it costs a few hundred bytes a frame.
    """
    parts: list[bytes] = []
    got, pos, n = 0, 0, len(data)
    piece = n                                       # the first frame: all of it at once
    while True:                                     # at least one frame, as zstd.decompress
        d = make()
        while True:
            part = data[pos:pos + piece]
            parts.append(d.decompress(part, max_length=most - got))
            got += len(parts[-1])
            if d.eof:
                pos += len(part) - len(d.unused_data or b'')   # (lz4: None for none)
                break
            if not d.needs_input:
                return b''.join(parts)              # at the bound: more than declared
            pos += len(part)
            if pos >= n:
                raise ValueError(f'{name}: the data end inside a frame')
            piece = min(2 * piece, FRAME_PIECE_MAX)
        if pos >= n or got >= most:
            return parts[0] if len(parts) == 1 else b''.join(parts)
        piece = FRAME_PIECE


#: the largest zstd window the reference decoder (``compression.zstd``) accepts: zstd's default
ZSTD_WINDOW_MAX = 1 << 27
#: a zstd chunk of at most this many bytes may be decompressed in one pass (its buffer is
#: allocated at once, from the size its frame declares); a larger one is streamed
ONE_PASS_MAX_BYTES = 64 << 20


def _zstd_one_pass(data: memoryview, size: int) -> bytes | None:
    """A zstd chunk decompressed in one pass into one buffer of its ``size``, or None.

    ``zstandard`` decompresses a frame that declares its size straight into one buffer of that
    size; ``compression.zstd`` (the reference, used otherwise) streams it through growing blocks
    and copies them into the result: 2-4 ms more CPU per bag of the fleet benchmark (31 chunks
    of 1 MiB). Only a chunk that is one whole frame declaring exactly ``size`` bytes (at least
    one, at most :data:`ONE_PASS_MAX_BYTES`: the buffer is allocated before a byte is decoded)
    with a window the reference accepts comes back from here, and the two give the same bytes
    for such a frame (the same format, checksum and all). Anything else (several frames, bytes
    after the frame, another size, damage, no ``zstandard`` installed) is None: the reference
    then decides, so the bytes, the problems and their texts stay its own.
    """
    if not 0 < size <= ONE_PASS_MAX_BYTES:      # (zstandard answers b'' for a size of 0 unread)
        return None
    try:
        import zstandard
    except ImportError:
        return None
    try:
        frame = zstandard.get_frame_parameters(data)
        if frame.content_size != size or frame.window_size > ZSTD_WINDOW_MAX:
            return None
        out = zstandard.ZstdDecompressor().decompress(data, max_output_size=size,
                                                      allow_extra_data=False)
    except zstandard.ZstdError:
        return None
    return out if len(out) == size else None


def _string(b: Content, p: int) -> tuple[str, int]:
    (n,) = struct.unpack_from('<I', b, p)
    if p + 4 + n > len(b):
        raise struct.error(f'a string of {n} bytes runs past its record')
    return bytes(b[p + 4:p + 4 + n]).decode('utf-8', 'replace'), p + 4 + n


@dataclass
class McapScanner:
    """Walk one ``.mcap`` file; :meth:`blocks` yields the wanted topics' raw messages."""

    path: Path
    report: ReadReport
    schemas: dict[int, tuple[str, str]] = field(default_factory=dict)   # id -> (name, text)
    channels: dict[int, tuple[str, int, str]] = field(default_factory=dict)  # id -> topic ...
    walked: int = 0                 # chunks read by the record walk (no usable message index)
    #: the message type each topic asked for must have (topic -> ``pkg/msg/Type``): a channel of
    #: that topic whose schema names another type is not read, and noted once
    types: dict[str, str] = field(default_factory=dict)
    _refused: set[int] = field(default_factory=set, repr=False)
    _tables: tuple[tuple[tuple[str, int], ...], NDArray[np.int64]] | None = field(
        default=None, repr=False)     # the topics asked for, and the channel -> stream table

    def _note_record(self, op: int, content: Content) -> None:
        """Keep a Schema or Channel record; one shorter than its fields is skipped and noted."""
        try:
            self._parse_record(op, content)
        except struct.error as err:
            kind = 'Schema' if op == OP_SCHEMA else 'Channel'
            self.report.problem(f'{self.path.name}: a {kind} record of {len(content)} bytes is '
                                f'shorter than its fields ({err}); skipped')

    def _parse_record(self, op: int, content: Content) -> None:
        if op == OP_SCHEMA:
            (sid,) = struct.unpack_from('<H', content, 0)
            name, p = _string(content, 2)
            _enc, p = _string(content, p)
            (n,) = struct.unpack_from('<I', content, p)
            if p + 4 + n > len(content):
                raise struct.error(f'schema data of {n} bytes runs past its record')
            text = bytes(content[p + 4:p + 4 + n]).decode('utf-8', 'replace')
            self.schemas[sid] = (name, text)
            self._tables = None
        elif op == OP_CHANNEL:
            cid, sid = struct.unpack_from('<HH', content, 0)
            topic, p = _string(content, 4)
            enc, _ = _string(content, p)
            self.channels[cid] = (topic, sid, enc)
            self._tables = None

    def topics(self, counts: dict[int, int] | None = None) -> list[TopicInfo]:
        """The channels seen so far (by :meth:`blocks` or :meth:`scan_channels`)."""
        out = []
        for cid, (topic, sid, enc) in sorted(self.channels.items()):
            name = self.schemas.get(sid, ('?', ''))[0]
            out.append(TopicInfo(name=topic, msgtype=name, encoding=enc,
                                 count=(counts or {}).get(cid)))
        return out

    def scan_channels(self) -> dict[int, int]:
        """Find the channels: from the summary section when the file has one (with message
        counts per channel), else by walking every record (a file cut short has no summary)."""
        counts = self._summary()
        if counts is None:
            for _ in self.blocks(set()):
                pass
            return {}
        return counts

    def _summary(self) -> dict[int, int] | None:
        size = self.path.stat().st_size
        if size < 8 + 37 + 8:
            return None
        with self.path.open('rb') as fh:
            fh.seek(size - 8 - 29)
            tail = fh.read(29 + 8)
            if tail[-8:] != MAGIC or tail[0] != OP_FOOTER:
                return None
            start, _ = struct.unpack_from('<QQ', tail, 9)
            if start == 0 or start >= size - 37:
                return None
            fh.seek(start)
            data = fh.read(size - 8 - 29 - start)
        counts: dict[int, int] = {}
        p = 0
        while p + 9 <= len(data):
            op = data[p]
            (n,) = struct.unpack_from('<Q', data, p + 1)
            content = data[p + 9:p + 9 + n]
            if len(content) < n:
                return None
            if op == 0x0B and n >= 46:                     # Statistics
                (mlen,) = struct.unpack_from('<I', content, 42)
                if 46 + mlen > n:                          # a damaged summary: walk instead
                    return None
                for q in range(46, 46 + mlen - 9, 10):
                    cid, c = struct.unpack_from('<HQ', content, q)
                    counts[cid] = c
            else:
                self._note_record(op, content)
            p += 9 + n
        return counts if self.channels else None

    def _indexed(self, buf: NDArray[np.uint8], data: Content, want: dict[str, int],
                 indexes: list[Content]) -> RawBlock | None:
        """The chunk's wanted messages found through its MessageIndex records, or None when
        the index is missing or does not account exactly for the chunk (module text)."""
        entries = _index_entries(indexes, buf.size)
        if entries is None:
            return None
        off, ch = entries
        if (off[1:] < off[:-1]).any():      # entries go by channel, then by log time: file order
            order = off.argsort(kind='stable')
            off, ch = off[order], ch[order]
        rec = gather(buf, MESSAGE, off)                  # every record header, one gather
        length = rec['length'].astype(np.int64)
        if ((rec['op'] != OP_MESSAGE) | (length < 22) | (length > buf.size - 9 - off)
                | (rec['channel'] != ch)).any():
            return None
        end = off + 9 + length
        if (off[1:] < end[:-1]).any():                   # overlapping or repeated entries
            return None
        gaps = _gaps(off, end, buf.size)
        if len(gaps) > MAX_GAPS:
            return None
        for a, b in gaps:
            if not self._between(data, a, b):
                return None
        stream = self._table(want)[ch]
        keep = stream >= 0
        if keep.all():
            return RawBlock(stream=stream, log_ns=rec['log_time'].astype(np.int64), buf=buf,
                            offsets=off + 31, lengths=length - 22)
        return RawBlock(stream=stream[keep], log_ns=rec['log_time'][keep].astype(np.int64),
                        buf=buf, offsets=off[keep] + 31, lengths=length[keep] - 22)

    def _between(self, data: Content, a: int, b: int) -> bool:
        """Read the records in ``data[a:b]``: True if they are whole and none is a message."""
        p = a
        while p < b:
            if p + 9 > b:
                return False
            op = data[p]
            (n,) = struct.unpack_from('<Q', data, p + 1)
            if op == OP_MESSAGE or n > b - p - 9:
                return False
            self._note_record(op, bytes(data[p + 9:p + 9 + n]))
            p += 9 + n
        return True

    def _table(self, topics: dict[str, int]) -> NDArray[np.int64]:
        """Stream index (or -1) of every channel id 0-65535; made again when a channel or the
        topics asked for change."""
        key = tuple(topics.items())
        if self._tables is None or self._tables[0] != key:
            w = np.full(1 << 16, -1, np.int64)
            for cid, (topic, sid, _enc) in self.channels.items():
                if topic not in topics:
                    continue
                want = self.types.get(topic)
                name = self.schemas[sid][0] if sid in self.schemas else None
                if want and name is not None and type_key(name) != type_key(want):
                    if cid not in self._refused:
                        self._refused.add(cid)
                        self.report.problem(
                            f'{self.path.name}: channel {cid} of topic {topic!r} has the '
                            f'schema {name!r}, not {want}; its messages are not read')
                    continue
                w[cid] = topics[topic]
            self._tables = (key, w)
        return self._tables[1]

    def blocks(self, topics: dict[str, int] | set[str], *,
               reuse: bool = False) -> Iterator[RawBlock]:
        """Raw messages of ``topics`` (name -> stream index), one block per chunk.

        With ``reuse`` the chunks are read into two buffers kept from one chunk to the next
        (no new memory per chunk): a block's bytes are then valid only until the iterator is
        resumed, so the caller must decode each block before asking for the next.
        """
        want = topics if isinstance(topics, dict) else {}
        try:
            fh = self.path.open('rb')
        except OSError as err:
            raise BagError(f'{self.path}: cannot open: {err}') from err
        with fh:
            head = fh.read(8)
            if head != MAGIC:
                raise BagError(f'{self.path}: not an MCAP file (starts with {head[:8]!r})')
            yield from self._records(fh, want, reuse)

    def _records(self, fh: BufferedReader, want: dict[str, int], reuse: bool
                 ) -> Iterator[RawBlock]:
        loose: list[tuple[int, int, Content]] = []    # top-level (unchunked) messages
        # a chunk waits for the MessageIndex records that follow it: (content, position, index)
        pending: tuple[Content, int, list[Content]] | None = None
        for op, pos, content in self._top_level(fh, reuse):
            if op == OP_MESSAGE_INDEX and pending is not None:
                pending[2].append(content)
                continue
            if pending is not None:
                block = self._chunk(*pending, want)
                pending = None
                if block is not None:
                    yield block
            if op == OP_CHUNK:
                pending = (content, pos, [])
            elif op == OP_MESSAGE and len(content) >= 22:
                cid, = struct.unpack_from('<H', content, 0)
                topic = self.channels.get(cid, ('',))[0]
                if topic in want:
                    # log time as the chunked path reads it (int64: 2^63 and beyond negative)
                    (t,) = struct.unpack_from('<q', content, 6)
                    loose.append((want[topic], t, content[22:]))
                    if len(loose) >= 65536:
                        yield _loose_block(loose)
                        loose = []
            elif op != OP_MESSAGE_INDEX:
                self._note_record(op, content)
        if pending is not None:
            block = self._chunk(*pending, want)
            if block is not None:
                yield block
        if loose:
            yield _loose_block(loose)

    def _top_level(self, fh: BufferedReader, reuse: bool = False
                   ) -> Iterator[tuple[int, int, Content]]:
        """(opcode, position, content) of each top-level record up to the footer.

        With ``reuse`` a chunk's content is read into one of two buffers taken in turn (a
        chunk waits for its index records while the next one is read), as a view."""
        rep = self.report
        spare = [bytearray(), bytearray()]
        turn = 0
        size = self.path.stat().st_size
        pos = 8
        while True:
            hdr = fh.read(9)
            if len(hdr) == 0:
                rep.problem(f'{self.path.name}: ends at byte {pos} without a footer '
                            '(truncated); read up to there', stopped_at=pos)
                return
            if len(hdr) < 9:
                rep.problem(f'{self.path.name}: truncated at byte {pos}: a record header is cut '
                            'short; read up to there', stopped_at=pos)
                return
            op = hdr[0]
            (length,) = struct.unpack_from('<Q', hdr, 1)
            if length > MAX_RECORD or pos + 9 + length > size:
                rep.problem(f'{self.path.name}: truncated or corrupt at byte {pos}: record '
                            f'0x{op:02x} of {length} bytes runs past the end ({size} bytes); '
                            'read up to there', stopped_at=pos)
                return
            if op == OP_FOOTER:
                return
            if reuse and op == OP_CHUNK:
                if len(spare[turn]) < length:   # a new buffer: a view of the old may live on
                    spare[turn] = bytearray(length + length // 8)
                view = memoryview(spare[turn])[:length]
                turn ^= 1
                yield op, pos, view[:fh.readinto(view) or 0]
            else:
                yield op, pos, fh.read(length)
            pos += 9 + length

    def _chunk(self, content: Content, pos: int, indexes: list[Content],
               want: dict[str, int]) -> RawBlock | None:
        rep = self.report
        try:
            _t0, _t1, usize, crc = struct.unpack_from('<QQQI', content, 0)
            kind, p = _string(content, 28)
            (clen,) = struct.unpack_from('<Q', content, p)
            data = _decompress(kind, memoryview(content)[p + 8:p + 8 + clen], usize)
        except (struct.error, RuntimeError, ValueError, OSError) as err:
            rep.problem(f'{self.path.name}: chunk at byte {pos} cannot be decompressed '
                        f'({err}); skipped', skipped_chunks=1)
            return None
        if len(data) != usize or (crc and zlib.crc32(data) != crc):
            rep.problem(f'{self.path.name}: chunk at byte {pos} fails its size or CRC check; '
                        'skipped', skipped_chunks=1)
            return None
        buf = np.frombuffer(data, np.uint8)
        block = self._indexed(buf, data, want, indexes)
        if block is not None:
            rep.chunks += 1
            return block
        if indexes:
            rep.problem(f'{self.path.name}: the message index of the chunk at byte {pos} does '
                        'not match its records; the chunk was read record by record instead')
        self.walked += 1
        from trc_monitor.storage.mcap_walk import _walk
        # a message record is at least 31 bytes, so this bounds the count
        cap = buf.size // 31 + 1
        chan, log = np.empty(cap, np.int64), np.empty(cap, np.int64)
        offs, lens = np.empty(cap, np.int64), np.empty(cap, np.int64)
        other = np.empty(2 * 256, np.int64)
        while True:
            k, j, stop = _walk(buf, self._table(want), chan, log, offs, lens, other)
            if j < other.size // 2:
                break
            other = np.empty(other.size * 4, np.int64)     # many schema/channel records
        before = len(self.channels)
        for q in range(j):
            a, n = int(other[2 * q]), int(other[2 * q + 1])
            self._note_record(int(buf[a]), bytes(data[a + 9:a + 9 + n]))
        if len(self.channels) != before:     # channels defined inside this chunk: walk again
            k, j, stop = _walk(buf, self._table(want), chan, log, offs, lens, other)
        if stop != buf.size:
            rep.problem(f'{self.path.name}: chunk at byte {pos} is cut inside at record byte '
                        f'{stop}; its first {k} wanted messages kept', skipped_chunks=0)
        rep.chunks += 1
        return RawBlock(stream=chan[:k], log_ns=log[:k], buf=buf, offsets=offs[:k],
                        lengths=lens[:k])


def type_key(name: str) -> str:
    """A message type's name without the ``msg`` part (``sensor_msgs/msg/Imu`` and the ROS 1
    form ``sensor_msgs/Imu`` are the same type)."""
    return name.replace('/msg/', '/')


def _index_entries(indexes: list[Content], size: int
                   ) -> tuple[NDArray[np.int64], NDArray[np.int64]] | None:
    """(offsets, channel ids) of every MessageIndex entry, or None if one is malformed."""
    offs, chans, counts = [], [], []
    room = size // 31                                 # a message record has >= 31 bytes
    for rec in indexes:
        if len(rec) < 6:
            return None
        cid, nbytes = struct.unpack_from('<HI', rec, 0)
        room -= nbytes // 16
        if nbytes % 16 or 6 + nbytes > len(rec) or room < 0:   # more entries than can fit
            return None
        e = np.frombuffer(rec, '<u8', count=nbytes // 8, offset=6)[1::2]
        if e.size and int(e.max()) > size - 31:
            return None
        offs.append(e)
        chans.append(cid)
        counts.append(e.size)
    if not offs:
        return None
    off = (offs[0] if len(offs) == 1 else np.concatenate(offs)).astype(np.int64)
    return off, np.repeat(np.array(chans, np.int64), counts)


def _gaps(off: NDArray[np.int64], end: NDArray[np.int64], size: int) -> list[tuple[int, int]]:
    """The byte ranges of a chunk that no indexed message covers (``off`` sorted, no overlap).
    """
    if off.size == 0:
        return [(0, size)]
    holes = (off[1:] > end[:-1]).nonzero()[0]
    out = [(int(end[i]), int(off[i + 1])) for i in holes[:MAX_GAPS + 1]]
    if off[0] > 0:
        out.insert(0, (0, int(off[0])))
    if end[-1] < size:
        out.append((int(end[-1]), size))
    return out


def _loose_block(items: list[tuple[int, int, Content]]) -> RawBlock:
    lens = np.array([len(d) for _, _, d in items], np.int64)
    offs = np.r_[0, np.cumsum(lens)[:-1]].astype(np.int64)
    buf = np.frombuffer(b''.join(d for _, _, d in items), np.uint8)
    return RawBlock(stream=np.array([s for s, _, _ in items], np.int64),
                    log_ns=np.array([t for _, t, _ in items], np.int64), buf=buf, offsets=offs,
                    lengths=lens)
