"""What the command line shows while it works: a planning run's progress in one line, a sweep's status, the
note that the kernels are compiled first."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def compiling_note(cfg: Any) -> str:
    """``": compiling the kernels ..."`` where this machine's caches lack the kernels the config's robot runs
    (the general ones in numba's cache, the robot's own in underact's: a first run)."""
    import os

    from ..core import kernels, sized_kernels
    from ..core.discretization import DiscreteModel

    folder = Path(os.environ.get("NUMBA_CACHE_DIR") or Path(kernels.__file__).parent / "__pycache__")
    general = folder.is_dir() and any(folder.rglob("kernels.rollout-*.nbi"))
    kind, mode, _, free, known, inp, n = DiscreteModel(cfg.build_robot(), 1.0).model_arguments
    if general and sized_kernels.compiled(kind, mode, free, known, inp, n):
        return ""
    return ": compiling the kernels first (first run on this machine only, up to a minute)"


def sweep_status(description: str, p: Any, note: str) -> str:
    """The sweep bar's label: before its first point ends (while the base motion is planned), says so, with
    ``note`` (:func:`compiling_note`)."""
    return description if p.done > p.resumed else f"{description}: planning the motion{note}"


def progress_line(p: Any) -> str:
    """A :class:`PlanningProgress` in one short line: the stage and its runs, the time so far, an estimate
    of the stage's rest (before a run ended: of one minimum-norm iteration), the best norm, the budget."""
    left = p.stage_left
    parts = [f"{p.stage} {p.done}/{p.total}", clock(p.elapsed)]
    if left is not None:
        parts.append(f"~{clock(left)} left")
    elif p.iteration_time == p.iteration_time:  # known (not NaN)
        parts.append(f"~{clock(p.iteration_time)} per min-norm iteration")
    if p.best_norm == p.best_norm:  # not NaN
        parts.append(f"|u_hat| {p.best_norm:.4g}")
    if p.budget_left is not None:
        parts.append(f"budget {clock(p.budget_left)}")
    return " · ".join(parts)


def clock(seconds: float) -> str:
    """``0.4 s``, ``42 s``, ``3:07`` or ``2:05:00``."""
    if seconds < 10:
        return f"{seconds:.1f} s"
    if seconds < 60:
        return f"{seconds:.0f} s"
    minutes, secs = divmod(round(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"


class SweepBar:
    """A sweep's progress bar on ``console`` (rich), shown from the first progress report on (after the checks
    of the output and the journal), with the points failed, the resumed ones and the runner's notes; a context
    that stops it however the sweep ends.

    Parameters
    ----------
    description : str
        What runs (the sweep's name, executor and workers).
    total : int
        The points.
    note : str
        :func:`compiling_note` of the base config.
    console : rich.console.Console
        Where the bar is drawn (stderr).
    """

    def __init__(self, description: str, total: int, note: str, console: Any) -> None:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                   TextColumn("[red]{task.fields[failures]} failed[/]"), TimeElapsedColumn(), TextColumn("eta"),
                   TimeRemainingColumn())
        self.bar = Progress(*columns, console=console, transient=False)
        self.description, self.note = description, note
        self.task = self.bar.add_task(description, total=total, failures=0)

    def update(self, p: Any) -> None:
        """Show a progress report of the runner."""
        from rich.markup import escape

        bar = self.bar
        if not bar.live.is_started:
            bar.start()
        bar.update(self.task, description=sweep_status(self.description, p, self.note))
        if p.record is None and p.resumed:
            bar.console.print(f"resuming: {p.resumed} of {p.total} points were done; running the other "
                              f"{p.total - p.resumed}", highlight=False)
        if p.note:
            bar.console.print(f"note: {escape(p.note)}", highlight=False, soft_wrap=True)
        bar.update(self.task, completed=p.done, failures=p.failures)

    def __enter__(self) -> SweepBar:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.bar.live.is_started:
            self.bar.stop()
