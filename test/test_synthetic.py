"""Synthetic recordings: the interaction model -> a bag -> replay gives back the model's W_z."""
import json
from dataclasses import replace

import numpy as np
import pytest

from trc_monitor.app.replay import replay
from trc_monitor.app.synthetic import SensorModel, recording_from_run
from trc_monitor.base.errors import InputError
from trc_monitor.catalog.lines import get_line
from trc_monitor.catalog.vehicles import get_vehicle
from trc_monitor.cli import main
from trc_monitor.monitor.config import build_config, make_store
from trc_monitor.simulation.model import load_sim_config, simulate_run, simulate_segment
from trc_monitor.storage.reader import open_bag
from trc_monitor.storage.writer import write_recording


@pytest.fixture(scope='module')
def short_line():
    line = get_line('isfahan_line1')
    return replace(line, segments=line.segments[1:5])          # S02-S05, 160 m


def test_recording_gives_back_the_per_segment_simulation(tmp_path, short_line):
    conf, veh = load_sim_config(), get_vehicle('isfahan_metro')
    run = simulate_run(line=short_line, vehicle=veh, speed_kmh=50.0, seed=0, conf=conf)
    quiet = SensorModel(noise_density_mps2_per_rthz=0.0, resolution_mps2=2.0 ** -30)
    rec = recording_from_run(run, line_start_m=short_line.start_m, seed=1, sensor=quiet)
    # sensor frame: +x up with gravity, a bias on every axis, nothing on the others
    assert np.mean(rec.accel_mps2[:, 0]) == pytest.approx(9.80665, abs=0.06)
    assert np.std(rec.accel_mps2[:, 1]) == 0.0
    bag = write_recording(tmp_path / 'b', rec)
    cfg = build_config({'line': 'isfahan_line1', 'vehicle': 'isfahan_metro',
                        'vertical_axis': '+x', 'lateral_axis': '-y',
                        'start_chainage_m': short_line.start_m})
    res = replay(open_bag(bag), cfg, make_store(cfg), imu_topic='/imu/data',
                 odom_topic='/odom')
    done = [s for s in res.segments if s.traverse.complete]
    assert [s.traverse.segment_id for s in done] == ['S03', 'S04', 'S05'][:len(done)]
    assert len(done) >= 2
    for s in done:
        seg = next(x for x in short_line.segments if x.segment_id == s.traverse.segment_id)
        alone = simulate_segment(segment=seg, line=short_line, vehicle=veh, speed_kmh=50.0,
                                 seed=0, conf=conf)
        # the segment run starts at rest 30 m before; the line run is already moving
        assert s.traverse.wz == pytest.approx(alone.wz, rel=0.01)   # measured: 0.09, 0.28 %


def test_one_run_needs_one_track_and_severity():
    line = get_line('isfahan_line1')
    mixed = replace(line, segments=(line.segments[0], replace(
        line.segments[1], track=get_line('tehran_line1').segments[0].track)))
    with pytest.raises(InputError, match='one run needs one track and severity'):
        simulate_run(line=mixed, vehicle=get_vehicle('isfahan_metro'), speed_kmh=50.0, seed=0,
                     conf=load_sim_config())


def test_trc_simulate_bag(tmp_path, capsys):
    code = main(['simulate', '--line', 'isfahan_line1', '--vehicle', 'isfahan_metro',
                 '--speeds-kmh', '50', '--seeds', '1', '--segments', 'S01', '--bag',
                 str(tmp_path), '--json'])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc['bags'] == [str(tmp_path / 'isfahan_line1_50kmh')]
    info = open_bag(tmp_path / 'isfahan_line1_50kmh')
    assert info.custom['trc_monitor.vertical_axis'] == '+x'
    assert info.custom['trc_monitor.synthetic'].startswith('true')
    n = {t.name: t.count for t in info.topics}
    # the whole line (400 m at 50 km/h = 28.8 s): IMU at 640 Hz, odometry at 50 Hz
    assert n['/imu/data'] == pytest.approx(28.8 * 640, abs=2)
    assert n['/odom'] == pytest.approx(28.8 * 50, abs=2)
    assert main(['simulate', '--line', 'isfahan_line1', '--vehicle', 'isfahan_metro',
                 '--speeds-kmh', '50', '--segments', 'S01', '--bag', str(tmp_path)]) == 2
    assert 'exists' in capsys.readouterr().err


def test_trc_simulate_histories_with_probes(tmp_path, capsys):
    out = tmp_path / 'h'
    code = main(['simulate', '--line', 'isfahan_line1', '--vehicle', 'isfahan_metro',
                 '--speeds-kmh', '50', '--seeds', '2', '--segments', 'S02', '--histories',
                 str(out), '--probes-m', '12410.2,12900'])
    assert code == 0
    files = sorted(p.name for p in out.iterdir())
    assert files == ['S02_50kmh_seed0.npz', 'S02_50kmh_seed1.npz']
    with np.load(out / files[0]) as z:
        meta = json.loads(str(z['meta']))
        assert meta['segment_id'] == 'S02' and meta['speed_kmh'] == 50.0
        # the carbody centre runs through the segment; the probe near it is snapped to a node
        assert z['chainage_m'][0] == pytest.approx(12392.0, abs=0.05)
        assert z['chainage_m'][-1] == pytest.approx(12432.0, abs=0.05)
        assert z['probe_requested_m'].tolist() == [12410.2]      # 12900 m is far from S02
        assert abs(z['probe_chainage_m'][0] - 12410.2) <= 0.3 + 1e-9
        rail, slab = z['probe0_rail_m'], z['probe0_slab_m']
        assert rail.size == z['probe0_t_s'].size > 100
        # FST: the slab deflects under the passing bogies, the rail more (pad on top)
        assert 0 < slab.max() < rail.max()
        assert z['wheel_acc_mps2'].shape == (z['t_s'].size, 4)
    assert main(['simulate', '--line', 'isfahan_line1', '--vehicle', 'isfahan_metro',
                 '--speeds-kmh', '50', '--segments', 'S02', '--probes-m', '1']) == 2
    assert '--probes-m needs --histories' in capsys.readouterr().err
