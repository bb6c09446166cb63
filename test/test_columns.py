"""The growing columns of base/columns.py against plain lists, and the fix stores that use them:
the segment accumulator's fixes bounded while the IMU is silent, and the tracker's look-ups
between fixes for a train that reverses."""
import numpy as np
import pytest

from trc_monitor.base.columns import START_ROWS, Columns
from trc_monitor.base.errors import InputError
from trc_monitor.base.interval import Interval
from trc_monitor.comfort.distance import MAX_FIX_AGE_S, SegmentAccumulator, TraverseSettings
from trc_monitor.comfort.resample import GridChunk, GridSettings
from trc_monitor.monitor.position import PositionSettings, PositionTracker


def test_columns_equal_two_lists_under_random_appends_and_drops():
    rng = np.random.default_rng(3)
    cols = Columns(np.int64, np.float64)
    ref_t: list[int] = []
    ref_x: list[float] = []
    for _ in range(500):
        m = int(rng.integers(0, 3 * START_ROWS))
        t = rng.integers(-10**18, 10**18, m)
        x = rng.normal(size=m)
        cols.append(t, x)
        ref_t += t.tolist()
        ref_x += x.tolist()
        k = int(rng.integers(0, len(ref_t) + 1)) if rng.random() < 0.4 else 0
        cols.drop(k)
        del ref_t[:k], ref_x[:k]
        vt, vx = cols.views()
        assert vt.dtype == np.int64 and len(cols) == len(ref_t)
        assert vt.tolist() == ref_t and vx.tolist() == ref_x


def test_columns_reject_what_they_cannot_hold():
    cols = Columns(np.int64, np.float64)
    with pytest.raises(ValueError, match='1 columns given, 2 kept'):
        cols.append(np.arange(3))
    with pytest.raises(ValueError, match=r'one length: \[\(3,\), \(2,\)\]'):
        cols.append(np.arange(3), np.zeros(2))
    with pytest.raises(ValueError, match='a column of float64 cannot be kept as int64'):
        cols.append(np.array([1.9]), np.zeros(1))
    with pytest.raises(ValueError, match='a column of uint64 cannot be kept as int64'):
        cols.append(np.array([2**63], np.uint64), np.zeros(1))
    with pytest.raises(ValueError, match='a column of <U1 cannot be kept as float64'):
        cols.append(np.arange(1), np.array(['x']))
    cols.append(np.arange(3), np.arange(3))                 # ints into a float column: safe
    assert cols.views()[1].tolist() == [0.0, 1.0, 2.0]
    with pytest.raises(ValueError, match='k=4 must be >= 0 and <= 3'):
        cols.drop(4)
    with pytest.raises(ValueError, match='at least one dtype'):
        Columns()
    with pytest.raises(ValueError, match='k=1.5 must be'):
        cols.drop(1.5)
    cols.append(np.array([], np.float64), np.array([], np.int64))  # no rows: nothing to cast
    assert len(cols) == 3


@pytest.mark.parametrize('row, what', [
    ((1.0, 0.0), 'float64 cannot be kept as int64'),
    ((np.float32(1.9), 0.0), 'float32 cannot be kept as int64'),
    ((np.uint64(5), 0.0), 'uint64 cannot be kept as int64'),
    (('7', 0.0), '<U1 cannot be kept as int64'),
    ((1, None), 'object cannot be kept as float64'),
    ((1, '2.5'), '<U3 cannot be kept as float64'),
    ((1, 2**70), 'object cannot be kept as float64'),
    ((2**63, 0.0), 'uint64 cannot be kept as int64')])
def test_one_row_is_refused_as_append_refuses_it(row, what):
    """append_one takes a row as append takes one-element arrays of it: a float (of any width)
    in an integer column, a string or None anywhere, a number beyond the column's range are
    refused, the columns unchanged, and append refuses each the same way."""
    cols = Columns(np.int64, np.float64)
    cols.append_one(5, 2.5)
    with pytest.raises(ValueError, match=what):
        cols.append_one(*row)
    with pytest.raises(ValueError, match=what.split(' cannot')[0]):
        cols.append(*[np.asarray([x]) for x in row])
    assert [v.tolist() for v in cols.views()] == [[5], [2.5]]
    cols.append_one(np.int64(6), 3)                 # an integer in a float column: safe
    assert [v.tolist() for v in cols.views()] == [[5, 6], [2.5, 3.0]]


SEG = [Interval(segment_id='A', start_m=0.0, end_m=1e6)]
GRID = GridSettings(fs_hz=100.0)


def chunk(t0_s, seconds, piece=0):
    n = int(seconds * 100)
    return GridChunk(origin_ns=int(t0_s * 1e9), k0=0, values=np.ones(n),
                     gap=np.zeros(n, bool), piece=piece)


@pytest.mark.parametrize('per_push', [1, 7])
def test_fixes_are_bounded_while_the_imu_is_silent(per_push):
    """1 500 s of 50 Hz odometry and no IMU, one fix per push (the live node) or 7: at most
    MAX_FIX_AGE_S (600 s) of fixes are kept (75 000 were before), and a sample stamped within
    that age still gets the chainage of a linear interpolation between the two fixes around it
    (np.interp over every fix sent)."""
    acc = SegmentAccumulator(SEG, TraverseSettings(grid=GRID))
    acc.consume_grid([chunk(0.0, 1.0)])
    ft = np.arange(0, 1501 * 50) * 20_000_000
    fc = 3.0 * ft * 1e-9 + np.sin(ft * 1e-9)
    for a in range(0, ft.size, per_push):
        acc.push_position(ft[a:a + per_push], fc[a:a + per_push])
        assert acc._fix_t.size <= MAX_FIX_AGE_S * 50 + 2
    assert acc._fix_t.size >= MAX_FIX_AGE_S * 50
    # the IMU comes back stamped 300 s behind the newest fix: positioned from the fixes kept
    back = GridChunk(origin_ns=1_200_003_000_000, k0=0, values=np.ones(50),
                     gap=np.zeros(50, bool), piece=1)
    assert len(acc.consume_grid([back])) == 1        # the run of the first second closes
    assert acc._run is not None and acc._run.n == 50
    # stamps in ns as doubles are exact: the interpolation over all fixes, independently
    assert acc._run.entry_m == float(np.interp(1_200_003_000_000.0, ft.astype(float), fc))
    assert acc.no_position == 0


def test_a_sample_older_than_the_fixes_kept_has_no_position():
    acc = SegmentAccumulator(SEG, TraverseSettings(grid=GRID), max_fix_age_s=10.0)
    ft = np.arange(0, 30 * 50) * 20_000_000                  # 0 - 29.98 s
    acc.push_position(ft, ft * 1e-9)
    assert acc._fix_t[0] == 19_980_000_000                   # the last one at or before 19.98 s
    acc.consume_grid([chunk(15.0, 1.0), chunk(25.0, 1.0, piece=1)])
    assert acc.no_position == 100                            # 15 - 16 s: counted, not placed
    assert acc._run is not None and acc._run.n == 100
    with pytest.raises(InputError, match='max_fix_age_s=0'):
        SegmentAccumulator(SEG, TraverseSettings(grid=GRID), max_fix_age_s=0)


@pytest.mark.parametrize('name, value', [('max_fix_age_s', 1e300), ('max_fix_age_s', 1.01e9),
                                         ('max_pending_s', 1e300), ('max_pending_s', 1.01e9),
                                         ('max_fix_age_s', float('nan'))])
def test_the_accumulator_bounds_its_waits(name, value):
    """The review's case: an age of 1e300 s overflowed converting to ns (a traceback); a wait
    beyond its documented bound (1e9 s, longer than any recording) is an error that names it.
    """
    with pytest.raises(InputError, match=name):
        SegmentAccumulator(SEG, TraverseSettings(grid=GRID), **{name: value})


@pytest.mark.parametrize('per_push', [11, 1])
@pytest.mark.parametrize('direction', [1, -1])
@pytest.mark.parametrize('twist, pose_rate', [(5.0, 5.0), (-5.0, -5.0), (-5.0, 5.0), (5.0, -5.0)])
def test_a_look_up_after_a_fix_moves_the_way_the_pose_goes(direction, twist, pose_rate,
                                                            per_push):
    """5 m/s for 1 s at 10 Hz on ``pose_x``, pushed at once or one fix at a time (the live
    node): 0.05 s after the last fix the chainage has moved 0.25 m on from it, the way the
    pose moved times ``direction``, whatever the twist's sign (a reversing train; a base_link
    facing -x of the odometry frame, REP 105)."""
    pos = PositionTracker(PositionSettings(source='pose_x', start_chainage_m=100.0,
                                           direction=direction))
    t = np.arange(11) * 100_000_000
    v, x = np.full(t.size, twist), 50.0 + pose_rate * t * 1e-9
    for a in range(0, t.size, per_push):
        pos.push_many(t[a:a + per_push], v[a:a + per_push], x[a:a + per_push])
    c_last = float(pos._c[-1])
    assert c_last == pytest.approx(100.0 + direction * (50.0 + pose_rate))
    moving = direction * np.sign(pose_rate)
    assert pos.chainage_at(1_050_000_000) == pytest.approx(c_last + moving * 0.25, abs=1e-12)
    chains, speeds = pos.windows([0], [1_050_000_000])
    assert chains[0] == pos.chainage_at(1_050_000_000)
    assert speeds[0] == (5.0, 5.0, 5.0)


@pytest.mark.parametrize('twist', [5.0, -5.0])
def test_a_pose_that_wraps_falls_back_on_the_twist(twist):
    """A pose that wraps from 999.9 to 0.1 m between two 10 Hz fixes at 5 m/s (a step of
    999.8 m against 0.5 m of travel) says nothing of the direction: after that fix the
    chainage moves with the twist's sign (REP 105: forward is +x), 0.25 m in 0.05 s."""
    pos = PositionTracker(PositionSettings(source='pose_x', start_chainage_m=0.0))
    t = np.array([0, 100_000_000])
    pos.push_many(t, np.full(2, twist), np.array([999.9, 0.1]))
    assert pos.chainage_at(150_000_000) == pytest.approx(0.1 + np.sign(twist) * 0.25)


@pytest.mark.parametrize('direction', [1, -1])
@pytest.mark.parametrize('twist', [5.0, -5.0])
def test_a_speed_chainage_only_moves_in_its_direction(direction, twist):
    """On ``speed`` the chainage integrates |speed| (trapezoids: 5 m in 1 s), so a look-up
    after the last fix moves on by |speed| x 0.05 s in ``direction``."""
    pos = PositionTracker(PositionSettings(source='speed', start_chainage_m=100.0,
                                           direction=direction))
    t = np.arange(11) * 100_000_000
    pos.push_many(t, np.full(t.size, twist), np.zeros(t.size))
    assert float(pos._c[-1]) == pytest.approx(100.0 + direction * 5.0)
    assert pos.chainage_at(1_050_000_000) == pytest.approx(100.0 + direction * 5.25)
