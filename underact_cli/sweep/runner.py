"""Running a sweep: every missing point, journaled as it completes, checkpointed into one HDF5 file.

Every point is validated before any runs (:func:`~.spec.load_sweep`); then
the points run on local processes or a Dask cluster (:mod:`.executors`). Each
completed point is journaled at once (:class:`~.journal.Journal`), and the
HDF5 file is rewritten atomically and synced from the records every few seconds and at
the end, so a crash or Ctrl-C loses no completed point; ``--resume`` runs only
the points the journal (or the file) lacks. The journal is removed once every
point is in the HDF5 file. A sweep that stops early says what it kept: how many
points, where, and that ``--resume`` continues them, or that nothing was written.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..config.sweep import Sweep, sweep_to_yaml
from ..errors import Interrupted, OutputError, ResultFileError, UnderactError
from ..storage import PointRecord, SweepHeader, read_sweep, save_sweep
from . import executors
from .journal import Journal
from .point import PointJob


@dataclass
class SweepProgress:
    """What the caller learns after every completed point.

    Attributes
    ----------
    done, total, failures : int
        Points done, in all, and failed.
    record : PointRecord or None
        The point just completed (None for the report before the first).
    resumed : int
        Points that were done before this run.
    note : str or None
        Something to tell in one line (a worker that died and what runs again).
    """

    done: int
    total: int
    failures: int
    record: PointRecord | None = None
    resumed: int = 0
    note: str | None = None


def header(sweep: Sweep) -> SweepHeader:
    """What the sweep file records of ``sweep`` besides the points' results."""
    return SweepHeader(sweep.config.name, sweep_to_yaml(sweep), sweep.base, str(sweep.path),
                       sweep.success_bound, sweep.sha256, sweep.config.keys, sweep.points,
                       list(sweep.config.controllers))


def _points_done(head: SweepHeader, output: Path, journal: Journal, resume: bool,
                 overwrite: bool) -> dict[int, PointRecord]:
    """Open the journal; the points already done (none unless ``resume``), all in the journal."""
    if output.exists() and not (resume or overwrite):
        raise UnderactError(f"{output}: exists; pass --resume to continue its sweep, or --overwrite to run it again")
    # --resume without a journal (the sweep finished, or its journal was removed): from the file itself
    from_file = _recorded(output, head) if resume and not journal.dir.exists() and output.exists() else {}
    records = journal.open(resume)
    for record in from_file.values():
        journal.add(record)
    return records | from_file


def run_sweep(sweep: Sweep, output: Path, workers: int, executor: str = "local", scheduler: str | None = None,
              resume: bool = False, keep_signals: bool = False, checkpoint_seconds: float = 5.0,
              on_progress: Callable[[SweepProgress], None] | None = None,
              overwrite: bool = False, connect_timeout: float = executors.CONNECT_TIMEOUT) -> dict[int, PointRecord]:
    """Run every missing point of ``sweep`` and write ``output``.

    With ``resume``, the points already done are taken from the journal ``OUTPUT.parts/`` of an
    unfinished run or, when there is none, from ``output`` itself (it must hold this sweep). An
    existing ``output`` is replaced only with ``overwrite``: a sweep's results are not lost to a rerun.

    Parameters
    ----------
    sweep : Sweep
        From :func:`~.spec.load_sweep`.
    output : Path
        The sweep's HDF5 file.
    workers : int
        Worker processes.
    executor : {"local", "dask"}
        Where the points run.
    scheduler : str or None
        A Dask scheduler's address (``executor="dask"``); None starts a local cluster.
    resume : bool
        Run only the points not done yet.
    keep_signals : bool
        Store every run's states and inputs.
    checkpoint_seconds : float
        Seconds between two rewrites of ``output``.
    on_progress : callable, optional
        Called with a :class:`SweepProgress` before the first point and after each.
    overwrite : bool
        Replace an existing ``output``.
    connect_timeout : float
        Seconds to try to reach ``scheduler`` before giving up.

    Returns
    -------
    dict of int to PointRecord
        Every point's record, by index.
    """
    head = header(sweep)
    journal = Journal(output, sweep.fingerprint)
    records = _points_done(head, output, journal, resume, overwrite)
    total = len(sweep.points)
    todo = [i for i in range(total) if i not in records]
    job = PointJob(sweep.configs, sweep.success_bound, keep_signals)
    failures = sum(not r.ok for r in records.values())
    resumed = len(records)
    if on_progress:
        on_progress(SweepProgress(len(records), total, failures, resumed=resumed))

    def note(text: str) -> None:
        if on_progress:
            on_progress(SweepProgress(len(records), total, failures, resumed=resumed, note=text))

    stream = (executors.dask(sweep, job, todo, workers, scheduler, connect_timeout) if executor == "dask"
              else executors.local(sweep, job, todo, workers, note))
    last = time.monotonic()
    try:
        for record in stream:
            journal.add(record)
            records[record.index] = record
            failures += not record.ok
            if on_progress:
                on_progress(SweepProgress(len(records), total, failures, record, resumed))
            if time.monotonic() - last > checkpoint_seconds:
                save_sweep(output, head, records)
                last = time.monotonic()
        save_sweep(output, head, records)
    except BaseException as exc:  # Ctrl-C, a full disk, a dead worker, a scheduler that cannot be reached
        kept = _keep(output, head, records, journal)
        if isinstance(exc, KeyboardInterrupt):
            raise Interrupted(f"interrupted; {kept}") from None
        if isinstance(exc, UnderactError):
            raise _with(exc, kept) from None
        raise
    journal.remove()
    return records


def _with(exc: UnderactError, kept: str) -> UnderactError:
    """``exc`` with what was kept after its message (its class, exit code and all)."""
    exc.args = (f"{exc}; {kept}",)
    return exc


def _keep(output: Path, head: SweepHeader, records: dict[int, PointRecord], journal: Journal) -> str:
    """Keep what a sweep that stops early has done: its points into ``output`` (else the journal keeps them),
    or nothing where none is done; what was kept, to tell the user."""
    if not records:
        journal.remove()  # nothing ran: leave nothing behind
        return "nothing was written" + (f"; {output} is as it was" if output.exists() else "")
    try:
        save_sweep(output, head, records)
    except OutputError:
        journaled = len(list(journal.dir.glob("point_*.pkl")))
        if journaled:
            return f"the {journaled} completed points are kept in {journal.dir}: continue with --resume"
        return "nothing was written" + (f"; {output} is as it was" if output.exists() else "")
    return f"the {len(records)} completed points are in {output}: continue with --resume"


def _recorded(output: Path, head: SweepHeader) -> dict[int, PointRecord]:
    """The completed points of the sweep file ``output``, which must hold this very sweep."""
    try:
        data = read_sweep(output)
    except ResultFileError as exc:
        raise ResultFileError(f"{exc}; cannot resume from it") from None
    if data.sha256 != head.sha256:
        raise ResultFileError(f"{output}: holds a different sweep or base config; cannot resume from it")
    return data.records
