"""Speed of ``trc fleet-baseline`` and of a baseline look-up in the monitor.

**Fit.** ``--rows`` traverses (default 1 M: 40 segments x 8 trains, speeds 8-18 m/s, 2 % bad
runs) are written as one Parquet file in the dataset layout. Timed on one core, each the best of
``--repeat``: :func:`~trc_monitor.app.fleet.baseline.fit_baseline` from the file (reading,
filtering, the robust two-way fit, the medians and the provenance), against a plain reference in
the same process: pyarrow reads the same columns and dictionary-encodes the segment ids,
numpy groups them and ``numpy.linalg.lstsq`` fits ``ln W_z`` on ``[1, ln V]`` per segment (no
vehicle effect, not robust). The goal: under 30 s for 1 M traverses.

**Look-up.** ``PredictionStore.lookup`` of a baseline segment at a varying speed, against the
same call answered by a prediction table curve (``np.interp``). The goal: under 10 us.
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from trc_monitor.app.fleet.baseline import fit_baseline
from trc_monitor.catalog.lines import get_line
from trc_monitor.monitor.predictions import SOURCE_TABLE, PredictionStore
from trc_monitor.prediction.table import SpeedCurve

LINE = 'isfahan_line1'


def write(path: Path, rows: int, seed: int = 0) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq
    rng = np.random.default_rng(seed)
    seg = rng.integers(0, 40, rows)
    veh = rng.integers(0, 8, rows)
    v = rng.uniform(8.0, 18.0, rows)
    ln = (0.3 + 0.01 * seg + (1.0 + 0.01 * seg) * np.log(v / 12.0) + 0.02 * (veh - 3.5)
          + rng.normal(0, 0.05, rows) + np.where(rng.random(rows) < 0.02, 1.0, 0.0))
    t0 = 1_700_006_400 * 10**9
    t = pa.table({
        'bag': pa.array(np.char.add('bag', (np.arange(rows) // 400).astype(str))),
        'vehicle_id': pa.array(np.char.add('train', veh.astype(str))),
        'run_id': pa.array(np.full(rows, 'r')),
        'segment_id': pa.array(np.char.add('S', seg.astype(str))),
        'chainage_start_m': np.zeros(rows), 'chainage_end_m': np.ones(rows),
        't_start_ns': t0 + np.arange(rows, dtype=np.int64) * 10**9,
        'wz_measured': np.exp(ln), 'wz_predicted': np.ones(rows), 'speed_mean_mps': v,
        'complete': np.ones(rows, bool), 'valid': np.ones(rows, bool),
        'prediction_version': pa.array(np.full(rows, 'paper'))})
    part = path / 'traverses' / f'line={LINE}' / 'date=2023-11-15'
    part.mkdir(parents=True)
    pq.write_table(t, part / 'all.parquet')


def reference(path: Path) -> dict[str, np.ndarray]:
    """pyarrow read + numpy group-by + lstsq per segment: the plain way."""
    import pyarrow.compute as pc
    import pyarrow.dataset as ds
    t = ds.dataset(path / 'traverses', format='parquet', partitioning='hive').to_table(
        columns=['line', 'segment_id', 'wz_measured', 'speed_mean_mps', 'complete', 'valid'])
    t = t.filter(pc.and_(pc.and_(t['complete'], t['valid']), pc.equal(t['line'], LINE)))
    enc = pc.dictionary_encode(t['segment_id']).combine_chunks()
    segs = enc.dictionary.to_pylist()
    code = enc.indices.to_numpy()
    x = np.log(t['speed_mean_mps'].to_numpy())
    y = np.log(t['wz_measured'].to_numpy())
    order = np.argsort(code, kind='stable')
    bounds = np.r_[0, np.cumsum(np.bincount(code, minlength=len(segs)))]
    out = {}
    for i, s in enumerate(segs):
        idx = order[bounds[i]:bounds[i + 1]]
        a = np.column_stack([np.ones(idx.size), x[idx]])
        out[str(s)] = np.linalg.lstsq(a, y[idx], rcond=None)[0]
    return out


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--rows', type=int, default=1_000_000)
    ap.add_argument('--repeat', type=int, default=3)
    args = ap.parse_args()
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})      # one core
    with tempfile.TemporaryDirectory() as tmp:
        ds = Path(tmp)
        write(ds, args.rows)
        t_ref = best(lambda: reference(ds), args.repeat)
        t_fit = best(lambda: fit_baseline(ds, line=LINE), args.repeat)
        b = fit_baseline(ds, line=LINE)
    true_b = {f'S{k}': 1.0 + 0.01 * k for k in range(40)}
    err = max(abs(s.speed_exponent - true_b[i]) for i, s in b.segments.items())
    print(f'fit of {args.rows} traverses, {len(b.segments)} segments, one core:')
    print(f'  fit_baseline (robust, vehicles) {t_fit:7.2f} s   goal < 30 s')
    print(f'  reference (group-by + lstsq)    {t_ref:7.2f} s   ratio {t_fit / t_ref:.1f}')
    print(f'  largest error of the speed exponent {err:.4f} (2 % bad runs at e x W_z)')

    store = PredictionStore(get_line(LINE))
    from trc_monitor.prediction.baseline import Baseline, SegmentBaseline
    seg = SegmentBaseline(segment_id='S01', ln_wz_ref=0.1, speed_ref_mps=12.0,
                          speed_exponent=1.0, spread=0.05, n=100, speed_min_mps=8.0,
                          speed_max_mps=18.0)
    store.load_baseline(Baseline(line=LINE, version='bench', segments={'S01': seg},
                                 vehicles={}))
    speeds = np.linspace(8.0, 18.0, 9)
    store.set_curve('S02', SpeedCurve(speed_mps=tuple(speeds), wz_mean=tuple(speeds / 10),
                                      wz_std=(0.0,) * 9, seeds=(1,) * 9),
                    source=SOURCE_TABLE, version='bench')
    sp = [float(s) for s in np.random.default_rng(1).uniform(8.0, 18.0, 20_000)]

    def run(seg_id: str) -> float:
        t0 = time.perf_counter()
        for s in sp:
            store.lookup(seg_id, s)
        return (time.perf_counter() - t0) / len(sp)
    t_base = min(run('S01') for _ in range(5))
    t_tab = min(run('S02') for _ in range(5))
    print(f'look-up: baseline {1e6 * t_base:.2f} us (goal < 10 us), table curve '
          f'{1e6 * t_tab:.2f} us, ratio {t_base / t_tab:.2f}')


if __name__ == '__main__':
    main()
