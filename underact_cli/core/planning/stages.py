"""The stages of a planner's search, each a list of independent runs, and their progress reports."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from .results import Attempt, PlanningProgress


class PlanningStages:
    """Runs a planner's stages, each a list of independent runs, and reports them to ``progress``.

    Parameters
    ----------
    parallel_map : callable
        ``map``-like, for the stages run in parallel.
    progress : callable or None
        Called with a :class:`PlanningProgress` at each stage's start and after each run.
    iteration_time : float
        The :attr:`PlanningProgress.iteration_time` to report (NaN where unknown).
    """

    def __init__(self, parallel_map: Callable[..., Any], progress: Callable[[PlanningProgress], None] | None,
                 iteration_time: float) -> None:
        self._map, self._progress, self._iteration_time = parallel_map, progress, iteration_time
        self._start = time.monotonic()
        self._deadline: float | None = None
        self._best_norm = np.nan
        self.budget_reached = False  # a stage was left out because the time budget had run out

    def start_budget(self, seconds: float | None) -> None:
        """No further round starts ``seconds`` from now (None: no time budget)."""
        self._deadline = None if seconds is None else time.monotonic() + seconds

    def over_budget(self) -> bool:
        """Whether the time budget (:meth:`start_budget`) has run out; a caller that is told so leaves its next
        round out (:attr:`budget_reached`)."""
        if self._deadline is not None and time.monotonic() > self._deadline:
            self.budget_reached = True
        return self.budget_reached

    def run(self, stage: str, fn: Callable[[Any], Any], items: list[Any], parallel: bool = False) -> list[Any]:
        """``fn`` over ``items`` (over ``parallel_map`` if ``parallel``), reporting each result.

        Parameters
        ----------
        stage : str
            Its name in the reports.
        fn : callable
            One run; an :class:`Attempt` result updates the best norm.
        items : list
            The runs' arguments.
        parallel : bool
            Over ``parallel_map`` (else in this process).

        Returns
        -------
        list
            The results, in order.
        """
        t0 = time.monotonic()
        results: list[Any] = []
        self._report(stage, 0, len(items), t0)
        for result in (self._map if parallel else map)(fn, items):
            results.append(result)
            if isinstance(result, Attempt) and result.converged and not result.norm >= self._best_norm:
                self._best_norm = result.norm
            self._report(stage, len(results), len(items), t0)
        return results

    def _report(self, stage: str, done: int, total: int, stage_start: float) -> None:
        if self._progress is None:
            return
        now = time.monotonic()
        left = None if self._deadline is None else max(self._deadline - now, 0.0)
        self._progress(PlanningProgress(stage, done, total, now - self._start, now - stage_start, self._best_norm,
                                        self._iteration_time, left))
