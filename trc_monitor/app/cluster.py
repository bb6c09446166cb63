"""The Dask client of ``trc study`` and ``trc fleet``: an existing scheduler, or a local cluster.

:func:`dask_results` maps a function over jobs and yields each result as it completes. With a
scheduler address it connects to that cluster and leaves it running. Without one it starts a
local cluster of ``workers`` single-threaded processes (default: the cores) and closes it at
the end, also when the caller stops early or an error is raised.

The local cluster (:func:`local_cluster`) starts its workers without the
``MALLOC_TRIM_THRESHOLD_`` that Dask's nanny sets by default (64 KiB): an explicit trim threshold
switches off glibc's dynamic mmap threshold, so every array above 128 KiB is mapped and unmapped
again, which made a replay take about 30 % more CPU (docs/fleet.md). The replay's memory is
bounded per chunk, so the trimming buys nothing here. Its workers also run without Dask's
statistical profiler (a stack sample every 10 ms for the dashboard): 3-8 ms of CPU per bag of
the fleet benchmark. Its periodic housekeeping is slowed down (:data:`LOCAL_SETTINGS`): the
event-loop tick of every server (20 ms by default, a watchdog for blocked loops), the system and
memory monitors and the scheduler's work stealing (the fleet's tasks are alike, and queued on
the scheduler until a worker is free). An idle 2-worker cluster then takes about 14 ms of CPU
per second instead of about 110, on the cores the workers replay on (docs/fleet.md). On a
cluster started by hand, set the same keys in its Dask configuration.
"""
from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

from trc_monitor.base.errors import InputError
from trc_monitor.base.limits import MAX_LOCAL_WORKERS

#: how long a run on an existing scheduler waits for its first worker by default [s]: workers
#: started after the scheduler (or by an autoscaler) have time to join; a cluster that never
#: gets one is an error, not a run that waits for ever
WORKER_WAIT_S = 600.0
#: the longest wait that may be asked for [s] (a day)
MAX_WORKER_WAIT_S = 86_400.0


def worker_wait(value: float) -> float:
    """``value`` as a wait for the first worker [s]: a number > 0 and at most a day."""
    try:
        v = float(value)
    except (TypeError, ValueError) as err:
        raise InputError(f'--worker-wait={value!r} must be a number') from err
    if not (math.isfinite(v) and 0.0 < v <= MAX_WORKER_WAIT_S):
        raise InputError(f'--worker-wait={value!r} must be > 0 and <= '
                         f'{MAX_WORKER_WAIT_S:g} s')
    return v


def local_workers(value: int | None, *, minimum: int = 1) -> int | None:
    """``--workers``: None (the cores), or an integer from ``minimum`` to
    :data:`~trc_monitor.base.limits.MAX_LOCAL_WORKERS` (local processes; a larger cluster is
    a ``--scheduler``)."""
    if value is not None and not (not isinstance(value, bool) and isinstance(value, int)
                                  and minimum <= value <= MAX_LOCAL_WORKERS):
        raise InputError(f'--workers {value!r} must be >= {minimum} and <= {MAX_LOCAL_WORKERS} '
                         '(local processes; a larger cluster is a --scheduler)')
    return value


def connect(address: str, *, timeout_s: float = 10.0) -> Any:
    """A ``dask.distributed.Client`` of the scheduler at ``address``."""
    from dask.distributed import Client
    try:
        return Client(address, timeout=f'{timeout_s:g}s')
    except (OSError, TimeoutError, ValueError) as err:
        raise InputError(f'--scheduler {address!r}: cannot connect within {timeout_s:g} s '
                         f'({err})') from err


#: the Dask configuration of :func:`local_cluster` (its scheduler, nannies and workers)
LOCAL_SETTINGS: dict[str, Any] = {
    'distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_': None,
    'distributed.worker.profile.enabled': False,
    'distributed.admin.tick.interval': '1s',                  # Dask: 20 ms
    'distributed.admin.system-monitor.interval': '10s',       # Dask: 500 ms (dashboard only)
    'distributed.worker.memory.monitor-interval': '500ms',    # Dask: 100 ms
    'distributed.scheduler.work-stealing': False,             # Dask: on
}


def local_cluster(workers: int) -> Any:
    """A local Dask cluster of ``workers`` single-threaded processes, malloc left to glibc.

    Configured by :data:`LOCAL_SETTINGS` (the nanny hands the workers this config): no
    statistical profiler, no work stealing, housekeeping slowed down.
    """
    local_workers(workers)
    import dask
    from dask.distributed import LocalCluster
    with dask.config.set(LOCAL_SETTINGS):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                            dashboard_address=':0', silence_logs=logging.CRITICAL)


#: a ``shared`` value of at most this many items goes with every task instead of being
#: scattered first (a round trip to every worker before the first task, 5-12 ms of wall)
SHARED_INLINE_ITEMS = 64


def _inline(value: Any) -> bool:
    try:
        return len(value) <= SHARED_INLINE_ITEMS
    except TypeError:
        return False


def dask_results(func: Callable[..., Any],
                 jobs: Sequence[Any] | Callable[..., Sequence[Any]], *, scheduler: str | None,
                 workers: int | None, shared: Mapping[str, Any] | None = None,
                 worker_wait_s: float = WORKER_WAIT_S) -> Iterator[Any]:
    """``func(job, **shared)`` for every job, in completion order; a job's error is raised here.

    On an existing ``scheduler`` the run waits for a first worker to join, at most
    ``worker_wait_s`` (:data:`WORKER_WAIT_S` by default, :func:`worker_wait`), before anything
    is sent to the cluster (a shared value, a task): a cluster without workers is an
    :class:`InputError` naming the scheduler and the wait. Workers lost later (all of them
    gone in the middle of a run) are the cluster's failure: its tasks wait for new ones.

    ``jobs`` may be a function that makes them from the cluster's size: it is called as
    ``jobs(workers=N)``, N the worker threads of the cluster once a worker has joined it. An
    adaptive cluster is planned at its size then.

    Each value of ``shared`` is sent to every worker once (scattered, broadcast), not once per
    job: for a large read-only argument such as the keys already in a dataset. A small one (a
    container of at most :data:`SHARED_INLINE_ITEMS` items, such as the keys of a new dataset)
    goes with each task instead.
    """
    from dask.distributed import Client, as_completed
    wait_s = worker_wait(worker_wait_s)
    cluster = None
    if scheduler:
        client = connect(scheduler)
    else:
        cluster = local_cluster(workers or os.cpu_count() or 1)
        client = Client(cluster)
    try:
        # a local cluster has its workers when it is made: no wait there
        _first_worker(client, scheduler, wait_s)
        kwargs = {k: v if _inline(v) else client.scatter([v], broadcast=True)[0]
                  for k, v in (shared or {}).items()}
        if callable(jobs):
            jobs = jobs(workers=max(1, sum(client.nthreads().values())))
        for fut in as_completed(client.map(func, list(jobs), pure=False, **kwargs)):
            yield fut.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _first_worker(client: Any, address: str | None, wait_s: float) -> None:
    """Wait until the scheduler at ``address`` (None: the local cluster's) has a worker, at
    most ``wait_s``."""
    try:
        client.wait_for_workers(1, timeout=wait_s)
    except TimeoutError as err:
        if address is None:
            raise InputError(f'the local Dask cluster has no worker after {wait_s:g} s '
                             '(--worker-wait)') from err
        raise InputError(f'--scheduler {address!r}: no worker joined within {wait_s:g} s '
                         f'(--worker-wait); start one with: dask worker {address}') from err
