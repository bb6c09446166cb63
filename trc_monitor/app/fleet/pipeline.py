"""The fleet pipeline: many bags through the fast replay, into one Parquet dataset, on Dask.

**Dataset layout** (Hive partitioning, so DuckDB, pandas/pyarrow and Spark read it as is)::

    DATASET/windows/line=<line>/date=<YYYY-MM-DD>/<bag>.parquet     per-window comfort
    DATASET/traverses/line=<line>/date=<YYYY-MM-DD>/<bag>.parquet   per-segment traverses
    DATASET/blocks/line=<line>/date=<YYYY-MM-DD>/<bag>.parquet      EN 12299 5 s blocks
    DATASET/runs/line=<line>/date=<YYYY-MM-DD>/<bag>.parquet        one row: the run's standards
    DATASET/_state/<bag>.json                                       done or skipped, and why

``<bag>`` is the bag's content hash (sha256 of its storage files) joined to the pipeline
version. A bag whose state file exists is not processed again: a re-run after a crash
completes the dataset, and an unchanged bag is never read twice.

**Hashing is the workers' job.** The driver only lists the bags and stats their files
(:func:`~trc_monitor.app.fleet.sources.bag_stamp`: real path, names, sizes, mtimes). A stamp
recorded in a state file by an earlier run is that key: the bag is done, unread. Any other bag
goes to a worker, which hashes it (streamed, bounded memory) just before reading it; when the
key is already in the dataset (a renamed or copied bag, a touched file) the worker stops there
and the driver adds the new stamp to the key's state file. ``rehash=True`` ignores the stamps
and has the workers hash every bag.

**Atomic writes.** Every file is written to a temporary name in its folder and renamed into
place, and the state file is written last. A crash leaves complete files, and at worst
the Parquet files of a bag without its state file. A re-run then writes the same content
under the same names.

Workers compute; only the driver writes. A cluster's workers therefore need to read the bags,
not the dataset. One driver at a time per dataset, held by a lock file
(:mod:`trc_monitor.app.fleet.lock`): at its start it removes the temporary files a crashed run left
behind. A bag rewritten with new content replaces its earlier rows (:func:`replace_older`).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from datetime import UTC, datetime
from functools import cache, partial
from pathlib import Path
from typing import Any

from trc_monitor.app.cluster import WORKER_WAIT_S, dask_results, worker_wait
from trc_monitor.app.fleet.lock import dataset_lock
from trc_monitor.app.fleet.sources import BagIdentity, bag_stamp, content_hash, identify
from trc_monitor.app.replay import ReplayResult, keep_heap_memory, replay_bag
from trc_monitor.app.report import standards_json
from trc_monitor.app.rows import (
    BLOCK_TABLE,
    FLEET_BLOCK_FIELDS,
    FLEET_TRAVERSE_FIELDS,
    FLEET_WINDOW_FIELDS,
    IDENTITY_FIELDS,
    SEGMENT_TABLE,
    WINDOW_TABLE,
    arrow_schema,
    block_columns,
    segment_columns,
    window_columns,
)
from trc_monitor.base.errors import InputError, TrcError
from trc_monitor.base.validate import count
from trc_monitor.prediction.model import MODEL_VERSION as PREDICTION_VERSION
from trc_monitor.storage.reader import open_bag

PIPELINE_VERSION = 'trc-fleet/2'   # 2: the blocks and runs tables (issue 16)


def _plain_version() -> str:
    return f'{PIPELINE_VERSION}; prediction {PREDICTION_VERSION}'


@dataclass(frozen=True, kw_only=True)
class BagJob:
    """One bag for a worker: its path, how to identify it, and the parameters over its own.

    ``mapping`` and ``default_line`` identify it (:func:`~trc_monitor.app.fleet.sources.identify`);
    ``params`` go over the bag's metadata; ``key``, when set, is used instead of hashing the
    bag; ``stamp`` is the driver's cheap identity of it (:func:`bag_stamp`), kept in its state.
    """

    path: str
    mapping: tuple[dict[str, str], ...] = ()
    default_line: str | None = None
    params: dict[str, Any] = field(default_factory=dict)
    key: str = ''
    stamp: str = ''


@dataclass(frozen=True, kw_only=True)
class BagOutput:
    """What a worker made of one bag: its rows by column, or why it was skipped.

    ``status`` is ``'done'``, ``'skipped'`` (``reason`` says why) or ``'known'`` (the content is
    already in the dataset: nothing replayed); ``windows``, ``traverses``, ``blocks`` and
    ``runs`` map the columns of :data:`WINDOW_COLUMNS`, ... to their values, until
    :func:`encode_tables` turns them into ``parquet`` (table -> Parquet bytes) and ``rows``
    (table -> row count).
    """

    path: str
    key: str
    status: str                       # 'done', 'skipped' or 'known'
    reason: str
    identity: dict[str, Any] | None
    date: str
    windows: dict[str, list[Any]]
    traverses: dict[str, list[Any]]
    problems: tuple[str, ...]
    messages: dict[str, int]
    wall_s: float
    blocks: dict[str, list[Any]] = field(default_factory=dict)
    runs: dict[str, list[Any]] = field(default_factory=dict)
    stamp: str = ''
    rows: dict[str, int] = field(default_factory=dict)
    parquet: dict[str, bytes] = field(default_factory=dict)


#: the dataset's tables, in the order they are written
TABLES = ('windows', 'traverses', 'blocks', 'runs')

#: the fleet tables' column names, in order (their one definition: trc_monitor.app.rows)
WINDOW_COLUMNS = IDENTITY_FIELDS + FLEET_WINDOW_FIELDS
TRAVERSE_COLUMNS = IDENTITY_FIELDS + FLEET_TRAVERSE_FIELDS

BLOCK_COLUMNS = IDENTITY_FIELDS + FLEET_BLOCK_FIELDS
_ISO_KEYS = ('aw_mps2', 'mtvv_mps2', 'vdv_mps175', 'crest_factor', 'basic_method_sufficient')
RUN_COLUMNS = ('bag', 'vehicle_id', 'run_id', 't_start_ns', 't_end_ns',
               *(f'iso_{d}_{k}' for d in ('vertical', 'lateral') for k in _ISO_KEYS),
               'wz_interval_total', 'wz_intervals', 'nmv_periods', 'nmv_max')


def _with_identity(common: dict[str, Any], cols: dict[str, list[Any]], n: int
                   ) -> dict[str, list[Any]]:
    """A table's columns: the identity columns (``n`` times ``common``'s values), then ``cols``."""
    return {**{c: [v] * n for c, v in common.items()}, **cols}


def _standard_rows(res: ReplayResult, common: dict[str, Any], first: int, last: int
                   ) -> tuple[dict[str, list[Any]], dict[str, list[Any]]]:
    """The blocks table's rows and the runs table's one row of a replay."""
    blk = _with_identity(common, block_columns(res.blocks, FLEET_BLOCK_FIELDS), len(res.blocks))
    st = standards_json(res)
    run = dict(common, t_start_ns=first, t_end_ns=last,
               wz_interval_total=st['sperling_interval_total']['wz_total'],
               wz_intervals=st['sperling_interval_total']['count'],
               nmv_periods=st['en12299']['nmv_periods'], nmv_max=st['en12299']['nmv_max'])
    for d in ('vertical', 'lateral'):
        iso = st['iso2631'].get(d) or {}
        for k in _ISO_KEYS:
            run[f'iso_{d}_{k}'] = iso.get(k)
    return blk, {c: [run[c]] for c in RUN_COLUMNS}


def process_bag(job: BagJob, known: frozenset[str] = frozenset()) -> BagOutput:
    """One bag to rows (run by a worker). A bag with no usable data comes back skipped.

    The worker opens the bag and hashes its storage files (unless ``job.key`` is set); a key
    in ``known`` (already in the dataset) comes back ``'known'`` without being replayed.
    """
    t0 = time.perf_counter()
    try:
        info = open_bag(job.path)
        key = job.key or f'{content_hash(info)}-{version_tag()}'
    except TrcError as err:
        name = hashlib.sha256(job.path.encode()).hexdigest()[:16]
        return BagOutput(path=job.path, key=f'unreadable-{name}-{version_tag()}',
                         status='skipped', reason=str(err), identity=None, date='',
                         windows={}, traverses={}, problems=(), messages={},
                         wall_s=time.perf_counter() - t0, stamp=job.stamp)
    if key in known:
        return BagOutput(path=job.path, key=key, status='known', reason='', identity=None,
                         date='', windows={}, traverses={}, problems=(), messages={},
                         wall_s=time.perf_counter() - t0, stamp=job.stamp)
    ident: BagIdentity | None = None
    try:
        ident = identify(Path(job.path), info, list(job.mapping), job.default_line)
        res = replay_bag(info, defaults={'vehicle_id': ident.vehicle_id},   # a baseline's effect
                         params=job.params, overrides={'line': ident.line}).result
    except TrcError as err:
        return BagOutput(path=job.path, key=key, status='skipped', reason=str(err),
                         identity=None if ident is None else asdict(ident), date='',
                         windows={}, traverses={}, problems=(), messages={},
                         wall_s=time.perf_counter() - t0, stamp=job.stamp)
    if not res.indices:
        return BagOutput(path=job.path, key=key, status='skipped',
                         reason='no complete comfort window in the bag', identity=asdict(ident),
                         date='', windows={}, traverses={}, problems=tuple(res.report.problems),
                         messages=dict(res.report.messages), wall_s=time.perf_counter() - t0,
                         stamp=job.stamp)
    first = min(w.t_start_ns for w in res.indices)
    date = datetime.fromtimestamp(first / 1e9, tz=UTC).strftime('%Y-%m-%d')
    common = {'bag': key, 'vehicle_id': ident.vehicle_id, 'run_id': ident.run_id}
    # the output rule (no NaN or inf, null instead): trc_monitor.app.rows
    win = _with_identity(common, window_columns(res.indices, FLEET_WINDOW_FIELDS),
                         len(res.indices))
    trv = _with_identity(common, segment_columns(res.segments, FLEET_TRAVERSE_FIELDS),
                         len(res.segments))
    blk, run = _standard_rows(res, common, first, max(w.t_end_ns for w in res.indices))
    return BagOutput(path=job.path, key=key, status='done', reason='', identity=asdict(ident),
                     date=date, windows=win, traverses=trv, blocks=blk, runs=run,
                     problems=tuple(res.report.problems), messages=dict(res.report.messages),
                     wall_s=time.perf_counter() - t0, stamp=job.stamp)


def process_batch(jobs: Sequence[BagJob], known: frozenset[str] = frozenset()
                  ) -> list[BagOutput]:
    """A worker's task: each bag hashed, replayed unless ``known``, its tables encoded.

    The results carry Parquet bytes (:func:`encode_tables`), not row lists, so the driver's
    work per bag is writing files. The worker's process first gets ``trc replay``'s heap
    setting (:func:`~trc_monitor.app.replay.keep_heap_memory`: no page faults per array of a
    bag, about 10 ms of CPU per bag of the fleet benchmark); it stays the process's.
    """
    keep_heap_memory()
    return [encode_tables(process_bag(j, known)) for j in jobs]


def version_tag() -> str:
    """A short tag of the pipeline and prediction versions (part of every bag's key)."""
    return hashlib.sha256(_plain_version().encode()).hexdigest()[:8]


@cache
def _schemas() -> tuple[Any, Any, Any, Any]:
    import pyarrow as pa
    f64, i64, s, b = pa.float64(), pa.int64(), pa.string(), pa.bool_()
    windows = arrow_schema(WINDOW_TABLE, FLEET_WINDOW_FIELDS)
    traverses = arrow_schema(SEGMENT_TABLE, FLEET_TRAVERSE_FIELDS)
    blocks = arrow_schema(BLOCK_TABLE, FLEET_BLOCK_FIELDS)
    kinds = {'basic_method_sufficient': b}
    runs = pa.schema([('bag', s), ('vehicle_id', s), ('run_id', s), ('t_start_ns', i64),
                      ('t_end_ns', i64),
                      *((f'iso_{d}_{k}', kinds.get(k, f64))
                        for d in ('vertical', 'lateral') for k in _ISO_KEYS),
                      ('wz_interval_total', f64), ('wz_intervals', i64),
                      ('nmv_periods', i64), ('nmv_max', f64)])
    return windows, traverses, blocks, runs


def _atomic_bytes(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f'.{path.name}.tmp{os.getpid()}')
    tmp.write_bytes(data)
    os.replace(tmp, path)


def encode_tables(out: BagOutput) -> BagOutput:
    """``out`` with its four tables as zstd Parquet bytes and row counts (its row lists dropped).

    A bag not done, or already encoded, is returned as it is.
    """
    if out.status != 'done' or out.parquet:
        return out
    import pyarrow as pa
    import pyarrow.parquet as pq
    files, rows = {}, {}
    for name, schema in zip(TABLES, _schemas()):
        cols = getattr(out, name)
        table = pa.table({c: cols.get(c, []) for c in schema.names}, schema=schema)
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink, compression='zstd')
        files[name] = sink.getvalue().to_pybytes()
        rows[name] = table.num_rows
    return replace(out, windows={}, traverses={}, blocks={}, runs={}, rows=rows, parquet=files)


#: the most stamps kept per key (a bag touched again and again must not grow its state file)
MAX_STAMPS = 8


def _state_doc(out: BagOutput, earlier_stamps: Sequence[str] = ()) -> dict[str, Any]:
    keep = ('path', 'key', 'status', 'reason', 'identity', 'date', 'problems', 'messages',
            'wall_s', 'rows')
    state = {k: getattr(out, k) for k in keep}
    state['problems'] = list(out.problems)
    state['rows'] = out.rows or {t: 0 for t in TABLES}
    state['version'] = _plain_version()
    state['source'] = os.path.realpath(out.path)
    stamps = [s for s in earlier_stamps if s != out.stamp] + ([out.stamp] if out.stamp else [])
    state['stamps'] = stamps[-MAX_STAMPS:]
    return state


def _write_state(dataset: Path, key: str, state: dict[str, Any]) -> None:
    _atomic_bytes(dataset / '_state' / f'{key}.json',
                  (json.dumps(state, indent=1, sort_keys=True) + '\n').encode())


def write_output(dataset: Path, out: BagOutput, *, earlier_stamps: Sequence[str] = ()
                 ) -> dict[str, Any]:
    """The bag's Parquet files (if any), then its state file, each atomically; the state.

    ``earlier_stamps``: the stamps of the key's previous state, kept in the new one.
    """
    out = encode_tables(out)
    if out.status == 'done':
        ident = out.identity or {}
        part = Path(f'line={ident.get("line", "")}') / f'date={out.date}'
        for name in TABLES:
            _atomic_bytes(dataset / name / part / f'{out.key}.parquet', out.parquet[name])
    state = _state_doc(out, earlier_stamps)
    _write_state(dataset, out.key, state)
    return state


def add_stamp(dataset: Path, state: dict[str, Any], out: BagOutput) -> None:
    """Record ``out``'s stamp (a bag found by its hash) in its key's state file, atomically.

    The next run then knows that bag from its stamp alone. The state keeps its first
    ``source``; the bag's real path joins ``sources`` (:func:`replace_older` uses both).
    """
    st = state[out.key]
    stamps = [s for s in st.get('stamps', []) if s != out.stamp] + [out.stamp]
    st['stamps'] = stamps[-MAX_STAMPS:]
    src = os.path.realpath(out.path)
    if src != _source(st):
        st['sources'] = sorted(set(st.get('sources', [])) | {src})
    _write_state(dataset, out.key, st)


@dataclass
class FleetSummary:
    """What one ``trc fleet`` run did.

    Bags seen, done before, done now, skipped (with why), messages read, earlier versions
    replaced, and the wall time [s].
    """

    bags: int = 0
    done_before: int = 0
    done_now: int = 0
    skipped: list[tuple[str, str]] = field(default_factory=list)
    messages: int = 0
    replaced: int = 0          # earlier versions of rewritten bags removed
    wall_s: float = 0.0
    hashed: int = 0            # bags the workers hashed (the others were known by their stamp)
    recognised: int = 0        # of those, content already in the dataset (a renamed copy)


def _source(st: dict[str, Any]) -> str:
    """The real path of the bag a state file is about (older state files: from its path)."""
    return str(st.get('source') or os.path.realpath(str(st.get('path', ''))))


def _sources(st: dict[str, Any]) -> set[str]:
    """Every real path a state file's content was found at (its source, renamed copies)."""
    return {_source(st), *st.get('sources', [])}


def replace_older(dataset: Path, state: dict[str, dict[str, Any]], out: BagOutput) -> list[str]:
    """The re-processing rule: the latest content of a bag replaces the earlier ones.

    A bag (by its real path) rewritten with new content has a new key; once the new version is
    written (status done), the rows and state of every other key of the same bag are removed:
    Parquet files first, the state file last, so a crash leaves at worst a state whose rows are
    gone, which the next run removes. Returns the keys removed.
    """
    src = os.path.realpath(out.path)
    gone = []
    for key, st in list(state.items()):
        if key == out.key or src not in _sources(st):
            continue
        for f in dataset.glob(f'*/*/*/{key}.parquet'):
            f.unlink(missing_ok=True)
        (dataset / '_state' / f'{key}.json').unlink(missing_ok=True)
        del state[key]
        gone.append(key)
    return gone


def run_fleet(bags: list[Path], dataset: Path, *, mapping: list[dict[str, str]],
              default_line: str | None, params: dict[str, Any] | None = None,
              scheduler: str | None = None, workers: int | None = None,
              max_bags: int | None = None, rehash: bool = False, batch: int | None = None,
              worker_wait_s: float = WORKER_WAIT_S,
              progress: Callable[[int, int, str], None] | None = None) -> FleetSummary:
    """Process the bags not yet in ``dataset`` (by content hash and pipeline version).

    The driver stats the bags (:func:`bag_stamp`); the workers hash the ones whose stamp no
    state file records (all of them with ``rehash``) and replay those not in the dataset.
    ``max_bags`` bounds the bags sent to the workers, ``batch`` the bags per Dask task (by
    default tasks of small bags that shrink towards the end: :func:`batches`). One
    driver at a time (:func:`~trc_monitor.app.fleet.lock.dataset_lock`); a bag rewritten with
    new content replaces its earlier rows (:func:`replace_older`). On an existing
    ``scheduler`` a first worker is waited for at most ``worker_wait_s``
    (:func:`~trc_monitor.app.cluster.dask_results`).
    """
    for name, value in (('batch', batch), ('workers', workers)):
        if value is not None:
            count(name, value)
    worker_wait(worker_wait_s)
    try:
        (dataset / '_state').mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f'--out {str(dataset)!r}: cannot create: {err}') from err
    with dataset_lock(dataset):
        return _run_locked(bags, dataset, mapping=mapping, default_line=default_line,
                           params=params, scheduler=scheduler, workers=workers,
                           max_bags=max_bags, rehash=rehash, batch=batch,
                           worker_wait_s=worker_wait_s, progress=progress)


#: a Dask task holds bags of at most this many bytes of files together (its first bag: any size)
BATCH_BYTES = 16 << 20
#: a task of a round (one task per worker) holds at most ceil(bags left x this / workers) bags:
#: a round takes about this share of the bags left (more when few are left, by the rounding)
ROUND_SHARE = 0.5


def _stamp_bytes(stamp: str) -> int:
    """The bytes of a bag's files as its stamp lists them (0: no stamp)."""
    if not stamp:
        return 0
    return sum(max(size, 0) for _, size, _ in json.loads(stamp)[1])


def batches(jobs: Sequence[BagJob], batch: int | None = None, *, workers: int = 1
            ) -> list[tuple[BagJob, ...]]:
    """The jobs in order, ``batch`` per Dask task, or by default in tasks that shrink.

    By default the tasks come in rounds of ``workers`` (the cluster's worker threads), and each
    task of a round holds at most ``ceil(left * ROUND_SHARE / workers)`` of the ``left`` bags
    (:data:`ROUND_SHARE`), so a round takes about half of them: with 32 bags on 2 workers
    8, 8, 4, 4, 2, 2, 1, 1, 1, 1 (factoring, as in the loop schedulers of parallel runtimes).
    Large tasks first spread the scheduler's and the driver's work per task over many small
    bags; the tasks shrink to single bags at the end, so the workers finish close together.
    Consecutive bags share a task only while their files (by their stamps) stay within
    :data:`BATCH_BYTES`: a large bag (a train-day is gigabytes) has a task of its own.

    Raises
    ------
    InputError
        ``batch`` or ``workers`` not an integer >= 1.
    """
    if batch is not None:
        batch = count('batch', batch)
        return [tuple(jobs[i:i + batch]) for i in range(0, len(jobs), batch)]
    workers = count('workers', workers)
    tasks: list[tuple[BagJob, ...]] = []
    i = 0
    while i < len(jobs):
        most = max(1, math.ceil((len(jobs) - i) * ROUND_SHARE / workers))
        for _ in range(min(workers, len(jobs) - i)):
            group: list[BagJob] = []
            size = 0
            while i < len(jobs) and len(group) < most:
                n = _stamp_bytes(jobs[i].stamp)
                if group and size + n > BATCH_BYTES:
                    break
                group.append(jobs[i])
                size += n
                i += 1
            if group:
                tasks.append(tuple(group))
    return tasks


def _count_known(summary: FleetSummary, path: str, st: dict[str, Any]) -> None:
    if st.get('status') == 'done':
        summary.done_before += 1
    else:
        summary.skipped.append((path, str(st.get('reason', ''))))


def _run_locked(bags: list[Path], dataset: Path, *, mapping: list[dict[str, str]],
                default_line: str | None, params: dict[str, Any] | None,
                scheduler: str | None, workers: int | None, max_bags: int | None,
                rehash: bool, batch: int | None, worker_wait_s: float,
                progress: Callable[[int, int, str], None] | None) -> FleetSummary:
    t0 = time.perf_counter()
    for stale in dataset.rglob('.*.tmp*'):     # left by a crash mid-write (one driver only)
        stale.unlink(missing_ok=True)
    state: dict[str, dict[str, Any]] = {}
    for p in (dataset / '_state').glob('*.json'):
        try:
            state[p.stem] = json.loads(p.read_text(encoding='utf-8'))
        except (OSError, ValueError):
            continue                      # unreadable state: the bag is processed again
    tag = f'-{version_tag()}'
    by_stamp = {stamp: key for key, st in state.items() if key.endswith(tag)
                for stamp in st.get('stamps', [])}
    summary = FleetSummary(bags=len(bags))
    todo = []
    for b in bags:
        stamp = bag_stamp(b)
        key = None if rehash or not stamp else by_stamp.get(stamp)
        if key is not None:
            _count_known(summary, str(b), state[key])
        else:
            todo.append(BagJob(path=str(b), mapping=tuple(mapping), default_line=default_line,
                               params=dict(params or {}), stamp=stamp))
    if max_bags is not None:
        todo = todo[:max_bags]
    summary.hashed = len(todo)
    while todo:
        # the keys a worker may stop at; a key this run replaces (replace_older) after the
        # snapshot makes its bag come back here, and it goes round again (rarely more than once)
        known = frozenset(k for k in state if k.endswith(tag))
        jobs = {j.path: j for j in todo}
        tasks = partial(batches, todo, batch)     # by the cluster's worker threads
        todo = []
        for outs in dask_results(process_batch, tasks, scheduler=scheduler, workers=workers,
                                 shared={'known': known}, worker_wait_s=worker_wait_s):
            for out in outs:
                if not _collect(dataset, state, summary, out):
                    todo.append(replace(jobs[out.path], key=out.key))
                elif progress is not None:
                    progress(summary.done_before + summary.done_now + len(summary.skipped),
                             len(bags), Path(out.path).name[-24:])
    summary.wall_s = time.perf_counter() - t0
    return summary


def _collect(dataset: Path, state: dict[str, dict[str, Any]], summary: FleetSummary,
             out: BagOutput) -> bool:
    """One worker result into the dataset and the summary; False: the bag must be sent again.

    A key already in the dataset (the worker found it there, or the same content came twice in
    this run) is not written again: the bag's stamp joins the key's state file. A skipped bag's
    state is rewritten (its reason may have changed), keeping its stamps.
    """
    prev = state.get(out.key)
    if out.status == 'known' or (prev is not None and prev.get('status') == 'done'):
        if prev is None:         # known at the start, since replaced by a newer version
            return False
        summary.recognised += 1
        if out.stamp:
            add_stamp(dataset, state, out)
        _count_known(summary, out.path, prev)
        return True
    state[out.key] = write_output(dataset, out,
                                  earlier_stamps=() if prev is None else prev.get('stamps', []))
    if out.status == 'done':
        summary.replaced += len(replace_older(dataset, state, out))
        summary.done_now += 1
        summary.messages += sum(out.messages.values())
    else:
        summary.skipped.append((out.path, out.reason))
    return True
