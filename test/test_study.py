"""trc study: grids, the Dask path with an interruption and a resume, and the refit."""
import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from trc_monitor.app.study.fit import fit_vehicle_polynomial, published_paper_params, refit_track
from trc_monitor.app.study.grid import load_grid
from trc_monitor.app.study.run import ResultStore, run_study
from trc_monitor.app.study.table import Cell, cells
from trc_monitor.base.enums import PredictionSource
from trc_monitor.base.errors import CatalogError
from trc_monitor.cli import main
from trc_monitor.prediction.refit import LOGLIN_NAMES, PAPER_NAMES, Data, paper_form
from trc_monitor.simulation.model import MODEL_VERSION, load_sim_config

ROOT = Path(__file__).resolve().parents[1]
TINY = """schema: trc_monitor/app/study/1
name: tiny
description: a tiny grid
sources: [test]
vehicle: chr3
structure_track: isfahan_fst
length_m: 60.0
seeds: 2
speeds_kmh: [60, 100]
severities: [high]
rail_pads: [soft, 500.0e+6]
resilient_layers: [pu_soft]
subgrades: [medium]
"""


def test_the_paper_grids_expand_to_the_paper_cells():
    g = load_grid(ROOT / 'config/studies/sec41_track.yaml')
    assert len(g.tracks) == 3 * 4 * 3 and len(g.cases()) == 36 * 3 * 10 * 3
    assert g.tracks[0].rail_pad_n_per_m == 15e6 and g.tracks[-1].subgrade_n_per_m2 == 120e6
    d = load_grid(ROOT / 'config/studies/sec42_damping.yaml')
    cs = d.cases()
    assert len(cs) == 3 * (9 + 9) * 3 * 3
    assert {c.dr_primary for c in cs if c.dr_primary is not None} == set(
        1.23 * np.linspace(0, 2, 9).round(12))


@pytest.mark.parametrize('change, match', [
    (('rail_pads: [soft, 500.0e+6]', 'rail_pads: [squishy]'), "'squishy' is not a rail_pad"),
    (('length_m: 60.0', 'length_m: 40.0'), 'lasts 1.44 s at 100 km/h'),
    (('seeds: 2', 'seeds: 0'), 'must be an integer >= 1'),
    (('severities: [high]', 'severities: [awful]'), "'awful' is not one of"),
    (('structure_track: isfahan_fst', 'structure_track: nowhere'),
     "track 'nowhere' is not in the catalog"),
    (('structure_track: isfahan_fst', 'structure_track: table4_case01'), 'has no structure'),
    (('vehicle: chr3', 'vehicle: tgv'), "'tgv'"),
])
def test_bad_grids_name_the_key(tmp_path, change, match):
    p = tmp_path / 'g.yaml'
    p.write_text(TINY.replace(*change))
    with pytest.raises(CatalogError, match=match):
        load_grid(p)


def test_keys_follow_the_inputs_the_model_and_the_settings(tmp_path):
    p = tmp_path / 'g.yaml'
    p.write_text(TINY)
    c = load_grid(p).cases()
    st = load_sim_config().settings
    keys = {x.key(MODEL_VERSION, st) for x in c}
    assert len(keys) == len(c)
    assert c[0].key(MODEL_VERSION + 'x', st) != c[0].key(MODEL_VERSION, st)
    assert c[0].key(MODEL_VERSION, dict(st, dt_s=st['dt_s'] / 2)) != c[0].key(MODEL_VERSION, st)


def test_an_interrupted_study_resumes_to_the_uninterrupted_result(tmp_path):
    grid_file = tmp_path / 'g.yaml'
    grid_file.write_text(TINY)
    grid = load_grid(grid_file)
    first, ran = run_study(grid, tmp_path / 'a', workers=2, max_cases=3)
    assert ran == 3 and len(first) == 3
    assert not list((tmp_path / 'a' / 'cases').glob('*.tmp*'))        # nothing half-written
    rest, ran = run_study(grid, tmp_path / 'a', workers=2)
    assert ran == len(grid.cases()) - 3 and len(rest) == len(grid.cases())
    again, ran = run_study(grid, tmp_path / 'a', workers=2)
    assert ran == 0
    whole, _ = run_study(grid, tmp_path / 'b', workers=1)
    assert [r.wz for r in rest] == [r.wz for r in whole] == [r.wz for r in again]
    cs = cells(whole)
    assert len(cs) == 4 and all(len(c.wz) == 2 for c in cs)
    assert all(c.wz_std > 0 for c in cs)                 # two rails, two values
    # the CLI on the finished study: nothing to run, the table written
    assert main(['study', str(grid_file), '--out', str(tmp_path / 'b'), '--json']) == 0
    assert (tmp_path / 'b' / 'cells.csv').read_text().count('\n') == 5
    assert ResultStore(tmp_path / 'b').has(whole[0].key)


def synthetic_cells(wz_of):
    out = []
    for v, pad, lay, sev in itertools.product([10, 30, 50, 70, 100], [15, 150, 500],
                                              [5, 200, 900, 5000], ['low', 'medium', 'high']):
        w = wz_of(v, pad, lay, sev)
        out.append(Cell(track=f'{pad}/{lay}', rail_pad_n_per_m=pad * 1e6,
                        resilient_layer_n_per_m2=lay * 1e6, subgrade_n_per_m2=60e6,
                        levels=('', '', ''), severity=sev, dr_primary=None, dr_secondary=None,
                        speed_kmh=float(v), wz=(w,)))
    return out


def test_the_refit_recovers_the_coefficients_it_was_made_with():
    true = dict(published_paper_params(), b1=0.25, b3=0.012, s_low=0.5)
    p = np.array([true[k] for k in PAPER_NAMES])

    def paper(v, pad, lay, sev):
        d = Data(v=np.array([v], float), krp=np.array([pad], float), krl=np.array([lay], float),
                 ksg=np.array([60.0]), sev=np.array([['low', 'medium', 'high'].index(sev)]),
                 wz=np.zeros(1))
        return float(paper_form(p, d)[0])

    fit = refit_track(synthetic_cells(paper))
    got = fit.fits['paper']
    assert got.r2 > 1 - 1e-9
    for k in ('s_low', 's_medium', 'b1', 'b3'):
        assert got.params[k] == pytest.approx(true[k], rel=1e-3), k
    assert fit.chosen == 'paper'            # the true family has the lower out-of-sample error

    coef = dict(zip(LOGLIN_NAMES, (-0.6, -0.3, 0.0, 0.2, 0.05, 0.02)))

    def loglin(v, pad, lay, sev):
        return float(np.exp(coef[f'c_{sev}'] + coef['c_speed'] * np.log(v)
                            + coef['c_pad'] * np.log(pad) + coef['c_layer'] * np.log(lay)))

    fit = refit_track(synthetic_cells(loglin))
    for k in ('c_speed', 'c_pad', 'c_layer'):
        assert fit.fits['loglinear'].params[k] == pytest.approx(coef[k], abs=1e-9)
    assert fit.chosen == 'loglinear'


def test_the_vehicle_polynomial_is_recovered():
    true = np.array([3e-11, 1e-10, -1e-7, -3e-6, 1e-4, 0.0484, -0.0633])    # eq. 17
    phi = np.linspace(-100, 100, 9)
    got = fit_vehicle_polynomial(phi, np.polyval(true, phi))
    assert np.polyval(got, phi) == pytest.approx(np.polyval(true, phi), abs=1e-9)
    with pytest.raises(ValueError, match='cannot fit a degree-6'):
        fit_vehicle_polynomial(phi[:5], phi[:5])


def test_study_cli_errors(tmp_path, capsys):
    assert main(['study', str(tmp_path / 'none.yaml')]) == 2
    assert 'error:' in capsys.readouterr().err
    g = tmp_path / 'g.yaml'
    g.write_text(TINY)
    assert main(['study', str(g), '--seeds', '0']) == 2
    assert '--seeds 0 must be >= 1' in capsys.readouterr().err


def cells_41(sub_effect=0.005, flex=0.5, sev_step=0.8):
    """A synthetic §4.1 result with chosen effect sizes (subgrade, track, severity)."""
    out = []
    pads, layers, subs = [15, 150, 500], [5, 200, 900, 5000], [20, 60, 120]
    for v, (i, pad), (j, lay), (k, sub), (m, sev) in itertools.product(
            [10, 40, 70, 100], enumerate(pads), enumerate(layers), enumerate(subs),
            enumerate(['low', 'medium', 'high'])):
        w = (0.8 + 0.006 * v) * (1 + flex * (i * 4 + j) / 11) * (1 + sub_effect * k / 2) \
            * (1 + sev_step) ** m
        out.append(Cell(track=f'{pad}/{lay}/{sub}', rail_pad_n_per_m=pad * 1e6,
                        resilient_layer_n_per_m2=lay * 1e6, subgrade_n_per_m2=sub * 1e6,
                        levels=('', '', ''), severity=sev, dr_primary=None, dr_secondary=None,
                        speed_kmh=float(v), wz=(w, w * 1.01)))
    return out


def test_findings_flag_an_injected_disagreement():
    from trc_monitor.app.study.findings import check_findings
    ok = {f.name: f for f in check_findings(cells_41())}
    assert ok['subgrade stiffness changes TRC by < 2 %'].agree is True
    assert ok['track flexibility changes TRC by up to 70 %'].agree is True
    assert ok['low -> medium severity raises TRC by 70-100 %'].agree is True
    assert ok['TRC rises with speed'].agree is True
    bad = {f.name: f for f in check_findings(cells_41(sub_effect=0.10, sev_step=0.1))}
    assert bad['subgrade stiffness changes TRC by < 2 %'].agree is False
    assert bad['subgrade stiffness changes TRC by < 2 %'].ours == '10.0 %'
    assert bad['low -> medium severity raises TRC by 70-100 %'].agree is False
    assert bad['primary damping changes TRC by at most 16 %'].agree is None   # no such cells


def test_analysis_writes_every_figure_the_refit_and_the_report(tmp_path):
    from trc_monitor.app.study.analyse import analyse
    from trc_monitor.prediction.refit import load_refit
    grid_file = tmp_path / 'g.yaml'
    grid_file.write_text(TINY)
    grid = load_grid(grid_file)
    damp = []
    for tr, v, (attr, ref) in itertools.product(['t1', 't2'], [50.0, 100.0],
                                                [('dr_primary', 1.23), ('dr_secondary', 0.67)]):
        for phi in np.linspace(-100, 100, 9):
            dr = ref * (1 + phi / 100)
            w = 1.2 * (1 + (0.001 if attr == 'dr_primary' else -0.002) * phi)
            damp.append(Cell(track=tr, rail_pad_n_per_m=15e6, resilient_layer_n_per_m2=5e6,
                             subgrade_n_per_m2=60e6, levels=('', '', ''), severity='medium',
                             dr_primary=dr if attr == 'dr_primary' else None,
                             dr_secondary=dr if attr == 'dr_secondary' else None,
                             speed_kmh=v, wz=(w,)))
    summary = analyse(grid, cells_41() + damp, tmp_path)
    for name in ('speed_high.png', 'speed_medium.png', 'speed_low.png', 'damping.png',
                 'variation.png', 'refit.png'):
        assert (tmp_path / name).stat().st_size > 10_000, name
        assert name in (tmp_path / 'report.html').read_text()
    veh = json.loads((tmp_path / 'vehicle_fit.json').read_text())
    # W_z linear in phi: F = 0.1 phi (primary) and -0.2 phi (secondary), recovered
    assert veh['primary']['coefficients_highest_first'][-2] == pytest.approx(0.1, abs=1e-6)
    assert veh['secondary']['coefficients_highest_first'][-2] == pytest.approx(-0.2, abs=1e-6)
    assert summary['cells'] == len(cells_41()) + len(damp)
    model = load_refit(tmp_path / 'refit.json')
    assert model.version.startswith('refit/tiny/')
    assert (tmp_path / 'findings.md').read_text().count('\n') == 9


def test_published_normalisation_is_the_paper_model_and_a_refit_predicts_like_it(
        tmp_path, capsys):
    from trc_monitor.app.study.analyse import analyse
    from trc_monitor.prediction.model import track_coefficient
    from trc_monitor.prediction.severity import ALPHA
    pub = published_paper_params()
    p = np.array([pub[k] for k in PAPER_NAMES])
    for v, pad, lay, sev in [(30, 15.6, 14.5, 'low'), (100, 500, 5000, 'high'),
                             (50, 120, 900, 'medium')]:
        d = Data(v=np.array([v], float), krp=np.array([pad], float), krl=np.array([lay], float),
                 ksg=np.array([60.0]), sev=np.array([['low', 'medium', 'high'].index(sev)]),
                 wz=np.zeros(1))
        assert paper_form(p, d)[0] == pytest.approx(track_coefficient(
            rail_pad_mn_per_m=pad, resilient_layer_mn_per_m=lay, speed_kmh=v,
            alpha=ALPHA[sev]), rel=1e-12)

    def paper(v, pad, lay, sev):
        d = Data(v=np.array([v], float), krp=np.array([pad], float), krl=np.array([lay], float),
                 ksg=np.array([60.0]), sev=np.array([['low', 'medium', 'high'].index(sev)]),
                 wz=np.zeros(1))
        return float(paper_form(p, d)[0])

    grid_file = tmp_path / 'g.yaml'
    grid_file.write_text(TINY)
    analyse(load_grid(grid_file), synthetic_cells(paper), tmp_path)
    args = ['predict', '--track', 'isfahan_fst_hrf', '--vehicle', 'isfahan_metro',
            '--speed-kmh', '50', '--severity', 'low', '--json']
    assert main(args) == 0
    ref = json.loads(capsys.readouterr().out)
    assert main(args + ['--model', str(tmp_path / 'refit.json')]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got['wz_predicted'] == pytest.approx(ref['wz_predicted'], rel=1e-6)
    assert got['model_version'].startswith('refit/tiny/paper')
    assert got['extrapolated'] is False and got['sensitivities'] == []
    # the monitor's store takes the same model
    from trc_monitor.monitor.config import build_config, make_store
    cfg = build_config({'line': 'isfahan_line1', 'vehicle': 'isfahan_metro',
                        'prediction_source': 'refit',
                        'prediction_model': str(tmp_path / 'refit.json')})
    hit = make_store(cfg).lookup('S01', 50 / 3.6)
    assert hit.wz == pytest.approx(ref['wz_predicted'], rel=1e-6)
    assert hit.version.startswith('refit/tiny/paper')
    assert hit.source == PredictionSource.REFIT        # not published as the paper model


def test_a_killed_study_process_resumes_and_loses_nothing(tmp_path):
    """SIGINT to a running ``trc study`` process, then the same command again."""
    import signal
    import subprocess
    import sys
    import time
    grid_file = tmp_path / 'g.yaml'
    grid_file.write_text(TINY.replace('speeds_kmh: [60, 100]', 'speeds_kmh: [30, 40]')
                         .replace('seeds: 2', 'seeds: 3'))   # 12 cases of ~0.4 s
    grid = load_grid(grid_file)
    trc = str(Path(sys.executable).parent / 'trc')
    cmd = [trc, 'study', str(grid_file), '--out', str(tmp_path / 'a'), '--workers', '1']
    # SIGINT as a terminal's Ctrl-C meets it: a test run started in the background (a shell's
    # `&`) ignores SIGINT, and a child would inherit that and run to the end
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    cases = tmp_path / 'a' / 'cases'
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list(cases.glob('*.json'))) < 2:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=60)
    kept = len(list(cases.glob('*.json')))
    assert 2 <= kept < len(grid.cases())               # stopped part-way, results kept
    assert not list(cases.glob('*.tmp*'))
    done = subprocess.run(cmd + ['--json'], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary['complete'] and summary['ran_now'] == len(grid.cases()) - kept
    whole, _ = run_study(grid, tmp_path / 'b', workers=1)
    again, ran = run_study(grid, tmp_path / 'a', workers=1)
    assert ran == 0 and [r.wz for r in again] == [r.wz for r in whole]


def test_an_existing_cluster_by_address(tmp_path):
    """--scheduler: the cases go to a cluster that was already running (and stays up)."""
    import logging

    from dask.distributed import LocalCluster
    grid_file = tmp_path / 'g.yaml'
    grid_file.write_text(TINY.replace('seeds: 2', 'seeds: 1'))
    grid = load_grid(grid_file)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=':0', silence_logs=logging.CRITICAL) as cluster:
        res, ran = run_study(grid, tmp_path / 'a', scheduler=cluster.scheduler_address)
        assert ran == len(grid.cases()) == 4
        assert len(cluster.workers) == 1                     # not closed by the study
    local, _ = run_study(grid, tmp_path / 'b', workers=1)
    assert [r.wz for r in res] == [r.wz for r in local]
