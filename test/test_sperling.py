"""W_z of single records: the definition, Parseval, invariances and bad input."""
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from reference import b_vertical, weighted_rms_full_fft, wz_reference

from trc_monitor.base.errors import InputError
from trc_monitor.comfort.spectral import Weighting, weighted_rms
from trc_monitor.comfort.sperling import sperling_wz
from trc_monitor.comfort.standards import iso2631_aw
from trc_monitor.comfort.weighting import iso_weighting

FS = 640.0


def sine(amp, f, seconds=5.0, fs=FS, phase=0.0):
    t = np.arange(int(round(seconds * fs))) / fs
    return amp * np.sin(2 * np.pi * f * t + phase)


@pytest.mark.parametrize('f', [0.6, 1.0, 2.0, 4.0, 6.4, 10.0, 16.0, 24.0, 30.0])
def test_sine_weighted_rms_is_amplitude_over_root2_times_b(f):
    # whole periods in the 5 s window: Parseval makes the result exact
    amp = 0.3
    got = weighted_rms(sine(amp, f), FS, detrend_kind='constant')
    assert got == pytest.approx(amp / np.sqrt(2) * b_vertical(f), rel=1e-9)
    assert sperling_wz(sine(amp, f), FS, detrend='constant') == pytest.approx(
        4.42 * (amp / np.sqrt(2) * b_vertical(f)) ** 0.3, rel=1e-9)


def test_outside_the_band_counts_nothing():
    x = sine(1.0, 0.2, seconds=10.0) + sine(1.0, 45.0, seconds=10.0)
    assert weighted_rms(x, FS, detrend_kind='constant') == pytest.approx(0.0, abs=1e-9)


def test_parseval_against_time_domain_reference():
    rng = np.random.default_rng(3)
    x = rng.standard_normal(3200) * 0.1 + 9.81 + np.linspace(0, 0.05, 3200)
    ref = weighted_rms_full_fft(x, FS, b_vertical)
    assert weighted_rms(x, FS) == pytest.approx(ref, rel=1e-10)
    assert sperling_wz(x, FS) == pytest.approx(wz_reference(x, FS), rel=1e-10)


def test_gravity_offset_and_linear_drift_do_not_change_wz():
    rng = np.random.default_rng(4)
    x = rng.standard_normal(3200) * 0.05
    ramp = np.linspace(-0.02, 0.02, x.size)
    base = sperling_wz(x, FS)
    assert sperling_wz(x + 9.80665, FS) == pytest.approx(base, rel=1e-9)
    assert sperling_wz(x + 9.80665 + ramp, FS) == pytest.approx(
        sperling_wz(x, FS, detrend='linear'), rel=1e-9)
    # without the linear detrend the drift leaks into the low bins and raises W_z
    assert sperling_wz(x + ramp, FS, detrend='constant') > base * 1.001


@given(k=st.floats(0.01, 100.0), seed=st.integers(0, 2 ** 16))
def test_wz_scales_as_amplitude_to_the_0_3(k, seed):
    x = np.random.default_rng(seed).standard_normal(1600)
    assert sperling_wz(k * x, FS) == pytest.approx(k ** 0.3 * sperling_wz(x, FS), rel=1e-9)


def test_rectangular_window_leakage_is_small_for_non_integer_periods():
    # No taper: whole periods are exact (above). A non-integer number of periods leaks into the
    # neighbouring bins, where B(f) differs; averaged over phase the mean square stays within
    # 1.5 % of A^2 B^2 / 2 above 1 Hz (0.45 % in W_z) and within 4 % at 0.75 Hz.
    rng = np.random.default_rng(5)
    for f, tol in ((0.75, 0.04), (1.13, 0.015), (3.71, 0.015), (7.9, 0.015), (13.3, 0.015),
                   (27.7, 0.015)):
        ms = [weighted_rms(sine(0.2, f, phase=p), FS, detrend_kind='constant') ** 2
              for p in rng.uniform(0, 2 * np.pi, 200)]
        expect = (0.2 / np.sqrt(2) * b_vertical(f)) ** 2
        assert np.mean(ms) == pytest.approx(expect, rel=tol), f


@pytest.mark.parametrize('fs', [60.0, 100.0, 200.0, 640.0, 1000.0])
def test_any_rate_from_60_hz(fs):
    f = 5.0
    x = sine(0.1, f, fs=fs)
    assert sperling_wz(x, fs, detrend='constant') == pytest.approx(
        4.42 * (0.1 / np.sqrt(2) * b_vertical(f)) ** 0.3, rel=1e-9)


def test_iso_aw_of_a_sine():
    for curve, f in (('Wk', 5.0), ('Wd', 1.0), ('Wb', 8.0)):
        got = iso2631_aw(sine(0.5, f), FS, curve=curve, detrend='constant')
        assert got == pytest.approx(0.5 / np.sqrt(2) * float(iso_weighting(f, curve=curve)),
                                    rel=1e-9)


def test_flat_weighting_is_plain_rms():
    x = sine(2.0, 3.0)
    got = weighted_rms(x, FS, weighting=Weighting(kind='flat'), detrend_kind='constant')
    assert got == pytest.approx(2.0 / np.sqrt(2), rel=1e-12)


@pytest.mark.parametrize('kwargs,match', [
    ({'fs': 59.9}, 'fs=59.9'),
    ({'fs': -1.0}, 'fs=-1.0'),
    ({'fs': float('nan')}, 'fs=nan'),
    ({'direction': 'down'}, "direction='down'"),
    ({'detrend': 'cubic'}, "detrend='cubic'"),
])
def test_bad_arguments_name_the_value(kwargs, match):
    args = {'fs': FS} | kwargs
    fs = args.pop('fs')
    with pytest.raises(InputError, match=match):
        sperling_wz(sine(0.1, 2.0), fs, **args)


def test_nan_and_short_records_are_refused():
    x = sine(0.1, 2.0)
    x[7] = np.nan
    with pytest.raises(InputError, match=r'x\[7\]=nan'):
        sperling_wz(x, FS)
    with pytest.raises(InputError, match='need >= 1280 samples'):
        sperling_wz(np.zeros(1000), FS)
