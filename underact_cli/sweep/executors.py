"""Where the points of a sweep run: local worker processes, or a Dask cluster.

Both plan the base motion once (its attempts spread over the workers), send
every worker the :class:`~.point.PointJob` once, and yield each point's
record as it completes (local workers take the points in small chunks, see
:func:`chunk_size`). An interrupt stops the workers at once.

A local worker that dies (killed by a signal, as the out-of-memory killer does) breaks its pool: the points
not completed run again on new workers, the point it was running once more; a point whose worker dies a
second time ends the sweep (:class:`~underact_cli.errors.WorkerDied`, naming the point and the signal).
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
from collections.abc import Callable, Iterator
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from ..config.sweep import Sweep
from ..errors import UnderactError, WorkerDied
from ..runtime.workers import ignoring_sigint, pool_map, worker_pool
from ..storage import PointRecord
from .point import BaseMotion, PointJob, plan_base, run_point

#: Seconds a sweep tries to reach a Dask scheduler before giving up (`--connect-timeout`).
CONNECT_TIMEOUT = 10.0

_JOB: PointJob | None = None
#: What each local worker runs: pairs (pid, point; -1 for none), shared with the main process.
_SLOTS: Any = None
_SLOT = -1


def _init_worker(job: PointJob, slots: Any) -> None:
    global _JOB, _SLOTS, _SLOT
    _JOB, _SLOTS = job, slots
    with slots.get_lock():
        _SLOT = next(k for k in range(0, len(slots), 2) if slots[k] == 0)
        slots[_SLOT], slots[_SLOT + 1] = os.getpid(), -1


def _run_in_worker(indices: list[int], base: BaseMotion | None) -> list[PointRecord]:
    assert _JOB is not None
    records = []
    for index in indices:
        _SLOTS[_SLOT + 1] = index
        records.append(run_point(_JOB, index, base))
    _SLOTS[_SLOT + 1] = -1
    return records


#: Most points a local worker takes at once.
MAX_CHUNK = 16


def chunk_size(points: int, workers: int) -> int:
    """Points per task of the local workers: one task per point costs its sending (the base motion with it)
    and its bookkeeping, about as much as a fast point's closed loops; chunks of up to :data:`MAX_CHUNK`
    points cost it once per chunk, and at least eight chunks per worker keep the workers evenly loaded.
    A killed sweep loses at most the chunks in flight (``--resume`` runs them again)."""
    return max(1, min(MAX_CHUNK, points // (8 * workers)))


def local(sweep: Sweep, job: PointJob, todo: list[int], workers: int,
          on_note: Callable[[str], None] | None = None) -> Iterator[PointRecord]:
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
    on_note : callable, optional
        Told, in one line, of a worker that died and of what runs again.

    Yields
    ------
    PointRecord
        Each point's record (of :func:`~.point.run_point`), in the order completed.

    Raises
    ------
    WorkerDied
        When the worker running a point dies a second time (see the module docstring).
    """
    if workers == 1:
        base = plan_base(sweep.base, sweep.configs, todo, map)
        for i in todo:
            yield run_point(job, i, base)
        return
    remaining, deaths = list(todo), _Deaths()
    planned: list[BaseMotion | None] = []
    while remaining:
        slots = multiprocessing.Array("q", 2 * workers)
        processes: dict[int, Any] = {}
        try:
            with worker_pool(workers, initializer=_init_worker, initargs=(job, slots)) as pool:
                for record in _pool_points(sweep, job, remaining, workers, pool, planned, processes):
                    remaining.remove(record.index)
                    yield record
        except BrokenProcessPool:
            note = deaths.record(slots, {pid: p.exitcode for pid, p in processes.items()}, bool(planned))
            if on_note is not None:
                on_note(f"{note}; the {len(remaining)} points left run on new workers")


def _pool_points(sweep: Sweep, job: PointJob, todo: list[int], workers: int, pool: Any,
                 planned: list[BaseMotion | None], processes: dict[int, Any]) -> Iterator[PointRecord]:
    """The points ``todo`` on ``pool``, the base motion planned first (once: kept in ``planned``); the pool's
    worker processes by pid into ``processes`` (their exit codes tell how a dead one died)."""
    from concurrent.futures import as_completed

    def workers_of_pool() -> None:
        processes.update(getattr(pool, "_processes", None) or {})  # private, as in workers._terminate

    if not planned:
        tasks = pool_map(pool)

        def mapped(fn: Callable[..., Any], items: Any) -> Iterator[Any]:
            results = tasks(fn, items)
            workers_of_pool()
            return results

        planned.append(plan_base(sweep.base, sweep.configs, todo, mapped))
    size = chunk_size(len(todo), workers)
    futures = [pool.submit(_run_in_worker, todo[i:i + size], planned[0]) for i in range(0, len(todo), size)]
    workers_of_pool()
    for fut in as_completed(futures):  # on an interrupt, worker_pool kills the workers
        yield from fut.result()


class _Deaths:
    """What the workers that died were running: a point (or the planning of the base motion) whose worker dies
    twice ends the sweep."""

    def __init__(self) -> None:
        self.struck: set[str] = set()

    def record(self, slots: Any, exit_codes: dict[int, int | None], planned: bool) -> str:
        """A death in the pool whose workers ran what ``slots`` holds and ended with ``exit_codes``: the
        one-line note of it.

        Raises
        ------
        WorkerDied
            Where what the dead worker ran had killed one before.
        """
        running = {slots[k]: slots[k + 1] for k in range(0, len(slots), 2) if slots[k] != 0}
        # the pool stops its other workers with SIGTERM: the dead one is the one ended otherwise, if any
        killed = {pid: code for pid, code in exit_codes.items() if code not in (None, 0, -signal.SIGTERM)}
        dead = killed or {pid: code for pid, code in exit_codes.items() if code == -signal.SIGTERM}
        points = sorted(point for pid, point in running.items() if pid in dead and point >= 0)
        how = _how(sorted({code for code in dead.values() if code is not None}))
        what = (f"point {' or '.join(map(str, points))}" if points
                else "the planning of the base motion" if not planned else "the points")
        culprits = {f"point {p}" for p in points} or {what}
        if culprits & self.struck:
            raise WorkerDied(f"{what}: its worker process {how}, a second time")
        self.struck |= culprits
        return f"a worker process {how} while running {what}"


def _how(codes: list[int]) -> str:
    """``was killed by SIGKILL`` (from negative exit codes), ``died`` where they are not known."""
    names = [signal.Signals(-c).name for c in codes if c < 0 and -c in signal.Signals._value2member_map_]
    return f"was killed by {' or '.join(names)}" if names else "died"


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
        # its worker processes inherit the ignored SIGINT: Ctrl-C is the main process's to handle; and they log
        # nothing below CRITICAL (a worker whose heartbeat finds the stopped scheduler gone logs an ERROR with
        # its traceback; what fails in a point reaches the sweep through its future)
        with ignoring_sigint():
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=None, silence_logs=logging.CRITICAL)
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
