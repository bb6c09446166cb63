"""bags/: every sample recording replays to the results bags/README.md states for it (a check
that the document stays true), and one bag measures what the model simulated (physics)."""
import re
from pathlib import Path

import pytest

from trc_monitor.app.replay import replay_bag
from trc_monitor.storage.reader import open_bag

BAGS = Path(__file__).resolve().parents[1] / 'bags'
ROW = re.compile(r'^\| (S\d+) \| ([\d.]+)–([\d.]+) \| ([\d.]+) \| ([\d.]+) \| ([+-][\d.]+) \| '
                 r'(complete|partial) \|$')


def stated():
    out, name = {}, None
    for line in (BAGS / 'README.md').read_text().splitlines():
        m = re.match(r'^### `(\w+)`$', line)
        if m:
            name = m.group(1)
            out[name] = {'rows': []}
        elif name and (m := re.match(r'^(\d+) Imu and (\d+) Odometry messages; .* (\d+) alerts '
                                     r'raised', line)):
            out[name].update(imu=int(m.group(1)), odom=int(m.group(2)), alerts=int(m.group(3)))
        elif name and (m := ROW.match(line)):
            out[name]['rows'].append(m.groups())
    return out


STATED = stated()


def test_every_bag_is_documented():
    on_disk = {p.name for p in BAGS.iterdir() if p.is_dir()}
    assert on_disk == set(STATED) and len(on_disk) == 4


@pytest.mark.parametrize('name', sorted(STATED))
def test_sample_bag_gives_the_stated_results(name):
    info = open_bag(BAGS / name)
    assert info.custom['trc_monitor.synthetic'].startswith('true')
    res = replay_bag(info).result
    assert (res.imu_topic, res.odom_topic) == ('/imu/data', '/odom')
    want = STATED[name]
    assert res.report.messages == {'/imu/data': want['imu'], '/odom': want['odom']}
    assert sum(a.active for a in res.alerts) == want['alerts']
    assert len(res.segments) == len(want['rows'])
    for s, (sid, a, b, wz, pred, dev, kind) in zip(res.segments, want['rows']):
        assert s.traverse.segment_id == sid
        assert (s.chainage_start_m, s.chainage_end_m) == (float(a), float(b))
        assert round(s.traverse.wz, 3) == float(wz)
        assert round(s.prediction.wz, 3) == float(pred)
        assert round(100 * s.deviation_ratio, 1) == float(dev)
        assert s.traverse.complete == (kind == 'complete')


def test_a_sample_bag_measures_what_the_model_simulated():
    """Independent of the numbers above: the bag's measured W_z per complete traverse against
    the interaction model run segment by segment on the same rail (profile seed 0). The bag
    adds sensor noise, bias and a moving start; the difference stays within 3 %."""
    from trc_monitor.catalog.lines import get_line
    from trc_monitor.catalog.vehicles import get_vehicle
    from trc_monitor.simulation.model import load_sim_config, simulate_segment
    res = replay_bag(BAGS / 'isfahan_line1_50kmh').result
    line, veh, conf = get_line('isfahan_line1'), get_vehicle('isfahan_metro'), load_sim_config()
    done = [s for s in res.segments if s.traverse.complete]
    assert len(done) == 9
    for s in done:
        seg = next(x for x in line.segments if x.segment_id == s.traverse.segment_id)
        alone = simulate_segment(segment=seg, line=line, vehicle=veh, speed_kmh=50.0, seed=0,
                                 conf=conf)
        assert s.traverse.wz == pytest.approx(alone.wz, rel=0.03), seg.segment_id
