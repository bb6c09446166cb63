"""Issue 14, classes 3-8: malformed records, unbounded input, paths, outputs, labels, fleet.

Every hostile input ends as a problem noted in the report (exit 0) or as one ``error:`` line
with exit 2, checked before any work where the issue asks for it.
"""
import json
import os
import shutil
import sqlite3
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from bag_data import sine_recording

from trc_monitor.base.errors import InputError
from trc_monitor.base.resources import YAML_MAX_ALIASES, YAML_MAX_BYTES, load_yaml
from trc_monitor.cli import main
from trc_monitor.storage.writer import write_recording

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / 'bags' / 'isfahan_line1_50kmh'
CUSTOM = {'trc_monitor.line': 'tehran_line1', 'trc_monitor.vehicle': 'tehran_metro',
          'trc_monitor.start_chainage_m': '0.0', 'trc_monitor.lateral_axis': 'none'}
LAUGHS = ('a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
          + ''.join(f'{chr(98 + i)}: &{chr(98 + i)} [' + ','.join([f'*{chr(97 + i)}'] * 9)
                    + ']\n' for i in range(8)))


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('hard')
    rec = sine_recording(8.0, custom=CUSTOM)
    return {s: write_recording(root / s, rec, storage=s) for s in ('mcap', 'sqlite3')}


def copy(bag, tmp_path, name='b'):
    return Path(shutil.copytree(bag, tmp_path / name))


def one_error(capsys, argv, *words):
    """Run argv; it must be exit 2 with exactly one ``error:`` line holding every word."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('error: '), err
    for w in words:
        assert w in err[0], (w, err[0])
    return err[0]


def replay_json(capsys, *args):
    assert main(['replay', *map(str, args), '--json']) == 0
    return json.loads(capsys.readouterr().out, parse_constant=_no_constant)


def _no_constant(name):
    raise ValueError(f'{name} in JSON')


def set_meta(folder, edit):
    import yaml
    p = folder / 'metadata.yaml'
    doc = yaml.safe_load(p.read_text())
    edit(doc['rosbag2_bagfile_information'])
    p.write_text(yaml.safe_dump(doc))


# -- 4. the bounded YAML loader --------------------------------------------------------------
def test_billion_laughs_is_refused_in_every_yaml(bags, tmp_path, capsys):
    p = tmp_path / 'laughs.yaml'
    p.write_text(LAUGHS)
    with pytest.raises(InputError, match='nodes once aliases are expanded'):
        load_yaml(p, error=InputError)
    b = copy(bags['mcap'], tmp_path)
    meta = (b / 'metadata.yaml').read_text()
    (b / 'metadata.yaml').write_text(LAUGHS.replace('\n', '\n  ').join(['x:\n  ', '\n'])
                                     + meta)
    one_error(capsys, ['replay', str(b)], 'metadata.yaml', 'aliases are expanded')
    params = tmp_path / 'params.yaml'
    params.write_text(LAUGHS)
    one_error(capsys, ['replay', str(bags['mcap']), '--params', str(params)], 'params.yaml')


def test_alias_count_file_size_and_unsafe_tags(tmp_path):
    p = tmp_path / 'many.yaml'
    p.write_text('a: &a 1\nb: [' + ','.join(['*a'] * (YAML_MAX_ALIASES + 1)) + ']\n')
    with pytest.raises(InputError, match=f'more than {YAML_MAX_ALIASES} aliases'):
        load_yaml(p, error=InputError)
    big = tmp_path / 'big.yaml'
    with big.open('wb') as fh:          # sparse: the size is refused before a byte is read
        fh.truncate(YAML_MAX_BYTES + 1)
    with pytest.raises(InputError, match='more than the limit of 8388608 bytes'):
        load_yaml(big, error=InputError)
    ctl = tmp_path / 'ctl.yaml'
    ctl.write_bytes(b'a: \x14\n')          # a control character: the reader refuses it
    with pytest.raises(InputError, match='not valid YAML: unacceptable character'):
        load_yaml(ctl, error=InputError)
    evil = tmp_path / 'evil.yaml'
    evil.write_text('!!python/object/apply:os.system ["echo pwned"]\n')
    with pytest.raises(InputError, match='not valid YAML'):
        load_yaml(evil, error=InputError)


@pytest.mark.parametrize('loader', ['CSafeLoader', 'SafeLoader'])
def test_both_yaml_loaders_keep_the_bounds_and_read_the_shipped_files_alike(tmp_path, loader,
                                                                         monkeypatch):
    """libyaml's loader (used where PyYAML has it) and PyYAML's own: the same documents for
    every shipped YAML file, and the alias bounds counted the same way in both."""
    import yaml

    from trc_monitor.base import resources
    root = Path(__file__).resolve().parents[1]
    shipped = sorted(root.glob('config/*.yaml')) + sorted(root.glob('bags/*/metadata.yaml'))
    assert len(shipped) >= 5
    pure = [yaml.load(f.read_text(), Loader=yaml.SafeLoader) for f in shipped]
    monkeypatch.setattr(resources, '_SafeLoader', getattr(yaml, loader))
    resources._parsed.clear()
    assert [load_yaml(f) for f in shipped] == pure
    at = tmp_path / 'at.yaml'
    at.write_text('a: &a [1]\nb: [' + ','.join(['*a'] * YAML_MAX_ALIASES) + ']\n')
    assert len(load_yaml(at)['b']) == YAML_MAX_ALIASES
    over = tmp_path / 'over.yaml'
    over.write_text('a: &a [1]\nb: {x: [' + ','.join(['*a'] * YAML_MAX_ALIASES) + '], y: *a}\n')
    with pytest.raises(InputError, match=f'more than {YAML_MAX_ALIASES} aliases'):
        load_yaml(over, error=InputError)
    loop = tmp_path / 'loop.yaml'
    loop.write_text('a: &a [1, *a]\n')
    with pytest.raises(InputError, match='recursive alias|not valid YAML'):
        load_yaml(loop, error=InputError)
    resources._parsed.clear()


def test_the_yaml_parse_cache_never_answers_old_content(tmp_path):
    """A file rewritten with the same size and mtime is parsed again; every call a fresh copy."""
    p = tmp_path / 'c.yaml'
    p.write_text('a: [1, 2]\n')
    st = p.stat()
    first = load_yaml(p)
    first['a'].append(3)                    # the caller changes what it got ...
    assert load_yaml(p) == {'a': [1, 2]}    # ... the next call does not see it
    p.write_text('a: [7, 9]\n')             # same size
    os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns))       # and the same mtime
    assert p.stat().st_size == st.st_size and p.stat().st_mtime_ns == st.st_mtime_ns
    assert load_yaml(p) == {'a': [7, 9]}
    (tmp_path / 'd.yaml').write_text('a: [7, 9]\n')           # the same text elsewhere
    assert load_yaml(tmp_path / 'd.yaml') == {'a': [7, 9]}
    (tmp_path / 'e.yaml').write_text(LAUGHS)
    for _ in range(2):                      # an error is not cached: raised every time
        with pytest.raises(InputError, match='e.yaml: not valid YAML'):
            load_yaml(tmp_path / 'e.yaml', error=InputError)
    from trc_monitor.base import resources
    for i in range(resources.YAML_CACHE_ENTRIES + 5):       # the cache stays bounded
        (tmp_path / f'n{i}.yaml').write_text(f'n: {i}\n')
        assert load_yaml(tmp_path / f'n{i}.yaml') == {'n': i}
    assert len(resources._parsed) == resources.YAML_CACHE_ENTRIES
    big = 'k: [' + ','.join(['1'] * (resources.YAML_CACHE_MAX_BYTES // 2)) + ']\n'
    (tmp_path / 'big.yaml').write_text(big)
    assert len(load_yaml(tmp_path / 'big.yaml')['k']) == resources.YAML_CACHE_MAX_BYTES // 2
    assert big not in resources._parsed                      # too long to keep


def test_a_huge_prediction_table_is_refused_before_it_is_read(bags, tmp_path, capsys):
    from trc_monitor.base.resources import JSON_MAX_BYTES
    big = tmp_path / 'table.json'
    with big.open('wb') as fh:
        fh.truncate(JSON_MAX_BYTES + 1)
    one_error(capsys, ['replay', str(bags['mcap']), '--prediction-table', str(big)],
              'more than the limit')


# -- 3. malformed records --------------------------------------------------------------------
@pytest.mark.parametrize('edit, words', [
    (lambda m: m['topics_with_message_count'][0].update(message_count='many'),
     ["message_count='many'"]),
    (lambda m: m.update(custom_data=['a', 'b']), ['custom_data is list']),
    (lambda m: m.update(topics_with_message_count={'a': 1}), ['is dict, not a list']),
    (lambda m: m.update(relative_file_paths='x.mcap'), ['relative_file_paths']),
])
def test_metadata_fields_of_the_wrong_type_are_one_error(bags, tmp_path, capsys, edit, words):
    b = copy(bags['mcap'], tmp_path)
    set_meta(b, edit)
    one_error(capsys, ['replay', str(b)], *words)


def test_metadata_without_topics_is_an_error_not_a_traceback(bags, tmp_path, capsys):
    b = copy(bags['mcap'], tmp_path)
    set_meta(b, lambda m: m.update(topics_with_message_count=None))
    one_error(capsys, ['replay', str(b)], 'no sensor_msgs/msg/Imu topic')


def _insert_after_magic(f, record):
    data = f.read_bytes()
    f.write_bytes(data[:8] + record + data[8:])


@pytest.mark.parametrize('op', [3, 4])
def test_a_short_schema_or_channel_record_is_skipped_and_noted(bags, tmp_path, capsys, op):
    b = copy(bags['mcap'], tmp_path)
    f = next(b.glob('*.mcap'))
    full = json.loads(_replay(capsys, bags['mcap']))
    _insert_after_magic(f, bytes([op]) + struct.pack('<Q', 3) + b'\x01\x00\x02')
    doc = replay_json(capsys, b)
    kind = 'Schema' if op == 3 else 'Channel'
    assert any(f'a {kind} record of 3 bytes is shorter than its fields' in p
               for p in doc['problems'])
    assert doc['segments'] == full['segments']          # nothing else lost


def _replay(capsys, bag):
    assert main(['replay', str(bag), '--json']) == 0
    return capsys.readouterr().out


def test_sqlite_rows_with_null_data_or_text_stamps_are_skipped_and_counted(bags, tmp_path,
                                                                           capsys):
    b = copy(bags['sqlite3'], tmp_path)
    db = next(b.glob('*.db3'))
    con = sqlite3.connect(db)
    # rosbag2 declares NOT NULL; a file from elsewhere need not: the table without it
    con.executescript('CREATE TABLE m2 (id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp, '
                      'data); INSERT INTO m2 SELECT id, topic_id, timestamp, data FROM messages;'
                      'DROP TABLE messages; ALTER TABLE m2 RENAME TO messages;')
    con.execute('UPDATE messages SET data = NULL WHERE id = 100')
    con.execute("UPDATE messages SET timestamp = 'soon' WHERE id = 200")
    con.execute('UPDATE messages SET timestamp = NULL WHERE id = 300')
    con.commit()
    con.close()
    doc = replay_json(capsys, b)
    assert any('3 rows skipped' in p for p in doc['problems'])
    good = replay_json(capsys, bags['sqlite3'])
    n = sum(good['messages'].values())
    assert sum(doc['messages'].values()) == n - 3


def test_a_cut_sqlite_file_keeps_what_can_be_read(bags, tmp_path, capsys):
    b = copy(bags['sqlite3'], tmp_path)
    db = next(b.glob('*.db3'))
    db.write_bytes(db.read_bytes()[:int(db.stat().st_size * 0.6)])
    code = main(['replay', str(b), '--json'])
    out, err = capsys.readouterr()
    if code == 0:
        doc = json.loads(out, parse_constant=_no_constant)
        assert doc['problems'] and 0 < sum(doc['messages'].values())
    else:
        assert code == 2 and len(err.strip().splitlines()) == 1 and err.startswith('error: ')


def _rows_sqlite_reads(db):
    """Rows SQLite itself gives in id order before it stops (the independent count)."""
    con = sqlite3.connect(f'file:{db}?mode=ro', uri=True)
    n = 0
    try:
        for _ in con.execute('SELECT id, topic_id, timestamp, data FROM messages ORDER BY id'):
            n += 1
    except sqlite3.DatabaseError:
        pass
    finally:
        con.close()
    return n


@pytest.mark.parametrize('as_file', [False, True])
def test_one_flipped_bit_in_a_sqlite_page_loses_only_what_sqlite_cannot_read(bags, tmp_path,
                                                                            capsys, as_file):
    """A bit flipped in a data page in the middle of the file: every row SQLite reads in id
    order before the damaged page is replayed. Before (a hostile review, 2026-12-22), one bad
    page lost its whole block of 65 536 ids (here: every row), and a lone .db3 was refused
    because counting the topics' rows met the page."""
    b = copy(bags['sqlite3'], tmp_path)
    db = next(b.glob('*.db3'))
    data = bytearray(db.read_bytes())
    total = _rows_sqlite_reads(db)
    for off in range(len(data) // 2, len(data), 97):   # the first place that damages a row
        data[off] ^= 0x10
        db.write_bytes(bytes(data))
        readable = _rows_sqlite_reads(db)
        if 0 < readable < total:
            break
        data[off] ^= 0x10
    else:
        pytest.skip('no flip damaged a row')
    doc = replay_json(capsys, db if as_file else b)
    assert sum(doc['messages'].values()) == readable
    assert any('unreadable from row id' in x for x in doc['problems'])


@pytest.mark.parametrize('as_file', [False, True])
@pytest.mark.parametrize('kind', ['same type', 'other type'])
def test_a_topic_listed_twice_in_a_sqlite_topics_table(bags, tmp_path, capsys, as_file, kind):
    """/imu/data listed again (id 99) and the IMU rows past the middle moved to it: with the
    same type every row is read (the name -> id map kept only the last id: half the rows
    lost without a note); with another type those rows are not read, and noted. As a lone
    .db3 the topic was 'several ... topics (/imu/data, /imu/data)'."""
    b = copy(bags['sqlite3'], tmp_path)
    db = next(b.glob('*.db3'))
    con = sqlite3.connect(db)
    (imu_id,) = con.execute("SELECT id FROM topics WHERE name = '/imu/data'").fetchone()
    (total,) = con.execute('SELECT COUNT(*) FROM messages WHERE topic_id = ?',
                           (imu_id,)).fetchone()
    typ = 'sensor_msgs/msg/Imu' if kind == 'same type' else 'nav_msgs/msg/Odometry'
    con.execute('INSERT INTO topics SELECT 99, name, ?, serialization_format, '
                'offered_qos_profiles, type_description_hash FROM topics WHERE id = ?',
                (typ, imu_id))
    (moved,) = con.execute('SELECT COUNT(*) FROM messages WHERE topic_id = ? AND id > '
                           '(SELECT MAX(id) / 2 FROM messages)', (imu_id,)).fetchone()
    con.execute('UPDATE messages SET topic_id = 99 WHERE topic_id = ? AND id > '
                '(SELECT MAX(id) / 2 FROM messages)', (imu_id,))
    con.commit()
    con.close()
    assert 0 < moved < total
    # (a lone .db3 with the other type has two Odometry topics: the user names one)
    doc = replay_json(capsys, db if as_file else b, '--odom-topic', '/odom')
    if kind == 'same type':
        assert doc['messages']['/imu/data'] == total
        assert any('listed 2 times' in x for x in doc['problems'])
    else:
        assert doc['messages']['/imu/data'] == total - moved
        assert any("(id 99) has the type 'nav_msgs/msg/Odometry'" in x for x in doc['problems'])


# -- 5. one path policy for bags -------------------------------------------------------------
@pytest.mark.parametrize('name, words', [
    ('/etc/passwd', ['must be a relative file name']),
    ('../other/x.mcap', ['lies outside the bag folder']),
    ('loop.mcap', ['cannot be used']),
    ('fifo.mcap', ['not a regular file']),
    ('a\0b.mcap', ['must be a relative file name']),       # os calls refuse a NUL (ValueError)
])
def test_storage_files_are_regular_files_inside_the_bag_folder(bags, tmp_path, capsys, name,
                                                               words):
    b = copy(bags['mcap'], tmp_path)
    other = tmp_path / 'other'
    other.mkdir()
    shutil.copy(next(b.glob('*.mcap')), other / 'x.mcap')
    os.symlink('loop.mcap', b / 'loop.mcap')
    os.mkfifo(b / 'fifo.mcap')
    set_meta(b, lambda m: m.update(relative_file_paths=[name]))
    one_error(capsys, ['replay', str(b)], *words)


def test_a_fifo_in_a_folder_without_metadata_is_not_opened(bags, tmp_path):
    b = copy(bags['mcap'], tmp_path)
    (b / 'metadata.yaml').unlink()
    os.mkfifo(b / 'a_fifo.mcap')          # sorts first: a reader that opened it would hang
    code = (f'import sys; from trc_monitor.cli import main; '
            f'sys.exit(main(["replay", {str(b)!r}, "--json"]))')
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert any('not regular files, not read: a_fifo.mcap' in n for n in doc['problems'])


# -- 4. bounds on the command line, checked before any work ----------------------------------
@pytest.mark.parametrize('args, words', [
    (['--fs', '1e9'], ['--fs=1000000000.0', '10000']),
    (['--hop-s', '1e-9'], ['--hop-s=1e-09']),
    (['--window-s', '1e9'], ['--window-s=1000000000.0', '600']),
    (['--fs', 'nan'], ['--fs=nan']),
])
def test_wz_bounds_before_the_file_is_read(tmp_path, capsys, args, words):
    # the file does not exist: the error must be about the value, found first
    one_error(capsys, ['wz', str(tmp_path / 'missing.csv'), *args], *words)


def test_csv_lines_are_bounded_and_must_be_utf8(tmp_path, capsys):
    p = tmp_path / 'long.csv'
    p.write_text('t,a\n0,' + '1' * 100_000 + '\n')
    one_error(capsys, ['wz', str(p)], 'line 2 is longer than 4096')
    nl = tmp_path / 'nonl.csv'
    nl.write_bytes(b'x' * 5_000_000)                # one line, no newline: not read whole
    one_error(capsys, ['wz', str(nl)], 'line 1 is longer')
    bad = tmp_path / 'latin.csv'
    bad.write_bytes(b't,a\n0,1\n0.1,\xe9\xff\n')
    one_error(capsys, ['wz', str(bad)], 'not UTF-8')
    far = tmp_path / 'far.csv'
    far.write_text('t,a\n0,0\n1e300,0\n')
    one_error(capsys, ['wz', str(far)], "'1e300' s is beyond")
    # finite, but its square overflowed: NaN windows marked valid (a hostile review)
    huge = tmp_path / 'huge.csv'
    huge.write_text('t,a\n0,0\n0.01,1e200\n')
    one_error(capsys, ['wz', str(huge)], "line 3: a='1e200' m/s^2 is beyond +-1961.33")


def test_wz_grid_size_is_bounded(tmp_path, capsys):
    p = tmp_path / 'wide.csv'
    # rows 8 s apart (no hole of 10 s that restarts the grid) for 2e6 s: 2e8 samples at 100 Hz
    t = np.arange(0.0, 2e6, 8.0)
    np.savetxt(p, np.c_[t, np.zeros_like(t)], delimiter=',', header='t,a', comments='',
               fmt='%.1f')
    one_error(capsys, ['wz', str(p), '--fs', '100'], '2e+08 grid samples', 'limit')


def test_simulate_bounds_and_outputs_before_any_work(tmp_path, capsys):
    base = ['simulate', '--line', 'tehran_line1', '--vehicle', 'tehran_metro']
    one_error(capsys, base + ['--speeds-kmh', '0.001'], '--speeds-kmh 0.001', 'limit is 3600')
    one_error(capsys, base + ['--speeds-kmh', '60', '--seeds', '100000'], '--seeds 100000')
    one_error(capsys, base + ['--speeds-kmh', '60', '--out', str(tmp_path / 'no' / 't.json')],
              '--out', 'does not exist')
    f = tmp_path / 'file.txt'
    f.write_text('x')
    one_error(capsys, base + ['--speeds-kmh', '60', '--histories', str(f / 'sub' / 'h')],
              '--histories', 'is not a folder')


def _grid(tmp_path, **changes):
    import yaml
    src = ROOT / 'config' / 'studies' / 'sec41_track.yaml'
    doc = yaml.safe_load(src.read_text())
    doc.update(changes)
    p = tmp_path / 'grid.yaml'
    p.write_text(yaml.safe_dump(doc))
    return p


def test_study_grid_size_and_name_are_checked_before_any_work(tmp_path, capsys):
    from trc_monitor.app.study.grid import load_grid
    from trc_monitor.base.limits import STUDY_MAX_CASES
    one_error(capsys, ['study', str(_grid(tmp_path, seeds=10_000_000))],
              f'limit of {STUDY_MAX_CASES}')
    one_error(capsys, ['study', str(_grid(tmp_path, name='../../evil'))], "'../../evil'",
              'plain name')
    g = load_grid(_grid(tmp_path, seeds=2))
    # the count is the product of the axes, without expanding them
    assert g.n_cases == len(g.tracks) * len(g.severities) * len(g.speeds_kmh) * 2
    assert g.n_cases == sum(1 for _ in g.iter_cases())


def test_replay_params_refuse_an_unknown_key(bags, tmp_path, capsys):
    p = tmp_path / 'p.yaml'
    p.write_text('comfort_monitor:\n  ros__parameters:\n    window_s: 5.0\n'
                 '    windw_hop: 1.0\n')
    one_error(capsys, ['replay', str(bags['mcap']), '--params', str(p)], "'windw_hop'")


@pytest.mark.parametrize(('line', 'words'), [
    ('imu_topic: 5', ('imu_topic=5 must be a string',)),
    ('odom_topic: [a, b]', ("odom_topic=['a', 'b'] must be a string",)),
    ('imu_topic: true', ('imu_topic=True must be a string',)),
    ('prediction_fallback: null', ('prediction_fallback=None must be a string',)),
    ('vertical_axis: ~', ('vertical_axis=None must be a string',)),
    ('grid_rate_hz: null', ('grid_rate_hz=None must be a number',)),
])
def test_replay_params_of_the_wrong_type_are_named_before_use(bags, tmp_path, capsys, line,
                                                               words):
    """Values a parameter file gives are checked before any is used: the topics were chosen
    (and the axes and fallback split) from them first, and a 5 or a null was an
    AttributeError traceback (a hostile review, 2026-12-22)."""
    p = tmp_path / 'p.yaml'
    p.write_text(f'/**:\n  ros__parameters:\n    {line}\n')
    one_error(capsys, ['replay', str(bags['mcap']), '--params', str(p)], 'p.yaml', *words)


@pytest.mark.parametrize(('argv', 'words'), [
    (['fleet-synth', '{out}', '--seed', '-1'], ('seed=-1 must be >= 0',)),
    (['fleet-synth', '{out}', '--degrade', 'S02:nan'], ('degrade S02=nan', 'within +-1')),
    (['fleet-synth', '{out}', '--degrade', 'S02:inf'], ('degrade S02=inf',)),
    (['fleet-synth', '{out}', '--degrade', 'S02:1.5'], ('degrade S02=1.5',)),
    (['fleet-synth', '{out}', '--step', 'S02:1:nan'], ('step S02: size=nan must be finite',)),
    (['fleet', '{bag}', '--out', '{out}', '--workers', '257'],
     ('--workers 257 must be >= 1 and <= 256',)),
    (['fleet', '{bag}', '--out', '{out}', '--workers', '99999999999999999999'],
     ('--workers 99999999999999999999 must be >= 1 and <= 256',)),
    (['study', '{grid}', '--out', '{out}', '--workers', '257'],
     ('--workers 257 must be >= 1 and <= 256',)),
    (['calibrate', '{bag}', '--line', 'x', '--vehicle', 'y', '--free', 'z', '--workers', '257'],
     ('--workers 257 must be >= 0 and <= 256',)),
])
def test_synthetic_fleet_and_worker_counts_are_bounded_before_any_work(bags, tmp_path, capsys,
                                                                       argv, words):
    """A negative seed was numpy's ValueError traceback; a NaN rate wrote NaN samples into
    every bag (exit 0); 10^20 local workers made dask build that many worker specs until the
    kernel killed the driver at 24 GB (a hostile review, 2026-12-22)."""
    out = tmp_path / 'out'
    values = {'out': str(out), 'bag': str(bags['mcap']), 'grid': str(_grid(tmp_path))}
    one_error(capsys, [a.format(**values) for a in argv], *words)
    assert not out.exists() or not any(out.iterdir())      # nothing written


def test_a_local_cluster_of_more_workers_than_the_bound_is_refused_before_dask():
    """The bound holds for a library call too (run_fleet, run_study start local_cluster)."""
    from trc_monitor.app.cluster import local_cluster
    for bad in (10**20, 257, 0, True):
        with pytest.raises(InputError, match=f'--workers {bad!r} must be >= 1 and <= 256'):
            local_cluster(bad)


# -- 6. one writable check, before any work --------------------------------------------------
def test_outputs_that_cannot_be_written_are_refused_first(tmp_path, capsys):
    """Run as root in CI: permission bits do not stop root, a path under a file does."""
    f = tmp_path / 'file.txt'
    f.write_text('x')
    under = f / 'sub' / 'out'
    missing = tmp_path / 'missing.bag'      # the bag does not exist: the output is checked first
    one_error(capsys, ['replay', str(missing), '--csv', f'{under}.csv'], '--csv',
              'is not a folder')
    one_error(capsys, ['replay', str(missing), '--plot', str(tmp_path / 'no' / 'p.png')],
              '--plot', 'does not exist')
    one_error(capsys, ['fleet', str(missing), '--out', str(under)], '--out', 'is not a folder')
    one_error(capsys, ['fleet-report', str(tmp_path), '--out', f'{under}.html'], '--out')
    one_error(capsys, ['fleet-synth', str(under)], 'out', 'is not a folder')
    one_error(capsys, ['study', str(_grid(tmp_path)), '--out', str(under)], '--out')
    one_error(capsys, ['record', str(under), '--topics', '/imu/data'], 'out')


# -- 7. labels are plain text ----------------------------------------------------------------
def test_labels_from_data_are_drawn_as_plain_text(tmp_path):
    from trc_monitor.app.fleet.report import heatmap, trend_plot, vehicle_plot
    from trc_monitor.app.fleet.trends import Traverses, fit_effects, segment_trends
    rng = np.random.default_rng(0)
    n = 40
    veh = np.array([r'$\foo$', '$x^{$'] * (n // 2))
    seg = np.array([r'S$\bar', 'S2'] * (n // 2))
    t_ns = (np.arange(n) // 4 * 86400 * 10**9).astype(np.int64)
    wz = 2.0 + 0.1 * rng.standard_normal(n)
    tr = Traverses(line=np.array(['l'] * n), segment=seg, vehicle=veh, t_ns=t_ns,
                   chainage_m=np.where(seg == 'S2', 150.0, 50.0), wz=wz, ratio=wz / 2.0)
    eff = fit_effects(tr)
    trends = segment_trends(tr, eff, alpha=0.05, min_rise=0.02)
    for draw, name in ((lambda p: heatmap(tr, r'$\line$', p), 'h.png'),
                       (lambda p: trend_plot(tr, eff, trends, r'$\line$', p), 't.png'),
                       (lambda p: vehicle_plot(tr, r'$\line$', p), 'v.png')):
        assert draw(tmp_path / name).stat().st_size > 1000


# -- 8. fleet data integrity -----------------------------------------------------------------
def test_fleet_report_on_an_empty_or_damaged_dataset_is_one_error(tmp_path, capsys):
    ds = tmp_path / 'ds'
    (ds / 'traverses').mkdir(parents=True)
    one_error(capsys, ['fleet-report', str(ds), '--out', str(tmp_path / 'r.html')],
              'the dataset is empty')
    part = ds / 'traverses' / 'line=x' / 'date=2026-01-01'
    part.mkdir(parents=True)
    (part / 'k.parquet').write_bytes(b'PAR1' + b'\x00' * 64)
    one_error(capsys, ['fleet-report', str(ds), '--out', str(tmp_path / 'r.html')],
              'damaged or unreadable Parquet')


def test_a_second_driver_is_refused_and_a_stale_lock_is_taken(tmp_path):
    from trc_monitor.app.fleet.lock import LOCK_NAME, dataset_lock
    from trc_monitor.app.fleet.pipeline import run_fleet
    ds = tmp_path / 'ds'
    ds.mkdir()
    with dataset_lock(ds):
        assert json.loads((ds / LOCK_NAME).read_text())['pid'] == os.getpid()
        with pytest.raises(InputError, match=f'in use by another trc fleet .pid {os.getpid()}'):
            run_fleet([SAMPLE], ds, mapping=[], default_line=None, workers=1)
    assert not (ds / LOCK_NAME).exists()
    dead = subprocess.run([sys.executable, '-c', 'import os; print(os.getpid())'],
                          capture_output=True, text=True, check=True)
    import socket
    (ds / LOCK_NAME).write_text(json.dumps({'host': socket.gethostname(),
                                            'pid': int(dead.stdout)}))
    with dataset_lock(ds) as p:             # the holder has exited: stale, taken
        assert json.loads(p.read_text())['pid'] == os.getpid()


def test_a_rewritten_bag_replaces_its_earlier_rows(tmp_path):
    import pyarrow.dataset as pds

    from trc_monitor.app.fleet.pipeline import run_fleet
    src = tmp_path / 'in'
    bag = copy(SAMPLE, src, 'run1')
    ds = tmp_path / 'ds'
    first = run_fleet([bag], ds, mapping=[], default_line=None, workers=1)
    assert first.done_now == 1 and first.replaced == 0

    def rows():
        t = pds.dataset(ds / 'traverses', format='parquet', partitioning='hive').to_table()
        return t.to_pylist()

    before = rows()
    # new content for the same bag: the acceleration of the last Imu message changed
    f = next(bag.glob('*.mcap'))
    data = bytearray(f.read_bytes())
    shutil.rmtree(bag)
    rec = sine_recording(60.0, custom={'trc_monitor.line': 'isfahan_line1'}, speed_mps=13.9)
    write_recording(bag, rec)
    assert next(bag.glob('*.mcap')).read_bytes() != bytes(data)
    second = run_fleet([bag], ds, mapping=[], default_line=None, workers=1)
    assert second.done_now == 1 and second.replaced == 1
    after = rows()
    assert len({r['bag'] for r in after}) == 1              # one version of the run
    assert {r['bag'] for r in after} != {r['bag'] for r in before}
    assert len(list((ds / '_state').glob('*.json'))) == 1
    third = run_fleet([bag], ds, mapping=[], default_line=None, workers=1)
    assert third.done_before == 1 and third.done_now == 0 and rows() == after
