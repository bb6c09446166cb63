"""Per-distance W_z: traverses of chainage intervals, stream against batch."""
import numpy as np
import pytest

from trc_monitor.base.errors import InputError
from trc_monitor.base.interval import Interval
from trc_monitor.comfort.distance import (
    DistanceComfort,
    TraverseSettings,
    segment_comfort,
)
from trc_monitor.comfort.resample import GridSettings
from trc_monitor.comfort.sperling import sperling_wz

FS = 640.0
PERIOD_NS = 1_562_500


def run(speed_mps, seconds, start_m=100.0, seed=0):
    rng = np.random.default_rng(seed)
    n = int(seconds * FS)
    t = np.arange(n, dtype=np.int64) * PERIOD_NS
    x = 9.81 + 0.1 * np.sin(2 * np.pi * 1.3 * t / 1e9) + 0.02 * rng.standard_normal(n)
    pt = np.arange(0, int(seconds * 50) + 1, dtype=np.int64) * 20_000_000
    return t, x, pt, start_m + speed_mps * pt / 1e9


SEGMENTS = [Interval(segment_id=f'S{i + 1:02d}', start_m=100.0 + 40 * i, end_m=140.0 + 40 * i)
            for i in range(10)]


def test_each_traverse_is_the_wz_of_its_own_samples():
    t, x, pt, ch = run(10.0, 40.0)
    res = segment_comfort(t, x, pt, ch, SEGMENTS, TraverseSettings(grid=GridSettings(fs_hz=FS)))
    assert [r.segment_id for r in res] == [s.segment_id for s in SEGMENTS]
    for r in res[1:-1]:
        assert r.complete and r.valid
        assert r.n_samples == pytest.approx(4.0 * FS, abs=1)   # 40 m at 10 m/s
        i0 = int(round((r.t_start_ns) / PERIOD_NS))
        assert r.wz == pytest.approx(sperling_wz(x[i0:i0 + r.n_samples], FS), rel=1e-12)
    assert not res[0].complete      # the record starts inside S01


def test_stream_equals_batch_with_interleaved_fixes():
    t, x, pt, ch = run(8.0, 45.0, seed=3)
    s = TraverseSettings(grid=GridSettings(fs_hz=FS))
    batch = segment_comfort(t, x, pt, ch, SEGMENTS, s)
    dc = DistanceComfort(SEGMENTS, s)
    out = []
    j = 0
    for a in range(0, t.size, 64):
        while j < pt.size and pt[j] <= t[min(a + 63, t.size - 1)]:
            out += dc.push_position(pt[j], ch[j])
            j += 1
        out += dc.push(t[a:a + 64], x[a:a + 64])
    out += dc.push_position(pt[j:], ch[j:])
    out += dc.finish()
    assert [(r.segment_id, r.n_samples, r.complete, r.reason) for r in batch] == [
        (r.segment_id, r.n_samples, r.complete, r.reason) for r in out]
    for a, b in zip(batch, out):
        assert a.wz == pytest.approx(b.wz, abs=1e-9)


def test_running_backwards_and_too_fast():
    t, x, pt, ch = run(-20.0, 10.0, start_m=499.0)   # 40 m in 2 s: just the minimum
    res = segment_comfort(t, x, pt, ch, SEGMENTS, TraverseSettings(grid=GridSettings(fs_hz=FS)))
    assert [r.segment_id for r in res] == ['S10', 'S09', 'S08', 'S07', 'S06', 'S05']
    assert all(r.entry_chainage_m > r.exit_chainage_m for r in res)
    t, x, pt, ch = run(30.0, 10.0)                    # 40 m in 1.33 s < 2 s
    res = segment_comfort(t, x, pt, ch, SEGMENTS, TraverseSettings(grid=GridSettings(fs_hz=FS)))
    assert {r.reason for r in res if r.complete} == {'too_short'}
    assert all(r.wz is None for r in res if not r.valid)


def test_a_standing_train_is_bounded():
    t, x, pt, _ = run(0.0, 30.0)
    ch = np.full(pt.size, 120.0)
    res = segment_comfort(t, x, pt, ch, SEGMENTS, TraverseSettings(grid=GridSettings(fs_hz=FS),
                                                                   max_traverse_s=10.0))
    assert len(res) == 1 and res[0].reason == 'too_long' and res[0].n_samples == 6400


def test_samples_without_position_are_counted():
    t, x, pt, ch = run(10.0, 20.0)
    s = TraverseSettings(grid=GridSettings(fs_hz=FS))
    dc = DistanceComfort(SEGMENTS, s)
    for k in range(20):                 # odometry starts only at 5 s
        sel = (pt >= k * 1e9) & (pt < (k + 1) * 1e9) & (pt >= 5e9)
        dc.push_position(pt[sel], ch[sel])
        dc.push(t[k * 640:(k + 1) * 640], x[k * 640:(k + 1) * 640])
    dc.finish()
    # before the first fix (5 s) and after the last one (t > pt[-1] within the 20 s)
    expect = int(np.count_nonzero(t < 5e9) + np.count_nonzero(t > pt[pt < 20e9][-1]))
    assert dc.accumulator.no_position == expect


def test_overlapping_or_empty_segments_are_refused():
    with pytest.raises(InputError, match="'A' and 'B' overlap"):
        segment_comfort([0], [0.0], [0], [0.0], [
            Interval(segment_id='A', start_m=0, end_m=50),
            Interval(segment_id='B', start_m=40, end_m=80)], TraverseSettings(grid=GridSettings(
                                                                                                fs_hz=FS)
                                                                              ))
    with pytest.raises(InputError, match='end_m=10'):
        Interval(segment_id='C', start_m=10, end_m=10)
