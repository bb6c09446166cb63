"""Resampling and rolling windows: stream against batch, gaps, disorder, bounded memory."""
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from reference import windows_reference

from trc_monitor.base.errors import InputError
from trc_monitor.comfort.resample import GridSettings, UniformResampler, resample_uniform
from trc_monitor.comfort.rolling import RollingComfort, WindowSettings, rolling_comfort

FS = 640.0
PERIOD_NS = 1_562_500


def record(seconds=20.0, seed=0, jitter_ns=30_000):
    rng = np.random.default_rng(seed)
    n = int(seconds * FS)
    t = np.arange(n, dtype=np.int64) * PERIOD_NS
    if jitter_ns:
        t += rng.integers(-jitter_ns, jitter_ns, n)
    tt = t / 1e9
    x = 9.81 + 0.08 * np.sin(2 * np.pi * 1.1 * tt) + 0.03 * np.sin(2 * np.pi * 7.0 * tt)
    return t, x + 0.01 * rng.standard_normal(n)


def stream(settings, t, x, chunk_sizes, order=None):
    rc = RollingComfort(settings)
    out = []
    i = 0
    k = 0
    while i < t.size:
        n = chunk_sizes[k % len(chunk_sizes)]
        out += rc.push(t[i:i + n], x[i:i + n])
        i += n
        k += 1
    return out + rc.flush(), rc


def assert_same(batch, streamed):
    assert len(batch) == len(streamed)
    for a, b in zip(batch, streamed):
        assert (a.t_start_ns, a.t_end_ns, a.valid, a.reason) == (
            b.t_start_ns, b.t_end_ns, b.valid, b.reason)
        for f in ('wz', 'a_w_rms_mps2', 'cc_mps2', 'iso_aw_mps2'):
            va, vb = getattr(a, f), getattr(b, f)
            assert (va is None) == (vb is None)
            if va is not None:
                assert va == pytest.approx(vb, abs=1e-9)


def test_resampling_equals_linear_interpolation():
    t, x = record(5.0)
    (chunk,) = resample_uniform(t, x, GridSettings(fs_hz=FS))
    grid = chunk.origin_ns + np.arange(chunk.values.size) * PERIOD_NS
    np.testing.assert_allclose(chunk.values, np.interp(grid, t, x), rtol=0, atol=1e-12)
    assert not chunk.gap.any()


def test_windows_match_the_slow_reference():
    t, x = record(12.0, jitter_ns=0)
    s = WindowSettings(grid=GridSettings(fs_hz=FS))
    got = [w.wz for w in rolling_comfort(t, x, s).records()]
    ref = windows_reference(t / 1e9, x, FS, 5.0, 1.0)
    np.testing.assert_allclose(got, ref, rtol=1e-9)
    assert len(got) == 8


@given(sizes=st.lists(st.integers(1, 3000), min_size=1, max_size=6),
       seed=st.integers(0, 1000))
def test_stream_equals_batch_for_any_chunking(sizes, seed):
    t, x = record(9.0, seed=seed)
    s = WindowSettings(grid=GridSettings(fs_hz=FS))
    out, _ = stream(s, t, x, sizes)
    assert_same(rolling_comfort(t, x, s).records(), out)


def test_out_of_order_within_the_reorder_window_is_put_back():
    t, x = record(10.0, seed=7)
    s = WindowSettings(grid=GridSettings(fs_hz=FS, reorder_s=0.05))
    perm = np.arange(t.size)
    rng = np.random.default_rng(1)
    for a in range(0, t.size - 16, 16):   # shuffle inside blocks of 16 samples (25 ms)
        perm[a:a + 16] = rng.permutation(perm[a:a + 16])
    out, rc = stream(s, t[perm], x[perm], [5])
    assert_same(rolling_comfort(t, x, s).records(), out)
    assert rc.counters.late == 0


def test_late_and_duplicate_samples_are_counted_not_lost_silently():
    t, x = record(8.0)
    s = WindowSettings(grid=GridSettings(fs_hz=FS, reorder_s=0.0))
    rc = RollingComfort(s)
    rc.push(t[:1000], x[:1000])
    rc.push(t[500:501], x[500:501])      # late: older than what was used
    rc.push(t[999:1000], x[999:1000])    # duplicate stamp
    assert rc.counters.late == 1
    assert rc.counters.duplicate == 1


def test_a_gap_longer_than_the_limit_invalidates_exactly_the_windows_that_contain_it():
    t, x = record(20.0, jitter_ns=0)
    hole = (t > 8.2e9) & (t < 8.4e9)    # 0.2 s missing > max_gap_s = 0.05 s
    series = rolling_comfort(t[~hole], x[~hole], WindowSettings(grid=GridSettings(fs_hz=FS)))
    for w in series.records():
        overlaps = w.t_start_ns < 8.4e9 and w.t_end_ns > 8.2e9
        assert w.valid == (not overlaps)
        assert (w.wz is None) == overlaps
        assert w.reason == ('gap' if overlaps else '')


def test_a_long_hole_restarts_the_grid_and_is_reported():
    t, x = record(30.0, jitter_ns=0)
    hole = (t > 10e9) & (t < 22e9)      # 12 s > restart_gap_s = 10 s
    s = WindowSettings(grid=GridSettings(fs_hz=FS))
    series = rolling_comfort(t[~hole], x[~hole], s)
    gaps = [w for w in series.records() if not w.valid]
    assert len(gaps) == 1 and gaps[0].reason == 'gap'
    assert gaps[0].t_end_ns == int(t[~hole][t[~hole] >= 22e9][0])
    out, rc = stream(s, t[~hole], x[~hole], [333])
    assert_same(series.records(), out)
    assert rc.counters.restarts == 1


def test_memory_stays_bounded_over_an_hour():
    s = WindowSettings(grid=GridSettings(fs_hz=FS))
    rc = RollingComfort(s)
    rng = np.random.default_rng(2)
    n = 0
    sizes = set()
    for _ in range(3600):
        t = (np.arange(n, n + 640, dtype=np.int64)) * PERIOD_NS
        rc.push(t, rng.standard_normal(640))
        n += 640
        sizes.add((rc._buf.size, rc.resampler._pend_t.size <= 64))
    assert sizes == {(2 * s.window_n, True)}


@pytest.mark.parametrize('kwargs,match', [
    ({'fs_hz': 50.0}, 'fs_hz=50.0'),
    ({'window_s': 1.0}, 'window_s=1.0'),
    ({'hop_s': 6.0}, 'hop_s=6.0'),
    ({'window_s': 5.0001}, 'whole number of samples'),
    ({'max_gap_s': 0.0}, 'max_gap_s=0.0'),
    ({'direction': 'yaw'}, "direction='yaw'"),
])
def test_bad_settings_name_the_value(kwargs, match):
    grid = {'fs_hz': FS} | {k: v for k, v in kwargs.items() if k in ('fs_hz', 'max_gap_s')}
    rest = {k: v for k, v in kwargs.items() if k not in grid}
    with pytest.raises(InputError, match=match):
        WindowSettings(grid=GridSettings(**grid), **rest)


def test_float_stamps_are_refused():
    with pytest.raises(InputError, match='integer nanoseconds'):
        UniformResampler(GridSettings(fs_hz=FS)).push(np.array([0.5]), np.array([1.0]))


def test_next_window_end_is_the_stamp_that_completes_a_window():
    from trc_monitor.comfort.rolling import RollingComfort, WindowSettings
    s = WindowSettings(grid=GridSettings(fs_hz=640.0, reorder_s=0.0), window_s=5.0, hop_s=1.0)
    rc = RollingComfort(s)
    assert rc.next_window_end_ns() is None
    t = 10**9 + np.arange(640 * 7) * 1_562_500          # exact 640 Hz stamps
    x = np.sin(np.arange(t.size) * 0.1)
    assert rc.push(t[:10], x[:10]) == []
    # the first window's last sample is number 3200 - 1 after the first; the next, 640 later
    assert rc.next_window_end_ns() == t[3199]
    assert rc.push(t[10:3199], x[10:3199]) == []
    assert len(rc.push(t[3199:3201], x[3199:3201])) == 1
    assert rc.next_window_end_ns() == t[3199 + 640]
