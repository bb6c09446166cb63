"""Sperling W_z: time-filtered, the classical per-component form, the interval total, FFT bias."""
import numpy as np
import pytest
from reference import b_vertical

from trc_monitor.base.errors import InputError
from trc_monitor.comfort.sperling import sperling_wz
from trc_monitor.comfort.sperling_time import sperling_wz_time, wz_components, wz_interval_total


def eq7_sine(amp, f, scale=1.0):
    """Eq. 7 of one steady sine: 4.42 (B(f) A / sqrt 2)^0.3."""
    return 4.42 * (scale * b_vertical(f) * amp / np.sqrt(2)) ** 0.3


@pytest.mark.parametrize('f', [0.7, 1.0, 1.9, 4.3, 9.5, 20.0])
@pytest.mark.parametrize('direction,scale', [('vertical', 1.0), ('lateral', 1.25)])
def test_time_filtered_wz_of_a_steady_sine_at_any_phase(f, direction, scale):
    fs = 200.0
    t = np.arange(int(45 * fs)) / fs
    for phase in (0.0, 0.9, 2.2):
        x = 9.81 + 0.6 * np.sin(2 * np.pi * f * t + phase)
        wz = sperling_wz_time(x, fs, direction=direction, window_s=5.0)
        # after the first 10 s, whole blocks of a settled sine; W_z^(1/0.3) is a mean square,
        # and a 5 s block holds whole periods only when 5 f is whole: allow 1 % in W_z
        np.testing.assert_allclose(wz[2:], eq7_sine(0.6, f, scale), rtol=0.01)


def test_fft_bias_of_a_slow_sine_in_a_short_window():
    # documented bias: a 0.5 Hz sine in a 5 s window reads about -10 % by the FFT (the linear
    # detrend takes out part of 2.5 periods); the time filter over settled blocks does not
    fs = 200.0
    t = np.arange(int(5 * fs)) / fs
    want = eq7_sine(1.0, 0.5)
    biases = [sperling_wz(np.sin(2 * np.pi * 0.5 * t + p), fs) / want - 1
              for p in np.linspace(0, np.pi, 7)]
    assert -0.12 < np.mean(biases) < -0.05
    t_long = np.arange(int(40 * fs)) / fs
    wz = sperling_wz_time(np.sin(2 * np.pi * 0.5 * t_long), fs, window_s=5.0)
    np.testing.assert_allclose(wz[2:], want, rtol=0.01)


def test_components_form_equals_eq7_for_one_sine_on_a_bin():
    fs = 100.0
    t = np.arange(int(10 * fs)) / fs
    x = 0.5 * np.sin(2 * np.pi * 3.0 * t + 0.4)
    assert wz_components(x, fs, detrend='constant') == pytest.approx(eq7_sine(0.5, 3.0),
                                                                    rel=1e-9)


def test_components_form_of_two_sines_is_the_tenth_power_sum():
    fs = 100.0
    t = np.arange(int(10 * fs)) / fs
    x = 0.5 * np.sin(2 * np.pi * 2.0 * t) + 0.3 * np.sin(2 * np.pi * 7.0 * t + 1.0)
    w1, w2 = eq7_sine(0.5, 2.0), eq7_sine(0.3, 7.0)
    assert wz_components(x, fs, detrend='constant') == pytest.approx(
        (w1 ** 10 + w2 ** 10) ** 0.1, rel=1e-9)
    # and below eq. 7 of the sum (RMS form), since sum p^3 <= (sum p)^3
    assert wz_components(x, fs, detrend='constant') < sperling_wz(x, fs, detrend='constant')


def test_interval_total_is_a_tenth_power_sum():
    assert wz_interval_total([2.0]) == pytest.approx(2.0)
    assert wz_interval_total(np.full(32, 2.0)) == pytest.approx(2.0 * 32 ** 0.1)
    with pytest.raises(InputError, match='negative'):
        wz_interval_total([1.0, -1.0])
    with pytest.raises(InputError, match='non-empty'):
        wz_interval_total([])


def test_bad_inputs_name_the_value():
    with pytest.raises(InputError, match='fs=30'):
        sperling_wz_time(np.zeros(300), 30.0)
    with pytest.raises(InputError, match='window_s=1'):
        sperling_wz_time(np.zeros(3000), 100.0, window_s=1.0)
    with pytest.raises(InputError, match="direction='up'"):
        wz_components(np.zeros(300), 100.0, direction='up')
