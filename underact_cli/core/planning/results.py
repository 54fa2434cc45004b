"""What planning returns: the plan, every attempt, the distinct local solutions, and the progress reports."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..limits import InputLimits

Array = NDArray[np.float64]

#: The kinds of attempt: the first attempts (from zero, from random starts, the goal continuation), the
#: continuation in the dry friction, the wider search, the search rounds, and IPOPT's starts.
ATTEMPT_KINDS = ("direct from zero", "random starts", "goal continuation", "dry-friction continuation",
                 "multiple shooting", "wide search", "search", "ipopt", "weighted objective")


@dataclass
class Attempt:
    """Outcome of one solver run.

    Attributes
    ----------
    kind : str
        The kind of attempt, one of :data:`ATTEMPT_KINDS` (what a failed plan's message groups by).
    strategy : str
        How it started, in words (its stage and start).
    u : ndarray, shape (m, n_u)
        Where it ended.
    residual : float
        Terminal residual there.
    iterations : int
        Iterations it took.
    converged : bool
        Whether it reached the terminal tolerance.
    stationarity : float
        :func:`~.problem.stationarity` where it ended (NaN if it never got a Jacobian).
    """

    kind: str
    strategy: str
    u: Array
    residual: float
    iterations: int
    converged: bool
    stationarity: float = np.nan

    @property
    def norm(self) -> float:
        return float(np.linalg.norm(self.u))


@dataclass(frozen=True)
class LocalSolution:
    """One distinct local solution of the minimum-norm problem, as the attempts found it.

    Attributes
    ----------
    u : ndarray, shape (m, n_u)
        The input sequence.
    norm : float
        ``||u||``.
    peak_input : float
        ``max |u|`` [input units].
    peak_torque : float
        Largest |active-joint torque| along the motion [N m; N for a cart]
        (the input itself in torque mode).
    attempts : int
        How many attempts ended at it.
    """

    u: Array
    norm: float
    peak_input: float
    peak_torque: float
    attempts: int


@dataclass
class FeedforwardPlan:
    """The planned motion.

    Attributes
    ----------
    u_hat : ndarray, shape (m, n_u)
        Feedforward input sequence.
    x_start, x_goal : ndarray, shape (2n,)
        Desired start and final states.
    residual : float
        Terminal residual ``||f^[m](x_start, u_hat) - x_goal||``.
    strategy : str
        How the kept solution was found.
    stationarity : float
        :func:`stationarity` of ``u_hat``: 0 at an exact minimum-norm (KKT) point.
    attempts : list of Attempt
        Every solver run, in order.
    solutions : list of LocalSolution
        The distinct local solutions the converged attempts found without the limits, least norm
        first (without limits ``u_hat`` is the first).
    limits : InputLimits
        The actuator limits ``u_hat`` respects (none by default).
    budget_reached : bool
        Whether the search stopped at :attr:`~.settings.PlanningSettings.time_budget` rather than on its counts:
        then a faster or idler machine may find another plan.
    objective : float
        The weighted objective ``J(u_hat)`` (:mod:`.weighted`; NaN for the paper's minimum-norm plan, whose
        objective is ``||u_hat||^2``).
    """

    u_hat: Array
    x_start: Array
    x_goal: Array
    residual: float
    strategy: str
    stationarity: float
    attempts: list[Attempt] = field(default_factory=list)
    solutions: list[LocalSolution] = field(default_factory=list)
    limits: InputLimits = field(default_factory=InputLimits)
    budget_reached: bool = False
    objective: float = float("nan")

    @property
    def iterations(self) -> int:
        return sum(a.iterations for a in self.attempts)


@dataclass(frozen=True)
class PlanningProgress:
    """Where planning is; :func:`plan_feedforward` passes one to its ``progress`` callback when a stage
    starts and after each of the stage's runs.

    Attributes
    ----------
    stage : str
        ``"first attempts"``, a wider search or search round, or the limited problem.
    done, total : int
        Runs of the stage finished, and in it.
    elapsed : float
        Seconds since planning started.
    stage_elapsed : float
        Seconds since the stage started.
    best_norm : float
        Least ``||u||`` of a converged attempt so far (NaN before one).
    iteration_time : float
        Estimated seconds of one minimum-norm iteration (one rollout of the motion per input, timed once).
    budget_left : float or None
        Seconds until no further round starts (:attr:`PlanningSettings.time_budget`; None during the first
        attempts, which always run).
    """

    stage: str
    done: int
    total: int
    elapsed: float
    stage_elapsed: float
    best_norm: float
    iteration_time: float
    budget_left: float | None

    @property
    def stage_left(self) -> float | None:
        """Estimated seconds to the end of the stage: its time per finished run times the runs left
        (None before one finished)."""
        return self.stage_elapsed / self.done * (self.total - self.done) if self.done else None
