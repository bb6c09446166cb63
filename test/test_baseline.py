"""Fleet baselines: the robust fit, the file's checks, the store's chain and the z-score rule.

Expected values come from the synthetic truth the traverses are drawn from (a known level, speed
exponent, vehicle effects and noise sigma), from numpy's own median, and from the definition of
the rule (z = ln(measured / predicted) / spread).
"""
import json
import math

import numpy as np
import pytest

from trc_monitor.app.fleet.baseline import _group_median, fit_baseline
from trc_monitor.base.errors import CatalogError, InputError
from trc_monitor.catalog.lines import get_line
from trc_monitor.catalog.vehicles import get_vehicle
from trc_monitor.cli import main
from trc_monitor.monitor.alerts import ERROR, OK, WARN, AlertEngine, AlertSettings
from trc_monitor.monitor.config import build_config, make_store
from trc_monitor.monitor.predictions import SOURCE_BASELINE, SOURCE_PAPER_MODEL, PredictionStore
from trc_monitor.prediction.baseline import (
    SCHEMA_VERSION,
    baseline_from_dict,
    baseline_table,
    baseline_to_dict,
    read_baseline,
)

LINE = 'isfahan_line1'
DAY_NS = 86_400 * 10**9
T0 = 1_700_006_400 * 10**9           # 2023-11-15 00:00 UTC
SIGMA = 0.05
VEH = {'train00': -0.08, 'train01': 0.0, 'train02': 0.08}   # ln factors, summing to zero


def truth(seg_index):
    """(ln W_z at 12 m/s, speed exponent) of a segment."""
    return math.log(1.5 + 0.1 * seg_index), 1.0 + 0.1 * seg_index


def write_dataset(path, *, n_per_seg=200, segs=('S01', 'S02', 'S03'), outliers=0, days=10,
                  seed=1, short=None, trend=None):
    import pyarrow as pa
    import pyarrow.parquet as pq
    rng = np.random.default_rng(seed)
    rows = {k: [] for k in ('bag', 'line', 'vehicle_id', 'run_id', 'segment_id',
                            'chainage_start_m', 'chainage_end_m', 't_start_ns', 'wz_measured',
                            'wz_predicted', 'speed_mean_mps', 'complete', 'valid',
                            'prediction_version')}
    for k, seg in enumerate(segs):
        a, b = truth(k)
        for i in range((short or {}).get(seg, n_per_seg)):
            veh = list(VEH)[i % 3]
            v = rng.uniform(8.0, 18.0)
            ln = a + b * math.log(v / 12.0) + VEH[veh] + rng.normal(0, SIGMA)
            if i < outliers:
                ln += math.log(3.0)          # a few bad runs: three times the normal
            day = i % days
            if trend and seg in trend:
                ln += trend[seg] * day               # a segment wearing by this per day
            for key, val in (('bag', f'bag{day}-{veh}'), ('line', LINE), ('vehicle_id', veh),
                             ('run_id', f'd{day}'), ('segment_id', seg),
                             ('chainage_start_m', 100.0 * k), ('chainage_end_m', 100.0 * k + 90),
                             ('t_start_ns', T0 + day * DAY_NS + i), ('wz_measured', math.exp(ln)),
                             ('wz_predicted', 2.0), ('speed_mean_mps', v), ('complete', True),
                             ('valid', True), ('prediction_version', 'paper-1')):
                rows[key].append(val)
    part = path / 'traverses' / f'line={LINE}' / 'date=2023-11-15'
    part.mkdir(parents=True)
    t = pa.table(rows)
    pq.write_table(t.drop_columns(['line']), part / 'x.parquet')
    return path


def test_group_median_is_numpys_median():
    rng = np.random.default_rng(0)
    codes = np.sort(rng.integers(0, 5, 101))
    vals = rng.normal(size=101)
    got = _group_median(codes, vals, 6)
    for c in range(5):
        assert got[c] == pytest.approx(np.median(vals[codes == c]))
    assert math.isnan(got[5])


def test_fit_recovers_level_exponent_vehicles_and_spread(tmp_path):
    b = fit_baseline(write_dataset(tmp_path), line=LINE)
    assert set(b.segments) == {'S01', 'S02', 'S03'}
    # the line's other segments have no traverse in the data: listed, so they say so
    assert b.fallback == {f'S{k:02d}': 'no complete, valid traverse' for k in range(4, 11)}
    for k, sid in enumerate(('S01', 'S02', 'S03')):
        s = b.segments[sid]
        a, e = truth(k)
        assert s.ln_wz(12.0) == pytest.approx(a, abs=0.015)
        assert s.speed_exponent == pytest.approx(e, abs=0.06)
        assert s.spread == pytest.approx(SIGMA, rel=0.2)
        assert s.n == 200 and 8.0 <= s.speed_min_mps < s.speed_max_mps <= 18.0
    for veh, eff in VEH.items():
        assert b.vehicles[veh] == pytest.approx(eff, abs=0.01)
    p = b.provenance
    assert p['n_bags'] == 30 and p['first_date'] == '2023-11-15'
    assert p['last_date'] == '2023-11-24' and p['schema_version'] == SCHEMA_VERSION


def test_a_few_bad_runs_do_not_move_the_robust_fit(tmp_path):
    ds = write_dataset(tmp_path, outliers=12)          # 6 % of the runs at 3x
    robust = fit_baseline(ds, line=LINE)
    plain = fit_baseline(ds, line=LINE, robust=False)
    a, _ = truth(0)
    # the outliers' pull on a mean is 0.06 x ln 3 = 0.066 in ln W_z; Huber bounds it
    assert abs(robust.segments['S01'].ln_wz(12.0) - a) < 0.02
    assert abs(plain.segments['S01'].ln_wz(12.0) - a) > 0.04
    assert robust.segments['S01'].spread == pytest.approx(SIGMA, rel=0.3)


def test_too_few_traverses_fall_back_and_say_so(tmp_path):
    b = fit_baseline(write_dataset(tmp_path, short={'S03': 12}), line=LINE, min_traverses=20)
    assert set(b.segments) == {'S01', 'S02'}
    assert b.fallback['S03'] == '12 traverses, fewer than 20'
    with pytest.raises(InputError, match='S01: 200 traverses, fewer than 300'):
        fit_baseline(tmp_path, line=LINE, min_traverses=300)


def test_exclude_flagged_leaves_a_degrading_segment_to_the_fallback(tmp_path):
    ds = write_dataset(tmp_path, trend={'S02': 0.03})          # +3 % W_z per day
    assert 'S02' in fit_baseline(ds, line=LINE).segments
    b = fit_baseline(ds, line=LINE, exclude_flagged=True)
    assert set(b.segments) == {'S01', 'S03'}
    why = b.fallback['S02']
    assert why.startswith('flagged by the degradation rule (+') and why.endswith(' %/day)')
    # the rule sees the ratio to a constant prediction, so the speed scatter (b x 0.2 in ln)
    # is its noise: its Theil-Sen slope is +3 %/day within a few standard errors (0.6 %/day)
    assert 1.0 < float(why.split('(')[1].split(' ')[0]) < 5.0


def test_period_options_pick_the_days(tmp_path):
    ds = write_dataset(tmp_path)
    b = fit_baseline(ds, line=LINE, since='2023-11-17', until='2023-11-18')
    assert b.provenance['first_date'] == '2023-11-17'
    assert b.provenance['last_date'] == '2023-11-18'
    assert b.segments['S01'].n == 40                  # 2 of 10 days, 20 traverses each
    with pytest.raises(InputError, match='since'):
        fit_baseline(ds, line=LINE, since='17.11.2023')
    with pytest.raises(InputError, match="line 'tehran_line1'"):
        fit_baseline(ds, line='tehran_line1')


def _doc(**change):
    seg = {'segment_id': 'S01', 'ln_wz_ref': math.log(1.5), 'speed_ref_mps': 12.0,
           'speed_exponent': 1.0, 'spread': 0.05, 'n': 100, 'speed_min_mps': 8.0,
           'speed_max_mps': 18.0}
    seg.update(change.pop('seg', {}))
    doc = {'format': 'trc_monitor/baseline', 'schema_version': 1, 'line': LINE,
           'version': 'baseline test', 'vehicles': {'train00': 0.1}, 'segments': [seg],
           'fallback': {'S02': '3 traverses, fewer than 20'}}
    doc.update(change)
    return doc


@pytest.mark.parametrize('change, match', [
    ({'line': 'tehran_line1'}, "for line 'tehran_line1', not 'isfahan_line1'"),
    ({'schema_version': SCHEMA_VERSION + 1}, f'schema_version={SCHEMA_VERSION + 1} is newer'),
    ({'seg': {'spread': math.nan}}, "segment 'S01': spread=nan must be a finite number"),
    ({'seg': {'spread': -0.05}}, "segment 'S01': spread=-0.05 must be > 0"),
    ({'seg': {'n': 0}}, "segment 'S01': n=0: an empty segment"),
    ({'format': 'trc_monitor/prediction-table/1'}, 'format must be'),
])
def test_bad_baselines_are_one_error_naming_what_is_wrong(tmp_path, change, match):
    f = tmp_path / 'b.json'
    f.write_text(json.dumps(_doc(**change)), encoding='utf-8')
    with pytest.raises(CatalogError, match=match):
        read_baseline(f, line=LINE)


def test_a_baseline_survives_its_file():
    b = baseline_from_dict(_doc())
    assert baseline_from_dict(json.loads(json.dumps(baseline_to_dict(b)))) == b


def test_store_answers_from_the_baseline_and_the_fallback_elsewhere():
    line = get_line(LINE)
    b = baseline_from_dict(_doc())
    store = PredictionStore(line)
    store.use_paper_model(get_vehicle('isfahan_metro'))
    assert store.load_baseline(b, vehicle_id='train00') == []
    hit = store.lookup('S01', 12.0 * 1.2)
    # ln W_z = ln 1.5 + 1.0 ln 1.2 + 0.1 (train00)
    assert hit.wz == pytest.approx(1.5 * 1.2 * math.exp(0.1))
    assert hit.source == SOURCE_BASELINE and hit.spread == 0.05 and not hit.extrapolated
    assert store.lookup('S01', 20.0).extrapolated          # beyond the 18 m/s seen
    other = store.lookup('S02', 12.0)                      # fallback: the paper model
    assert other.source == SOURCE_PAPER_MODEL and other.spread is None


def test_z_rule_in_units_of_the_spread():
    eng = AlertEngine(AlertSettings(deviation_z_warn=3.0, deviation_z_error=5.0,
                                    deviation_min_ratio=0.05))
    sig = 0.05

    def level(z, seg='S01'):
        out = eng.traverse(t_ns=1, segment_id=seg, wz_measured=math.exp(z * sig),
                           wz_predicted=1.0, spread=sig)
        return out[-1].level if out else None

    assert level(2.9) is None                 # below 3 spreads: still OK, nothing changes
    assert level(3.1) == WARN                 # +16.8 %: 3.1 spreads
    assert level(5.2) == ERROR
    assert level(2.4) == OK                   # below warn - hysteresis (2.5): clears
    tight = AlertEngine(AlertSettings(deviation_min_ratio=0.05))
    # 10 spreads of a 0.4 % spread is a 4 % rise: under the minimum ratio, no alert
    assert tight.traverse(t_ns=1, segment_id='S01', wz_measured=math.exp(10 * 0.004),
                          wz_predicted=1.0, spread=0.004) == []


def test_config_chain_and_a_bad_baseline_on_the_fallback(tmp_path):
    f = tmp_path / 'b.json'
    f.write_text(json.dumps(_doc(line='tehran_line1')), encoding='utf-8')
    cfg = build_config({'prediction_source': 'baseline', 'prediction_baseline': str(f),
                        'prediction_fallback': 'paper_model'})
    assert cfg.prediction_chain == ('baseline', 'paper_model')
    with pytest.raises(CatalogError, match="not 'isfahan_line1'"):
        make_store(cfg)
    problems = []
    store = make_store(cfg, problems=problems)           # the node's way: keep running
    assert len(problems) == 1 and "for line 'tehran_line1'" in problems[0]
    assert store.lookup('S01', 12.0).source == SOURCE_PAPER_MODEL
    for values, match in (({'prediction_source': 'baseline'}, 'needs prediction_baseline'),
                          ({'prediction_fallback': 'refit'}, 'both paper_model and refit'),
                          ({'prediction_fallback': 'paper_model'}, 'repeats'),
                          ({'prediction_fallback': 'tabel'}, "'tabel' must be one of")):
        with pytest.raises(InputError, match=match):
            build_config(values)


def test_cli_fleet_baseline_writes_a_file_the_monitor_reads(tmp_path, capsys):
    ds = write_dataset(tmp_path / 'ds')
    out = tmp_path / 'baseline.json'
    assert main(['fleet-baseline', str(ds), '--line', LINE, '--out', str(out)]) == 0
    b = read_baseline(out, line=LINE)
    assert set(b.segments) == {'S01', 'S02', 'S03'}
    assert main(['fleet-baseline', str(ds), '--line', LINE, '--out', str(out),
                 '--until', 'x']) == 2
    err = capsys.readouterr().err
    assert err.startswith('error: ') and "until='x'" in err and 'Traceback' not in err


def test_a_baseline_as_speed_curves_keeps_its_level_and_spread():
    # what interaction_sim publishes as SegmentPrediction, back in the monitor's store
    b = baseline_from_dict(_doc())
    store = PredictionStore(get_line(LINE))
    store.load_table(baseline_table(b, vehicle_id='train00'))
    hit = store.lookup('S01', 12.0)
    assert hit.source == SOURCE_BASELINE
    # 12 m/s sits between grid speeds: linear interpolation of a power 1 curve is exact
    assert hit.wz == pytest.approx(1.5 * math.exp(0.1), rel=1e-9)
    assert hit.spread == pytest.approx(0.05, rel=1e-9)
    assert not hit.extrapolated and store.lookup('S01', 19.0).extrapolated


def test_fleet_report_draws_the_evaluation_bars(tmp_path):
    from trc_monitor.app.fleet.report import fleet_report
    ds = write_dataset(tmp_path / 'ds', n_per_seg=30)
    ev = {'results': {'baseline': {'healthy': 100, 'false_alarms_per_1000': 0.0,
                                   'worn_first_alert': 7, 'step_first_alert': 1},
                      'paper model': {'healthy': 100, 'false_alarms_per_1000': 300.0,
                                      'worn_first_alert': None, 'step_first_alert': 2}}}
    fleet_report(ds, tmp_path / 'r.html', evaluation=ev)
    text = (tmp_path / 'r.html').read_text()
    assert '<td>paper model</td><td>100</td><td>300</td><td>none</td><td>2</td>' in text
    assert (tmp_path / 'r_baseline_evaluation.png').stat().st_size > 1000
