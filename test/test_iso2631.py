"""ISO 2631-1 evaluation: a_w, running RMS, MTVV, VDV, crest factor and the basic-method rule."""
import numpy as np
import pytest
from test_weighting import NOMINAL_HZ, WK_X1000

from trc_monitor.base.errors import InputError
from trc_monitor.comfort.iso2631 import Iso2631Stream, aw_windows, evaluate, running_rms, vdv

FS = 640.0


def sine(f, amp, seconds, fs=FS, phase=0.0):
    t = np.arange(int(round(seconds * fs))) / fs
    return amp * np.sin(2 * np.pi * f * t + phase)


@pytest.mark.parametrize('amp,seconds', [(0.3, 10.0), (1.7, 64.0)])
def test_vdv_of_a_sine_is_a_times_3t_over_8_to_the_quarter(amp, seconds):
    # int_0^T (A sin)^4 dt = 3 A^4 T / 8 over whole periods (the sum is exact for > 4
    # samples per period)
    got = vdv(sine(2.0, amp, seconds), FS)
    assert got == pytest.approx(amp * (3 * seconds / 8) ** 0.25, rel=1e-9)


def test_sine_through_the_filter_has_table_factor_aw_mtvv_and_vdv():
    # Wk at 4 Hz = 0.967 (ISO 2631-1 Table 3); settled part of the record only
    f, amp = 4.0, 0.8
    factor = WK_X1000[NOMINAL_HZ.index(f)] / 1000.0
    x = sine(f, amp, 40.0)
    assert aw_windows(x, FS, window_s=10.0)[1:] == pytest.approx(factor * amp / np.sqrt(2),
                                                                 rel=0.006)
    r = evaluate(x, FS, curve='Wk')
    assert r.mtvv_mps2 == pytest.approx(factor * amp / np.sqrt(2), rel=0.02)
    assert r.vdv_mps175 == pytest.approx(factor * amp * (3 * 40.0 / 8) ** 0.25, rel=0.02)
    # (the crest factor here also sees the start transient of a sine switched on at t = 0)
    assert r.basic_method_sufficient and r.reasons == ()


def test_weighted_sine_ratios():
    # a steady sine: crest sqrt 2, MTVV / a_w = 1, VDV / (a_w T^1/4) = (3/8)^1/4 sqrt 2 = 1.107
    r = evaluate(sine(5.0, 1.0, 20.0), FS, weighted=True)
    assert r.aw_mps2 == pytest.approx(1 / np.sqrt(2), rel=1e-9)
    assert r.crest_factor == pytest.approx(np.sqrt(2), rel=1e-3)
    assert r.mtvv_ratio == pytest.approx(1.0, rel=1e-9)
    assert r.vdv_ratio == pytest.approx((3 / 8) ** 0.25 * np.sqrt(2), rel=1e-9)


def test_shocks_flag_the_basic_method():
    # one 1 s burst of 10x the amplitude in 60 s of a steady sine: running RMS of the burst =
    # 10 A/sqrt 2; a_w = A/sqrt 2 sqrt((59 + 100) / 60); MTVV / a_w = 10 sqrt(60/159) = 6.1
    x = sine(5.0, 0.1, 60.0)
    x[int(30 * FS):int(31 * FS)] *= 10.0
    r = evaluate(x, FS, weighted=True)
    assert r.mtvv_ratio == pytest.approx(10 * np.sqrt(60 / 159), rel=1e-6)
    assert not r.basic_method_sufficient and 'mtvv_ratio' in r.reasons
    # a single spike: crest factor = spike / a_w > 9
    y = sine(5.0, 0.01, 60.0)
    y[1000] = 1.0
    r = evaluate(y, FS, weighted=True)
    assert r.crest_factor > 9 and 'crest_factor' in r.reasons


def test_running_rms_linear_and_exponential():
    a = np.ones(int(10 * FS))
    lin = running_rms(a, FS, tau_s=1.0)
    assert lin.size == a.size - int(FS) + 1 and np.allclose(lin, 1.0)
    # eq. 3 with a^2 = 1 from t = 0: a_w(t)^2 = 1 - exp(-t / tau)
    ex = running_rms(a, FS, tau_s=1.0, method='exponential')
    t = np.arange(a.size) / FS
    np.testing.assert_allclose(ex ** 2, 1 - np.exp(-(t + 1 / FS)), atol=2e-3)


def test_bad_inputs_name_the_value():
    with pytest.raises(InputError, match="method='box'"):
        running_rms(np.ones(10), FS, method='box')
    with pytest.raises(InputError, match='tau_s=1'):
        running_rms(np.ones(10), FS, tau_s=1.0)
    with pytest.raises(InputError, match="curve='Wz'"):
        evaluate(np.ones(1000), FS, curve='Wz')
    with pytest.raises(InputError, match=r'x\[3\]=inf'):
        evaluate(np.r_[np.ones(3), np.inf], FS)


def test_stream_equals_evaluate_under_random_chunking():
    fs = 200.0
    rng = np.random.default_rng(3)
    x = 9.81 + rng.normal(0.0, 0.1, int(40 * fs))
    x[int(12 * fs):int(13 * fs)] *= 6.0                          # a shock for MTVV
    want = evaluate(x, fs, curve='Wk')
    s = Iso2631Stream(fs, curve='Wk')
    assert s.result() is None
    at = 0
    while at < x.size:
        n = int(rng.integers(1, 900))
        s.push(x[at:at + n])
        at += n
    got = s.result()
    for name in ('aw_mps2', 'peak_mps2', 'mtvv_mps2', 'vdv_mps175', 'crest_factor'):
        assert getattr(got, name) == pytest.approx(getattr(want, name), rel=1e-9), name
    assert got.reasons == want.reasons and got.duration_s == pytest.approx(40.0)



_VDV_SCRIPT = """
import numpy as np
from trc_monitor.comfort.iso2631 import Iso2631Stream, evaluate, vdv
for seed in range(8):
    x = np.random.default_rng(seed).normal(0.0, 0.3, 40_000)
    s = Iso2631Stream(640.0, curve='Wk')
    s.push(x)
    print(repr(vdv(x, 640.0)), repr(evaluate(x, 640.0).vdv_mps175), repr(s.result().vdv_mps175))
"""


def test_vdv_does_not_depend_on_the_blas_threads():
    # OpenBLAS splits a dot product of more than 10 000 elements across its threads, which
    # regroups the sum: the VDV of one record depended on OPENBLAS_NUM_THREADS (trc replay
    # sets 1, a script importing the core gets one per core; before the change 6 of these 8
    # records differed in evaluate's last bits). The same records in two processes with 1 and
    # 2 threads give the same numbers to the last bit, and the dose is that of an exactly
    # rounded sum of a^4 (math.fsum) to a few ulps.
    import math
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = str(Path(__file__).resolve().parents[1])
    got = []
    for threads in ('1', '2'):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=threads,
                   PYTHONPATH=root + os.pathsep + os.environ.get('PYTHONPATH', ''))
        out = subprocess.run([sys.executable, '-c', _VDV_SCRIPT], env=env, cwd=root,
                             capture_output=True, text=True, timeout=120,
                             check=True).stdout.split()
        got.append([float(v) for v in out])
    assert len(got[0]) == 24 and got[0] == got[1]
    for seed in range(8):
        x = np.random.default_rng(seed).normal(0.0, 0.3, 40_000)
        exact = (math.fsum((v * v) ** 2 for v in x.tolist()) / 640.0) ** 0.25
        assert got[0][3 * seed] == pytest.approx(exact, rel=1e-14)
