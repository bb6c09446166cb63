"""Speed and memory of the interaction model: the ring solver against the plain reference.

The reference case of the interaction-model issue: the Isfahan FST track (Table 1) and vehicle
(Table 2), FRA class 6, 50 km/h over 400 m. Each solver runs the same seeds in this process:

* ``ring``: the fast solver (trc_monitor.simulation.ring), the settings of
  config/simulation.yaml;
* ``reference``: the plain solver on a fixed full-length track, same settings (the baseline);
* ``converged``: the reference solver with dt and the element length both halved, for the W_z
  accuracy check (one seed; slow).

It prints wall seconds per simulated second, the speed-up of ring over the baseline, the W_z
differences, and the traced peak memory of ring runs of 100 m and 400 m.
"""
from __future__ import annotations

import argparse
import time
import tracemalloc
from dataclasses import replace

from trc_monitor.catalog.lines import Line, Segment, get_line
from trc_monitor.catalog.vehicles import get_vehicle
from trc_monitor.simulation.model import SimConfig, load_sim_config, simulate_segment


def _segment(length_m: float) -> tuple[Line, Segment]:
    line = get_line('isfahan_line1_fst')
    seg = line.segments[0]
    seg = replace(seg, segment_id='bench', end_m=seg.start_m + length_m)
    return replace(line, segments=(seg,), gaps=()), seg


def _run(conf: SimConfig, solver: str, seed: int, length_m: float) -> tuple[float, float, float]:
    line, seg = _segment(length_m)
    t0 = time.perf_counter()
    r = simulate_segment(segment=seg, line=line, vehicle=get_vehicle('isfahan_metro'),
                         speed_kmh=50.0, seed=seed, conf=conf, solver=solver)
    wall = time.perf_counter() - t0
    sim_s = (length_m + conf.settings['settle_m']) / (50 / 3.6)
    return r.wz, wall, wall / sim_s


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--seeds', type=int, default=3)
    ap.add_argument('--length-m', type=float, default=400.0)
    ap.add_argument('--no-converged', action='store_true', help='skip the slow converged run')
    a = ap.parse_args()
    conf = load_sim_config()
    _run(conf, 'ring', 0, 40.0)                           # compile (numba cache) outside timing
    print(f'Isfahan FST, isfahan_metro, class 6, 50 km/h, {a.length_m:g} m + '
          f'{conf.settings["settle_m"]:g} m settling; dt {conf.settings["dt_s"]:g} s, '
          f'{conf.settings["elements_per_spacing"]:g} element(s) per spacing')
    ring, ref = [], []
    for seed in range(a.seeds):
        ring.append(_run(conf, 'ring', seed, a.length_m))
        ref.append(_run(conf, 'reference', seed, a.length_m))
        print(f'  seed {seed}: ring W_z {ring[-1][0]:.5f} ({ring[-1][2]:.4f} wall s/sim s), '
              f'reference W_z {ref[-1][0]:.5f} ({ref[-1][2]:.4f} wall s/sim s)', flush=True)
    r_rate = sum(x[2] for x in ring) / len(ring)
    b_rate = sum(x[2] for x in ref) / len(ref)
    dev = max(abs(x[0] / y[0] - 1) for x, y in zip(ring, ref))
    print(f'ring      {r_rate:.4f} wall s per simulated s (goal <= 0.05)')
    print(f'reference {b_rate:.4f} wall s per simulated s')
    print(f'speed-up  {b_rate / r_rate:.1f}x; largest W_z difference ring/reference '
          f'{100 * dev:.4f} %')
    if not a.no_converged:
        fine = dict(conf.settings)
        fine['dt_s'] = conf.settings['dt_s'] / 2
        fine['elements_per_spacing'] = conf.settings['elements_per_spacing'] * 2
        conv = _run(SimConfig(settings=fine, estimates=conf.estimates), 'reference', 0,
                    a.length_m)
        print(f'converged reference (dt/2, element/2), seed 0: W_z {conv[0]:.5f} '
              f'({conv[2]:.3f} wall s/sim s); ring differs by '
              f'{100 * abs(ring[0][0] / conv[0] - 1):.4f} %')
    for length in (100.0, a.length_m):
        tracemalloc.start()
        _run(conf, 'ring', 0, length)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        hist = (length + conf.settings['settle_m']) / (50 / 3.6) * 640 * 16 * 8
        print(f'ring run of {length:g} m: traced peak {peak / 1e6:.1f} MB '
              f'(of which the run-length histories and profile are ~{hist / 1e6:.1f} MB+)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
