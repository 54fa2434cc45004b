"""Where the points of a sweep run: local worker processes, or a Dask cluster.

Both plan the base motion once (its attempts spread over the workers), send
every worker the :class:`~.point.PointJob` once, and yield each point's
record as it completes (local workers take the points in small chunks, see
:func:`chunk_size`). An interrupt stops the workers at once.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator

from ..errors import UnderactError
from ..storage import PointRecord
from ..workers import ignoring_sigint, pool_map, worker_pool
from .point import BaseMotion, PointJob, plan_base, run_point
from .spec import Sweep

#: Seconds a sweep tries to reach a Dask scheduler before giving up (`--connect-timeout`).
CONNECT_TIMEOUT = 10.0

_JOB: PointJob | None = None


def _init_worker(job: PointJob) -> None:
    global _JOB
    _JOB = job


def _run_in_worker(indices: list[int], base: BaseMotion | None) -> list[PointRecord]:
    assert _JOB is not None
    return [run_point(_JOB, index, base) for index in indices]


#: Most points a local worker takes at once.
MAX_CHUNK = 16


def chunk_size(points: int, workers: int) -> int:
    """Points per task of the local workers: one task per point costs its sending (the base motion with it)
    and its bookkeeping, about as much as a fast point's closed loops; chunks of up to :data:`MAX_CHUNK`
    points cost it once per chunk, and at least eight chunks per worker keep the workers evenly loaded.
    A killed sweep loses at most the chunks in flight (``--resume`` runs them again)."""
    return max(1, min(MAX_CHUNK, points // (8 * workers)))


def local(sweep: Sweep, job: PointJob, todo: list[int], workers: int) -> Iterator[PointRecord]:
    """Run the points ``todo`` on ``workers`` local processes (in this process for one).

    Parameters
    ----------
    sweep : Sweep
        The sweep.
    job : PointJob
        Its points.
    todo : list of int
        The points to run.
    workers : int
        Worker processes.

    Yields
    ------
    PointRecord
        Each point's record (of :func:`~.point.run_point`), in the order completed.
    """
    if workers == 1:
        base = plan_base(sweep.base, sweep.configs, todo, map)
        for i in todo:
            yield run_point(job, i, base)
        return
    from concurrent.futures import as_completed

    # the job (every point's config) goes to each worker once, not with every task
    with worker_pool(workers, initializer=_init_worker, initargs=(job,)) as pool:
        base = plan_base(sweep.base, sweep.configs, todo, pool_map(pool))
        size = chunk_size(len(todo), workers)
        futures = [pool.submit(_run_in_worker, todo[i:i + size], base) for i in range(0, len(todo), size)]
        for fut in as_completed(futures):  # on an interrupt, worker_pool kills the workers
            yield from fut.result()


def dask(sweep: Sweep, job: PointJob, todo: list[int], workers: int,
         scheduler: str | None, connect_timeout: float = CONNECT_TIMEOUT) -> Iterator[PointRecord]:
    """Run the points ``todo`` on a Dask cluster: the one at ``scheduler``, or a local one of ``workers``.

    Parameters
    ----------
    sweep, job, todo : Sweep, PointJob, list of int
        As for :func:`local`.
    workers : int
        Worker processes of a local cluster.
    scheduler : str or None
        Address of a running scheduler (``tcp://host:8786``); None starts a local cluster.
    connect_timeout : float
        Seconds to try to reach the scheduler.

    Yields
    ------
    PointRecord
        As :func:`local`.

    Raises
    ------
    UnderactError
        When dask.distributed is not installed or the scheduler cannot be reached.
    """
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise UnderactError("--executor dask: needs dask.distributed (pip install 'dask[distributed]')") from None
    cluster = None
    if scheduler is None:
        with ignoring_sigint():  # its worker processes inherit it: Ctrl-C is the main process's to handle
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=None, silence_logs=logging.ERROR)
    try:
        client = Client(cluster if cluster is not None else scheduler, timeout=connect_timeout)
    except OSError as exc:
        raise UnderactError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    try:
        base = plan_base(sweep.base, sweep.configs, todo,
                         lambda fn, items: client.gather(client.map(fn, list(items), pure=False)))
        shared = client.scatter(job, broadcast=True)
        futures = [client.submit(run_point, shared, i, base, pure=False) for i in todo]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        finally:
            client.cancel(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
