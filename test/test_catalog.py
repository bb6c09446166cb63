"""The shipped catalogs against the paper's tables, and one clear error per kind of bad file."""
import pytest

from trc_monitor.base.errors import CatalogError
from trc_monitor.base.resources import config_path
from trc_monitor.catalog.lines import load_lines
from trc_monitor.catalog.tracks import load_tracks
from trc_monitor.catalog.vehicles import get_vehicle, load_vehicles

# Paper Table 3 (MN/m) and the Table 4 layout: rows = rail pad, columns = resilient layer.
PADS = {'soft': 15.0, 'medium': 150.0, 'hard': 500.0}
LAYERS = {'pu_soft': 5.0, 'pu_hard': 200.0, 'cam_soft': 900.0, 'cam_hard': 5000.0}


def test_table4_cases_are_the_twelve_combinations():
    tracks = load_tracks().tracks
    n = 0
    for pad in PADS.values():
        for layer in LAYERS.values():
            n += 1
            t = tracks[f'table4_case{n:02d}']
            assert (t.rail_pad_mn_per_m, t.resilient_layer_mn_per_m) == (pad, layer)
    # Table 5: soft 15/5, medium 150/200, hard 500/900 MN/m.
    for name, pad, layer in (('soft', 15, 5), ('medium', 150, 200), ('hard', 500, 900)):
        t = tracks[f'table5_{name}']
        assert (t.rail_pad_mn_per_m, t.resilient_layer_mn_per_m) == (pad, layer)
    assert load_tracks().levels['subgrade_n_per_m2'] == {'soft': 20e6, 'medium': 60e6,
                                                          'hard': 120e6}


def test_isfahan_structure_follows_table1():
    s = load_tracks().tracks['isfahan_fst'].structure
    assert s.rail.flexural_rigidity_n_m2 == 3819900.0 and s.rail.mass_kg_per_m == 49.69
    # Half of a 2.6 m x 0.4 m slab of 35 GPa and 2500 kg/m^3 under one rail.
    assert s.slab.flexural_rigidity_n_m2 == pytest.approx(35e9 * 1.3 * 0.4 ** 3 / 12, rel=1e-5)
    assert s.slab.mass_kg_per_m == pytest.approx(2500 * 1.3 * 0.4)
    assert s.base.flexural_rigidity_n_m2 == pytest.approx(33e9 * 1.3 * 0.3 ** 3 / 12, rel=1e-5)
    # Table 6's 14.5 MN/m is the Sylomer mat E_dyn/t over half the slab width, per metre.
    assert s.resilient_layer.stiffness_n_per_m2 == pytest.approx(2.8e5 / 0.025 * 1.3, rel=5e-3)
    assert s.resilient_layer.damping_n_s_per_m2 == pytest.approx(243549 * 1.3, rel=1e-6)


def test_vehicles_follow_tables_2_and_6():
    isf, teh = get_vehicle('isfahan_metro'), get_vehicle('tehran_metro')
    assert (isf.carbody_mass_kg, isf.bogie_mass_kg, isf.wheelset_mass_kg) == (21400, 7500, 2000)
    assert (isf.primary.stiffness_n_per_m, isf.secondary.stiffness_n_per_m) == (970e3, 275e3)
    assert (teh.carbody_mass_kg, teh.bogie_mass_kg) == (22000, 7470)
    assert (teh.primary.stiffness_n_per_m, teh.secondary.stiffness_n_per_m) == (931.95e3,
                                                                                347.5e3)
    assert isf.damping_ratios() is None and teh.damping_ratios() is None


def test_lines_of_the_paper():
    lines = load_lines()
    isf = lines['isfahan_line1']
    assert [s.end_m - s.start_m for s in isf.segments] == [40.0] * 10
    assert (isf.start_m, isf.end_m) == (12352.0, 12752.0)             # §6
    assert (lines['isfahan_line1_fst'].start_m, lines['isfahan_line1_fst'].end_m) == (
        12329.0, 12729.0)                                               # §3
    teh = lines['tehran_line1']
    assert len(teh.segments) == 25 and teh.end_m - teh.start_m == 1000.0
    assert teh.segment_at(400.0).segment_id == 'S11' and teh.segment_at(1000.0) is None
    assert [i.segment_id for i in teh.intervals()][:2] == ['S01', 'S02']


# ---- bad files: each kind gets an error naming the file, the key and the reason -------------

TRACKS_OK = """schema: trc_monitor/tracks/1
levels:
  rail_pad_n_per_m: {soft: 15.0e+6}
  resilient_layer_n_per_m2: {pu_soft: 5.0e+6}
  subgrade_n_per_m2: {soft: 20.0e+6}
tracks:
  t1: {description: d, rail_pad_level: soft, resilient_layer_level: pu_soft}
"""


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize(('text', 'match'), [
    ('vehicles: [1, 2', 'not valid YAML'),
    ('- a\n- b\n', r'\(top\): expected a mapping'),
    ('schema: trc_monitor/vehicles/2\nvehicles: {a: {}}\n', 'schema'),
    ('schema: trc_monitor/vehicles/1\nvehicles: {}\n', 'vehicles: expected a non-empty'),
    ('schema: trc_monitor/vehicles/1\nvehicles: {a: {description: d}}\n',
     'vehicles.a.carbody_mass_kg: missing'),
    ('schema: trc_monitor/vehicles/1\nvehicles: {a: {description: d, colour: red}}\n',
     'vehicles.a.colour: unknown key'),
])
def test_bad_vehicle_files(tmp_path, text, match):
    p = _write(tmp_path, 'vehicles.yaml', text)
    with pytest.raises(CatalogError, match=match) as info:
        load_vehicles(p)
    assert str(p) in str(info.value)


VEH = """schema: trc_monitor/vehicles/1
vehicles:
  a:
    description: d
    carbody_mass_kg: {carbody}
    bogie_mass_kg: 2000
    primary: {{stiffness_n_per_m: {kp}, damping_n_s_per_m: null}}
    secondary: {{stiffness_n_per_m: 1.0e+5}}
"""


@pytest.mark.parametrize(('carbody', 'kp', 'match'), [
    ('-5', '1.0e+6', r'vehicles\.a\.carbody_mass_kg: -5 must be > 0'),
    ('.nan', '1.0e+6', r'carbody_mass_kg: nan is not a finite number'),
    ('true', '1.0e+6', r'carbody_mass_kg: True is not a finite number'),
    # YAML 1.1 reads 1.0e6 (no exponent sign) as a string: named, not silently used
    ('2.0e4', '1.0e+6', r"carbody_mass_kg: '2.0e4' is not a finite number"),
    ('20000', 'stiff', r"vehicles\.a\.primary\.stiffness_n_per_m: 'stiff'"),
])
def test_bad_vehicle_values(tmp_path, carbody, kp, match):
    p = _write(tmp_path, 'vehicles.yaml', VEH.format(carbody=carbody, kp=kp))
    with pytest.raises(CatalogError, match=match):
        load_vehicles(p)


def test_unknown_vehicle_lists_the_known_ones():
    with pytest.raises(CatalogError, match="'nope' is not in the catalog; known: chr3"):
        get_vehicle('nope')


@pytest.mark.parametrize(('entry', 'match'), [
    ('{description: d, rail_pad_level: stiff, resilient_layer_level: pu_soft}',
     r"tracks\.t2\.rail_pad_level: 'stiff' is not a level"),
    ('{description: d, rail_pad_level: soft, rail_pad_stiffness_n_per_m: 1.0e+7,'
     ' resilient_layer_level: pu_soft}', 'either rail_pad_stiffness_n_per_m or rail_pad_level'),
    ('{description: d, rail_pad_level: soft}',
     r'tracks\.t2\.resilient_layer_stiffness_n_per_m2: missing'),
    ('{description: d, rail_pad_level: soft, resilient_layer_level: pu_soft, structure: {}}',
     r'tracks\.t2\.structure\.rail: missing'),
])
def test_bad_track_files(tmp_path, entry, match):
    p = _write(tmp_path, 'tracks.yaml', TRACKS_OK + f'  t2: {entry}\n')
    with pytest.raises(CatalogError, match=match):
        load_tracks(p)


def _lines(tmp_path, segments, extra=''):
    tracks = _write(tmp_path, 'tracks.yaml', TRACKS_OK)
    body = ''.join(f'      - {s}\n' for s in segments)
    p = _write(tmp_path, 'lines.yaml', 'schema: trc_monitor/lines/1\nlines:\n  l:\n'
               f'    description: d\n    segments:\n{body}{extra}')
    return p, tracks


SEG = '{{id: {i}, start_m: {a}, end_m: {b}, track: t1, severity: low}}'


@pytest.mark.parametrize(('segments', 'extra', 'match'), [
    ([SEG.format(i='A', a=0, b=40), SEG.format(i='B', a=30, b=70)], '',
     r"'A' \(0-40 m\) overlaps 'B' \(30-70 m\)"),
    ([SEG.format(i='A', a=0, b=40), SEG.format(i='B', a=50, b=90)], '',
     r"the hole 40-50 m between 'A' and 'B' is not listed as a gap"),
    ([SEG.format(i='A', a=0, b=40), SEG.format(i='B', a=50, b=90)],
     '    gaps:\n      - {start_m: 40, end_m: 45, reason: bridge}\n',
     'the hole 40-50 m'),
    ([SEG.format(i='A', a=0, b=40), SEG.format(i='B', a=40, b=80)],
     '    gaps:\n      - {start_m: 100, end_m: 120, reason: bridge}\n',
     'gap 100-120 m is not a hole between two adjacent segments'),
    ([SEG.format(i='A', a=0, b=40), SEG.format(i='A', a=40, b=80)], '',
     "segment id 'A' appears more than once"),
    ([SEG.format(i='A', a=40, b=40)], '', r'segments\[0\]\.end_m: 40.0 must be > start_m'),
    (['{id: A, start_m: 0, end_m: 40, track: t9, severity: low}'], '',
     r"segments\[0\]\.track: 't9' is not in the track catalog"),
    (['{id: A, start_m: 0, end_m: 40, track: t1}'], '', 'exactly one of severity'),
    (['{id: A, start_m: 0, end_m: 40, track: t1, severity: low, max_amplitude_mm: 1}'], '',
     'got severity, max_amplitude_mm'),
    (['{id: A, start_m: 0, end_m: 40, track: t1, severity: awful}'], '',
     "'awful' must be one of low, medium, high"),
    (['{id: A, start_m: 0, end_m: 40, track: t1, profile: missing.csv}'], '',
     'missing.csv: cannot read the profile'),
])
def test_bad_line_files(tmp_path, segments, extra, match):
    p, tracks = _lines(tmp_path, segments, extra)
    with pytest.raises(CatalogError, match=match) as info:
        load_lines(p, tracks)
    assert str(tmp_path) in str(info.value)


def test_a_declared_gap_is_accepted(tmp_path):
    p, tracks = _lines(tmp_path, [SEG.format(i='B', a=50, b=90), SEG.format(i='A', a=0, b=40)],
                       '    gaps:\n      - {start_m: 40, end_m: 50, reason: bridge}\n')
    line = load_lines(p, tracks)['l']
    assert [s.segment_id for s in line.segments] == ['A', 'B']     # sorted by chainage
    assert line.segment_at(45.0) is None and line.gaps[0].reason == 'bridge'


@pytest.mark.parametrize(('rows', 'expect'), [
    ('chainage_m,amplitude_mm\n0,0.5\n20,-3.2\n39,1.0\n60,8.0\n', ('medium', 3.2)),
    ('chainage_m,amplitude_mm\n0,0.5\n40,-1.9\n', ('low', 1.9)),
])
def test_profile_severity_uses_the_rows_inside_the_segment(tmp_path, rows, expect):
    (tmp_path / 'prof.csv').write_text(rows)
    p, tracks = _lines(tmp_path, ['{id: A, start_m: 0, end_m: 40, track: t1, profile: prof.csv}'])
    seg = load_lines(p, tracks)['l'].segments[0]
    assert (seg.severity.name, seg.severity.max_amplitude_mm) == expect
    assert seg.severity_source.endswith('prof.csv')


@pytest.mark.parametrize(('rows', 'match'), [
    ('x,y\n0,1\n', 'header must be chainage_m,amplitude_mm'),
    ('chainage_m,amplitude_mm\n0,1\n10,abc\n', r"line 3: \['10', 'abc'\] is not two numbers"),
    ('chainage_m,amplitude_mm\n0,1\n10,nan\n', 'line 3'),
    ('chainage_m,amplitude_mm\n100,1\n200,2\n', '0 profile points inside 0-40 m'),
])
def test_bad_profiles(tmp_path, rows, match):
    (tmp_path / 'prof.csv').write_text(rows)
    p, tracks = _lines(tmp_path, ['{id: A, start_m: 0, end_m: 40, track: t1, profile: prof.csv}'])
    with pytest.raises(CatalogError, match=match):
        load_lines(p, tracks)


def test_shipped_catalog_files_are_found():
    for name in ('vehicles.yaml', 'tracks.yaml', 'lines.yaml'):
        assert config_path(name).is_file()
