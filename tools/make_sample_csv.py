"""Write samples/carbody_vertical_640hz.csv: a synthetic carbody record (see samples/README.md).

Run: .venv/bin/python tools/make_sample_csv.py   (deterministic: seed 20261212)
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import signal

SEED = 20261212
FS_HZ = 640.0
DURATION_S = 30.0


def resonance(x: np.ndarray, f_hz: float, zeta: float) -> np.ndarray:
    """Base-excited single-DOF response (absolute acceleration), discretised bilinearly."""
    w = 2 * np.pi * f_hz
    b, a = signal.bilinear([2 * zeta * w, w * w], [1, 2 * zeta * w, w * w], fs=FS_HZ)
    return signal.lfilter(b, a, x)


def main() -> None:
    rng = np.random.default_rng(SEED)
    n = int(DURATION_S * FS_HZ)
    white = rng.standard_normal(n)
    body = resonance(white, 1.1, 0.25)          # carbody bounce, about 1 Hz
    bogie = resonance(rng.standard_normal(n), 8.0, 0.1)   # bogie bounce seen through the floor
    acc = 0.06 * body / body.std() + 0.02 * bogie / bogie.std()
    acc += 9.80665 + 0.015                        # gravity and sensor bias
    acc += 0.003 * rng.standard_normal(n)         # sensor noise
    t = np.arange(n) / FS_HZ + rng.uniform(-20e-6, 20e-6, n)   # +-20 us stamp jitter
    out = Path(__file__).resolve().parents[1] / 'samples' / 'carbody_vertical_640hz.csv'
    with out.open('w', encoding='utf-8') as fh:
        fh.write('# synthetic, not a field recording: see samples/README.md\n')
        fh.write('time_s,accel_z_mps2\n')
        for ti, ai in zip(t, acc):
            fh.write(f'{ti:.7f},{ai:.6f}\n')
    print(f'wrote {out} ({n} rows)')


if __name__ == '__main__':
    main()
