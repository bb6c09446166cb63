"""A run on an existing Dask scheduler that has no worker: one error after the wait, no hang.

``trc fleet``, ``trc study`` and ``trc calibrate`` wait for a first worker at most
``--worker-wait`` seconds (app/cluster.py). The scheduler here is a real one with no worker.
"""
import time

import pytest
from bag_data import sine_recording

from trc_monitor.app import cluster
from trc_monitor.app.cluster import MAX_WORKER_WAIT_S, WORKER_WAIT_S, dask_results, worker_wait
from trc_monitor.base.errors import InputError
from trc_monitor.cli import main
from trc_monitor.storage.writer import write_recording

CUSTOM = {'trc_monitor.line': 'tehran_line1', 'trc_monitor.vehicle': 'tehran_metro',
          'trc_monitor.start_chainage_m': '0.0'}


@pytest.fixture(scope='module')
def empty_scheduler():
    """The address of a scheduler with no worker (in this process)."""
    from dask.distributed import LocalCluster
    with LocalCluster(n_workers=0, processes=False, dashboard_address=':0') as c:
        yield c.scheduler_address


def _error_within(seconds, run):
    """The error ``run()`` raises, which it must within ``seconds`` (in a thread: a run that
    waited for ever would fail this test, not hang it)."""
    import threading
    box = {}

    def target():
        try:
            run()
        except BaseException as err:  # noqa: BLE001 - handed to the test
            box['err'] = err
    t = threading.Thread(target=target, daemon=True)
    t.start()
    t.join(seconds)
    assert not t.is_alive(), f'still waiting after {seconds} s'
    return box.get('err')


def test_no_worker_is_an_error_naming_the_scheduler_and_the_wait(empty_scheduler):
    ran = []
    t0 = time.monotonic()
    err = _error_within(60, lambda: list(dask_results(
        ran.append, [1, 2], scheduler=empty_scheduler, workers=None, worker_wait_s=0.5)))
    waited = time.monotonic() - t0
    assert isinstance(err, InputError)
    assert str(err) == (f'--scheduler {empty_scheduler!r}: no worker joined within 0.5 s '
                        f'(--worker-wait); start one with: dask worker {empty_scheduler}')
    # the wait said, not more: bounded well below what ten times the wait would take
    assert ran == [] and 0.5 <= waited < 5.0
    # a plan made from the cluster's size is not made without a worker either
    planned = []
    err = _error_within(60, lambda: list(dask_results(
        abs, lambda *, workers: planned.append(workers) or [1], scheduler=empty_scheduler,
        workers=None, worker_wait_s=0.25)))
    assert isinstance(err, InputError) and 'no worker joined within 0.25 s' in str(err)
    assert planned == []
    # nor is a large shared value scattered to a cluster without workers (dask's own error)
    big = {'known': frozenset(range(cluster.SHARED_INLINE_ITEMS + 1))}
    err = _error_within(60, lambda: list(dask_results(
        abs, [1], scheduler=empty_scheduler, workers=None, shared=big, worker_wait_s=0.25)))
    assert isinstance(err, InputError) and 'no worker joined within 0.25 s' in str(err)


def test_a_worker_that_joins_within_the_wait_runs_the_jobs():
    import threading

    from dask.distributed import LocalCluster
    # a scheduler with no worker, given one 0.5 s after the run starts waiting
    with LocalCluster(n_workers=0, threads_per_worker=1, processes=False,
                      dashboard_address=':0') as c:
        later = threading.Timer(0.5, c.scale, args=(1,))
        later.start()
        try:
            got = sorted(dask_results(abs, [-1, -2, 3], scheduler=c.scheduler_address,
                                      workers=None, worker_wait_s=60))
        finally:
            later.cancel()
    assert got == [1, 2, 3]


@pytest.mark.parametrize('value', [0, 0.0, -1.0, float('nan'), float('inf'), -float('inf'),
                                   MAX_WORKER_WAIT_S * 2, MAX_WORKER_WAIT_S + 1e-6])
def test_the_wait_is_more_than_nothing_and_at_most_a_day(value):
    with pytest.raises(InputError) as err:
        worker_wait(value)
    assert str(err.value) == f'--worker-wait={value!r} must be > 0 and <= 86400 s'


def test_the_wait_takes_numbers_only_and_keeps_the_bounds():
    with pytest.raises(InputError, match=r"^--worker-wait='soon' must be a number$"):
        worker_wait('soon')
    assert worker_wait(WORKER_WAIT_S) == 600.0 and worker_wait(MAX_WORKER_WAIT_S) == 86_400.0
    assert worker_wait(1e-3) == 1e-3 and worker_wait('2.5') == 2.5


def _one_error(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('error: ')
    return err[0]


def test_trc_fleet_on_a_scheduler_without_workers_ends_with_one_line(tmp_path, capsys,
                                                                      empty_scheduler):
    bag = write_recording(tmp_path / 'bag', sine_recording(12.0, custom=CUSTOM, seed=1))
    out = tmp_path / 'ds'
    err = _one_error(['fleet', str(bag), '--out', str(out), '--scheduler', empty_scheduler,
                      '--worker-wait', '0.5'], capsys)
    assert err == (f'error: --scheduler {empty_scheduler!r}: no worker joined within 0.5 s '
                   f'(--worker-wait); start one with: dask worker {empty_scheduler}')
    # nothing was written for the bag, and the dataset's lock is released: a run with a
    # cluster processes it
    assert not list(out.glob('traverses/**/*.parquet')) and not list(out.glob('_state/*.json'))
    assert main(['fleet', str(bag), '--out', str(out), '--workers', '1', '--json']) == 0
    assert '"done_now": 1' in capsys.readouterr().out


@pytest.mark.parametrize('command', ['fleet', 'study', 'calibrate'])
def test_a_bad_wait_is_refused_before_any_work(command, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cluster, 'local_cluster', lambda n: pytest.fail('a cluster started'))
    out = tmp_path / 'o'
    if command == 'fleet':
        bag = write_recording(tmp_path / 'bag', sine_recording(12.0, custom=CUSTOM, seed=1))
        argv = ['fleet', str(bag), '--out', str(out)]
    elif command == 'study':
        g = tmp_path / 'g.yaml'
        g.write_text('schema: trc_monitor/app/study/1\nname: tiny\ndescription: tiny\n'
                     'sources: [test]\n'
                     'vehicle: chr3\nstructure_track: isfahan_fst\nlength_m: 60.0\nseeds: 1\n'
                     'speeds_kmh: [60]\nseverities: [high]\nrail_pads: [soft]\n'
                     'resilient_layers: [pu_soft]\nsubgrades: [medium]\n')
        argv = ['study', str(g), '--out', str(out)]
    else:
        t = tmp_path / 't.yaml'
        t.write_text('schema: trc_monitor/measurements/1\nline: tehran_line1\nmeasurements:\n'
                     '  - {segment: S11, speed_kmh: 30, wz: 1.44}\n')
        argv = ['calibrate', str(t), '--out', str(out), '--vehicle', 'isfahan_metro',
                '--line', 'tehran_line1', '--free', 'secondary.damping_n_s_per_m=5e3:5e4']
    assert _one_error(argv + ['--worker-wait', '0'], capsys) == (
        'error: --worker-wait=0.0 must be > 0 and <= 86400 s')
    assert not out.exists()
