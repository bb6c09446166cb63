"""Weightings against their published definitions and tables."""
import numpy as np
import pytest
from reference import b_vertical
from scipy import signal

from trc_monitor.base.errors import InputError
from trc_monitor.comfort.sperling import classical_wz_sine, wz_from_rms
from trc_monitor.comfort.weighting import iso_weighting, sperling_b

# ISO 2631-1:1997 Table 3, weighting factors x 1000 at the nominal one-third-octave frequencies.
# (Wd at 10 Hz is 202; a public transcription that reads 212 breaks the 1/f slope of the row.)
NOMINAL_HZ = [0.1, 0.125, 0.16, 0.2, 0.25, 0.315, 0.4, 0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5,
              3.15, 4, 5, 6.3, 8, 10, 12.5, 16, 20, 25, 31.5, 40, 50, 63, 80]
WK_X1000 = [31.2, 48.6, 79.0, 121, 182, 263, 352, 418, 459, 477, 482, 484, 494, 531, 631, 804,
            967, 1039, 1054, 1036, 988, 902, 768, 636, 513, 405, 314, 246, 186, 132]
WD_X1000 = [62.4, 97.3, 158, 243, 365, 530, 713, 853, 944, 992, 1011, 1008, 968, 890, 776, 642,
            512, 409, 323, 253, 202, 161, 125, 100, 80.0, 63.2, 49.4, 38.8, 29.5, 21.1]


@pytest.mark.parametrize('curve,table', [('Wk', WK_X1000), ('Wd', WD_X1000)])
def test_iso_weighting_matches_iso2631_table(curve, table):
    got = iso_weighting(NOMINAL_HZ, curve=curve) * 1000.0
    # three significant figures in the table: 0.5 % covers the rounding
    np.testing.assert_allclose(got, table, rtol=5e-3)


def test_wb_equals_an_independent_polynomial_realisation():
    # Wb built as one rational transfer function with numpy polynomials and evaluated by
    # scipy.signal.freqs: an independent path to the ISO 2631-1 definition.
    w = lambda f: 2 * np.pi * f  # noqa: E731
    q1 = 1 / np.sqrt(2)
    num = np.polymul([1, 0, 0], [w(100) ** 2])
    den = np.polymul([1, w(0.4) / q1, w(0.4) ** 2], [1, w(100) / q1, w(100) ** 2])
    num = np.polymul(num, [1 / w(16), 1])
    den = np.polymul(den, [1 / w(16) ** 2, 1 / (0.55 * w(16)), 1])
    num = np.polymul(num, [1, w(2.5) / 0.9, w(2.5) ** 2])
    den = np.polymul(den, [1, w(4) / 0.95, w(4) ** 2])
    f = np.logspace(-1, 2, 40)
    _, h = signal.freqs(1.024 * num, den, worN=2 * np.pi * f)
    np.testing.assert_allclose(iso_weighting(f, curve='Wb'), np.abs(h), rtol=1e-9)


def test_sperling_b_against_written_out_form_and_lateral_factor():
    f = np.linspace(0.0, 40.0, 401)
    np.testing.assert_allclose(sperling_b(f), b_vertical(f), rtol=1e-12)
    np.testing.assert_allclose(sperling_b(f, direction='lateral'), 1.25 * b_vertical(f))
    assert sperling_b(0.0) == 0.0


@pytest.mark.parametrize('direction', ['vertical', 'lateral'])
def test_rms_form_agrees_with_classical_sperling_for_one_sine(direction):
    # Between 1 and 15 Hz the two definitions agree within a few percent for one sine
    # (reference facts); 4.42 = (100 sqrt 2)^0.3 makes the RMS form a peak in cm/s^2.
    amp = 0.4
    for f in np.linspace(1.0, 15.0, 29):
        rms_form = wz_from_rms(amp / np.sqrt(2) * sperling_b(f, direction=direction))
        classic = classical_wz_sine(100 * amp, f, direction=direction)
        assert rms_form == pytest.approx(classic, rel=0.04), f


def test_coefficient_is_sperling_peak_conversion():
    assert 4.42 == pytest.approx((100 * np.sqrt(2)) ** 0.3, abs=3e-3)


def test_bad_curve_names_the_value():
    with pytest.raises(InputError, match="curve='Wz'"):
        iso_weighting([1.0], curve='Wz')
    with pytest.raises(InputError, match="direction='up'"):
        sperling_b([1.0], direction='up')
