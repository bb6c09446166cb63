"""Held-out evaluation of the fleet baseline as the alert reference (docs/fleet.md).

A synthetic fleet (``trc fleet-synth``: ``--trains`` trains with vehicle factors over 1 +- 0.10,
fresh noise per run, ``--days`` days) from each of the sample bags ``--bases`` (30 and 50 km/h),
with segment ``S04`` degrading by ``--rate`` per day and segment ``S08`` stepping up by ``--step``
from day ``--step-day`` (both on the vertical dynamic acceleration, which W_z follows as about its
0.3 power), goes through ``run_fleet`` (the paper model as the prediction, which only names the
traverses). The baseline is fitted on the first ``--fit-days`` days; every later traverse is then
judged, with the monitor's own per-segment rule (``AlertEngine.traverse``, default thresholds),
against:

- the baseline (z-score rule, its spread), the train's vehicle effect;
- the paper model (percent rule, +20 % warns);
- a simulation table (``trc simulate``, percent rule), given as ``--table``.

Reported: false alarms per 1000 healthy traverses (every segment but S04, S08) on the same
traverses; for S04 and S08 the number of traverses (in time order, from the onset for S08, from
the first held-out day for S04) until the first alert. Finally the sample bags of the line are
replayed through the baseline (fallback: the paper model) and their per-segment alerts counted.
"""
from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

from trc_monitor.app.fleet.baseline import fit_baseline
from trc_monitor.app.fleet.pipeline import run_fleet
from trc_monitor.app.fleet.synth import DAY_NS, FleetSpec, make_fleet
from trc_monitor.app.fleet.trends import traverse_table
from trc_monitor.app.replay import replay
from trc_monitor.catalog.lines import get_line
from trc_monitor.catalog.vehicles import get_vehicle
from trc_monitor.monitor.alerts import WARN, AlertEngine, AlertSettings
from trc_monitor.monitor.config import PARAMETERS, build_config, make_store
from trc_monitor.monitor.predictions import PredictionStore
from trc_monitor.prediction.baseline import baseline_to_dict
from trc_monitor.prediction.table import read_prediction_table
from trc_monitor.storage.reader import bag_values, choose_topic, open_bag
from trc_monitor.storage.records import IMU_TYPE, ODOM_TYPE

ROOT = Path(__file__).resolve().parents[1]
LINE = 'isfahan_line1'
WORN, STEPPED = 'S04', 'S08'


def alerting(store: PredictionStore, seg: str, speed: float, wz: float, settings: AlertSettings
             ) -> bool | None:
    p = store.lookup(seg, speed)
    if p is None or not p.wz > 0:
        return None
    out = AlertEngine(settings).traverse(t_ns=0, segment_id=seg, wz_measured=wz,
                                         wz_predicted=p.wz, spread=p.spread)
    return bool(out) and out[-1].level >= WARN


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--trains', type=int, default=4)
    ap.add_argument('--days', type=int, default=14)
    ap.add_argument('--fit-days', type=int, default=4)
    ap.add_argument('--rate', type=float, default=0.07,
                    help='S04: acceleration growth per day (0.07: W_z about +2 %% per day)')
    ap.add_argument('--step', type=float, default=0.594,
                    help='S08: acceleration step (0.594 = 1.15^(10/3) - 1: W_z +15 %%)')
    ap.add_argument('--step-day', type=int, default=8)
    ap.add_argument('--table', default=None, help='a trc simulate table of the line')
    ap.add_argument('--workers', type=int, default=1)
    ap.add_argument('--bases', default='isfahan_line1_50kmh,isfahan_line1_30kmh',
                    help='sample bags the fleet is resampled from (both speeds: the speed '
                    'exponent is fitted)')
    ap.add_argument('--json', default=None, help='also write the results here')
    args = ap.parse_args()
    bases = [ROOT / 'bags' / b for b in args.bases.split(',')]
    settings = AlertSettings()
    with tempfile.TemporaryDirectory() as tmp:
        spec = FleetSpec(trains=args.trains, days=args.days, degrade={WORN: args.rate},
                         step={STEPPED: (args.step_day, args.step)}, seed=7)
        bags = [p for base in bases
                for p in make_fleet(base, Path(tmp) / 'bags' / base.name, spec)]
        ds = Path(tmp) / 'ds'
        run_fleet(bags, ds, mapping=[], default_line=None, workers=args.workers)
        t = traverse_table(ds).to_pydict()
        day0 = min(t['t_start_ns']) // DAY_NS
        split = day0 + args.fit_days
        from datetime import UTC, datetime
        last_fit = datetime.fromtimestamp((split - 1) * 86_400, tz=UTC).strftime('%Y-%m-%d')
        wz = np.array(t['wz_measured'], dtype=float)
        seg = np.array(t['segment_id'])
        dd = np.array(t['t_start_ns']) // DAY_NS - day0
        onset = wz[(seg == STEPPED) & (dd >= args.step_day)].mean() / wz[
            (seg == STEPPED) & (dd < args.step_day)].mean() - 1
        first_last = wz[(seg == WORN) & (dd == args.days - 1)].mean() / wz[
            (seg == WORN) & (dd == 0)].mean() - 1
        b = fit_baseline(ds, line=LINE, until=last_fit, min_traverses=2 * args.trains)
    line = get_line(LINE)
    paper = PredictionStore(line)
    paper.use_paper_model(get_vehicle('isfahan_metro'))
    stores = {'baseline': {}, 'paper model': paper}
    if args.table:
        tab = PredictionStore(line)
        tab.load_table(read_prediction_table(args.table))
        stores['simulation table'] = tab
    rows = [i for i in range(len(t['bag'])) if t['complete'][i] and t['valid'][i]
            and t['t_start_ns'][i] // DAY_NS >= split and t['wz_measured'][i]]
    rows.sort(key=lambda i: t['t_start_ns'][i])
    res: dict[str, dict[str, float]] = {}
    for name, st in stores.items():
        healthy = alarms = 0
        first = {WORN: None, STEPPED: None}
        seen = {WORN: 0, STEPPED: 0}
        before = 0                                 # S08 alerts before its step: not detection
        for i in rows:
            seg, veh = t['segment_id'][i], t['vehicle_id'][i]
            if name == 'baseline':
                if veh not in st:
                    s = PredictionStore(line)
                    s.use_paper_model(get_vehicle('isfahan_metro'))
                    s.load_baseline(b, vehicle_id=veh)
                    st[veh] = s
                store = st[veh]
            else:
                store = st
            a = alerting(store, seg, t['speed_mean_mps'][i], t['wz_measured'][i], settings)
            if a is None:
                continue
            day = t['t_start_ns'][i] // DAY_NS - day0
            if seg in first:
                if seg == STEPPED and day < args.step_day:
                    before += bool(a)
                    continue
                seen[seg] += 1
                if a and first[seg] is None:
                    first[seg] = seen[seg]
            else:
                healthy += 1
                alarms += bool(a)
        res[name] = {'healthy': healthy, 'false_alarms_per_1000': 1000 * alarms / healthy,
                     'worn_first_alert': first[WORN], 'step_first_alert': first[STEPPED],
                     'worn_seen': seen[WORN], 'step_seen': seen[STEPPED],
                     'step_alerts_before_onset': before}
    samples = {}
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / 'baseline.json'
        f.write_text(json.dumps(baseline_to_dict(b)), encoding='utf-8')
        for bag in sorted((ROOT / 'bags').glob('isfahan_line1_*')):
            info = open_bag(bag)
            values = bag_values(info)
            imu = choose_topic(info, None, IMU_TYPE, 'IMU')
            odom = choose_topic(info, None, ODOM_TYPE, 'odometry')
            values.update(imu_topic=imu, odom_topic=odom, prediction_source='baseline',
                          prediction_baseline=str(f), prediction_fallback='paper_model')
            cfg = build_config({k: v for k, v in values.items() if k in PARAMETERS})
            r = replay(info, cfg, make_store(cfg), imu_topic=imu, odom_topic=odom)
            seg_alerts = [a for a in r.alerts if a.segment_id and a.active
                          and a.reason == 2]
            extrap = sum(1 for s in r.segments if s.prediction and s.prediction.extrapolated)
            samples[bag.name] = {'alerts': len(seg_alerts), 'extrapolated_segments': extrap,
                                 'segments': len(r.segments)}
    spreads = [s.spread for s in b.segments.values()]
    print(f'fleet: {args.trains} trains x {args.days} days, fit on days 0-{args.fit_days - 1}, '
          f'{WORN} +{100 * args.rate:g} %/day, {STEPPED} +{100 * args.step:g} % from day '
          f'{args.step_day} (vertical acceleration)')
    print(f'measured W_z change: S08 step {100 * onset:+.1f} %, S04 day 0 to '
          f'{args.days - 1} {100 * first_last:+.1f} %')
    print(f'baseline: {len(b.segments)} segments, spreads {100 * min(spreads):.2f}-'
          f'{100 * max(spreads):.2f} %, fallback {b.fallback or "none"}')
    print('| reference | healthy traverses | false alarms / 1000 | S04 2 %/day: traverses to '
          'first alert | S08 step: traverses to first alert |')
    print('|---|---|---|---|---|')
    for name, r in res.items():
        w = r['worn_first_alert'] or f'none in {r["worn_seen"]}'
        s = r['step_first_alert'] or f'none in {r["step_seen"]}'
        print(f'| {name} | {r["healthy"]} | {r["false_alarms_per_1000"]:.0f} | {w} | {s} '
              f'({r["step_alerts_before_onset"]} alerts before the step) |')
    for bag, r in samples.items():
        print(f'sample {bag} through the baseline: {r["alerts"]} per-segment alerts, '
              f'{r["extrapolated_segments"]} of {r["segments"]} segments extrapolated')
    if args.json:
        Path(args.json).write_text(json.dumps({'results': res, 'samples': samples,
                                               'step_wz_change': onset,
                                               'worn_wz_change': first_last,
                                               'spreads': spreads}, indent=1))


if __name__ == '__main__':
    np.seterr(all='ignore')
    main()
