"""A replay gives the live node's records on bags where the order of the streams matters.

The reference is the node's own feeding rule, written out slowly: every message in log order
(at one log time the IMU sample first, as the writers order them), IMU samples batched and
handed over when 32 are held, when one reaches the core's due stamp, and before each odometry
message (trc_monitor/ros/monitor_io.py). The replay cuts its slices where that order shows
(trc_monitor/app/slicing.py) and must give the same records: odometry outages, clock jumps
and outlier stamps in the odometry, odometry logged late, IMU logged late, and a slow train
whose traverses outlast the position history.
"""
from dataclasses import replace

import numpy as np
import pytest
from bag_data import sine_recording

from trc_monitor.app.replay import MAX_SLICE_S, MIN_SLICE_S, node_order, replay
from trc_monitor.app.slicing import NodeOrder, slices
from trc_monitor.base.errors import InputError
from trc_monitor.base.interval import Interval
from trc_monitor.comfort.distance import SegmentAccumulator, TraverseSettings
from trc_monitor.comfort.resample import GridChunk, GridSettings
from trc_monitor.monitor.config import build_config, make_store
from trc_monitor.monitor.core import MonitorCore
from trc_monitor.monitor.position import PositionSettings, PositionTracker
from trc_monitor.storage.reader import open_bag
from trc_monitor.storage.records import ImuArrays, OdomArrays
from trc_monitor.storage.writer import write_recording

SETTINGS = {'line': 'tehran_line1', 'vehicle': 'tehran_metro', 'start_chainage_m': 0.0,
            'lateral_axis': 'none'}


def node_records(rec, cfg):
    """The live node's feeding rule over the recording, one message at a time."""
    core = MonitorCore(cfg.settings, cfg.line, make_store(cfg))
    ilog = rec.imu_stamp_ns if rec.imu_log_ns is None else rec.imu_log_ns
    olog = rec.odom_stamp_ns if rec.odom_log_ns is None else rec.odom_log_ns
    events = sorted([(int(t), 0, k, 'imu') for k, t in enumerate(ilog)]
                    + [(int(t), 1, k, 'odom') for k, t in enumerate(olog)])
    segs, idx, alerts, batch, due = [], [], [], [], 0

    def take(out):
        segs.extend(out.segments)
        idx.extend(out.indices)
        alerts.extend(out.alerts)

    def flush():
        nonlocal due
        if batch:
            take(core.push_imu(rec.imu_stamp_ns[batch], rec.accel_mps2[batch]))
            batch.clear()
            nxt = core.next_due_ns()
            due = 0 if nxt is None else nxt

    for _, _, k, kind in events:
        if kind == 'imu':
            batch.append(k)
            if len(batch) >= 32 or rec.imu_stamp_ns[k] >= due:
                flush()
        else:
            flush()
            take(core.push_odometry(int(rec.odom_stamp_ns[k]), speed_mps=rec.speed_mps[k],
                                    pose_x_m=rec.pose_x_m[k]))
    flush()
    take(core.finish())
    return segs, idx, alerts, core.counters()


def approx(x):
    return x if x is None else pytest.approx(x, rel=1e-12, abs=1e-12)


def seg_keys(segs):
    return [(s.traverse.segment_id, s.traverse.complete, s.traverse.n_samples,
             approx(s.traverse.wz), None if s.speed is None else tuple(map(approx, s.speed)))
            for s in segs]


def index_keys(idx):
    return [(w.t_end_ns, w.segment_id, approx(w.chainage_m), approx(w.speed_mps),
             approx(w.vertical.wz)) for w in idx]


def assert_replay_is_the_node(tmp_path, rec, slices_s, **settings):
    cfg = build_config({**SETTINGS, **settings})
    segs, idx, alerts, counters = node_records(rec, cfg)
    write_recording(tmp_path / 'b', rec)
    for slice_s in slices_s:
        res = replay(open_bag(tmp_path / 'b'), cfg, make_store(cfg), imu_topic='/imu/data',
                     odom_topic='/odom', slice_s=slice_s)
        assert res.counters == counters, slice_s
        assert seg_keys(res.segments) == seg_keys(segs), slice_s
        assert index_keys(res.indices) == index_keys(idx), slice_s
        assert [(a.t_ns, a.active, a.reason, a.segment_id) for a in res.alerts] == [
            (a.t_ns, a.active, a.reason, a.segment_id) for a in alerts], slice_s
    return segs, counters


def without_odometry(rec, start_s, length_s):
    t = (rec.odom_stamp_ns - rec.odom_stamp_ns[0]) * 1e-9
    keep = (t < start_s) | (t >= start_s + length_s)
    return replace(rec, odom_stamp_ns=rec.odom_stamp_ns[keep], pose_x_m=rec.pose_x_m[keep],
                   speed_mps=rec.speed_mps[keep])


@pytest.mark.parametrize('start_s,length_s', [(20.0, 20.0), (10.0, 6.0), (12.0, 5.1)])
def test_an_odometry_outage(tmp_path, start_s, length_s):
    """The review's case (2026-12-22): 19 segments in 8 s slices against the node's 20."""
    rec = without_odometry(sine_recording(60.0, odom_hz=20.0), start_s, length_s)
    segs, counters = assert_replay_is_the_node(tmp_path, rec, (2.0, 8.0, 16.0))
    # the samples of the outage beyond the accumulator's 5 s wait had no position (the grid
    # runs at 640 Hz)
    assert counters['samples_without_position'] >= (length_s - 5.0) * 640


def test_clock_jump_and_outlier_stamps_in_the_odometry(tmp_path):
    rec = sine_recording(50.0, odom_hz=20.0)
    s = rec.odom_stamp_ns.copy()
    s[200:] += 7 * 10**9                  # the odometry's clock set 7 s on at 10 s
    s[500] -= 400 * 10**9                 # and one stamp 400 s off at 25 s
    rec = replace(rec, odom_stamp_ns=s, odom_log_ns=rec.odom_stamp_ns)
    _, counters = assert_replay_is_the_node(tmp_path, rec, (8.0, 16.0))
    assert counters['odometry_clock_jumps'] == 1 and counters['odometry_outlier_stamps'] == 1


def test_odometry_logged_late(tmp_path):
    """Fixes logged 0.3 s after their stamps: the node has windows decided without them."""
    rec = sine_recording(30.0, odom_hz=20.0)
    rec = replace(rec, odom_log_ns=rec.odom_stamp_ns + 300_000_000,
                  speed_mps=rec.speed_mps * (1 + 0.2 * np.sin(np.arange(rec.speed_mps.size))))
    assert_replay_is_the_node(tmp_path, rec, (8.0,))


def test_imu_logged_late(tmp_path):
    """IMU samples logged 25 s after their stamps: the odometry runs far ahead of them."""
    rec = sine_recording(60.0, odom_hz=20.0)
    t = (rec.odom_stamp_ns - rec.odom_stamp_ns[0]) * 1e-9
    v = 10.0 * (1 + 0.3 * np.sin(2 * np.pi * t / 17.0))
    x = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))))
    rec = replace(rec, imu_log_ns=rec.imu_stamp_ns + 25 * 10**9, speed_mps=v, pose_x_m=x)
    assert_replay_is_the_node(tmp_path, rec, (8.0, MAX_SLICE_S))


@pytest.mark.parametrize('lag_s, slice_s, reorder_s', [
    (575.0, MAX_SLICE_S, 0.005), (590.0, 16.0, 0.005), (620.0, 16.0, 0.005),
    (590.0, 16.0, 0.5)])
def test_imu_logged_near_the_age_of_the_fixes_kept(tmp_path, lag_s, slice_s, reorder_s):
    """IMU stamped 575-620 s behind the odometry (an unsynchronised IMU clock), around the
    600 s of fixes the segment accumulator keeps. A slice's odometry goes to the core first,
    so its newest fix is up to a slice further on than the node's: without its own rule the
    age cut took the fixes the samples needed (the review: IMU 110 s behind with 120 s kept,
    43 215 samples without a position against the node's 31). At 620 s behind, neither has a
    position for the samples stamped in the first 100 s (their fixes are more than 600 s older
    than the last one, 699.9 s): 10 000 samples of the 100 Hz grid. The fifth review's case:
    with ``reorder_s`` 0.5 s the grid samples the accumulator gets lag the raw stamps the
    slicer judges by up to that much, beyond its 0.1 s margin (20-80 more samples without a
    position in the replay); the margin now takes the IMU guard's tolerance too."""
    rec = sine_recording(700.0, fs=100.0, odom_hz=10.0)
    rec = replace(rec, imu_log_ns=rec.imu_stamp_ns + int(lag_s * 1e9))
    _, counters = assert_replay_is_the_node(tmp_path, rec, (slice_s,), grid_rate_hz=100.0,
                                            reorder_s=reorder_s)
    lost = counters['samples_without_position']
    assert (9_900 <= lost <= 10_100) if lag_s > 600 else (lost < 100)


@pytest.mark.parametrize('odom_hz, shift_s', [(5.0, 0.0), (10.0, 0.0), (5.0, 0.05)])
def test_imu_far_behind_across_a_hole_in_the_fixes(tmp_path, odom_hz, shift_s):
    """The third review's case: a 700 s odometry outage (100-800 s), the IMU stamped 650 s
    behind the odometry and logged on time. The accumulator keeps the last fix at or before
    the newest less 600 s, so across the hole it keeps the fix at 100 s and the node places the
    samples stamped in the hole; the replay's age rule took a sample more than 600 s behind
    for unplaceable and lost 800-2 000 more (by slice). Without a position, in the node: the
    65 000 samples stamped before the first fix, the 10 000 of the first 100 s (their fixes
    are more than 600 s older than the one logged with them), and the samples of 100-145 s,
    logged 45-50 s before the fix at 800 s arrives and waiting longer than the 5 s allowed:
    4 500, so 79 500 and a few hundred at the edges. The fourth review's variants: at 10 Hz,
    or with the first fix after the hole 50-100 ms later, that fix lands within the slicer's
    0.1 s margin of the newest less 600 s; the slicer took the age less the margin for the
    oldest fix kept, so it thought the samples of the hole unplaceable and lost 10-20 more."""
    rec = sine_recording(1500.0, fs=100.0, odom_hz=odom_hz)
    t = (rec.odom_stamp_ns - rec.odom_stamp_ns[0]) * 1e-9
    keep = (t < 100.0) | (t >= 800.0)
    o = rec.odom_stamp_ns[keep].copy()
    o[np.searchsorted(t[keep], 800.0)] += int(round(shift_s * 1e9))
    rec = replace(rec, odom_stamp_ns=o, pose_x_m=rec.pose_x_m[keep],
                  speed_mps=rec.speed_mps[keep], odom_log_ns=o)
    lag = 650 * 10**9
    rec = replace(rec, imu_stamp_ns=rec.imu_stamp_ns - lag, imu_log_ns=rec.imu_stamp_ns)
    _, counters = assert_replay_is_the_node(tmp_path, rec, (30.0,), grid_rate_hz=100.0)
    assert 79_200 <= counters['samples_without_position'] <= 79_800


def _pieces(lag_s):
    """16 s slices of 60 s of log time: 10 Hz fixes, 100 Hz IMU stamped ``lag_s`` behind."""
    t0 = 2_000 * 10**9
    ilog = t0 + np.arange(6_000) * 10_000_000
    olog = t0 + np.arange(600) * 100_000_000
    imu = ImuArrays(log_ns=ilog, stamp_ns=ilog - int(lag_s * 1e9),
                    accel_mps2=np.zeros((6_000, 3)))
    odom = OdomArrays(log_ns=olog, stamp_ns=olog, pose_x_m=np.arange(600.0),
                      speed_mps=np.full(600, 10.0))
    order = node_order(build_config(SETTINGS).settings)
    pieces = list(slices(iter([(imu, odom)]), 16 * 10**9, order))
    assert sum(p[0].log_ns.size for p in pieces) == 6_000
    return len(pieces)


@pytest.mark.parametrize('lag_s', [650.0, 700.0, 3600.0])
def test_imu_far_behind_is_not_cut_fix_by_fix(lag_s):
    """docs/bags.md: a bag whose IMU runs more than the 600 s of fixes kept behind, with no
    hole in the odometry, is not cut into one piece per fix (the samples the age rule could
    lose are beyond what the node places anyway): as many pieces as with the IMU in step, the
    four slices and the first fixes' own places (the odometry guard holds the first fix until
    three more have come), and far fewer than near the age (599 s), where the rule cuts."""
    assert _pieces(lag_s) == _pieces(0.0) == 4 + 1 + 3
    assert _pieces(599.0) > 30


def test_a_traverse_longer_than_the_position_history(tmp_path):
    """At 0.5-1.5 m/s a 40 m segment takes about 39 s, more than the 30 s of fixes kept for the
    windows: its speed is over all of its fixes (an independent mean of the recorded speeds)."""
    rec = sine_recording(150.0, odom_hz=10.0)
    t = (rec.odom_stamp_ns - rec.odom_stamp_ns[0]) * 1e-9
    v = 1.0 + 0.5 * np.sin(2 * np.pi * t / 37.0)
    x = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))))
    rec = replace(rec, speed_mps=v, pose_x_m=x)
    segs, _ = assert_replay_is_the_node(tmp_path, rec, (8.0, 16.0))
    long = [s for s in segs if s.traverse.t_end_ns - s.traverse.t_start_ns > 35e9]
    assert long
    for s in long:
        inside = (rec.odom_stamp_ns >= s.traverse.t_start_ns) & (
            rec.odom_stamp_ns <= s.traverse.t_end_ns)
        assert s.speed[0] == pytest.approx(v[inside].mean(), rel=1e-12)
        assert (s.speed[1], s.speed[2]) == (v[inside].min(), v[inside].max())


@pytest.mark.parametrize('jump_s', [-0.5, -20.0])
def test_imu_clock_set_back(tmp_path, jump_s):
    """The second review's case: the IMU's stamps set back at 5 s ends the stream there; the
    samples still waiting then have no position (120 in the node, 300-5100 in the replay
    before, by slice length)."""
    rec = sine_recording(40.0, fs=200.0, odom_hz=10.0)
    s = rec.imu_stamp_ns.copy()
    s[1000:] += int(jump_s * 1e9)
    rec = replace(rec, imu_stamp_ns=s, imu_log_ns=rec.imu_stamp_ns)
    _, counters = assert_replay_is_the_node(tmp_path, rec, (2.0, 8.0, MAX_SLICE_S),
                                            grid_rate_hz=200.0)
    assert counters['clock_jumps_back'] == 1


def test_odometry_logged_just_past_the_reorder_wait(tmp_path):
    """A window is completed one grid period before its end plus ``reorder_s``: fixes logged
    4.8 ms late, with a 5 ms wait, miss the node's windows (25 of 26 differed before)."""
    rec = sine_recording(30.0, odom_hz=50.0)
    t = (rec.odom_stamp_ns - rec.odom_stamp_ns[0]) * 1e-9
    v = 10.0 * (1 + 0.3 * np.sin(2 * np.pi * t / 7.0))
    x = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))))
    rec = replace(rec, speed_mps=v, pose_x_m=x, odom_log_ns=rec.odom_stamp_ns + 4_800_000)
    assert_replay_is_the_node(tmp_path, rec, (8.0,), reorder_s=0.005)


def test_alerts_after_an_imu_dropout_come_in_the_nodes_order(tmp_path):
    """A 0.5 s IMU dropout at 20 m/s (DATA_LOSS next to a traverse alert)."""
    for at in (22.1, 30.5):
        rec = sine_recording(45.0, fs=200.0, odom_hz=5.0, speed_mps=20.0)
        t = (rec.imu_stamp_ns - rec.imu_stamp_ns[0]) * 1e-9
        keep = (t < at) | (t >= at + 0.5)
        rec = replace(rec, imu_stamp_ns=rec.imu_stamp_ns[keep], accel_mps2=rec.accel_mps2[keep])
        assert_replay_is_the_node(tmp_path / str(at), rec, (8.0,),
                                  grid_rate_hz=200.0, hop_s=2.0, window_s=10.0)


def test_the_tracker_equals_a_list_of_fixes():
    """The growing buffers against a plain list trimmed the same way (the tracker's rule:
    drop fixes older than the horizon, keep the last one before it and at least two)."""
    rng = np.random.default_rng(5)
    pos = PositionTracker(PositionSettings(history_s=2.0), hold_limit_s=7.0)
    ref: list[tuple[int, float]] = []
    t = 0
    for _ in range(300):
        m = int(rng.integers(0, 40))
        ts = t + np.cumsum(rng.integers(1, 10**8, m))
        t = int(ts[-1]) if m else t
        hold = None if rng.random() < 0.5 else int(t - rng.integers(0, 10 * 10**9))
        pos.hold_from_ns = hold
        v = rng.random(m)
        pos.push_many(ts, v, v)
        ref += list(zip(ts.tolist(), v.tolist()))
        if len(ref) > 2:
            horizon = ref[-1][0] - 2 * 10**9
            if hold is not None:
                horizon = min(horizon, max(hold, ref[-1][0] - 7 * 10**9))
            cut = min(sum(1 for x in ref if x[0] < horizon) - 1, len(ref) - 2)
            if cut > 0:
                ref = ref[cut:]
        assert pos._t.tolist() == [x[0] for x in ref]
        assert pos._v.tolist() == [x[1] for x in ref]


def test_slice_lengths_are_bounded(tmp_path):
    write_recording(tmp_path / 'b', sine_recording(2.0))
    cfg = build_config(SETTINGS)
    for bad in (1e-10, 0.0, MAX_SLICE_S + 1):
        with pytest.raises(InputError, match=f'slice_s={bad!r} must be >= {MIN_SLICE_S:g}'):
            replay(open_bag(tmp_path / 'b'), cfg, make_store(cfg), imu_topic='/imu/data',
                   odom_topic='/odom', slice_s=bad)


def test_the_wait_for_a_fix_keeps_the_newest_samples_whatever_the_chunks():
    """The 5 s wait drops the oldest samples one by one: 20 s of grid in one chunk or in 400
    keeps the same newest 5 s, and a fix after them places the same samples."""
    grid = GridSettings(fs_hz=100.0)
    far = [Interval(segment_id='A', start_m=1000.0, end_m=1040.0)]
    accs = [SegmentAccumulator(far, TraverseSettings(grid=grid)) for _ in range(2)]
    for a in accs:
        a.push_position([0], [0.0])
    k = np.arange(2000)
    whole = GridChunk(origin_ns=0, k0=1, values=np.ones(2000), gap=np.zeros(2000, bool),
                      piece=0)
    accs[0].consume_grid([whole])
    for lo in range(0, 2000, 5):
        accs[1].consume_grid([GridChunk(origin_ns=0, k0=1 + lo, values=np.ones(5),
                                        gap=np.zeros(5, bool), piece=0)])
    for a in accs:
        assert a.no_position == 2000 - 500          # 5 s at 100 Hz kept
        a.push_position([int(k[-1] + 1) * 10_000_000], [1.0])
        a.finish()
        assert a.no_position == 1500


def test_the_tracker_keeps_the_fixes_it_is_told_to_hold():
    """Fixes are dropped older than the horizon, the last one before it kept: 1 s of history,
    or back to ``hold_from_ns`` but no more than ``hold_limit_s``."""
    pos = PositionTracker(PositionSettings(history_s=1.0), hold_limit_s=5.0)
    pos.hold_from_ns = 0
    t = np.arange(100) * 10**8                       # 0 - 9.9 s at 10 Hz
    pos.push_many(t, np.ones(t.size), t * 1e-9)
    assert pos._t[0] == 48 * 10**8                   # the horizon 9.9 - 5 s, one before it
    pos.hold_from_ns = None
    pos.push_many(np.array([100 * 10**8]), np.ones(1), np.ones(1))
    assert pos._t[0] == 89 * 10**8                   # 10 - 1 s, one before it


def test_node_order_bounds_are_checked():
    with pytest.raises(InputError, match='confirm=0'):
        NodeOrder(tolerance_ns=1, confirm=0, pending_ns=1, speed_limit_mps=1.0,
                  pose_limit_m=1.0)


def _segment_runs(segs):
    return [(s.traverse.segment_id, s.traverse.n_samples) for s in segs]


def test_a_pose_that_wraps_crosses_no_segment_between():
    """A loop line: the pose runs 900 -> 1100 m at 10 m/s and is reported modulo 1000 m. The
    samples between the last fix before the wrap and the wrap's fix were placed on a line
    from 999.5 m down to 0 m (S24 down to S02 got one or two samples each: 23 phantom
    traverses). Now each segment the train is inside for 4 s (40 m at 10 m/s) has
    exactly 4 s of the 640 Hz grid: 2560 samples (1/640 s is 1 562 500 ns, so the grid
    stamps and the 20 Hz fixes are exact, and a fix is at the wrap, t = 10 s)."""
    rec = sine_recording(20.0, odom_hz=20.0, start_x=900.0)
    rec = replace(rec, pose_x_m=rec.pose_x_m % 1000.0)
    cfg = build_config(SETTINGS)
    segs, _, _, counters = node_records(rec, cfg)
    runs = _segment_runs(segs)
    assert [r[0] for r in runs] == ['S23', 'S24', 'S25', 'S01', 'S02', 'S03']
    assert runs[1:5] == [('S24', 2560), ('S25', 2560), ('S01', 2560), ('S02', 2560)]
    assert all(s.traverse.complete and s.traverse.valid for s in segs[1:5])


def test_a_pose_reset_crosses_no_segment_between():
    """The pose is reset to 0 at t = 10.3 s (603 m, inside S16 600-640 m): S16 keeps the
    0.3 s (192 samples) it was inside before the reset, and then S01 follows; none of
    S15-S02, which the line through the jump crossed, appears."""
    rec = sine_recording(16.0, odom_hz=20.0, start_x=500.0)
    to = (rec.odom_stamp_ns - rec.odom_stamp_ns[0]) * 1e-9
    pose = np.where(to < 10.3, rec.pose_x_m, 10.0 * (to - 10.3))
    rec = replace(rec, pose_x_m=pose)
    cfg = build_config(SETTINGS)
    segs, _, _, _ = node_records(rec, cfg)
    runs = _segment_runs(segs)
    assert [r[0] for r in runs] == ['S13', 'S14', 'S15', 'S16', 'S01', 'S02']
    assert runs[3] == ('S16', 192)
    assert runs[1:3] == [('S14', 2560), ('S15', 2560)]


@pytest.mark.parametrize('case', ['wrap', 'reset'])
def test_a_pose_jump_replays_as_the_node(tmp_path, case):
    rec = sine_recording(20.0, odom_hz=20.0, start_x=900.0 if case == 'wrap' else 500.0)
    to = (rec.odom_stamp_ns - rec.odom_stamp_ns[0]) * 1e-9
    pose = (rec.pose_x_m % 1000.0 if case == 'wrap'
            else np.where(to < 10.3, rec.pose_x_m, 10.0 * (to - 10.3)))
    assert_replay_is_the_node(tmp_path, replace(rec, pose_x_m=pose), (2.0, 8.0, 16.0))


@pytest.mark.parametrize('direction', [1, -1])
def test_the_points_samples_are_placed_by_across_a_jump(direction):
    """Before a jump the accumulator gets one more point 1 ns before the fix, where the fix
    before stood then at its rate (10 m/s, the way the chainage moved: +-1 m from 999 to
    999.5 m of pose in 50 ms); a step the speed explains and the first fix get none. One fix
    at a time (the node's path) gives the same points as the whole batch (the replay's)."""
    t = np.array([0, 5 * 10**7, 10**8, 15 * 10**7], np.int64)
    pose = np.array([999.0, 999.5, 0.0, 0.5])
    speed = np.full(4, 10.0)
    start = 0.0 if direction == 1 else 2000.0
    settings = PositionSettings(start_chainage_m=start, direction=direction)
    batch = PositionTracker(settings).push_fixes(t, speed, pose)
    c = start + direction * pose
    moved = c[1] + direction * 10.0 * (10**8 - 1 - 5 * 10**7) * 1e-9
    assert batch.place_t_ns.tolist() == [0, 5 * 10**7, 10**8 - 1, 10**8, 15 * 10**7]
    assert batch.place_chainage_m.tolist() == pytest.approx(
        [c[0], c[1], moved, c[2], c[3]], rel=0, abs=1e-9)
    assert batch.t_ns.tolist() == t.tolist() and batch.chainage_m.tolist() == c.tolist()
    one = PositionTracker(settings)
    got_t, got_c = [], []
    for k in range(4):
        f = one.push_fixes(t[k:k + 1], speed[k:k + 1], pose[k:k + 1])
        got_t += f.place_t_ns.tolist()
        got_c += f.place_chainage_m.tolist()
    assert got_t == batch.place_t_ns.tolist() and got_c == batch.place_chainage_m.tolist()


def test_no_point_is_added_between_fixes_1_ns_apart():
    f = PositionTracker(PositionSettings()).push_fixes(
        np.array([0, 1], np.int64), np.zeros(2), np.array([0.0, 500.0]))
    assert f.place_t_ns.tolist() == [0, 1] and f.place_chainage_m.tolist() == [0.0, 500.0]


def _imu_silent(rec, start_s, end_s):
    t = (rec.imu_stamp_ns - rec.imu_stamp_ns[0]) * 1e-9
    keep = (t < start_s) | (t >= end_s)
    return replace(rec, imu_stamp_ns=rec.imu_stamp_ns[keep], accel_mps2=rec.accel_mps2[keep])


@pytest.mark.parametrize('end_s', [13.0, 17.0])
def test_segments_crossed_while_the_imu_is_silent_are_reported(tmp_path, end_s):
    """The IMU silent from 5 s (50 m, in S02) at 10 m/s; the odometry goes on. Through 8 s
    (hole filled on the grid, shorter than restart_gap_s = 10 s) S03 (80-120 m) has a traverse
    with reason 'gap'; through 12 s (a new grid piece) it had none, and S04 neither: both are
    now invalid 'gap' traverses without samples, entered and left where the line through the
    20 Hz fixes meets the segment's ends (8.0 s at 80 m, 12.0 s at 120 m)."""
    rec = _imu_silent(sine_recording(24.0, odom_hz=20.0), 5.0, end_s)
    segs, _ = assert_replay_is_the_node(tmp_path, rec, (2.0, 8.0, 16.0))
    by_id = {s.traverse.segment_id: s.traverse for s in segs}
    assert [s.traverse.segment_id for s in segs][:4] == ['S01', 'S02', 'S03', 'S04']
    s03 = by_id['S03']
    assert (s03.valid, s03.reason) == (False, 'gap')
    if end_s == 17.0:
        t0 = int(rec.odom_stamp_ns[0])
        assert s03.n_samples == 0 and by_id['S04'].n_samples == 0
        assert (s03.t_start_ns - t0, s03.t_end_ns - t0) == (8 * 10**9, 12 * 10**9)
        assert (s03.entry_chainage_m, s03.exit_chainage_m) == (80.0, 120.0)
        assert (by_id['S04'].valid, by_id['S04'].reason) == (False, 'gap')
        assert by_id['S05'].n_samples > 0                    # samples again from 170 m


def test_a_segment_crossed_between_two_fixes_in_a_silence_is_reported():
    """The IMU silent from 5 s to 17 s and the odometry out from 6 s to 12 s (10 m/s): S03
    (80-120 m) holds no fix, and the line from the fix at 5.95 s (59.5 m) to the one at
    12.0 s (120 m) meets 80 m at 5.95 + 20.5 / 60.5 * 6.05 = 8.0 s; S04 is entered at 12.0 s,
    the fix at 120 m, and left at 16.0 s."""
    rec = _imu_silent(without_odometry(sine_recording(24.0, odom_hz=20.0), 6.0, 6.0), 5.0,
                      17.0)
    segs, _, _, _ = node_records(rec, build_config(SETTINGS))
    gaps = [s.traverse for s in segs if s.traverse.n_samples == 0]
    t0 = int(rec.odom_stamp_ns[0])
    assert [(g.segment_id, g.reason, g.complete) for g in gaps] == [
        ('S03', 'gap', True), ('S04', 'gap', True)]
    assert [(g.t_start_ns - t0, g.t_end_ns - t0) for g in gaps] == [
        (8 * 10**9, 12 * 10**9), (12 * 10**9, 16 * 10**9)]
    assert [(g.entry_chainage_m, g.exit_chainage_m) for g in gaps] == [(80.0, 120.0),
                                                                     (120.0, 160.0)]


def test_a_silence_while_standing_or_reversing_inside_one_segment_reports_nothing_more():
    """Standing at 50 m (S02) through a 12 s silence: no crossing. Going 50 -> 70 -> 45 m in
    it (inside S02 throughout): none either."""
    for pose in (lambda to: np.full(to.size, 50.0),
                 lambda to: 50.0 + 20.0 * np.sin(np.pi * to / 24.0) - 5.0 * (to > 12.0)):
        rec = sine_recording(24.0, odom_hz=20.0)
        to = (rec.odom_stamp_ns - rec.odom_stamp_ns[0]) * 1e-9
        rec = _imu_silent(replace(rec, pose_x_m=pose(to), speed_mps=np.full(to.size, 0.0)),
                          5.0, 17.0)
        segs, _, _, _ = node_records(rec, build_config(SETTINGS))
        assert [s.traverse for s in segs if s.traverse.n_samples == 0] == []
        assert {s.traverse.segment_id for s in segs} == {'S02'}
