"""Throughput of the comfort core on one hour of 640 Hz data, against a plain scipy reference.

Run: ./tools/bootstrap.sh && .venv/bin/python benchmarks/bench_comfort.py

The reference is what a careful but plain implementation does: ``np.interp`` onto the grid,
then per window ``scipy.signal.detrend``, ``scipy.fft.rfft`` and a weighted sum, one window at a
time. All runs are in this process on the same data; the figures are ratios to the reference,
so they carry over between machines better than seconds do.
"""
from __future__ import annotations

import argparse

import numpy as np
import scipy.fft
import scipy.signal
from timing import timed

from trc_monitor.comfort.resample import GridSettings
from trc_monitor.comfort.rolling import RollingComfort, WindowSettings, rolling_comfort
from trc_monitor.comfort.weighting import sperling_b

FS = 640.0


def make_hour(seconds: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    n = int(seconds * FS)
    t = np.arange(n, dtype=np.int64) * 1_562_500 + rng.integers(-20_000, 20_000, n)
    x = 9.81 + 0.05 * np.sin(2 * np.pi * 1.1 * t / 1e9) + 0.02 * rng.standard_normal(n)
    return t, x


def reference(t: np.ndarray, x: np.ndarray) -> list[float]:
    grid = t[0] + np.arange(int((t[-1] - t[0]) / 1_562_500) + 1) * 1_562_500.0
    y = np.interp(grid, t.astype(np.float64), x)
    n, h = 3200, 640
    f = np.fft.rfftfreq(n, 1 / FS)
    w = np.where((f >= 0.5) & (f <= 30), sperling_b(f), 0.0)
    c = np.full(f.size, 2.0)
    c[0] = c[-1] = 1.0
    out = []
    for a in range(0, y.size - n + 1, h):
        spec = scipy.fft.rfft(scipy.signal.detrend(y[a:a + n]))
        out.append(4.42 * np.sqrt(np.sum(c * (w * np.abs(spec)) ** 2) / n / n) ** 0.3)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=3600.0, help='record length (default 1 h)')
    ap.add_argument('--repeat', type=int, default=3, help='best of N runs (default 3)')
    args = ap.parse_args()
    t, x = make_hour(args.seconds)
    s = WindowSettings(grid=GridSettings(fs_hz=FS))
    n = t.size

    def stream(step: int):
        rc = RollingComfort(s)
        out = []
        for a in range(0, n, step):
            out += rc.push(t[a:a + step], x[a:a + step])
        return out + rc.flush()

    t_ref, ref = timed(lambda: reference(t, x), 1)
    t_batch, batch = timed(lambda: rolling_comfort(t, x, s), args.repeat)
    t_stream, streamed = timed(lambda: stream(64), 1)      # 10 pushes per second of data
    t_chunk, _ = timed(lambda: stream(6400), 1)            # replay-sized chunks of 10 s
    diff = max(abs(a - b.wz) for a, b in zip(batch.wz, streamed))
    ref_diff = float(np.max(np.abs(np.asarray(ref[:len(batch)]) - batch.wz[:len(ref)])))
    print(f'data: {args.seconds:g} s at {FS:g} Hz = {n} samples, {len(batch)} windows')
    print(f'{"path":<12} {"seconds":>8} {"Msamples/s":>11} {"x reference":>12}')
    rows = (('reference', t_ref), ('batch', t_batch), ('stream/64', t_stream),
            ('stream/6400', t_chunk))
    for name, sec in rows:
        print(f'{name:<12} {sec:8.3f} {n / sec / 1e6:11.2f} {t_ref / sec:12.1f}')
    print(f'max |W_z batch - W_z stream| = {diff:.1e}; max |batch - reference| = {ref_diff:.1e}')


if __name__ == '__main__':
    main()
