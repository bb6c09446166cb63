"""One outlier stamp must not blind the monitor; a real clock jump is followed (issue 14 #1).

Expected window counts come from the closed form of a rolling window over N samples at fs:
``floor((N / fs - window_s) / hop_s) + 1`` windows per continuous piece.
"""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from ros_data import FS, ODOM_HZ, imu_samples

from trc_monitor.base.errors import InputError
from trc_monitor.catalog.lines import get_line
from trc_monitor.comfort.resample import GridSettings
from trc_monitor.comfort.rolling import WindowSettings
from trc_monitor.monitor.core import MonitorCore, MonitorOutput, MonitorSettings
from trc_monitor.monitor.position import PositionSettings
from trc_monitor.monitor.predictions import PredictionStore
from trc_monitor.monitor.stamps import StampGuard, imu_guard

WINDOW_S, HOP_S = 2.0, 0.5
BIG = 300_000_000 * 1_000_000_000            # +3e8 s, the glitch of the issue


def n_windows(n_samples):
    return math.floor((n_samples / FS - WINDOW_S) / HOP_S + 1e-9) + 1


def make_core():
    line = get_line('tehran_line1')
    s = MonitorSettings(window=WindowSettings(grid=GridSettings(fs_hz=FS, reorder_s=0.005),
                                              window_s=WINDOW_S, hop_s=HOP_S),
                        position=PositionSettings(start_chainage_m=0.0))
    return MonitorCore(s, line, PredictionStore(line))


def odom_for(t_imu):
    """50 Hz odometry at 15 m/s, stamped on the IMU stamps' clock (one per 12.8 samples)."""
    every = FS / ODOM_HZ
    idx = np.arange(0, t_imu.size, every).astype(int)
    return idx, t_imu[idx], 15.0 * (t_imu[idx] - t_imu[0]) * 1e-9


def run(t, acc, chunks=None, odom=True, odom_t=None):
    """IMU in arrival order cut into ``chunks`` (sizes, cycled); odometry before its sample."""
    core = make_core()
    out = MonitorOutput()
    oi, ot, ox = odom_for(t) if odom else (np.empty(0, int), None, None)
    if odom_t is not None:
        ot = odom_t
    sizes = chunks or [32]
    i = k = j = 0
    while i < t.size:
        n = sizes[j % len(sizes)]
        j += 1
        b = min(t.size, i + n)
        while k < oi.size and oi[k] < b:
            if oi[k] > i:
                out.extend(core.push_imu(t[i:oi[k]], acc[i:oi[k]]))
                i = int(oi[k])
            out.extend(core.push_odometry(int(ot[k]), speed_mps=15.0, pose_x_m=float(ox[k])))
            k += 1
        if b > i:
            out.extend(core.push_imu(t[i:b], acc[i:b]))
        i = b
    out.extend(core.finish())
    return core, out


def wz(out):
    return [(r.t_end_ns, r.vertical.wz) for r in out.indices]


@pytest.fixture(scope='module')
def clean():
    t, acc = imu_samples(8.0)
    core, out = run(t, acc)
    return t, acc, core, out


def test_clean_stream_has_the_closed_form_count(clean):
    t, _, core, out = clean
    assert len(out.indices) == n_windows(t.size) == 13
    assert core.counters()['outlier_stamps'] == 0


@pytest.mark.parametrize('shift', [BIG, -BIG, 2_000_000_000, -2_000_000_000])
def test_one_outlier_stamp_is_dropped_and_counted(clean, shift):
    t, acc, _, ref = clean
    k = 3000
    t2, acc2 = np.insert(t, k, t[k] + shift), np.insert(acc, k, acc[k], axis=0)
    core, out = run(t2, acc2)
    c = core.counters()
    assert c['outlier_stamps'] == 1 and c['late_samples'] == 0
    assert c['clock_jumps_forward'] == c['clock_jumps_back'] == 0
    assert len(out.indices) == n_windows(t.size)
    # the same windows as without the glitch: the outlier never touched the data
    np.testing.assert_allclose([w for _, w in wz(out)], [w for _, w in wz(ref)], rtol=1e-12)
    assert all(r.vertical.valid for r in out.indices)


@pytest.mark.parametrize('burst', [2, 3])
def test_a_burst_of_outliers_is_dropped(clean, burst):
    t, acc, _, ref = clean
    k = 2000
    bad = t[k] + BIG + np.arange(burst) * 1_562_500
    t2 = np.insert(t, k, bad)
    acc2 = np.insert(acc, k, acc[k:k + burst], axis=0)
    core, out = run(t2, acc2)
    assert core.counters()['outlier_stamps'] == burst
    assert len(out.indices) == n_windows(t.size)
    np.testing.assert_allclose([w for _, w in wz(out)], [w for _, w in wz(ref)], rtol=1e-12)


@pytest.mark.parametrize('shift_s', [100.0, -1000.0])
def test_a_real_clock_jump_is_followed(clean, shift_s):
    t, acc, _, _ = clean
    k = 3000                                   # every sample from k on is shifted
    t2 = t.copy()
    t2[k:] += int(shift_s * 1e9)
    core, out = run(t2, acc)
    c = core.counters()
    assert c['outlier_stamps'] == 0 and c['late_samples'] == 0
    assert c['clock_jumps_forward' if shift_s > 0 else 'clock_jumps_back'] == 1
    # two pieces, each with its closed-form count; the second piece has windows again. A
    # forward jump is a hole in one stream: one invalid record covers it (reason 'gap'); a
    # backward jump starts a new stream, so nothing covers the time in between
    valid = [r for r in out.indices if r.vertical.valid]
    assert len(valid) == n_windows(k) + n_windows(t.size - k)
    assert len(out.indices) - len(valid) == (1 if shift_s > 0 else 0)
    assert sum(t2[k] <= r.t_start_ns <= t2[-1] for r in valid) == n_windows(t.size - k)


def test_odometry_outlier_does_not_stop_the_position(clean):
    t, acc, _, ref = clean
    oi, ot, ox = odom_for(t)
    ot = ot.copy()
    ot[50] += BIG                              # one odometry message stamped +3e8 s
    core, out = run(t, acc, odom_t=ot)
    c = core.counters()
    assert c['odometry_outlier_stamps'] == 1 and c['rejected_odometry'] == 0
    # chainage goes on: the last window ends at 8 s, 15 m/s -> 120 m (minus one period)
    last = out.indices[-1]
    assert last.chainage_m == pytest.approx(15.0 * (last.t_end_ns - t[0]) * 1e-9, abs=0.5)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.integers(1, 700), min_size=1, max_size=6),
       st.sampled_from(['future', 'past', 'burst', 'jump']))
def test_random_chunking_gives_identical_results(sizes, case):
    t, acc = imu_samples(6.0)
    k = 1500
    if case == 'future':
        t, acc = np.insert(t, k, t[k] + BIG), np.insert(acc, k, acc[k], axis=0)
    elif case == 'past':
        t, acc = np.insert(t, k, t[k] - BIG), np.insert(acc, k, acc[k], axis=0)
    elif case == 'burst':
        t = np.insert(t, k, t[k] + BIG + np.arange(3) * 1_562_500)
        acc = np.insert(acc, k, acc[k:k + 3], axis=0)
    else:
        t = t.copy()
        t[k:] += 50_000_000_000
    core_a, a = run(t, acc, chunks=[t.size])
    core_b, b = run(t, acc, chunks=sizes)
    assert wz(a) == wz(b)
    assert core_a.counters() == core_b.counters()


def test_guard_rule_on_its_own():
    g = StampGuard(tolerance_ns=10, confirm=2, width=1)
    seq = [0, 1, 2, 1000, 3, 4, 500, 501, 502, 503, 2]
    acc = []
    for s in seq:
        for tr, _, _ in g.push(np.array([s]), np.zeros((1, 1))):
            acc += tr.tolist()
    # 1000 is contradicted by 3 (outlier); 500 is continued by 501 and 502: a jump, followed;
    # the final 2 is a candidate back in time, undecided when the stream ends: an outlier
    assert acc == [0, 1, 2, 3, 4, 500, 501, 502, 503]
    assert g.outliers == 1 and g.jumps_forward == 1 and g.holding == 1
    assert g.flush() == [] and g.outliers == 2 and g.holding == 0


def _guard_run(seq, confirm=2, max_step_ns=None):
    g = StampGuard(tolerance_ns=10, confirm=confirm, width=1, max_step_ns=max_step_ns)
    acc = []
    for v in seq:
        for tr, _, _ in g.push(np.array([v]), np.zeros((1, 1))):
            acc += tr.tolist()
    return g, acc


def test_two_gaps_within_confirm_samples_do_not_blind_the_guard():
    """The live fault test's burst under load: message loss left two gaps beyond the tolerance
    within ``confirm`` samples, and the guard held the first candidate for good, counting
    every later sample an outlier (8 690 of them in the node). A step forward of at most
    ``max_step_ns`` continues a candidate (samples lost between: nothing dropped); a larger
    one opens a second candidate beside it. Either way the stream that continues itself is
    followed."""
    g, acc = _guard_run([0, 1, 2, 100, 200, 201, 202, 203, 204], max_step_ns=1000)  # loss
    assert acc == [0, 1, 2, 100, 200, 201, 202, 203, 204]
    assert g.outliers == 0 and (g.holes, g.jumps_forward) == (1, 0) and g.holding == 0
    g, acc = _guard_run([0, 1, 2, 100, 200, 201, 202, 203, 204])   # steps beyond max_step
    assert acc == [0, 1, 2, 200, 201, 202, 203, 204]
    assert g.outliers == 1 and g.jumps_forward == 1 and g.holding == 0
    g, acc = _guard_run([0, 1, 2, 500, 200, 201, 202, 203, 204])   # an outlier ahead of it
    assert acc == [0, 1, 2, 200, 201, 202, 203, 204]
    assert g.outliers == 1 and g.jumps_forward == 1 and g.holding == 0
    g, acc = _guard_run([100, 101, 102, 50, -200, -199, -198, -197])   # behind: a jump back
    assert acc == [100, 101, 102, -200, -199, -198, -197]
    assert g.outliers == 1 and g.jumps_back == 1 and g.holding == 0


def test_a_glitch_after_a_loss_gap_is_not_taken_for_the_stream():
    """The review's first case: samples lost, so the stream after the gap is a candidate, and a
    far-future glitch stamp arrives while it is held. The glitch is a candidate of its own;
    the stream's candidate goes on and is followed, the glitch is one outlier. Taken into the
    stream's candidate instead (the rule before), it became the newest stamp and the real
    stream behind it a clock jump back."""
    seq = list(range(10)) + [100, 101, 102, 103] + [BIG] + list(range(104, 112))
    g, acc = _guard_run(seq, confirm=4, max_step_ns=1000)
    assert acc == [v for v in seq if v != BIG]
    assert (g.outliers, g.holes, g.jumps_forward, g.jumps_back, g.holding) == (1, 1, 0, 0, 0)


def test_an_unset_stamp_every_few_samples_after_a_gap_does_not_blind_the_guard():
    """The review's second case: after a loss gap every 3rd sample is stamped 0 (an unset
    header). The zeros form their own candidate (they continue each other); the stream's
    candidate gets 2 of every 3 samples, reaches ``confirm`` first and is followed; every zero
    is counted an outlier."""
    real = list(range(1000, 1010)) + list(range(1100, 1140))
    seq = []
    for k, v in enumerate(real):
        seq.append(v)
        if k >= 10 and k % 2 == 1:
            seq.append(0)
    g, acc = _guard_run(seq, confirm=4, max_step_ns=1000)
    assert g.flush() == []                       # the last zero: held, then dropped
    assert acc == real and g.outliers == seq.count(0) == 20
    assert (g.holes, g.jumps_forward) == (1, 0)


def test_an_increasing_burst_of_garbage_is_dropped():
    """The review's third case: confirm + 1 stamps that only increase, by far more than a step
    a stream takes (1000 s here against a tolerance of 10 ns and a step of 1 us), then the
    stream goes on: every garbage stamp is an outlier, none followed."""
    junk = [10**12 * k for k in range(1, 6)]
    seq = list(range(10)) + junk + list(range(10, 20))
    g, acc = _guard_run(seq, confirm=4, max_step_ns=1000)
    assert acc == list(range(20)) and g.outliers == len(junk)
    assert g.jumps_forward == g.jumps_back == 0 and g.holding == 0


def test_a_stamp_in_the_past_before_a_loss_gap_is_one_outlier():
    """The second review's first case: a stamp 500 ns in the past, then samples lost. The
    stream after the gap is further on than that candidate by less than ``max_step``, but the
    candidate lies behind the stream, so it is not a loss gap of that candidate: the stream is
    followed as a jump forward and the past stamp is one outlier (before: taken in, and the
    stream closed as a jump back)."""
    seq = list(range(10)) + [-500] + list(range(100, 121))
    g, acc = _guard_run(seq, confirm=4, max_step_ns=1000)
    assert acc == [v for v in seq if v != -500]
    assert (g.outliers, g.holes, g.jumps_forward, g.jumps_back) == (1, 1, 0, 0)


def test_a_glitch_a_step_ahead_never_confirms_a_candidate():
    """The second review's second case: a loss gap, ``confirm`` samples of the stream, then a
    glitch 500 ns ahead (within ``max_step``) as the sample that would confirm it. A step only
    branches the candidate, and a branch is confirmed by samples after it: the stream behind
    the glitch confirms the candidate itself, and the glitch is one outlier (before: it became
    the newest stamp and the stream behind it a jump back)."""
    seq = list(range(10)) + [100, 101, 102, 103] + [603] + list(range(104, 121))
    g, acc = _guard_run(seq, confirm=4, max_step_ns=1000)
    assert acc == [v for v in seq if v != 603]
    assert (g.outliers, g.holes, g.jumps_forward, g.jumps_back) == (1, 1, 0, 0)


def test_jitter_within_the_tolerance_is_no_clock_jump():
    """The second review's third case (older than both reviews): at a period of 2, one sample 7
    early and the next 6 late, 11 behind it, beyond the tolerance of 10: that one is a
    candidate; the next, on time, continues the stream (regular, checked first) and makes it
    an outlier. Before, the on-time samples continued the late one's candidate and confirmed a
    clock jump back: the stream closed and restarted."""
    seq = [2 * k for k in range(40)]
    seq[20] += 7
    seq[21] -= 6
    g, acc = _guard_run(seq, confirm=4, max_step_ns=1000)
    assert acc == seq[:21] + seq[22:]
    assert (g.outliers, g.jumps_forward, g.jumps_back) == (1, 0, 0)


def test_unset_stamps_on_every_other_message_after_a_gap_confirm_nothing():
    """The second review's fourth case (older than both reviews): after a loss gap, a stamp 0
    before every sample of the stream. Equal stamps continue each other but move nothing on,
    so the zeros never confirm a candidate; the stream does, and every zero is an outlier.
    Before, the zeros came first, were followed as a jump back, and the stream was lost for
    good."""
    real = list(range(1000, 1010)) + list(range(1100, 1140))
    seq = real[:10]
    for v in real[10:]:
        seq += [0, v]
    g, acc = _guard_run(seq, confirm=4, max_step_ns=1000)
    assert g.flush() == []
    assert acc == real and g.outliers == seq.count(0) == 40
    assert (g.holes, g.jumps_forward, g.jumps_back) == (1, 0, 0)


def test_what_the_guard_holds_is_bounded():
    """Two candidates at most, each of at most 4 (confirm + 1) samples: a long run of one
    repeated stamp (which confirms nothing) and of stamps far apart hold no more."""
    g = StampGuard(tolerance_ns=10, confirm=4, width=1, max_step_ns=1000)
    g.push(np.arange(10), np.zeros((10, 1)))
    for k in range(500):
        g.push(np.array([-10**9 if k % 3 else 10**9 * (k + 1)]), np.zeros((1, 1)))
        assert g.holding <= 2 * 4 * (4 + 1)
    assert g.holding + g.outliers == 500


@pytest.mark.parametrize('received, lost', [(7, 6), (2, 6), (4, 8)])
def test_a_stream_that_loses_samples_every_few_is_followed(received, lost):
    """The third review's first case: a 640 Hz link that, after 1 s, keeps receiving
    ``received`` messages and losing ``lost`` (holes of 9.4-12.5 ms, beyond the 8.1 ms
    tolerance and within the 50 ms step). A branch keeps its candidate's moves, so the stream
    is followed across every hole: nothing is an outlier, and the samples still held when the
    test ends are fewer than a confirmation. Before (a branch's moves counted from 1 again),
    no branch got ``confirm`` moves inside one burst and nothing after the first hole came
    out."""
    g = imu_guard(640.0, 0.005, 0.05)
    p = 1_562_500
    k = np.arange(640 * 3)
    first, rest = k[:640], k[640:]
    rest = rest[(rest - 640) % (received + lost) < received]
    t = 1_700_000_000_000_000_000 + p * np.concatenate((first, rest))
    got = 0
    for a in range(0, t.size, 32):
        for tr, _, back in g.push(t[a:a + 32], np.zeros((t[a:a + 32].size, 3))):
            got += tr.size
            assert not back
    assert g.outliers == 0 and g.jumps_back == 0
    assert got + g.holding == t.size and g.holding <= g.confirm     # those not yet confirmed
    # lost samples, not a clock that moved: every step forward followed is a hole
    assert g.jumps_forward == 0 and g.holes >= 1


@pytest.mark.parametrize('step_s, hole', [(0.0125, True), (0.05, True), (0.0515, False),
                                          (0.2, False), (100.0, False)])
def test_a_step_forward_is_a_hole_up_to_max_gap_and_a_jump_beyond(step_s, hole):
    """640 Hz, then one step forward and the stream again: beyond the 8.1 ms tolerance and up
    to ``max_gap_s`` (50 ms, the longest hole the grid fills) it is samples lost in transport,
    counted in ``holes``; beyond it a clock jump, in ``jumps_forward``. Either way every sample
    is followed and none is an outlier."""
    g = imu_guard(640.0, 0.005, 0.05)
    p = 1_562_500
    a = 1_700_000_000_000_000_000 + p * np.arange(640)
    b = a[-1] + int(round(step_s * 1e9)) + p * np.arange(640)
    t = np.concatenate((a, b))
    got = sum(tr.size for tr, _, _ in g.push(t, np.zeros((t.size, 3))))
    assert got == t.size and g.outliers == 0 and g.jumps_back == 0
    assert (g.holes, g.jumps_forward) == ((1, 0) if hole else (0, 1))


@pytest.mark.parametrize('between, lost', [(3, 3), (7, 7), (8, 0)])
def test_a_few_samples_between_a_hole_and_a_long_one_are_outliers(between, lost):
    """Heavy loss (the live fault test's burst on a loaded machine): a 20 ms hole, ``between``
    samples, then a 100 ms hole (beyond ``max_gap_s``, so no branch) and the stream. The stream
    is followed as a jump; the samples between, unless they are ``confirm`` + 1 = 8 that
    continue each other, were never confirmed and are counted outliers (a glitch looks the
    same). Nothing else is lost."""
    g = imu_guard(640.0, 0.005, 0.05)
    p = 1_562_500
    a = 10**18 + p * np.arange(640)
    b = a[-1] + 20_000_000 + p * np.arange(between)
    c = b[-1] + 100_000_000 + p * np.arange(640)
    t = np.concatenate((a, b, c))
    got = sum(tr.size for tr, _, _ in g.push(t, np.zeros((t.size, 3))))
    assert (t.size - got, g.outliers, g.jumps_forward, g.jumps_back) == (lost, lost, 1, 0)


def test_without_branches_every_step_forward_is_a_jump():
    """``max_step_ns`` = ``tolerance_ns`` (the odometry rule): a step just beyond the
    tolerance is a clock jump, never a hole."""
    g, acc = _guard_run(list(range(0, 40)) + list(range(51, 90)), confirm=4)
    assert acc == list(range(0, 40)) + list(range(51, 90))
    assert (g.holes, g.jumps_forward, g.outliers) == (0, 1, 0)


def test_a_stale_first_sample_is_one_outlier():
    """The third review's second case: the first message stamped 3 s in the past (a latched
    sample), then the stream. Before anything is accepted nothing branches, so the stream's own
    candidate is confirmed and the stale stamp is one outlier (before: the stream branched off
    it and the 3 s between were filled with windows)."""
    seq = [-3000] + list(range(0, 40))
    g, acc = _guard_run(seq, confirm=4, max_step_ns=5000)
    assert acc == list(range(0, 40))
    assert (g.outliers, g.jumps_forward, g.jumps_back) == (1, 0, 0)


def test_max_step_below_the_tolerance_is_refused():
    with pytest.raises(InputError, match='max_step_ns=5'):
        StampGuard(tolerance_ns=10, confirm=2, width=1, max_step_ns=5)


@settings(max_examples=60, deadline=None)
@given(prefix=st.lists(st.integers(-10**6, 10**6), max_size=40),
       start=st.integers(-10**6, 10**6),
       steps=st.lists(st.integers(1, 10), min_size=8, max_size=30),
       cut=st.integers(1, 9))
def test_a_stream_that_continues_itself_is_followed_after_any_past(prefix, start, steps, cut):
    """Whatever came after a first stream (random stamps: outliers, jumps, repeats), a tail of
    samples each
    within the tolerance after the one before is followed: every tail sample from the
    ``confirm``-th on comes out (the first few may be taken as a candidate that a tail sample
    regular to the old stream then contradicts), in any chunking."""
    confirm = 3
    g = StampGuard(tolerance_ns=10, confirm=confirm, width=1)
    tail = (start + np.cumsum(steps)).tolist()
    lead = [-10**7, -10**7 + 5, -10**7 + 10, -10**7 + 15, -10**7 + 20]   # a stream to leave
    seq = np.array(lead + prefix + tail, np.int64)
    got = []
    for a in range(0, seq.size, cut):
        for tr, _, _ in g.push(seq[a:a + cut], np.zeros((seq[a:a + cut].size, 1))):
            got += tr.tolist()
    assert got[-(len(tail) - confirm):] == tail[confirm:]


def test_the_monitor_sees_again_after_loss_in_a_burst(clean):
    """640 Hz with, 3 s in, samples lost so that gaps of 20 ms (beyond the 8.1 ms tolerance)
    fall 3 samples apart, five times: the windows of the 4 s after the loss are all there and
    valid (closed form), as they were not when the first candidate blocked the guard, and no
    sample kept is counted an outlier stamp (the gaps are followed as holes, not clock
    jumps)."""
    t, acc, _, _ = clean
    k0 = 1920
    drop = np.concatenate([k0 + 16 * i + np.arange(3, 16) for i in range(5)])
    keep = np.setdiff1d(np.arange(t.size), drop)
    core, out = run(t[keep], acc[keep])
    tail0 = int(t[k0 + 80])
    after = [r for r in out.indices if r.t_start_ns >= tail0]
    assert len(after) >= n_windows(t.size - (k0 + 80)) - 1
    assert after and all(r.vertical.valid for r in after)
    c = core.counters()
    assert c['outlier_stamps'] == 0 and c['clock_jumps_forward'] == 0   # lost, not outliers
    assert 1 <= c['stream_holes'] <= 5                # five holes, followed one or more at once


def test_the_diagnostics_name_holes_not_clock_jumps(clean):
    """The loss of the test above, as the node's diagnostics report it: the IMU concern is
    WARN for holes of lost samples, and names no clock jump."""
    t, acc, _, _ = clean
    k0 = 1920
    drop = np.concatenate([k0 + 16 * i + np.arange(3, 16) for i in range(5)])
    keep = np.setdiff1d(np.arange(t.size), drop)
    core, _ = run(t[keep], acc[keep])
    core.note_receipt('imu', int(t[-1]), keep.size)      # the receiver saw them just now
    imu = next(r for r in core.diagnostics(int(t[-1])) if r.task == 'imu input')
    assert imu.level.name == 'WARN' and 'holes of lost samples followed' in imu.message
    assert 'clock jump' not in imu.message


def test_an_outlier_sorted_to_the_end_is_dropped(clean):
    # a replay that orders messages by stamp puts the +3e8 s sample last
    t, acc, _, ref = clean
    core, out = run(np.r_[t, t[-1] + BIG], np.r_[acc, acc[-1:]])
    c = core.counters()
    assert c['outlier_stamps'] == 1 and c['clock_jumps_forward'] == 0
    assert c['grid_restarts'] == 0 and wz(out) == wz(ref)


def test_imu_rule_from_the_rate():
    g = imu_guard(640.0, 0.005)
    assert g.confirm == 7                      # 10 ms at 640 Hz, rounded up
    assert g.tolerance_ns == round(5e6 + 2 * 1e9 / 640)

