"""A measured rail profile (CSV) instead of a random one: reading, extension, and use."""
from dataclasses import replace

import numpy as np
import pytest

from trc_monitor.base.errors import InputError
from trc_monitor.catalog.lines import get_line
from trc_monitor.catalog.vehicles import get_vehicle
from trc_monitor.simulation.irregularity import (
    Profile,
    extend_profile,
    random_profile,
    read_profile,
)
from trc_monitor.simulation.model import (
    load_sim_config,
    profile_seed,
    simulate_line,
    simulate_segment,
)


def write_csv(path, x, r_m):
    lines = ['chainage_m,amplitude_mm'] + [f'{float(a)!r},{float(b) * 1e3!r}'
                                           for a, b in zip(x, r_m)]
    path.write_text('\n'.join(lines) + '\n')
    return path


def test_read_keeps_line_chainage_and_mm(tmp_path):
    p = write_csv(tmp_path / 'p.csv', [100.0, 100.5, 101.0], [0.001, -0.002, 0.0005])
    prof = read_profile(p)
    assert prof.x_m.tolist() == [100.0, 100.5, 101.0]
    assert prof.r_m.tolist() == pytest.approx([0.001, -0.002, 0.0005])


def test_extension_keeps_the_measured_values_and_is_smooth():
    x = np.arange(50.0, 90.0, 0.05)
    prof = Profile(x_m=x, r_m=0.002 * np.sin(x), source='m')
    ext = extend_profile(prof, start_m=10.0, end_m=120.0, taper_m=10.0)
    inside = (ext.x_m >= 50.0) & (ext.x_m <= x[-1])
    assert np.array_equal(ext.r_m[inside], prof.r_m)
    assert ext.x_m[0] == 10.0 and ext.x_m[-1] >= 120.0 and np.all(np.diff(ext.x_m) > 0)
    assert np.all(ext.r_m[ext.x_m <= 40.0] == 0) and np.all(ext.r_m[ext.x_m >= x[-1] + 10] == 0)
    steps = np.abs(np.diff(ext.r_m))
    assert steps.max() <= np.abs(np.diff(prof.r_m)).max() + 1e-12     # no jump at the joins
    assert 'smooth rail beyond' in ext.source


def test_a_measured_profile_equal_to_the_generated_one_gives_the_same_wz(tmp_path):
    """The measured path and the random path agree when they are given the same rail."""
    conf, veh = load_sim_config(), get_vehicle('isfahan_metro')
    line = get_line('isfahan_line1')
    seg = line.segments[1]
    length = line.end_m - line.start_m + conf.settings['settle_m'] + 20.0
    gen = random_profile(length_m=length, severity='low', seed=profile_seed(line.name, 'low', 0))
    x = gen.x_m + line.start_m - conf.settings['settle_m']
    keep = (x >= seg.start_m - 40.0) & (x <= seg.end_m + 20.0)
    csv_path = write_csv(tmp_path / 'rail.csv', x[keep], gen.r_m[keep])
    measured = replace(seg, severity_source=str(csv_path))
    mline = replace(line, segments=(measured,))
    rows = simulate_line(line=mline, vehicle=veh, speeds_kmh=[50.0], seeds=3, conf=conf)
    assert rows[0]['seeds'] == 1 and rows[0]['profile'] == str(csv_path)
    ref = simulate_segment(segment=seg, line=line, vehicle=veh, speed_kmh=50.0, seed=0,
                           conf=conf)
    assert rows[0]['wz_mean'] == pytest.approx(ref.wz, rel=1e-6)


def test_a_profile_that_misses_the_segment_is_refused(tmp_path):
    line = get_line('isfahan_line1')
    seg = line.segments[1]
    p = write_csv(tmp_path / 'short.csv', [seg.start_m + 5.0, seg.end_m], [0.0, 0.0])
    mline = replace(line, segments=(replace(seg, severity_source=str(p)),))
    with pytest.raises(InputError, match='the profile covers 12397-12432 m; segment S02'):
        simulate_line(line=mline, vehicle=get_vehicle('isfahan_metro'), speeds_kmh=[50.0],
                      seeds=1, conf=load_sim_config())
