"""The catalogs a fleet worker asks for once per bag are validated once per process
(base/resources.cached_by_content): the same bytes give the value the uncached loaders give,
and any change of a file they were built from (same size and mtime too) gives a new one."""
import os

import pytest

from trc_monitor.base import resources
from trc_monitor.base.errors import CatalogError
from trc_monitor.catalog import lines as lines_mod
from trc_monitor.catalog import vehicles as vehicles_mod
from trc_monitor.catalog.lines import get_line, load_lines
from trc_monitor.catalog.vehicles import get_vehicle, load_vehicles

TRACKS = ('schema: trc_monitor/tracks/1\nlevels:\n  rail_pad_n_per_m: {soft: 15.0e+6}\n'
          '  resilient_layer_n_per_m2: {pu_soft: 5.0e+6}\n  subgrade_n_per_m2: {soft: 20.0e+6}\n'
          'tracks:\n  t1: {description: d, rail_pad_stiffness_n_per_m: 1.5e+8,\n'
          '       resilient_layer_level: pu_soft}\n')
LINES = ('schema: trc_monitor/lines/1\nlines:\n  l:\n    description: d\n    segments:\n'
         '      - {id: A, start_m: 0, end_m: 40, track: t1, profile: prof.csv}\n'
         '      - {id: B, start_m: 40, end_m: 90, track: t1, severity: low}\n')
PROFILE = 'chainage_m,amplitude_mm\n0,0.5\n20,-1.2\n39,1.0\n'


@pytest.fixture
def builds(monkeypatch):
    """Counts the real (uncached) builds of the line and vehicle catalogs, from an empty cache."""
    monkeypatch.setattr(resources, '_built', {})
    calls = []
    for mod, name in ((lines_mod, '_read_lines'), (vehicles_mod, '_read_vehicles')):
        real = getattr(mod, name)

        def counting(*a, _real=real, _name=name):
            calls.append(_name)
            return _real(*a)
        monkeypatch.setattr(mod, name, counting)
    return calls


def _catalog(tmp_path):
    (tmp_path / 'tracks.yaml').write_text(TRACKS)
    (tmp_path / 'lines.yaml').write_text(LINES)
    (tmp_path / 'prof.csv').write_text(PROFILE)
    return tmp_path / 'lines.yaml', tmp_path / 'tracks.yaml'


def _rewrite(path, text):
    """``path`` given ``text`` (of the same length) with its old mtime: only the bytes differ."""
    st = path.stat()
    assert len(text.encode()) == st.st_size
    path.write_text(text)
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))


def test_the_shipped_catalogs_equal_the_uncached_loaders(builds):
    for _ in range(3):
        assert load_lines() == lines_mod._read_lines(resources.config_path('lines.yaml'),
                                                     resources.config_path('tracks.yaml'))
        assert load_vehicles() == vehicles_mod._read_vehicles(
            resources.config_path('vehicles.yaml'))
    # one build each by the cache (the comparisons above called the uncached loaders too)
    assert builds.count('_read_lines') == 1 + 3 and builds.count('_read_vehicles') == 1 + 3
    first = load_lines()
    first.clear()                                   # a caller that edits its dict
    assert get_line('tehran_line1') == load_lines()['tehran_line1']
    assert get_vehicle('isfahan_metro').name == 'isfahan_metro'


def test_same_bytes_same_value_and_each_file_read_is_part_of_the_key(tmp_path, builds):
    p, tp = _catalog(tmp_path)
    a = load_lines(p, tp)['l']
    assert load_lines(p, tp)['l'] is a and builds == ['_read_lines']
    assert a.segments[0].severity.max_amplitude_mm == 1.2
    _rewrite(tmp_path / 'prof.csv', PROFILE.replace('-1.2', '-3.2'))   # the profile: medium
    b = load_lines(p, tp)['l']
    assert b.segments[0].severity.max_amplitude_mm == 3.2 and b.segments[0].severity.name \
        == 'medium'
    _rewrite(tp, TRACKS.replace('1.5e+8', '2.5e+8'))                      # the track catalog
    c = load_lines(p, tp)['l']
    assert c.segments[0].track.rail_pad_stiffness_n_per_m == 2.5e+8
    _rewrite(p, LINES.replace('end_m: 90', 'end_m: 95'))                # the line catalog
    d = load_lines(p, tp)['l']
    assert d.end_m == 95.0
    assert builds == ['_read_lines'] * 4
    assert d == lines_mod._read_lines(p, tp)['l']                       # the uncached value


def test_a_file_gone_or_broken_is_an_error_every_time(tmp_path, builds):
    p, tp = _catalog(tmp_path)
    load_lines(p, tp)
    (tmp_path / 'prof.csv').unlink()
    for _ in range(2):
        with pytest.raises(CatalogError, match='prof.csv: cannot read the profile'):
            load_lines(p, tp)
    (tmp_path / 'prof.csv').write_text(PROFILE)
    assert load_lines(p, tp)['l'].segments[0].severity.max_amplitude_mm == 1.2
    p.write_text(LINES.replace('track: t1, severity', 'track: t9, severity'))
    for _ in range(2):
        with pytest.raises(CatalogError, match="'t9' is not in the track catalog"):
            load_lines(p, tp)


def test_another_config_folder_is_another_catalog(tmp_path, monkeypatch, builds):
    shipped = load_vehicles()
    text = resources.config_path('vehicles.yaml').read_text()
    (tmp_path / 'vehicles.yaml').write_text(text.replace('isfahan_metro:', 'other_metro:', 1))
    monkeypatch.setenv('TRC_MONITOR_CONFIG', str(tmp_path))
    other = load_vehicles()
    assert 'other_metro' in other and 'isfahan_metro' not in other
    assert 'isfahan_metro' in shipped
    monkeypatch.delenv('TRC_MONITOR_CONFIG')
    assert load_vehicles() == shipped


def test_the_cache_is_bounded(tmp_path, builds, monkeypatch):
    monkeypatch.setattr(resources, 'BUILT_CACHE_ENTRIES', 2)
    text = resources.config_path('vehicles.yaml').read_text()
    for i in range(4):
        (tmp_path / f'v{i}.yaml').write_text(text)
        load_vehicles(tmp_path / f'v{i}.yaml')
    assert len(resources._built) == 2
    load_vehicles(tmp_path / 'v0.yaml')              # dropped: built again
    assert builds == ['_read_vehicles'] * 5
