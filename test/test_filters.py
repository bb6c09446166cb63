"""Time-domain weighting filters against their analog definitions, tables and a slow reference."""
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from reference import analog_tf, b_vertical
from scipy import signal
from test_weighting import NOMINAL_HZ, WD_X1000, WK_X1000

from trc_monitor.base.errors import InputError
from trc_monitor.comfort.filters import CURVES, WeightingFilter, weight, weighting_sos


def digital_magnitude(curve, fs, f):
    _, h = signal.sosfreqz(weighting_sos(curve, fs), worN=np.asarray(f, float), fs=fs)
    return np.abs(h)


def analog_magnitude(curve, f):
    num, den = analog_tf(curve)
    _, h = signal.freqs(num, den, worN=2 * np.pi * np.asarray(f, float))
    return np.abs(h)


@pytest.mark.parametrize('curve,table', [('Wk', WK_X1000), ('Wd', WD_X1000)])
@pytest.mark.parametrize('fs', [60.0, 640.0])
def test_digital_response_matches_iso2631_table(curve, table, fs):
    # ISO 2631-1 Table 3 (3 significant figures, 0.5 %) at the nominal frequencies up to 80 Hz
    # and 0.8 x Nyquist: the digital filter adds at most 0.4 dB there (docs/comfort-core.md)
    f = np.array(NOMINAL_HZ)
    keep = f <= min(80.0, 0.4 * fs)
    got = digital_magnitude(curve, fs, f[keep]) * 1000.0
    tol = 0.02 if fs >= 320 else 0.035
    np.testing.assert_allclose(got, np.array(table)[keep], rtol=tol)


@pytest.mark.parametrize('curve', CURVES)
@pytest.mark.parametrize('fs,top_hz,max_db', [(640.0, 100.0, 0.15), (1000.0, 100.0, 0.15),
                                             (320.0, 100.0, 0.2), (200.0, 99.0, 1.0),
                                             (100.0, 49.5, 0.8), (60.0, 29.7, 0.8)])
def test_digital_response_within_tolerance_up_to_the_band_edge(curve, fs, top_hz, max_db):
    # against the analog definition built independently (numpy polynomials, scipy freqs), up
    # to the band edge f2 = 100 Hz or Nyquist, whichever is lower
    f = np.geomspace(0.1, top_hz, 400)
    err_db = 20 * np.log10(digital_magnitude(curve, fs, f) / analog_magnitude(curve, f))
    assert np.max(np.abs(err_db)) < max_db


def test_sperling_filter_realises_b_of_f():
    f = np.linspace(0.5, 30.0, 60)
    np.testing.assert_allclose(analog_magnitude('sperling_vertical', f), b_vertical(f),
                               rtol=1e-4)  # sqrt(1.911) vs 1.3824: 4 digits
    np.testing.assert_allclose(digital_magnitude('sperling_lateral', 640.0, f),
                               1.25 * b_vertical(f), rtol=0.01)


@pytest.mark.parametrize('curve', CURVES)
def test_gravity_gives_nothing(curve):
    x = np.full(6400, 9.80665)
    assert np.max(np.abs(weight(x, 640.0, curve=curve))) < 1e-9


def steady_block_rms(curve, f, amp, phase, fs, t):
    """RMS of the analog steady-state response |H| A sin(w t + phase + arg H) over ``t``."""
    num, den = analog_tf(curve)
    _, h = signal.freqs(num, den, worN=[2 * np.pi * f])
    y = np.abs(h[0]) * amp * np.sin(2 * np.pi * f * t + phase + np.angle(h[0]))
    return float(np.sqrt(np.mean(y * y)))


@pytest.mark.parametrize('curve', ['Wb', 'Wd', 'Wk', 'sperling_vertical'])
@pytest.mark.parametrize('f', [0.6, 1.0, 1.1, 1.9, 4.0, 9.5, 16.3, 25.0])
def test_steady_sine_at_and_between_bins_any_phase(curve, f):
    fs, amp = 200.0, 0.7
    rng = np.random.default_rng(int(f * 10))
    t = np.arange(int(40 * fs)) / fs
    n = int(5 * fs)
    for phase in rng.uniform(0, 2 * np.pi, 3):
        y = weight(amp * np.sin(2 * np.pi * f * t + phase), fs, curve=curve)
        for b in range(3, 8):                   # blocks after the start transient
            sl = slice(b * n, (b + 1) * n)
            got = np.sqrt(np.mean(y[sl] ** 2))
            assert got == pytest.approx(steady_block_rms(curve, f, amp, phase, fs, t[sl]),
                                        rel=0.01)


def tone_burst(f, cycles, fs, lead_s=1.0, tail_s=3.0):
    t = np.arange(int(round((lead_s + cycles / f + tail_s) * fs))) / fs
    on = (t >= lead_s) & (t < lead_s + cycles / f)
    return t, np.where(on, np.sin(2 * np.pi * f * (t - lead_s)), 0.0)


@pytest.mark.parametrize('curve', CURVES[:5])
@pytest.mark.parametrize('fs,f,cycles', [(640.0, 1.0, 1), (640.0, 4.0, 4), (640.0, 16.0, 16),
                                         (60.0, 2.0, 4)])
def test_tone_burst_against_lsim_of_the_analog_system(curve, fs, f, cycles):
    # the slow reference: scipy.signal.lsim of the analog transfer function on a grid 4x finer
    up = 4
    t_fine, x_fine = tone_burst(f, cycles, fs * up)
    _, y_ref, _ = signal.lsim(analog_tf(curve), x_fine, t_fine)
    y_ref = y_ref[::up]
    _, x = tone_burst(f, cycles, fs)
    y = weight(x, fs, curve=curve, initial='rest')
    rms = lambda v: np.sqrt(np.mean(v * v))  # noqa: E731
    assert rms(y) == pytest.approx(rms(y_ref), rel=0.02)
    assert np.sum(y ** 4) ** 0.25 == pytest.approx(np.sum(y_ref ** 4) ** 0.25, rel=0.02)
    if fs >= 640:
        assert np.max(np.abs(y)) == pytest.approx(np.max(np.abs(y_ref)), rel=0.02)


@given(st.lists(st.integers(1, 700), min_size=1, max_size=30),
       st.sampled_from(CURVES), st.sampled_from(['steady', 'rest']))
def test_stream_equals_batch_under_any_chunking(sizes, curve, initial):
    rng = np.random.default_rng(len(sizes))
    x = 9.81 + rng.normal(0.0, 0.3, sum(sizes))
    whole = weight(x, 100.0, curve=curve, initial=initial)
    filt = WeightingFilter(curve, 100.0, initial=initial)
    parts, at = [], 0
    for s in sizes:
        parts.append(filt.push(x[at:at + s]))
        at += s
    np.testing.assert_allclose(np.concatenate(parts), whole, rtol=0, atol=1e-9)


def test_axis_and_rows_are_independent():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(3, 2000))
    both = weight(x.T, 100.0, axis=0, curve='Wd').T
    for i in range(3):
        np.testing.assert_allclose(both[i], weight(x[i], 100.0, curve='Wd'), atol=1e-12)


def test_bad_inputs_name_the_value():
    with pytest.raises(InputError, match='fs=50'):
        weight(np.zeros(100), 50.0)
    with pytest.raises(InputError, match="curve='Wz'"):
        weighting_sos('Wz', 100.0)
    with pytest.raises(InputError, match=r'x\[7\]=nan'):
        weight(np.r_[np.zeros(7), np.nan], 100.0)
    with pytest.raises(InputError, match="initial='warm'"):
        WeightingFilter('Wb', 100.0, initial='warm')
    with pytest.raises(InputError, match='1-D'):
        WeightingFilter('Wb', 100.0).push(np.zeros((2, 2)))
