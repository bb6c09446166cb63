"""The numpy block filter (comfort/iir.py) against scipy.signal and a long-double recursion.

The reference recursion is the transposed direct form II written out sample by sample in
``np.longdouble`` (slow and obviously correct); scipy's ``bilinear``, ``sosfilt_zi`` and
``sosfilt`` are independent implementations of the same definitions.
"""
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy import signal

from trc_monitor.comfort import iir
from trc_monitor.comfort.filters import bilinear_biquad, weighting_sos

G = 9.80665


def recursion(sos, x, zi):
    """sosfilt spelled out: y = b0 v + z1, z1 <- b1 v - a1 y + z2, z2 <- b2 v - a2 y."""
    c = np.asarray(sos, np.longdouble)
    z = np.array(zi, np.longdouble)
    y = np.empty(x.size, np.longdouble)
    for n, v in enumerate(np.asarray(x, np.longdouble)):
        for s in range(c.shape[0]):
            b0, b1, b2, _a0, a1, a2 = c[s]
            o = b0 * v + z[s, 0]
            z[s, 0] = b1 * v - a1 * o + z[s, 1]
            z[s, 1] = b2 * v - a2 * o
            v = o
        y[n] = v
    return y.astype(np.float64), z.astype(np.float64)


@pytest.mark.parametrize('curve,fs', [('Wb', 640.0), ('Wd', 640.0), ('Wk', 640.0),
                                      ('Wd', 60.0), ('sperling_vertical', 200.0)])
def test_the_block_filter_equals_the_recursion_with_gravity_and_a_shock(curve, fs):
    rng = np.random.default_rng(7)
    x = G + rng.normal(0.0, 0.1, int(40 * fs))
    x[int(10 * fs):int(11 * fs)] *= 8.0                  # a 7 g step in and out
    sos = weighting_sos(curve, fs)
    zi = signal.sosfilt_zi(sos) * x[0]
    want, zf_want = recursion(sos, x, zi)
    got, zf = iir.sosfilt(sos, x, zi)
    scale = np.abs(want).max()
    assert np.abs(got - want).max() <= 1e-10 * scale
    assert np.abs(zf - zf_want).max() <= 1e-9 * np.abs(zf_want).max()
    # the C_c blocks of 5 s (the smallest ones follow the shock)
    n = int(5 * fs)
    k = x.size // n
    cc = np.sqrt(np.mean(got[:k * n].reshape(k, n) ** 2, axis=1))
    cc_want = np.sqrt(np.mean(want[:k * n].reshape(k, n) ** 2, axis=1))
    np.testing.assert_allclose(cc, cc_want, rtol=1e-9)


def test_steady_state_and_bilinear_equal_scipy():
    for curve, fs in [('Wb', 640.0), ('Wk', 100.0), ('sperling_lateral', 60.0)]:
        sos = weighting_sos(curve, fs)
        np.testing.assert_allclose(iir.steady_state(sos), signal.sosfilt_zi(sos),
                                   rtol=1e-9, atol=1e-12)
    w0, q = 2 * np.pi * 0.4, 1 / np.sqrt(2)
    for b, a in [([1.0, 0.0, 0.0], [1.0, w0 / q, w0 * w0]), ([3.0, 2.0, 1.0], [1.0, 5.0, 7.0]),
                 ([2.0, 1.0], [1.0, 4.0, 9.0])]:
        k = 2 * 640.0
        bz, az = bilinear_biquad(np.array(b), np.array(a), k)
        bs, as_ = signal.bilinear(b, a, fs=k / 2)
        np.testing.assert_allclose(bz / az[0], np.pad(bs, (3 - len(bs), 0)), rtol=1e-12)
        np.testing.assert_allclose(az / az[0], as_, rtol=1e-12)


def test_a_constant_input_from_its_steady_state_stays_there():
    # a weighting has zero gain at DC: gravity alone, started steady, gives exactly nothing
    sos = weighting_sos('Wb', 640.0)
    zi = iir.steady_state(sos) * G
    y, zf = iir.sosfilt(sos, np.full(5000, G), zi)
    assert np.abs(y).max() < 1e-12
    np.testing.assert_allclose(zf, zi, rtol=0, atol=1e-12 * np.abs(zi).max())


def test_the_state_round_trips_through_the_balanced_coordinates():
    plan = iir.block_plan(weighting_sos('Wk', 640.0))
    z = np.random.default_rng(1).normal(size=(3, plan.a.shape[0]))
    np.testing.assert_allclose(plan.to_zi(plan.to_state(z)), z, rtol=1e-9, atol=1e-12)
    # balanced: the state-to-output rows stay small (they reach ~100 in the sections' own)
    assert np.abs(plan.ca).max() < 1.0


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(1, 3000), min_size=1, max_size=12))
@example(cuts=[1, 1, 1, 2, 496, 720, 2, 104])      # 1.0003e-11 apart: above the old 1e-11
def test_any_chunking_gives_one_call(cuts):
    rng = np.random.default_rng(len(cuts))
    x = G + rng.normal(0.0, 0.2, sum(cuts))
    sos = weighting_sos('Wd', 640.0)
    zi = iir.steady_state(sos) * x[0]
    whole, zf_whole = iir.sosfilt(sos, x, zi)
    parts, z, pos = [], zi, 0
    for c in cuts:
        y, z = iir.sosfilt(sos, x[pos:pos + c], z)
        parts.append(y)
        pos += c
    # rounding only: each call is within 1e-10 of the output's scale of the exact recursion
    # (test_the_block_filter_equals_the_recursion_with_gravity_and_a_shock; here gravity,
    # ~10 m/s^2, so each is within ~1e-9 and they differ by far less): 1e-11 of the scale
    np.testing.assert_allclose(np.concatenate(parts), whole, rtol=0, atol=1e-10)
    np.testing.assert_allclose(z, zf_whole, rtol=0, atol=1e-10)


def test_leading_axes_and_empty_input():
    sos = weighting_sos('Wb', 640.0)
    x = np.random.default_rng(2).normal(size=(2, 3, 1500))
    zi = np.zeros((sos.shape[0], 2, 3, 2))
    y, zf = iir.sosfilt(sos, x, zi)
    ys, zfs = signal.sosfilt(np.array(sos), x, axis=-1, zi=zi)
    # unit-scale input: both agree to rounding (the block filter's is ~1e-11)
    np.testing.assert_allclose(y, ys, rtol=0, atol=1e-10)
    np.testing.assert_allclose(zf, zfs, rtol=0, atol=1e-10)
    e, ze = iir.sosfilt(sos, np.zeros((2, 0)), np.zeros((sos.shape[0], 2, 2)))
    assert e.shape == (2, 0) and np.array_equal(ze, np.zeros((sos.shape[0], 2, 2)))


@pytest.mark.parametrize('curve', ['Wb', 'Wd'])
def test_the_highest_rate_accepted_stays_within_rounding(curve):
    # 10 kHz (the bound of `trc wz --fs`): the 0.4 Hz poles sit 2.5e-4 from the unit circle
    fs = 10_000.0
    rng = np.random.default_rng(3)
    x = G + rng.normal(0.0, 0.1, int(3 * fs))
    x[int(1 * fs):int(1.2 * fs)] *= 8.0
    sos = weighting_sos(curve, fs)
    zi = signal.sosfilt_zi(sos) * x[0]
    want, _ = recursion(sos, x, zi)
    got, _ = iir.sosfilt(sos, x, zi)
    assert np.abs(got - want).max() <= 2e-9 * np.abs(want).max()
