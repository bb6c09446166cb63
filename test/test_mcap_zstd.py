"""A zstd chunk in one pass gives what the streaming reference gives, or is left to the reference.

The reference is ``compression.zstd`` (``backports.zstd`` before Python 3.14): the module the
reader used alone before, which decodes every frame of the data, one after the other. The one
pass (``zstandard``, one frame straight into a buffer of the chunk's size) may answer only
where it gives the same bytes; on anything else the reader must come to the same bytes, or
the same error text, as the reference alone: several frames, bytes after the frame, a frame
without its size, a size other than the chunk's, a cut or damaged frame, an empty one.
"""
import random
import struct
import sys

import pytest

from trc_monitor.storage import mcap_scan

if sys.version_info >= (3, 14):
    from compression import zstd
else:
    from backports import zstd

pytest.importorskip('zstandard')

CHECKSUM = {zstd.CompressionParameter.checksum_flag: 1}
NO_SIZE = {zstd.CompressionParameter.content_size_flag: 0}


def reference(data, size):
    """What the reader made of a zstd chunk before: bytes of the chunk's size, or why not (a
    size other than the chunk's, or an error; the chunk is skipped for either)."""
    try:
        out = bytes(zstd.decompress(data))
    except zstd.ZstdError:
        return ('error',)
    return ('ok', out) if len(out) == size else ('size',)


def reader(data, size):
    try:
        out = bytes(mcap_scan._decompress('zstd', memoryview(data), size))
    except ValueError:
        return ('error',)
    assert len(out) <= size + 1           # never more than the chunk declares, and one byte
    return ('ok', out) if len(out) == size else ('size',)


def payloads():
    rng = random.Random(18)
    return [bytes(rng.getrandbits(8) for _ in range(100)), b'abc' * 50_000,
            bytes(range(256)) * 4_000, b'\x01']


def frames(payload):
    return [zstd.compress(payload), zstd.compress(payload, options=CHECKSUM),
            zstd.compress(payload, level=19)]


def test_a_whole_frame_of_the_chunks_size_goes_in_one_pass_with_the_reference_bytes():
    for payload in payloads():
        for frame in frames(payload):
            got = mcap_scan._zstd_one_pass(memoryview(frame), len(payload))
            assert got == payload
            assert reader(frame, len(payload)) == reference(frame, len(payload)) == ('ok',
                                                                                    payload)


def test_anything_else_is_left_to_the_reference_and_comes_out_as_it_did():
    rng = random.Random(7)
    left, spoilt = [], []
    skippable = b'\x50\x2a\x4d\x18' + struct.pack('<I', 3) + b'abc'
    for payload in payloads():
        n = len(payload)
        for frame in frames(payload) + [zstd.compress(payload, options=NO_SIZE)]:
            left += [(frame, n + 1), (frame, n - 1), (frame + frame, 2 * n), (frame + frame, n),
                     (frame + b'\0', n), (frame[:-1], n), (frame[:len(frame) // 2], n),
                     (skippable + frame, n), (frame + skippable, n)]
            for _ in range(25):
                bad = bytearray(frame)
                bad[rng.randrange(len(bad))] ^= 1 << rng.randrange(8)
                spoilt.append((bytes(bad), n))
        left.append((zstd.compress(payload, options=NO_SIZE), n))
    left += [(zstd.compress(b''), 0), (zstd.compress(b'', options=CHECKSUM), 0), (b'', 0),
             (b'\0' * 12, 12)]
    for data, size in left:
        assert mcap_scan._zstd_one_pass(memoryview(data), size) is None, (data[:16].hex(), size)
        assert reader(data, size) == reference(data, size), (data[:16].hex(), size)
    for data, size in spoilt:        # a flipped bit may leave a whole frame: either path, then
        assert reader(data, size) == reference(data, size), (data[:16].hex(), size)


def test_a_chunk_declaring_more_than_the_one_pass_bound_is_streamed():
    frame = zstd.compress(b'x' * 1000)
    assert mcap_scan._zstd_one_pass(memoryview(frame), mcap_scan.ONE_PASS_MAX_BYTES + 1) is None
    assert mcap_scan._zstd_one_pass(memoryview(frame), 1000) == b'x' * 1000


def test_without_zstandard_the_reference_decompresses(monkeypatch):
    monkeypatch.setitem(sys.modules, 'zstandard', None)      # import zstandard: ImportError
    payload = b'abc' * 50_000
    frame = zstd.compress(payload)
    assert mcap_scan._zstd_one_pass(memoryview(frame), len(payload)) is None
    assert reader(frame, len(payload)) == ('ok', payload)


def test_a_bomb_is_stopped_at_the_size_the_chunk_declares():
    """64 MiB of zeros in a 2 kB frame without its content size, in a chunk that declares 100
    bytes: decoded to 101 bytes, not 64 MiB (the reference decodes it all); a declared size
    beyond MAX_CHUNK_BYTES is refused before any decoding."""
    bomb = zstd.compress(b'\0' * (64 << 20), options=NO_SIZE)
    assert len(bomb) < 4096
    assert len(mcap_scan._decompress('zstd', memoryview(bomb), 100)) == 101
    assert reader(bomb, 100) == reference(bomb, 100) == ('size',)
    with pytest.raises(ValueError, match='beyond the bound of 1073741824'):
        mcap_scan._decompress('zstd', memoryview(bomb), mcap_scan.MAX_CHUNK_BYTES + 1)


def test_lz4_declaring_a_huge_content_size_is_a_skipped_chunk_not_a_memory_error():
    """An lz4 frame whose header says 2^40 bytes: lz4.frame.decompress allocated that much
    at once (MemoryError); now a ValueError (the chunk is skipped and noted)."""
    lz4frame = pytest.importorskip('lz4.frame')
    payload = b'abc' * 100
    bad = bytearray(lz4frame.compress(payload, store_size=True))
    bad[6:14] = struct.pack('<Q', 1 << 40)
    for hc in range(256):        # the header checksum over the changed size
        bad[14] = hc
        try:
            lz4frame.LZ4FrameDecompressor().decompress(bytes(bad), max_length=10)
        except RuntimeError as err:
            if 'eaderChecksum' in str(err):
                continue
        break
    with pytest.raises(ValueError, match='lz4'):
        mcap_scan._decompress('lz4', memoryview(bytes(bad)), len(payload))
    good = lz4frame.compress(payload * 1000)
    assert mcap_scan._decompress('lz4', memoryview(good), 300) == (payload * 1000)[:301]
    assert mcap_scan._decompress('lz4', memoryview(good), 300_000) == payload * 1000


def test_an_unknown_compression_is_a_value_error_the_chunk_skipped():
    with pytest.raises(ValueError, match="chunk compression 'gzip' is not supported"):
        mcap_scan._decompress('gzip', memoryview(b'xyz'), 3)


def test_a_chunk_of_many_empty_frames_costs_its_length_not_its_square():
    """200 000 empty zstd frames (1.7 MB) make no output, so the size bound never stops
    them; each frame copied the rest of the chunk (quadratic: 7 s a MiB). Counted, not timed:
    the bytes handed to the decompressors stay within a few times the chunk's length."""
    empty = zstd.compress(b'')
    data = empty * 200_000
    handed = []

    class Counting:
        def __init__(self):
            self.d = zstd.ZstdDecompressor()

        def decompress(self, part, max_length):
            handed.append(len(part))
            return self.d.decompress(part, max_length=max_length)

        def __getattr__(self, name):
            return getattr(self.d, name)

    assert mcap_scan._frames(Counting, memoryview(data), 1, 'zstd') == b''
    assert sum(handed) <= 40 * len(data)      # a piece of 256 bytes for each 9-byte frame


def test_several_lz4_frames_in_one_chunk_are_read_one_after_another():
    lz4frame = pytest.importorskip('lz4.frame')
    a, b = b'a' * 4000, b'b' * 4000
    data = lz4frame.compress(a) + lz4frame.compress(b)
    assert mcap_scan._decompress('lz4', memoryview(data), 8000) == a + b
