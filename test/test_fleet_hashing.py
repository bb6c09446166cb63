"""trc fleet: the workers hash the bags, the driver only stats them (issue 18).

The identity rules: a stamp (real path, file names, sizes, mtimes) recorded by an earlier run is
that bag's key; any other bag is hashed by a worker, which stops at a key already in the dataset
(a renamed copy); new content is a new key and replaces the old rows.
"""
import hashlib
import json
import os
import shutil
import sys
from pathlib import Path

import pytest
from bag_data import sine_recording

from trc_monitor.app.cluster import local_cluster
from trc_monitor.app.fleet.pipeline import run_fleet, version_tag
from trc_monitor.app.fleet.sources import bag_stamp
from trc_monitor.storage.writer import write_recording

CUSTOM = {'trc_monitor.line': 'tehran_line1', 'trc_monitor.vehicle': 'tehran_metro',
          'trc_monitor.start_chainage_m': '0.0', 'trc_monitor.lateral_axis': 'none'}


@pytest.fixture(scope='module')
def scheduler():
    """One local cluster of two worker processes for the module (each run connects to it)."""
    with local_cluster(2) as cluster:
        yield cluster.scheduler_address


def bag(path, seed, storage='mcap', amp=0.3, overwrite=False):
    """A 12 s recording (two complete comfort windows or more) written as a bag at ``path``."""
    return write_recording(path, sine_recording(12.0, custom=CUSTOM, seed=seed, amp=amp),
                           storage=storage, overwrite=overwrite)


def sha_key(*files):
    """The bag key computed here, independently: sha256 of the storage files, in order."""
    h = hashlib.sha256()
    for f in files:
        h.update(Path(f).read_bytes())
    return f'{h.hexdigest()[:32]}-{version_tag()}'


def keys(ds):
    return sorted(p.stem for p in (ds / '_state').glob('*.json'))


def tables(ds):
    import pyarrow.dataset as pds
    t = pds.dataset(ds / 'traverses', format='parquet', partitioning='hive').to_table()
    return sorted(t.to_pylist(), key=lambda r: (r['bag'], r['t_start_ns']))


_OPENED: list[str] = []
_WATCH: list[str] = []          # the folder whose files the driver must not open


def _audit(event, args):
    if _WATCH and event in ('open', 'sqlite3.connect') and args and isinstance(
            args[0], (str, bytes, os.PathLike)):
        p = os.fsdecode(args[0])
        if p.startswith(_WATCH[0]):
            _OPENED.append(p)


sys.addaudithook(_audit)


def test_the_driver_opens_no_bag_file_and_the_workers_hash(tmp_path, scheduler):
    src = tmp_path / 'in'
    mcap = bag(src / 'a', 1)
    db3 = bag(src / 'b', 2, 'sqlite3')
    single = src / 'c.mcap'                       # a bare file: its summary is not read either
    shutil.copy(next(bag(tmp_path / 'c', 3).glob('*.mcap')), single)
    from trc_monitor.app.fleet.sources import expand_inputs
    bags = expand_inputs([str(src)])
    assert len(bags) == 3
    _WATCH[:] = [str(src.resolve())]
    try:
        with open(next(mcap.glob('*.mcap')), 'rb'):     # the check itself sees an open
            pass
        assert len(_OPENED) == 1
        _OPENED.clear()
        s = run_fleet(bags, tmp_path / 'ds', mapping=[], default_line=None,
                      scheduler=scheduler)
        opened = list(_OPENED)
    finally:
        _WATCH.clear()
        _OPENED.clear()
    assert s.done_now == 3 and s.hashed == 3 and s.skipped == []
    assert opened == []          # not metadata.yaml, not a storage file, not the sqlite3 file
    # the keys are the sha256 of each bag's storage files, so the workers hashed them
    assert keys(tmp_path / 'ds') == sorted([sha_key(*mcap.glob('*.mcap')),
                                            sha_key(*db3.glob('*.db3')), sha_key(single)])


def test_a_renamed_copy_is_recognised_by_its_content(tmp_path, scheduler):
    a = bag(tmp_path / 'in' / 'a', 4)
    ds = tmp_path / 'ds'
    first = run_fleet([a], ds, mapping=[], default_line=None, scheduler=scheduler)
    assert first.done_now == 1
    rows = tables(ds)
    (key,) = keys(ds)
    # an unchanged bag: known by its stamp, nothing sent to a worker
    again = run_fleet([a], ds, mapping=[], default_line=None, scheduler=scheduler)
    assert (again.done_before, again.hashed, again.done_now) == (1, 0, 0)
    # a copy under another name: new stamp, hashed by a worker, found in the dataset
    b = Path(shutil.copytree(a, tmp_path / 'other' / 'b'))
    assert bag_stamp(b) != bag_stamp(a)
    copy = run_fleet([b], ds, mapping=[], default_line=None, scheduler=scheduler)
    assert (copy.done_before, copy.done_now, copy.hashed, copy.recognised) == (1, 0, 1, 1)
    assert keys(ds) == [key] and tables(ds) == rows          # nothing written again
    st = json.loads((ds / '_state' / f'{key}.json').read_text())
    assert sorted(st['stamps']) == sorted([bag_stamp(a), bag_stamp(b)])
    both = run_fleet([a, b], ds, mapping=[], default_line=None, scheduler=scheduler)
    assert (both.done_before, both.hashed) == (2, 0)       # now both known by their stamps
    # --rehash: every bag hashed by the workers, and still nothing processed again
    re = run_fleet([a, b], ds, mapping=[], default_line=None, scheduler=scheduler,
                   rehash=True)
    assert (re.hashed, re.recognised, re.done_before, re.done_now) == (2, 2, 2, 0)


def test_new_content_is_processed_again_and_replaces_the_old_rows(tmp_path, scheduler):
    ds = tmp_path / 'ds'
    a = bag(tmp_path / 'in' / 'a', 5)
    run_fleet([a], ds, mapping=[], default_line=None, scheduler=scheduler)
    (old,) = keys(ds)
    # a touched bag (new mtime, same bytes): hashed, same key, nothing processed
    f = next(a.glob('*.mcap'))
    os.utime(f, ns=(f.stat().st_atime_ns, f.stat().st_mtime_ns + 10**9))
    touched = run_fleet([a], ds, mapping=[], default_line=None, scheduler=scheduler)
    assert (touched.hashed, touched.recognised, touched.done_now) == (1, 1, 0)
    # moved to another folder, then rewritten there with new content: one version remains
    moved = tmp_path / 'moved' / 'a'
    moved.parent.mkdir()
    os.rename(a, moved)
    assert run_fleet([moved], ds, mapping=[], default_line=None,
                     scheduler=scheduler).recognised == 1
    bag(moved, 5, amp=0.6, overwrite=True)
    new = run_fleet([moved], ds, mapping=[], default_line=None, scheduler=scheduler)
    assert (new.hashed, new.done_now, new.replaced) == (1, 1, 1)
    assert keys(ds) == [sha_key(*moved.glob('*.mcap'))] != [old]
    assert {r['bag'] for r in tables(ds)} == set(keys(ds))


def test_same_size_and_mtime_is_trusted_until_rehash(tmp_path, scheduler):
    """The stamp's limit, as for make and rsync: --rehash finds such a change."""
    ds = tmp_path / 'ds'
    a = bag(tmp_path / 'a', 6, 'sqlite3')
    run_fleet([a], ds, mapping=[], default_line=None, scheduler=scheduler)
    (old,) = keys(ds)
    f = next(a.glob('*.db3'))
    st = f.stat()
    other = bag(tmp_path / 'b', 7, 'sqlite3')   # other noise
    g = next(other.glob('*.db3'))
    assert g.stat().st_size == st.st_size and g.read_bytes() != f.read_bytes()
    shutil.copyfile(g, f)
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert run_fleet([a], ds, mapping=[], default_line=None,
                     scheduler=scheduler).done_before == 1
    re = run_fleet([a], ds, mapping=[], default_line=None, scheduler=scheduler, rehash=True)
    assert (re.hashed, re.done_now, re.replaced) == (1, 1, 1)
    assert keys(ds) == [sha_key(f)] != [old]


def test_the_command_reports_what_the_workers_hashed(tmp_path, scheduler, capsys):
    from trc_monitor.cli import main
    a = bag(tmp_path / 'in' / 'a', 8)
    argv = ['fleet', str(a), '--out', str(tmp_path / 'ds'), '--scheduler', scheduler, '--json']
    runs = []
    for extra in ([], [], ['--rehash']):
        assert main(argv + extra) == 0
        doc = json.loads(capsys.readouterr().out)
        runs.append((doc['done_now'], doc['done_before'], doc['hashed'], doc['recognised']))
    assert runs == [(1, 0, 1, 0), (0, 1, 0, 0), (0, 1, 1, 1)]


def _worker_settings():
    import dask
    return (os.environ.get('MALLOC_TRIM_THRESHOLD_'),
            dask.config.get('distributed.worker.profile.enabled'))


def test_local_workers_start_without_a_malloc_trim_threshold(monkeypatch):
    """Dask's nanny would set MALLOC_TRIM_THRESHOLD_=65536: +30 % CPU per replay here."""
    import dask
    from dask.distributed import Client
    monkeypatch.delenv('MALLOC_TRIM_THRESHOLD_', raising=False)
    assert dask.config.get('distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_')
    assert dask.config.get('distributed.worker.profile.enabled')      # Dask's defaults
    with local_cluster(1) as cluster, Client(cluster) as client:
        env = client.run(_worker_settings)
    assert list(env.values()) == [(None, False)]      # neither the trim nor the profiler
    assert 'MALLOC_TRIM_THRESHOLD_' not in os.environ        # nor set in this process



def test_a_worker_task_first_gives_its_process_the_replays_heap_setting(monkeypatch, tmp_path):
    """glibc serving a bag's arrays from the heap (as ``trc replay`` has it): no page faults
    per slice and chunk; set before the first bag of each task, unknown bags included."""
    from trc_monitor.app.fleet import pipeline
    order = []
    monkeypatch.setattr(pipeline, 'keep_heap_memory', lambda: order.append('heap') or True)
    monkeypatch.setattr(pipeline, 'process_bag', lambda j, known: order.append(j.path)
                        or pipeline.BagOutput(path=j.path, key='k', status='skipped',
                                              reason='', identity=None, date='', windows={},
                                              traverses={}, problems=(), messages={},
                                              wall_s=0.0))
    jobs = [pipeline.BagJob(path=str(tmp_path / n)) for n in ('a', 'b')]
    assert [o.path for o in pipeline.process_batch(jobs)] == [j.path for j in jobs]
    assert pipeline.process_batch([]) == []
    assert order == ['heap', jobs[0].path, jobs[1].path, 'heap']

def _housekeeping():
    import dask
    return {k: dask.config.get(k) for k in ('distributed.admin.tick.interval',
                                            'distributed.admin.system-monitor.interval',
                                            'distributed.worker.memory.monitor-interval',
                                            'distributed.scheduler.work-stealing')}


def test_local_cluster_slows_down_its_housekeeping():
    """The workers get the slower tick and monitors; the scheduler steals no work."""
    import dask
    from dask.distributed import Client
    assert dask.config.get('distributed.scheduler.work-stealing')       # Dask's default
    assert dask.config.get('distributed.admin.tick.interval') == '20ms'
    with local_cluster(1) as cluster, Client(cluster) as client:
        env = client.run(_housekeeping)
        plugins = client.run_on_scheduler(lambda dask_scheduler: sorted(dask_scheduler.extensions))
    assert list(env.values()) == [{'distributed.admin.tick.interval': '1s',
                                   'distributed.admin.system-monitor.interval': '10s',
                                   'distributed.worker.memory.monitor-interval': '500ms',
                                   'distributed.scheduler.work-stealing': False}]
    assert 'stealing' not in plugins
    assert dask.config.get('distributed.admin.tick.interval') == '20ms'   # not changed here


def _jobs(sizes):
    from trc_monitor.app.fleet.pipeline import BagJob
    return [BagJob(path=f'b{i}', stamp=json.dumps([f'/f/b{i}', [['x.mcap', n, 1]]]) if n else '')
            for i, n in enumerate(sizes)]


def test_batches_of_a_given_size_are_the_plain_slices():
    """``batch=N``: the slicing run_fleet did before the default grouping."""
    from trc_monitor.app.fleet.pipeline import batches
    jobs = _jobs([5] * 11)
    for n in (1, 2, 3, 4, 11, 20):
        assert batches(jobs, n) == [tuple(jobs[i:i + n]) for i in range(0, len(jobs), n)]


def test_default_batches_shrink_round_by_round_within_the_byte_bound():
    """Factoring: each task of a round of ``workers`` holds at most ceil(left / 2 / workers)
    of the bags left, about half of them a round."""
    from trc_monitor.app.fleet.pipeline import BATCH_BYTES, batches
    mb = 1 << 20
    # 32 small bags on 2 workers: rounds of 32/2/2 = 8, then 4, 2, 1 and 1 bags a task
    tiny = _jobs([mb] * 32)
    assert [len(t) for t in batches(tiny, workers=2)] == [8, 8, 4, 4, 2, 2, 1, 1, 1, 1]
    # the same bags at 4 MiB: 16 MiB a task at most, so 4, until the rounds take fewer
    small = _jobs([4 * mb] * 32)
    assert [len(t) for t in batches(small, workers=2)] == [4] * 6 + [2, 2, 1, 1, 1, 1]
    assert [len(t) for t in batches(small[:5], workers=1)] == [3, 1, 1]      # 2.5 -> 3, 1, 1
    assert [len(t) for t in batches(small[:3], workers=8)] == [1, 1, 1]
    assert batches([], workers=4) == []
    # a large cluster gets a task per worker at once: 256 bags on 64 workers, 2 bags a task
    # (the earlier rule, at least 16 tasks, gave 16 tasks of 16 bags: 48 workers idle)
    assert [len(t) for t in batches(_jobs([mb] * 256), workers=64)[:65]] == [2] * 64 + [1]
    big = _jobs([BATCH_BYTES, 3 * mb, 3 * mb, 20 * BATCH_BYTES, 0, 0] * 20)
    for workers in (1, 3, 16):
        tasks = batches(big, workers=workers)
        assert [j for t in tasks for j in t] == big                          # all, in order
        left = len(big)
        for k in range(0, len(tasks), workers):                              # round by round
            for t in tasks[k:k + workers]:
                total = sum(int(json.loads(j.stamp)[1][0][1]) if j.stamp else 0 for j in t)
                assert len(t) == 1 or total <= BATCH_BYTES
                assert len(t) <= max(1, -(-left // (2 * workers)))
            left -= sum(len(t) for t in tasks[k:k + workers])
        assert max(len(t) for t in tasks) > 1
        assert len(tasks[-1]) == 1                                           # a short tail


def test_batches_refuse_sizes_below_one():
    from trc_monitor.app.fleet.pipeline import batches
    from trc_monitor.base.errors import InputError
    for bad in (0, -3, 1.5, 2.0, True, '2', None):
        kwargs = {'workers': bad} if bad is None else {}
        what = 'workers' if bad is None else 'batch'
        with pytest.raises(InputError) as err:
            batches(_jobs([1]), None if bad is None else bad, **kwargs)
        assert str(err.value) == f'{what}={bad!r} must be an integer >= 1'
    with pytest.raises(InputError, match=r'^workers=0 must be an integer >= 1$'):
        batches(_jobs([1]), workers=0)
    with pytest.raises(InputError, match=r'^batch=1\.5 must be an integer >= 1$'):
        run_fleet([], Path('/nonexistent'), mapping=[], default_line=None, batch=1.5)


def test_default_batching_writes_the_same_dataset_as_one_bag_per_task(tmp_path, scheduler,
                                                                     monkeypatch):
    """Every file of the dataset byte for byte, and the state files but for the timing."""
    from trc_monitor.app.fleet import pipeline
    bags = [bag(tmp_path / f'bag{i}', seed=i) for i in range(3)]
    # the module's cluster has two workers: a round of two tasks takes all three small bags
    monkeypatch.setattr(pipeline, 'ROUND_SHARE', 1.0)
    assert [len(t) for t in pipeline.batches([pipeline.BagJob(path=str(b), stamp=bag_stamp(b))
                                              for b in bags], workers=2)] == [2, 1]
    out = {}
    for name, batch in (('one', 1), ('default', None)):
        run_fleet(bags, tmp_path / name, mapping=[], default_line=None, scheduler=scheduler,
                  batch=batch)
        files = {}
        for f in sorted((tmp_path / name).rglob('*')):
            if f.is_file() and f.name != '.lock' and not f.name.startswith('.'):
                data = f.read_bytes()
                if f.suffix == '.json':
                    doc = json.loads(data)
                    doc.pop('wall_s')
                    data = doc
                files[str(f.relative_to(tmp_path / name))] = data
        out[name] = files
    assert len([f for f in out['one'] if f.endswith('.parquet')]) == 4 * 3
    assert out['default'] == out['one']


def test_jobs_made_from_the_cluster_size_see_its_worker_threads(scheduler):
    """dask_results calls a plan with the worker threads of the cluster it connected to: the
    module's cluster has two single-threaded workers."""
    from trc_monitor.app import cluster
    seen = []

    def plan(*, workers):
        seen.append(workers)
        return list(range(workers * 3))

    out = sorted(cluster.dask_results(abs, plan, scheduler=scheduler, workers=None))
    assert seen == [2]
    assert out == list(range(6))
    # threads, not workers: one worker of three threads (in this process, started quickly)
    from dask.distributed import LocalCluster
    with LocalCluster(n_workers=1, threads_per_worker=3, processes=False,
                      dashboard_address=':0') as three:
        assert sorted(cluster.dask_results(abs, plan, scheduler=three.scheduler_address,
                                           workers=None)) == list(range(9))
    assert seen == [2, 3]


def test_run_fleet_plans_its_tasks_for_the_cluster_it_runs_on(tmp_path, scheduler,
                                                              monkeypatch):
    """run_fleet hands batches the worker threads of the cluster (the module's: two)."""
    from trc_monitor.app.fleet import pipeline
    seen = []
    real = pipeline.batches

    def spy(jobs, batch=None, *, workers=1):
        seen.append((len(jobs), batch, workers))
        return real(jobs, batch, workers=workers)

    monkeypatch.setattr(pipeline, 'batches', spy)
    bags = [bag(tmp_path / f'bag{i}', seed=i) for i in range(3)]
    s = run_fleet(bags, tmp_path / 'ds', mapping=[], default_line=None, scheduler=scheduler)
    assert s.done_now == 3
    assert seen == [(3, None, 2)]


def test_a_shared_value_small_or_large_reaches_every_task_the_same(scheduler, monkeypatch):
    """dask_results: a small shared value goes with each task, a larger one is scattered once;
    every task gets the value itself either way (``dict(pairs, known=...)`` echoes it)."""
    from dask.distributed import Client

    from trc_monitor.app import cluster
    scattered = []
    real = Client.scatter

    def counting(self, data, *a, **k):
        scattered.append(len(data[0]))
        return real(self, data, *a, **k)
    monkeypatch.setattr(Client, 'scatter', counting)
    n_max = cluster.SHARED_INLINE_ITEMS
    for n in (0, n_max, n_max + 1, 1000):
        known = frozenset(f'key{i}' for i in range(n))
        out = list(cluster.dask_results(dict, [[('job', 1)], [('job', 2)]], scheduler=scheduler,
                                        workers=None, shared={'known': known}))
        assert sorted(o['job'] for o in out) == [1, 2]
        assert all(o['known'] == known for o in out)
    assert scattered == [n_max + 1, 1000]
