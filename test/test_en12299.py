"""EN 12299 from time-filtered accelerations: C_c blocks, N_MV, N_VD, N_VA, the block stream."""
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from test_filters import steady_block_rms

from trc_monitor.base.errors import InputError
from trc_monitor.comfort.en12299 import (
    En12299Stream,
    comfort_cc,
    nmv_series,
    seated_comfort_nva,
    standing_comfort_nvd,
)
from trc_monitor.comfort.iso2631 import evaluate
from trc_monitor.comfort.record_indices import record_indices
from trc_monitor.comfort.sperling_time import sperling_wz_time
from trc_monitor.comfort.weighting import iso_weighting


@pytest.mark.parametrize('direction,curve,f', [('vertical', 'Wb', 0.6), ('vertical', 'Wb', 1.9),
                                               ('lateral', 'Wd', 0.6), ('lateral', 'Wd', 1.1),
                                               ('lateral', 'Wd', 9.5)])
def test_cc_of_the_sines_the_fft_got_wrong(direction, curve, f):
    # issue 16: sine phase at 0.6 Hz read -4.8 % / -5.7 %, 1.9 Hz +4.4 % (up to 7.7 %),
    # 1.1 Hz -2.3 %, 9.5 Hz +3.3 %. By the definition C_c is the 5 s RMS of the filtered signal.
    fs, amp = 640.0, 0.5
    t = np.arange(int(60 * fs)) / fs
    for phase in (0.0, 1.0, 2.5):
        cc = comfort_cc(9.81 + amp * np.sin(2 * np.pi * f * t + phase), fs, direction=direction)
        n = int(5 * fs)
        for b in range(2, cc.size):
            want = steady_block_rms(curve, f, amp, phase, fs, t[b * n:(b + 1) * n])
            assert cc[b] == pytest.approx(want, rel=0.01)
        if abs(f * 5 - round(f * 5)) < 1e-9:       # whole periods: exactly |H| A / sqrt 2
            want = iso_weighting(f, curve=curve) * amp / np.sqrt(2)
            np.testing.assert_allclose(cc[2:], want, rtol=0.01)


def test_cc_drops_only_the_incomplete_last_block():
    x = np.random.default_rng(0).normal(size=int(12.3 * 100))
    assert comfort_cc(x, 100.0).shape == (2,)
    with pytest.raises(InputError, match='block_s=5.003'):
        comfort_cc(x, 100.0, block_s=5.003)


def test_nmv_series_with_known_percentiles():
    # 60 values k * 0.01, k = 0..59, shuffled: P95 (linear) = 0.95 * 59 * 0.01 = 0.5605
    rng = np.random.default_rng(4)
    ramp = np.arange(60) * 0.01
    x = np.concatenate([rng.permutation(ramp), np.full(60, 0.1)])
    y = np.concatenate([np.full(60, 0.2), rng.permutation(2 * ramp)])
    z = np.concatenate([np.full(60, 0.3), np.full(60, 0.0)])
    got = nmv_series(np.r_[x, 0.0], np.r_[y, 0.0], np.r_[z, 0.0])  # 121 blocks: 2 periods
    assert got.shape == (2,)
    assert got[0] == pytest.approx(6 * np.sqrt(0.5605 ** 2 + 0.2 ** 2 + 0.3 ** 2), rel=1e-12)
    assert got[1] == pytest.approx(6 * np.sqrt(0.1 ** 2 + 1.121 ** 2), rel=1e-12)


def test_nvd_and_nva_of_known_percentiles():
    ramp = np.arange(101) * 0.001          # P50 = 0.05, P95 = 0.095
    got = standing_comfort_nvd(ramp, 2 * ramp, np.full(101, 0.3))
    want = 3 * np.sqrt(16 * 0.05 ** 2 + 4 * 0.1 ** 2 + 0.3 ** 2) + 5 * 0.19
    assert got == pytest.approx(want, rel=1e-12)
    got = seated_comfort_nva(ramp, np.full(101, 0.1), np.full(101, 0.2), 3 * ramp)
    assert got == pytest.approx(4 * 0.095 + 2 * np.sqrt(0.1 ** 2 + 0.2 ** 2) + 4 * 0.285)


@given(st.lists(st.integers(1, 900), min_size=1, max_size=20))
def test_block_stream_equals_batch_under_any_chunking(sizes):
    fs = 60.0
    rng = np.random.default_rng(len(sizes))
    total = sum(sizes) + 6 * 300
    xyz = rng.normal(0.0, 0.2, (3, total)) + np.array([[0.0], [0.0], [9.81]])
    s = En12299Stream(fs, blocks_per_period=2)
    t0 = 1_700_000_000_123_456_789
    blocks, at = [], 0
    for n in [*sizes, 6 * 300]:
        blocks += s.push(t0 + int(round(at * 1e9 / fs)), *xyz[:, at:at + n])
        at += n
    for i, d in enumerate(('longitudinal', 'lateral', 'vertical')):
        want = comfort_cc(xyz[i], fs, direction=d)
        got = [getattr(b, f'cc_{"xyz"[i]}_mps2') for b in blocks]
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    assert blocks[0].t_start_ns == t0 and blocks[0].t_end_ns == t0 + 5_000_000_000
    assert [b.nmv is not None for b in blocks[:4]] == [False, True, False, True]
    cc = np.array([[b.cc_x_mps2, b.cc_y_mps2, b.cc_z_mps2] for b in blocks])
    assert blocks[1].nmv == pytest.approx(float(nmv_series(*cc.T, blocks_per_period=2)[0]))
    # N_VD of a 2-block period by hand: P50 the mean, P95 = 0.05 min + 0.95 max (linear)
    p50 = cc[:2].mean(axis=0)
    p95y = 0.05 * cc[:2, 1].min() + 0.95 * cc[:2, 1].max()
    want = 3 * np.sqrt(16 * p50[0] ** 2 + 4 * p50[1] ** 2 + p50[2] ** 2) + 5 * p95y
    assert blocks[1].nvd == pytest.approx(want, rel=1e-12) and blocks[0].nvd is None


def test_stream_refuses_a_gap_until_reset():
    s = En12299Stream(100.0)
    s.push(0, np.zeros(100), np.zeros(100), np.zeros(100))
    with pytest.raises(InputError, match='t_ns=2000000000'):
        s.push(2_000_000_000, np.zeros(10), np.zeros(10), np.zeros(10))
    s.reset()
    assert s.push(2_000_000_000, np.zeros(10), np.zeros(10), np.zeros(10)) == []


def test_bad_inputs_name_the_value():
    with pytest.raises(InputError, match="direction='up'"):
        comfort_cc(np.zeros(1000), 100.0, direction='up')
    with pytest.raises(InputError, match='cc_y_mps2'):
        standing_comfort_nvd([0.1], [], [0.1])
    with pytest.raises(InputError, match='negative'):
        seated_comfort_nva([0.1], [0.1], [-0.1], [0.1])
    with pytest.raises(InputError, match='one length'):
        nmv_series([0.1, 0.2], [0.1], [0.1])


@pytest.mark.parametrize('direction,running', [('vertical', 'linear'), ('lateral', 'linear'),
                                               ('vertical', 'exponential')])
def test_record_indices_equal_the_separate_functions(direction, running):
    # 250.3 s at 640 Hz: several internal pieces, a partial last block
    fs = 640.0
    rng = np.random.default_rng(7)
    x = 9.81 + rng.normal(0.0, 0.1, int(250.3 * fs))
    x[int(100 * fs):int(101 * fs)] *= 8.0                     # a shock for MTVV
    got = record_indices(x, fs, direction=direction, running=running)
    np.testing.assert_allclose(got.cc_mps2, comfort_cc(x, fs, direction=direction), rtol=1e-9)
    np.testing.assert_allclose(got.wz_time, sperling_wz_time(x, fs, direction=direction,
                                                             window_s=5.0), rtol=1e-9)
    want = evaluate(x, fs, curve='Wk' if direction == 'vertical' else 'Wd', running=running)
    for name in ('aw_mps2', 'peak_mps2', 'mtvv_mps2', 'vdv_mps175', 'crest_factor'):
        assert getattr(got.iso, name) == pytest.approx(getattr(want, name), rel=1e-9), name
    assert got.iso.reasons == want.reasons
