"""A streaming reader of MCAP files for bulk decoding: chunk by chunk, never the whole file.

The file is walked record by record from the start (MCAP specification, records: opcode uint8,
length uint64, content), so a file cut short is read up to its last whole record and the place
where it stopped is reported. Chunks (opcode 0x06) are decompressed one at a time (``''``,
``'zstd'`` or ``'lz4'``) and their CRC is checked when it is set. A compiled loop walks the records
inside a chunk and collects the Message records (0x05) of the wanted channels: log time, and where
the serialized bytes lie. Schema (0x03) and Channel (0x04) records are read wherever they are, at
the top level or inside chunks, so no summary section is needed.
"""
from __future__ import annotations

import struct
import sys
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import numba
import numpy as np
from numpy.typing import NDArray

from trc_monitor.base.errors import BagError
from trc_monitor.storage.records import RawBlock, ReadReport, TopicInfo

if sys.version_info >= (3, 14):
    from compression import zstd
else:  # the same module, from PyPI
    from backports import zstd

MAGIC = b'\x89MCAP0\r\n'
OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_DATA_END = 0x02, 3, 4, 5, 6, 0x0F
MAX_RECORD = 1 << 34          # a length beyond 16 GiB is corruption, not data


def _decompress(kind: str, data: bytes, size: int) -> bytes:
    if kind == '':
        return data
    if kind == 'zstd':
        return bytes(zstd.decompress(data))
    if kind == 'lz4':
        import lz4.frame
        return bytes(lz4.frame.decompress(data))
    raise BagError(f'chunk compression {kind!r} is not supported (none, zstd, lz4)')


@numba.njit(cache=True)
def _walk(buf: NDArray[np.uint8], wanted: NDArray[np.int64], chan: NDArray[np.int64],
          log: NDArray[np.int64], offs: NDArray[np.int64], lens: NDArray[np.int64],
          other: NDArray[np.int64]) -> tuple[int, int, int]:
    """Messages of wanted channels -> arrays; other records -> (offset, length) pairs.

    Returns (messages, other records, position where the walk stopped).
    """
    n = buf.size
    p = 0
    k = 0
    j = 0
    while p + 9 <= n:
        op = buf[p]
        length = np.int64(0)
        for i in range(8):
            length |= np.int64(buf[p + 1 + i]) << (8 * i)
        c = p + 9
        if length < 0 or length > n - c:      # never c + length: it can overflow int64
            break
        if op == 5 and length >= 22:
            ch = np.int64(buf[c]) | (np.int64(buf[c + 1]) << 8)
            if ch < wanted.size and wanted[ch] >= 0:
                t = np.int64(0)
                for i in range(8):
                    t |= np.int64(buf[c + 6 + i]) << (8 * i)
                chan[k] = wanted[ch]
                log[k] = t
                offs[k] = c + 22
                lens[k] = length - 22
                k += 1
        elif op != 5 and j < other.shape[0] // 2:
            other[2 * j] = p
            other[2 * j + 1] = length
            j += 1
        p = int(c + length)
    return k, j, p


def _string(b: bytes, p: int) -> tuple[str, int]:
    (n,) = struct.unpack_from('<I', b, p)
    if p + 4 + n > len(b):
        raise struct.error(f'a string of {n} bytes runs past its record')
    return b[p + 4:p + 4 + n].decode('utf-8', 'replace'), p + 4 + n


@dataclass
class McapScanner:
    """Walk one ``.mcap`` file; :meth:`blocks` yields the wanted topics' raw messages."""

    path: Path
    report: ReadReport
    schemas: dict[int, tuple[str, str]] = field(default_factory=dict)   # id -> (name, text)
    channels: dict[int, tuple[str, int, str]] = field(default_factory=dict)  # id -> topic ...

    def _note_record(self, op: int, content: bytes) -> None:
        """Keep a Schema or Channel record; one shorter than its fields is skipped and noted."""
        try:
            self._parse_record(op, content)
        except struct.error as err:
            kind = 'Schema' if op == OP_SCHEMA else 'Channel'
            self.report.problem(f'{self.path.name}: a {kind} record of {len(content)} bytes is '
                                f'shorter than its fields ({err}); skipped')

    def _parse_record(self, op: int, content: bytes) -> None:
        if op == OP_SCHEMA:
            (sid,) = struct.unpack_from('<H', content, 0)
            name, p = _string(content, 2)
            _enc, p = _string(content, p)
            (n,) = struct.unpack_from('<I', content, p)
            if p + 4 + n > len(content):
                raise struct.error(f'schema data of {n} bytes runs past its record')
            self.schemas[sid] = (name, content[p + 4:p + 4 + n].decode('utf-8', 'replace'))
        elif op == OP_CHANNEL:
            cid, sid = struct.unpack_from('<HH', content, 0)
            topic, p = _string(content, 4)
            enc, _ = _string(content, p)
            self.channels[cid] = (topic, sid, enc)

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

    def _wanted(self, topics: dict[str, int]) -> NDArray[np.int64]:
        top = max(self.channels, default=-1) + 1
        w = np.full(max(top, 1), -1, np.int64)
        for cid, (topic, _sid, _enc) in self.channels.items():
            if topic in topics:
                w[cid] = topics[topic]
        return w

    def blocks(self, topics: dict[str, int] | set[str]) -> Iterator[RawBlock]:
        """Raw messages of ``topics`` (name -> stream index), one block per chunk."""
        want = topics if isinstance(topics, dict) else {}
        try:
            fh = self.path.open('rb')
        except OSError as err:
            raise BagError(f'{self.path}: cannot open: {err}') from err
        with fh:
            head = fh.read(8)
            if head != MAGIC:
                raise BagError(f'{self.path}: not an MCAP file (starts with {head[:8]!r})')
            yield from self._records(fh, want)

    def _records(self, fh: BinaryIO, want: dict[str, int]) -> Iterator[RawBlock]:
        rep = self.report
        size = self.path.stat().st_size
        pos = 8
        loose: list[tuple[int, int, bytes]] = []    # top-level (unchunked) messages
        while True:
            hdr = fh.read(9)
            if len(hdr) == 0:
                rep.problem(f'{self.path.name}: ends at byte {pos} without a footer '
                            '(truncated); read up to there', stopped_at=pos)
                break
            if len(hdr) < 9:
                rep.problem(f'{self.path.name}: truncated at byte {pos}: a record header is cut '
                            'short; read up to there', stopped_at=pos)
                break
            op = hdr[0]
            (length,) = struct.unpack_from('<Q', hdr, 1)
            if length > MAX_RECORD or pos + 9 + length > size:
                rep.problem(f'{self.path.name}: truncated or corrupt at byte {pos}: record '
                            f'0x{op:02x} of {length} bytes runs past the end ({size} bytes); '
                            'read up to there', stopped_at=pos)
                break
            if op == OP_FOOTER:
                break
            content = fh.read(length)
            if op == OP_CHUNK:
                block = self._chunk(content, pos, want)
                if block is not None:
                    yield block
            elif op == OP_MESSAGE and len(content) >= 22:
                cid, = struct.unpack_from('<H', content, 0)
                topic = self.channels.get(cid, ('',))[0]
                if topic in want:
                    (t,) = struct.unpack_from('<Q', content, 6)
                    loose.append((want[topic], t, content[22:]))
                    if len(loose) >= 65536:
                        yield _loose_block(loose)
                        loose = []
            else:
                self._note_record(op, content)
            pos += 9 + length
        if loose:
            yield _loose_block(loose)

    def _chunk(self, content: bytes, pos: int, want: dict[str, int]) -> RawBlock | None:
        rep = self.report
        try:
            _t0, _t1, usize, crc = struct.unpack_from('<QQQI', content, 0)
            kind, p = _string(content, 28)
            (clen,) = struct.unpack_from('<Q', content, p)
            data = _decompress(kind, content[p + 8:p + 8 + clen], usize)
        except (struct.error, zstd.ZstdError, RuntimeError, ValueError, OSError) as err:
            rep.problem(f'{self.path.name}: chunk at byte {pos} cannot be decompressed '
                        f'({err}); skipped', skipped_chunks=1)
            return None
        if len(data) != usize or (crc and zlib.crc32(data) != crc):
            rep.problem(f'{self.path.name}: chunk at byte {pos} fails its size or CRC check; '
                        'skipped', skipped_chunks=1)
            return None
        buf = np.frombuffer(data, np.uint8)
        # a message record is at least 31 bytes, so this bounds the count
        cap = buf.size // 31 + 1
        chan, log = np.empty(cap, np.int64), np.empty(cap, np.int64)
        offs, lens = np.empty(cap, np.int64), np.empty(cap, np.int64)
        other = np.empty(2 * 256, np.int64)
        while True:
            k, j, stop = _walk(buf, self._wanted(want), chan, log, offs, lens, other)
            if j < other.size // 2:
                break
            other = np.empty(other.size * 4, np.int64)     # many schema/channel records
        before = len(self.channels)
        for q in range(j):
            a, n = int(other[2 * q]), int(other[2 * q + 1])
            self._note_record(int(buf[a]), data[a + 9:a + 9 + n])
        if len(self.channels) != before:     # channels defined inside this chunk: walk again
            k, j, stop = _walk(buf, self._wanted(want), chan, log, offs, lens, other)
        if stop != buf.size:
            rep.problem(f'{self.path.name}: chunk at byte {pos} is cut inside at record byte '
                        f'{stop}; its first {k} wanted messages kept', skipped_chunks=0)
        rep.chunks += 1
        return RawBlock(stream=chan[:k], log_ns=log[:k], buf=buf, offsets=offs[:k],
                        lengths=lens[:k])


def _loose_block(items: list[tuple[int, int, bytes]]) -> RawBlock:
    lens = np.array([len(d) for _, _, d in items], np.int64)
    offs = np.r_[0, np.cumsum(lens)[:-1]].astype(np.int64)
    buf = np.frombuffer(b''.join(d for _, _, d in items), np.uint8)
    return RawBlock(stream=np.array([s for s, _, _ in items], np.int64),
                    log_ns=np.array([t for _, t, _ in items], np.int64), buf=buf, offsets=offs,
                    lengths=lens)
