"""Throughput of the time-filtered standards (EN 12299, ISO 2631-1, W_z): one hour at 640 Hz.

Run: ./tools/bootstrap.sh && .venv/bin/python benchmarks/bench_standards.py

Batch: :func:`trc_monitor.comfort.record_indices.record_indices` on the vertical channel (Wb
C_c per 5 s, Wk a_w / running RMS / MTVV / VDV / crest factor and the basic-method flag, B_v
W_z per 5 s), one compiled pass (:mod:`trc_monitor.comfort.sos_kernel`). The first call, which
compiles or loads the kernel, is made before the timing. The reference is a plain scipy
implementation of the same numbers in the same process: ``scipy.signal.sosfilt`` of the same
three filters, then a Python loop over the 5 s windows for C_c and W_z, ``np.convolve`` for
the 1 s running RMS, and sums for VDV and the peak.
The stream row is :class:`trc_monitor.comfort.en12299.En12299Stream` on three axes (C_cx,
C_cy, C_cz, N_MV every 5 min). Samples are time samples of one channel (as in
``bench_comfort.py``); the stream row counts time samples of the 3-axis record.
"""
from __future__ import annotations

import argparse

import numpy as np
import scipy.signal
from timing import timed

from trc_monitor.comfort.en12299 import En12299Stream
from trc_monitor.comfort.filters import weighting_sos
from trc_monitor.comfort.record_indices import record_indices

FS = 640.0


def make_record(seconds: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = int(seconds * FS)
    t = np.arange(n) / FS
    return 9.81 + 0.05 * np.sin(2 * np.pi * 1.1 * t) + 0.02 * rng.standard_normal(n)


def reference(x: np.ndarray) -> dict[str, object]:
    ys = {c: scipy.signal.sosfilt(np.array(weighting_sos(c, FS)), x - x[0])
          for c in ('Wb', 'Wk', 'sperling_vertical')}
    n = int(5 * FS)
    cc = [float(np.sqrt(np.mean(ys['Wb'][a:a + n] ** 2))) for a in range(0, x.size - n + 1, n)]
    wz = [4.42 * float(np.sqrt(np.mean(ys['sperling_vertical'][a:a + n] ** 2))) ** 0.3
          for a in range(0, x.size - n + 1, n)]
    yk = ys['Wk']
    aw = float(np.sqrt(np.mean(yk ** 2)))
    run = np.sqrt(np.convolve(yk ** 2, np.ones(int(FS)) / FS, mode='valid'))
    return {'cc': cc, 'wz': wz, 'aw': aw, 'mtvv': float(run.max()),
            'vdv': float(np.sum(yk ** 4) / FS) ** 0.25, 'peak': float(np.max(np.abs(yk)))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=3600.0, help='record length (default 1 h)')
    ap.add_argument('--repeat', type=int, default=3, help='best of N runs (default 3)')
    args = ap.parse_args()
    z = make_record(args.seconds)
    xyz = np.stack([make_record(args.seconds, 1) - 9.81, make_record(args.seconds, 2) - 9.81, z])
    n = z.size

    def stream(step: int) -> list:
        s = En12299Stream(FS)
        out = []
        for a in range(0, n, step):
            out += s.push(int(round(a * 1e9 / FS)), *xyz[:, a:a + step])
        return out

    record_indices(z[:int(60 * FS)], FS)          # compile / load the kernel outside the timing
    t_ref, ref = timed(lambda: reference(z), args.repeat)
    t_batch, got = timed(lambda: record_indices(z, FS), args.repeat)
    t_s64, blocks = timed(lambda: stream(64), 1)
    t_s6400, _ = timed(lambda: stream(6400), 1)
    d_cc = float(np.max(np.abs(np.asarray(ref['cc']) - got.cc_mps2)))
    d_wz = float(np.max(np.abs(np.asarray(ref['wz']) - got.wz_time)))
    d_iso = max(abs(ref['aw'] - got.iso.aw_mps2), abs(ref['mtvv'] - got.iso.mtvv_mps2),
                abs(ref['vdv'] - got.iso.vdv_mps175), abs(ref['peak'] - got.iso.peak_mps2))
    d_stream = float(np.max(np.abs(np.array([b.cc_z_mps2 for b in blocks]) - got.cc_mps2)))
    print(f'data: {args.seconds:g} s at {FS:g} Hz = {n} samples, {got.cc_mps2.size} blocks of 5 s')
    print(f'{"path":<22} {"seconds":>8} {"Msamples/s":>11} {"x reference":>12}')
    rows = (('reference (sosfilt)', t_ref), ('batch record_indices', t_batch),
            ('stream 3-axis /64', t_s64), ('stream 3-axis /6400', t_s6400))
    for name, sec in rows:
        print(f'{name:<22} {sec:8.3f} {n / sec / 1e6:11.2f} {t_ref / sec:12.2f}')
    print(f'max |batch - reference|: C_c {d_cc:.1e}, W_z {d_wz:.1e}, ISO {d_iso:.1e}; '
          f'max |C_cz stream - batch| = {d_stream:.1e}; '
          f'N_MV values: {sum(b.nmv is not None for b in blocks)}')


if __name__ == '__main__':
    main()
