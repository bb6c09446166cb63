"""trc calibrate: recovery of known parameters, bad input before any work, the calibrated entry.

Tiny cases: one 24 m segment of isfahan_line1 (S09's rail), a 10 m settling run, a 10 m ring gap
and dt 1/320 s, so one traverse takes a fraction of a second.
"""
from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from trc_monitor.app.calibration import run as calrun
from trc_monitor.app.calibration.entry import write_entries
from trc_monitor.app.calibration.measurements import Measurement, check_against_line, read_table
from trc_monitor.app.calibration.params import free_parameters, full_vehicle, parse_free
from trc_monitor.app.calibration.run import Problem, calibrate, dask_mapper, serial_mapper
from trc_monitor.app.calibration.surface import design, features, fit_surface
from trc_monitor.base.errors import InputError
from trc_monitor.base.resources import config_path
from trc_monitor.catalog.lines import get_line
from trc_monitor.catalog.vehicles import get_vehicle
from trc_monitor.cli import main
from trc_monitor.simulation.model import load_sim_config, side_vehicle, simulate_segment

FAST = {'settle_m': 10.0, 'ramp_m': 5.0, 'dt_s': 1 / 320, 'ring_gap_m': 10.0}
SPEEDS = (30.0, 40.0)
DEFAULT_CS = 1.55e4          # config/simulation.yaml, isfahan_metro secondary damper


@pytest.fixture(scope='module')
def tiny():
    conf = load_sim_config()
    conf = replace(conf, settings=dict(conf.settings, **FAST))
    line = get_line('isfahan_line1')
    seg = next(s for s in line.segments if s.segment_id == 'S09')
    seg = replace(seg, end_m=seg.start_m + 24.0)
    return replace(line, segments=(seg,)), get_vehicle('isfahan_metro'), conf


def _mean_wz(line, vehicle, conf, speed, seeds):
    seg = line.segments[0]
    return float(np.mean([simulate_segment(segment=seg, line=line, vehicle=vehicle,
                                           speed_kmh=speed, seed=k, conf=conf).wz
                          for k in seeds]))


def _problem(tiny, ms, specs, seeds=3):
    line, vehicle, conf = tiny
    params = free_parameters(specs, vehicle=vehicle, track=line.segments[0].track, conf=conf)
    track = line.segments[0].track if any(p.kind == 'track' for p in params) else None
    return Problem(line=line, vehicle=full_vehicle(vehicle, conf), track=track, params=params,
                   measurements=tuple(ms), seeds=seeds, conf=conf)


def test_design_and_surface_recover_a_known_quadratic():
    u = design(3)
    assert len(u) == 2 ** 3 + 2 * 3 + 1
    rng = np.random.default_rng(1)
    coef = rng.normal(size=(features(u).shape[1], 2)) * 0.1
    surf = fit_surface(u, np.exp(features(u) @ coef))
    assert np.allclose(surf.coef, coef, atol=1e-10)
    assert np.all(surf.rms_log < 1e-10)


def test_the_minimum_and_range_on_a_known_surface():
    from trc_monitor.app.calibration.surface import PROFILE_POINTS, Misfit, Surface, fit
    # log W = a + b u: chi2 = ((exp(a + b u) - w) / sigma)^2 is 0 at u* = (ln w - a) / b and
    # 1 where exp(a + b u) = w -/+ sigma
    a, b, w, sig = 0.0, 0.2, 1.05, 0.03
    surf = Surface(coef=np.array([[a], [b], [0.0]]), rms_log=np.zeros(1))
    f = Misfit(surface=surf, case_index=np.array([0]), wz=np.array([w]),
               sigma=np.array([sig]))
    r = fit(f, design(1))
    assert r.u_best[0] == pytest.approx((np.log(w) - a) / b, abs=1e-5)
    step = 2.0 / (PROFILE_POINTS - 1)
    lo, hi = r.ranges[0]
    assert lo == pytest.approx((np.log(w - sig) - a) / b, abs=step)
    assert hi == pytest.approx((np.log(w + sig) - a) / b, abs=step)
    lo95, hi95 = r.ranges95[0]
    assert hi95 == pytest.approx((np.log(w + 2 * sig) - a) / b, abs=step)


def _made_with(tiny, cs):
    line, vehicle, conf = tiny
    made = full_vehicle(vehicle, conf)
    return replace(made, secondary=replace(made.secondary, damping_n_s_per_m=cs))


def test_synthetic_recordings_on_the_same_rails_recover_the_damping_exactly(tiny, tmp_path):
    """Common random numbers: recordings on the calibration's own rails (seeds 0-2) leave
    only the surface's approximation between the fit and the truth."""
    line, _, conf = tiny
    truth = 0.45 * DEFAULT_CS
    ms = [Measurement(source='synthetic', line=line.name, segment_id='S09', speed_kmh=v,
                      wz=_mean_wz(line, _made_with(tiny, truth), conf, v, range(3)))
          for v in SPEEDS]
    cal = calibrate(_problem(tiny, ms, [('secondary.damping_n_s_per_m', 3e3, 6e4)]),
                    tmp_path / 'out', mapper=serial_mapper)
    (lo, hi), = cal.ranges
    assert cal.values[0] == pytest.approx(truth, rel=0.1)
    assert lo <= truth <= hi
    assert cal.chi2_fitted < 0.05 < cal.chi2_default
    # the surface agrees with the model itself at the optimum within the seed spread
    assert np.all(np.abs(cal.surface_at_fit - cal.fitted[0]) < cal.sigma)


def test_synthetic_recordings_on_other_rails_fall_in_the_stated_range(tiny, tmp_path):
    """Recordings on rails the calibration never saw (seeds 10-13): the truth lies in the
    stated 95 % range; the 24 m segment's seed spread (about 8 % of W_z) is what limits it."""
    line, _, conf = tiny
    truth = 0.45 * DEFAULT_CS
    ms = [Measurement(source='synthetic', line=line.name, segment_id='S09', speed_kmh=v,
                      wz=_mean_wz(line, _made_with(tiny, truth), conf, v, range(10, 14)))
          for v in SPEEDS]
    cal = calibrate(_problem(tiny, ms, [('secondary.damping_n_s_per_m', 3e3, 6e4)]),
                    tmp_path / 'out', mapper=serial_mapper)
    (lo, hi), = cal.ranges95
    assert lo <= truth <= hi, (lo, cal.values, hi)
    assert hi < 6e4                              # the range says something


def test_a_parameter_the_data_do_not_see_is_reported_unpinned(tiny, tmp_path):
    line, vehicle, conf = tiny
    # the subgrade stiffness moves W_z by 0.4 % over the paper's soft-hard range
    # (docs/study.md), far less than the seed spread: no value is preferred
    base = full_vehicle(vehicle, conf)
    ms = [Measurement(source='synthetic', line=line.name, segment_id='S09', speed_kmh=v,
                      wz=_mean_wz(line, base, conf, v, range(20, 24))) for v in SPEEDS]
    cal = calibrate(_problem(tiny, ms, [('subgrade_stiffness_n_per_m2', 6.55e7, 2.62e8)]),
                    tmp_path / 'out', mapper=serial_mapper)
    assert cal.pinned[0].startswith('not pinned down')


def test_the_dask_path_resumes_and_gives_the_serial_result(tiny, tmp_path):
    line, vehicle, conf = tiny
    ms = [Measurement(source='t', line=line.name, segment_id='S09', speed_kmh=30.0, wz=0.8)]
    pr = _problem(tiny, ms, [('secondary.damping_n_s_per_m', 5e3, 4e4)], seeds=2)
    serial = calibrate(pr, tmp_path / 'a', mapper=serial_mapper)
    files = sorted((tmp_path / 'a' / 'cases').glob('*.json'))
    assert len(files) == serial.traverses
    for f in files[::2]:                         # an interruption lost half of them
        f.unlink()
    resumed = calibrate(pr, tmp_path / 'a', mapper=dask_mapper(None, 2))
    assert resumed.traverses_run == len(files[::2])
    assert resumed.values == serial.values
    assert np.array_equal(resumed.fitted[0], serial.fitted[0])
    assert not list((tmp_path / 'a' / 'cases').glob('*.tmp*'))


@pytest.mark.parametrize('spec, match', [
    (('secondary.damping_n_s_per_m', 2e4, 4e4), 'exclude the default 15500'),
    (('secondary_damper', 1e3, 1e5), "'secondary_damper' is not a parameter of the model"),
    (('carbody_mass_kg', 3e4, 2e4), 'must be 0 < lo < hi'),
])
def test_bad_parameters_are_refused(tiny, spec, match):
    line, vehicle, conf = tiny
    with pytest.raises(InputError, match=match):
        free_parameters([spec], vehicle=vehicle, track=line.segments[0].track, conf=conf)


def test_bad_recordings_are_refused(tiny):
    line, _, _ = tiny
    ok = Measurement(source='t.yaml: measurements[0]', line=line.name, segment_id='S09',
                     speed_kmh=30.0, wz=0.9)
    with pytest.raises(InputError, match="a recording of line 'tehran_line1'"):
        check_against_line([replace(ok, line='tehran_line1')], line)
    with pytest.raises(InputError, match="segment 'S11' is not a segment"):
        check_against_line([replace(ok, segment_id='S11')], line)
    # 24 m at 60 km/h is 1.44 s: shorter than Sperling's 2 s window
    with pytest.raises(InputError, match='lasts 1.44 s'):
        check_against_line([replace(ok, speed_kmh=60.0)], line)
    limited = replace(line, segments=(replace(line.segments[0], speed_limit_kmh=25.0),))
    with pytest.raises(InputError, match='above the speed limit of segment S09'):
        check_against_line([ok], limited)
    with pytest.raises(InputError, match='no measurement to fit'):
        check_against_line([replace(ok, use='holdout')], line)


def test_parse_free():
    assert parse_free('carbody_mass_kg=1e4:3e4') == ('carbody_mass_kg', 1e4, 3e4)
    with pytest.raises(InputError, match='NAME=LO:HI'):
        parse_free('carbody_mass_kg=1e4')


def test_tables_yaml_and_csv(tmp_path):
    y = tmp_path / 't.yaml'
    y.write_text('schema: trc_monitor/measurements/1\nline: tehran_line1\nmeasurements:\n'
                 '  - {segment: S11, speed_kmh: 30, wz: 1.44}\n'
                 '  - {segment: S11, speed_kmh: 50, wz: 1.58, use: holdout}\n')
    c = tmp_path / 't.csv'
    c.write_text('# Table 7\nline,segment,speed_kmh,wz,use\ntehran_line1,S11,30,1.44,fit\n'
                 'tehran_line1,S11,50,1.58,holdout\n')
    a, b = read_table(y), read_table(c)
    assert [(m.line, m.segment_id, m.speed_kmh, m.wz, m.use) for m in a] == \
        [(m.line, m.segment_id, m.speed_kmh, m.wz, m.use) for m in b] == \
        [('tehran_line1', 'S11', 30.0, 1.44, 'fit'), ('tehran_line1', 'S11', 50.0, 1.58,
                                                       'holdout')]
    c.write_text('line,segment,speed_kmh,wz\ntehran_line1,S11,30,fast\n')
    with pytest.raises(Exception, match="row 1: wz='fast' is not a number"):
        read_table(c)


def _cli_error(argv, capsys, monkeypatch):
    def no_simulation(case):          # every one of these must fail before simulating
        raise AssertionError('simulated')
    monkeypatch.setattr(calrun, 'run_cal_case', no_simulation)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('error: ')
    return err[0]


def test_cli_bad_input_is_one_error_before_any_simulation(tmp_path, capsys, monkeypatch):
    t = tmp_path / 't.yaml'
    t.write_text('schema: trc_monitor/measurements/1\nline: tehran_line1\nmeasurements:\n'
                 '  - {segment: S11, speed_kmh: 30, wz: 1.44}\n')
    base = ['calibrate', str(t), '--out', str(tmp_path / 'o'), '--vehicle', 'isfahan_metro']
    free = ['--free', 'secondary.damping_n_s_per_m=5e3:5e4']
    assert "recording of line 'tehran_line1'" in _cli_error(
        base + ['--line', 'isfahan_line1'] + free, capsys, monkeypatch)
    assert 'exclude the default' in _cli_error(
        base + ['--line', 'tehran_line1', '--free', 'secondary.damping_n_s_per_m=2e4:5e4'],
        capsys, monkeypatch)
    assert "'pad' is not a parameter" in _cli_error(
        base + ['--line', 'tehran_line1', '--free', 'pad=1e6:1e9'], capsys, monkeypatch)
    assert 'is already a vehicle' in _cli_error(
        base + ['--line', 'tehran_line1', '--name', 'chr3'] + free, capsys, monkeypatch)
    assert '--seeds 1 must be' in _cli_error(
        base + ['--line', 'tehran_line1'] + free + ['--seeds', '1'], capsys, monkeypatch)
    assert not (tmp_path / 'o' / 'cases').exists()


def test_the_calibrated_entry_loads_and_trc_simulate_uses_it(tiny, tmp_path, capsys,
                                                             monkeypatch):
    line, vehicle, conf = tiny
    ms = [Measurement(source='t', line=line.name, segment_id='S09', speed_kmh=30.0, wz=0.7)]
    pr = _problem(tiny, ms, [('secondary.damping_n_s_per_m', 5e3, 4e4),
                             ('resilient_layer_stiffness_n_per_m2', 7e6, 3e7)], seeds=2)
    cal = calibrate(pr, tmp_path / 'out', mapper=serial_mapper)
    cat = tmp_path / 'site'
    files = write_entries(cal, cat, name='isf_cal', date='2026-12-15', recordings=['t.yaml'])
    assert sorted(f.name for f in files) == ['lines.yaml', 'tracks.yaml', 'vehicles.yaml']
    # the fast settings for trc simulate too: a site folder may hold simulation.yaml
    sim = yaml.safe_load(config_path('simulation.yaml').read_text())
    sim['settings'].update(FAST)
    (cat / 'simulation.yaml').write_text(yaml.safe_dump(sim))
    monkeypatch.setenv('TRC_MONITOR_CONFIG', str(cat))
    v = get_vehicle('isf_cal')
    assert v.secondary.damping_n_s_per_m == pytest.approx(cal.values[0], rel=1e-12)
    assert any('calibrated by trc calibrate' in s and '2026-12-15' in s for s in v.sources)
    assert get_vehicle('isfahan_metro').carbody_pitch_inertia_kg_m2 is None   # untouched
    cline = get_line('isf_cal')
    seg = next(s for s in cline.segments if s.segment_id == 'S09')
    assert seg.track.name == 'isf_cal'
    assert seg.track.resilient_layer_stiffness_n_per_m2 == pytest.approx(cal.values[1])
    assert seg.track.structure.resilient_layer.stiffness_n_per_m2 == pytest.approx(
        cal.values[1])
    # the entry simulates exactly as the fitted vehicle did, without any estimate
    fitted, fitted_t = calrun.apply(pr.params, cal.values, vehicle=pr.vehicle, track=pr.track)
    assert side_vehicle(v, load_sim_config()) == side_vehicle(fitted, conf)
    out = tmp_path / 'table.json'
    assert main(['simulate', '--line', 'isf_cal', '--vehicle', 'isf_cal',
                 '--speeds-kmh', '30', '--seeds', '1', '--segments', 'S09',
                 '--out', str(out)]) == 0
    row, = json.loads(out.read_text())['segments']
    fitted_track = replace(fitted_t, name='isf_cal')
    one = replace(seg, track=fitted_track)            # trc simulate --segments keeps only S09
    want = simulate_segment(segment=one, line=replace(cline, segments=(one,)),
                            vehicle=fitted, speed_kmh=30.0, seed=0, conf=conf).wz
    assert row['wz_mean'] == pytest.approx(want, rel=1e-12)
    # interaction_sim takes the entry like any other: its table for S09 equals trc simulate's
    assert _interaction_sim_wz(monkeypatch, line='isf_cal', vehicle='isf_cal',
                               segment_id='S09') == pytest.approx(row['wz_mean'], rel=1e-12)
    # the shipped catalog is unchanged
    monkeypatch.delenv('TRC_MONITOR_CONFIG')
    with pytest.raises(Exception, match="'isf_cal' is not in the catalog"):
        get_vehicle('isf_cal')


def test_cli_runs_a_tiny_calibration_end_to_end(tmp_path, capsys, monkeypatch):
    site = tmp_path / 'site'
    site.mkdir()
    sim = yaml.safe_load(config_path('simulation.yaml').read_text())
    sim['settings'].update(FAST)
    (site / 'simulation.yaml').write_text(yaml.safe_dump(sim))
    monkeypatch.setenv('TRC_MONITOR_CONFIG', str(site))
    t = tmp_path / 't.csv'
    t.write_text('line,segment,speed_kmh,wz\nisfahan_line1,S09,30,0.85\n')
    assert main(['calibrate', str(t), '--line', 'isfahan_line1', '--vehicle', 'isfahan_metro',
                 '--free', 'secondary.damping_n_s_per_m=5e3:5e4', '--seeds', '2',
                 '--workers', '0', '--out', str(tmp_path / 'o'), '--json']) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep['parameters'][0]['name'] == 'secondary.damping_n_s_per_m'
    assert rep['residuals'][0]['measured_wz'] == 0.85
    assert Path(rep['catalog_files'][0]).is_file()
    assert (tmp_path / 'o' / 'calibration.json').is_file()


def test_a_bag_gives_its_segment_traverses_as_measurements(tmp_path):
    from trc_monitor.app.calibration.measurements import read_recordings
    from trc_monitor.app.synthetic import SensorModel, recording_from_run
    from trc_monitor.simulation.model import simulate_run
    from trc_monitor.storage.writer import write_recording
    conf, veh = load_sim_config(), get_vehicle('isfahan_metro')
    full = get_line('isfahan_line1')
    short = replace(full, segments=full.segments[1:5])          # S02-S05, 160 m
    run = simulate_run(line=short, vehicle=veh, speed_kmh=50.0, seed=0, conf=conf)
    quiet = SensorModel(noise_density_mps2_per_rthz=0.0, resolution_mps2=2.0 ** -30)
    custom = {'trc_monitor.line': 'isfahan_line1', 'trc_monitor.vehicle': 'isfahan_metro',
              'trc_monitor.vertical_axis': '+x', 'trc_monitor.lateral_axis': '-y',
              'trc_monitor.start_chainage_m': repr(short.start_m)}
    rec = recording_from_run(run, line_start_m=short.start_m, seed=1, sensor=quiet,
                             custom=custom)
    bag = write_recording(tmp_path / 'b', rec)
    ms = read_recordings([str(bag)])
    assert {m.line for m in ms} == {'isfahan_line1'}
    assert [m.speed_kmh for m in ms] == [50.0] * len(ms)
    assert 2 <= len(ms) and {m.segment_id for m in ms} <= {'S03', 'S04', 'S05'}
    for m in ms:          # the monitor's W_z of the recording is the model's (test_synthetic)
        seg = next(s for s in short.segments if s.segment_id == m.segment_id)
        alone = simulate_segment(segment=seg, line=short, vehicle=veh, speed_kmh=50.0, seed=0,
                                 conf=conf)
        assert m.wz == pytest.approx(alone.wz, rel=0.01)
    check_against_line(ms, full)


def _interaction_sim_wz(monkeypatch, *, line, vehicle, segment_id):
    """W_z at 30 km/h, 1 seed, that the interaction_sim node publishes for one segment."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from trc_monitor_msgs.msg import SegmentPrediction

    import trc_monitor.ros.interaction_sim as sim
    from trc_monitor.ros.comfort_monitor import LATCHED_QOS
    real = sim.simulate_table

    def one_segment(*, line, **kw):
        keep = tuple(s for s in line.segments if s.segment_id == segment_id)
        return real(line=replace(line, segments=keep), **kw)

    monkeypatch.setattr(sim, 'simulate_table', one_segment)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        got = []
        other = rclpy.create_node('cal_listener', context=ctx)
        other.create_subscription(SegmentPrediction, 'trc/segment_prediction', got.append,
                                  LATCHED_QOS)
        node = sim.InteractionSim(context=ctx, parameter_overrides=[
            Parameter('line', value=line), Parameter('vehicle', value=vehicle),
            Parameter('speeds_kmh', value=[30.0]), Parameter('seeds', value=1)])
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(other)
        ex.add_node(node)
        try:
            import time
            end = time.monotonic() + 120
            while not got and node.error is None and time.monotonic() < end:
                ex.spin_once(timeout_sec=0.05)
            assert node.error is None and [m.segment_id for m in got] == [segment_id]
            return got[0].wz_mean[0]
        finally:
            node.destroy_node()
            other.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
