"""trc fleet: a synthetic fleet end to end, resumable and idempotent, damaged bags skipped."""
import json
import shutil
from pathlib import Path

import pytest

from trc_monitor.app.fleet.pipeline import run_fleet
from trc_monitor.app.fleet.sources import expand_inputs, identify, load_mapping
from trc_monitor.app.fleet.synth import FleetSpec, make_fleet
from trc_monitor.base.errors import InputError
from trc_monitor.cli import main
from trc_monitor.storage.reader import open_bag

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / 'bags' / 'isfahan_line1_50kmh'


@pytest.fixture(scope='module')
def fleet(tmp_path_factory):
    out = tmp_path_factory.mktemp('fleet')
    make_fleet(BASE, out, FleetSpec(trains=2, days=2, degrade={'S07': 0.1}))
    return out


def tables(dataset):
    import pyarrow.dataset as ds
    out = {}
    for name in ('windows', 'traverses', 'blocks', 'runs'):
        t = ds.dataset(dataset / name, format='parquet', partitioning='hive').to_table()
        out[name] = t.sort_by([('bag', 'ascending'), ('t_start_ns', 'ascending')]).to_pylist()
    return out


def test_a_fleet_end_to_end_equals_replay_of_each_bag(fleet, tmp_path, capsys):
    assert main(['fleet', str(fleet), '--out', str(tmp_path / 'ds'), '--workers', '2',
                 '--json']) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc['done_now'] == 4 and doc['skipped'] == [] and doc['messages'] == 4 * 19874
    t = tables(tmp_path / 'ds')
    assert {r['line'] for r in t['traverses']} == {'isfahan_line1'}
    assert {str(r['date']) for r in t['traverses']} == {'2026-05-01', '2026-05-02'}
    assert {r['vehicle_id'] for r in t['traverses']} == {'train00', 'train01'}
    # each bag's traverses are what trc replay reports for it
    one = sorted(fleet.iterdir())[0]
    assert main(['replay', str(one), '--json']) == 0
    rep = json.loads(capsys.readouterr().out)
    rows = [r for r in t['traverses'] if r['run_id'] == 'day00-train00']
    assert [r['segment_id'] for r in rows] == [s['segment_id'] for s in rep['segments']]
    assert [r['wz_measured'] for r in rows] == [s['wz_measured'] for s in rep['segments']]
    # and its EN 12299 blocks and the run's standards are replay's
    blocks = [r for r in t['blocks'] if r['run_id'] == 'day00-train00']
    assert len(blocks) == len(rep['blocks']) > 0
    assert [r['cc_z_mps2'] for r in blocks] == [b['cc_z_mps2'] for b in rep['blocks']]
    (run,) = [r for r in t['runs'] if r['run_id'] == 'day00-train00']
    iso = rep['standards']['iso2631']['vertical']
    assert run['iso_vertical_aw_mps2'] == iso['aw_mps2']
    assert run['iso_vertical_vdv_mps175'] == iso['vdv_mps175']
    assert run['wz_interval_total'] == rep['standards']['sperling_interval_total']['wz_total']
    # readable without our code: DuckDB over the Hive layout
    duckdb = pytest.importorskip('duckdb')
    n = duckdb.sql(f"select count(*) from read_parquet('{tmp_path}/ds/traverses/**/*.parquet',"
                   " hive_partitioning=true) where segment_id = 'S07'").fetchall()[0][0]
    assert n == 4
    # the injected degradation shows: S07 rises from day 0 to day 1 on both trains
    s07 = {(r['vehicle_id'], str(r['date'])): r['wz_measured'] for r in t['traverses']
           if r['segment_id'] == 'S07'}
    for v in ('train00', 'train01'):
        assert s07[(v, '2026-05-02')] / s07[(v, '2026-05-01')] == pytest.approx(1.1 ** 0.3,
                                                                                 rel=0.01)


def test_an_interrupted_run_completes_to_the_same_dataset(fleet, tmp_path):
    bags = expand_inputs([str(fleet)])
    whole = run_fleet(bags, tmp_path / 'a', mapping=[], default_line=None, workers=1)
    assert whole.done_now == 4
    part = run_fleet(bags, tmp_path / 'b', mapping=[], default_line=None, workers=1,
                     max_bags=2)
    assert part.done_now == 2
    # a crash after a bag's Parquet files but before its state file
    state = sorted((tmp_path / 'b' / '_state').glob('*.json'))
    state[0].unlink()
    rest = run_fleet(bags, tmp_path / 'b', mapping=[], default_line=None, workers=1)
    assert rest.done_now == 3 and rest.done_before == 1
    again = run_fleet(bags, tmp_path / 'b', mapping=[], default_line=None, workers=1)
    assert again.done_now == 0 and again.done_before == 4
    assert tables(tmp_path / 'a') == tables(tmp_path / 'b')
    names = sorted(p.relative_to(tmp_path / 'a') for p in (tmp_path / 'a').rglob('*.parquet'))
    assert names == sorted(p.relative_to(tmp_path / 'b')
                           for p in (tmp_path / 'b').rglob('*.parquet'))
    assert not list((tmp_path / 'b').rglob('*.tmp*'))


def test_damaged_bags_are_skipped_with_a_report(fleet, tmp_path, capsys):
    src = tmp_path / 'in'
    shutil.copytree(sorted(fleet.iterdir())[0], src / 'good')
    bad = src / 'cut'
    shutil.copytree(sorted(fleet.iterdir())[1], bad)
    f = next(bad.glob('*.mcap'))
    f.write_bytes(f.read_bytes()[:3000])            # almost nothing left
    (src / 'junk.mcap').write_bytes(b'not an mcap file at all')
    assert main(['fleet', str(src), '--out', str(tmp_path / 'ds'), '--workers', '1']) == 0
    out = capsys.readouterr().out
    assert '1 processed now' in out and '2 skipped' in out
    assert 'junk.mcap: not an MCAP file' in out
    assert 'cut' in out and 'no readable messages' in out
    assert main(['fleet', str(src), '--out', str(tmp_path / 'ds'), '--workers', '1']) == 0
    assert '0 processed now, 1 already' in capsys.readouterr().out


def test_identity_rules_sidecar_then_mapping_then_metadata(fleet, tmp_path):
    bag = tmp_path / 'b'
    shutil.copytree(sorted(fleet.iterdir())[0], bag)
    info = open_bag(bag)
    ident = identify(bag, info, [], None)
    assert (ident.vehicle_id, ident.run_id, ident.line) == ('train00', 'day00-train00',
                                                            'isfahan_line1')
    mapping = tmp_path / 'map.yaml'
    mapping.write_text("- {match: '*/b', vehicle_id: 'T-101', run_id: 'morning'}\n")
    ident = identify(bag, info, load_mapping(mapping), None)
    assert (ident.vehicle_id, ident.run_id) == ('T-101', 'morning')
    (bag / 'trc.yaml').write_text('vehicle_id: T-202\n')
    ident = identify(bag, info, load_mapping(mapping), None)
    assert (ident.vehicle_id, ident.run_id) == ('T-202', 'morning')
    assert 'vehicle_id from sidecar' in ident.sources and 'run_id from mapping' in ident.sources
    (bag / 'trc.yaml').write_text('train: 7\n')
    with pytest.raises(InputError, match="unknown sidecar key 'train'"):
        identify(bag, info, [], None)
    with pytest.raises(InputError, match='matches nothing'):
        expand_inputs([str(tmp_path / 'nothing*')])


def test_the_report_finds_the_injected_degradation_and_the_vehicles(tmp_path):
    from trc_monitor.app.fleet.report import fleet_report
    runs = {}
    for name, degrade in (('null', {}), ('worn', {'S07': 0.05})):
        bags = make_fleet(BASE, tmp_path / name, FleetSpec(trains=3, days=5, degrade=degrade,
                                                           seed=11))
        run_fleet(bags, tmp_path / f'{name}_ds', mapping=[], default_line=None, workers=2)
        runs[name] = fleet_report(tmp_path / f'{name}_ds', tmp_path / f'{name}.html')
    worn = runs['worn']['isfahan_line1']
    null = runs['null']['isfahan_line1']
    assert worn['flagged'] == ['S07'] and null['flagged'] == []
    top = worn['segments'][0]
    assert top['segment'] == 'S07' and top['p_value'] < 0.05 / 9
    # +5 % of acceleration a day is (1.05^d)^0.3 on W_z: about +1.5 %/day at the start
    assert 1.0 < top['slope_pct_per_day'] < 1.6
    # vehicle factors 0.9 / 1.0 / 1.1 on acceleration are ^0.3 on W_z, relative to their mean
    f = null['vehicles']
    assert f['train02'] / f['train00'] == pytest.approx((1.1 / 0.9) ** 0.3, rel=0.01)
    for fig in null['figures']:
        assert (tmp_path / fig).stat().st_size > 10_000
    assert 'S07' in (tmp_path / 'worn.html').read_text()


def test_a_killed_fleet_process_is_completed_by_a_rerun(tmp_path):
    """SIGKILL to the whole process group (a crash), then the same command again."""
    import os
    import signal
    import subprocess
    import sys
    import time
    bags = make_fleet(BASE, tmp_path / 'in', FleetSpec(trains=3, days=3, seed=5))
    trc = str(Path(sys.executable).parent / 'trc')
    cmd = [trc, 'fleet', str(tmp_path / 'in'), '--out', str(tmp_path / 'ds'), '--workers', '1']
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    state = tmp_path / 'ds' / '_state'
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list(state.glob('*.json'))) < 2:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    kept = len(list(state.glob('*.json')))
    assert 2 <= kept < len(bags)
    done = subprocess.run(cmd + ['--json'], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    assert doc['done_before'] == kept and doc['done_now'] == len(bags) - kept
    whole = run_fleet(bags, tmp_path / 'whole', mapping=[], default_line=None, workers=1)
    assert whole.done_now == len(bags)
    assert tables(tmp_path / 'ds') == tables(tmp_path / 'whole')
    assert not [p for p in (tmp_path / 'ds').rglob('*') if '.tmp' in p.name]


def test_bad_dataset_and_unreachable_scheduler_are_one_error_line(tmp_path, capsys):
    from trc_monitor.app.cluster import connect
    assert main(['fleet-report', str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith('error: ') and 'no traverses/ folder' in err
    with pytest.raises(InputError, match=r"--scheduler 'tcp://127.0.0.1:1': cannot connect"):
        connect('tcp://127.0.0.1:1', timeout_s=1.0)
