"""Cost of a calibration: 2 speeds x 1 segment x 4 free parameters, against one traverse.

The goal case of the calibration issue: Table 7's Tehran S11 at 30 and 50 km/h, with the
secondary and primary dampers, the carbody pitch inertia and the resilient layer free, 3 seeds,
through the Dask path of ``trc study`` (a local cluster of ``--workers`` processes). The baseline,
run first in this process, is one traverse of the same segment at each speed (after a numba
warm-up). It prints the wall time, the traverses, the baseline's cost of that many traverses
spread over the workers, and the ratio of the two (1.0 would be perfect parallel use with no
overhead), and the machine's load average before and after.
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from trc_monitor.app.calibration.measurements import Measurement
from trc_monitor.app.calibration.params import free_parameters, full_vehicle
from trc_monitor.app.calibration.run import Problem, calibrate, dask_mapper, measured_line
from trc_monitor.catalog.lines import get_line
from trc_monitor.catalog.vehicles import get_vehicle
from trc_monitor.simulation.model import load_sim_config, simulate_segment

FREE = [('secondary.damping_n_s_per_m', 3.0e3, 6.0e4),
        ('primary.damping_n_s_per_m', 4.0e3, 4.0e4),
        ('carbody_pitch_inertia_kg_m2', 5.0e5, 2.0e6),
        ('resilient_layer_stiffness_n_per_m2', 2.0e8, 3.0e9)]
TABLE7 = {30.0: 1.44, 50.0: 1.58}         # Tehran S11, field (paper Table 7)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--workers', type=int, default=2)
    ap.add_argument('--seeds', type=int, default=3)
    ap.add_argument('--out', default=None, help='results folder (default: a temporary one)')
    a = ap.parse_args()
    conf = load_sim_config()
    full = get_line('tehran_line1')
    seg = next(s for s in full.segments if s.segment_id == 'S11')
    line = replace(full, segments=(seg,), gaps=())      # as trc simulate --segments S11
    vehicle = get_vehicle('tehran_metro')
    load0 = os.getloadavg()
    simulate_segment(segment=seg, line=line, vehicle=vehicle, speed_kmh=50.0, seed=0,
                     conf=conf)                                   # numba warm-up
    base = {}
    for v in TABLE7:
        t0 = time.perf_counter()
        simulate_segment(segment=seg, line=line, vehicle=vehicle, speed_kmh=v, seed=0,
                         conf=conf)
        base[v] = time.perf_counter() - t0
    ms = tuple(Measurement(source='Table 7', line=line.name, segment_id='S11', speed_kmh=v,
                           wz=w) for v, w in TABLE7.items())
    params = free_parameters(FREE, vehicle=vehicle, track=seg.track, conf=conf)
    pr = Problem(line=measured_line(full, ms), vehicle=full_vehicle(vehicle, conf),
                 track=seg.track, params=params, measurements=ms, seeds=a.seeds, conf=conf)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(a.out or tmp)
        t0 = time.perf_counter()
        cal = calibrate(pr, out, mapper=dask_mapper(None, a.workers))
        wall = time.perf_counter() - t0
    per = sum(base.values()) / len(base)
    ideal = cal.traverses_run * per / a.workers
    print(f'load average before: {load0[0]:.1f} {load0[1]:.1f} {load0[2]:.1f}; after: '
          + ' '.join(f'{x:.1f}' for x in os.getloadavg()) + f' ({os.cpu_count()} cores)')
    print('baseline, one traverse: ' + ', '.join(f'{v:g} km/h {t:.2f} s'
                                                 for v, t in base.items()))
    print(f'calibration: {len(params)} parameters, {cal.traverses_run} traverses run, '
          f'{wall:.0f} s wall on {a.workers} workers; the baseline cost of as many traverses '
          f'over {a.workers} workers is {ideal:.0f} s; ratio {wall / ideal:.2f}')
    for p, v, (lo, hi), st in zip(params, cal.values, cal.ranges, cal.pinned):
        print(f'  {p.name}: default {p.default:.4g}, fitted {v:.4g}, equally good '
              f'{lo:.4g}-{hi:.4g} ({st})')
    print(f'  chi2 {cal.chi2_default:.3g} at the default, {cal.chi2_fitted:.3g} fitted; '
          f'W_z fitted ' + ', '.join(f'{x:.3f}' for x in cal.fitted[0]))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
