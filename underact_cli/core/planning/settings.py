"""The planner's settings and the bound on the work of one planning iteration."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..timing import Timing

Array = NDArray[np.float64]

#: Most RK4 steps that one minimum-norm iteration of planning may take: it rolls the motion out
#: (m a m_S substeps steps) once per input (m n_u), so its time grows with the cube of m. The bound
#: admits m = 200 for the paper's arms (a = 2, m_S = 6, 4 substeps): an iteration of a few seconds, a plan
#: of up to an hour (docs/planning.md).
MAX_ITERATION_STEPS = 2_000_000


def iteration_steps(timing: Timing, n_u: int) -> int:
    """RK4 steps of one minimum-norm iteration: one rollout of ``timing.m`` samples per input."""
    return timing.m * n_u * timing.m * timing.samples_per_T * timing.substeps


@dataclass(frozen=True)
class PlanningSettings:
    """Settings of the feedforward solver.

    Attributes
    ----------
    tolerance : float
        Required terminal residual ``||f^[m](x_0, u) - x_goal||`` (rad, rad/s mixed).
    max_iterations : int
        Iterations per attempt (per continuation stage).
    random_starts : int
        Seeded random initial sequences tried after the zero start.
    seed : int
        Seed of the random starts.
    start_scale : float or None
        Standard deviation of the random starts, in input units; ``None``
        derives it from a bang-bang estimate of the active-joint motion.
    continuation_stages : int
        Stages of the goal and friction continuations.
    mu0 : float
        Initial damping ``mu`` of the LM steps, relative to the RMS row norm of ``S``.
    stall_window, stall_decrease : int, float
        An attempt stops as stalled (at a local minimum of the residual) when
        ``stall_window`` iterations lowered the residual by less than the
        fraction ``stall_decrease``.
    stationarity_tolerance : float
        First-order optimality (:func:`stationarity`) at which the minimum-norm
        iterations stop.
    search_rounds, round_starts, patience : int
        The search for a lower-norm local solution (:func:`_search`): at most
        ``search_rounds`` rounds of ``round_starts`` attempts, ending after
        ``patience`` rounds without a lower norm.
    wide_rounds, wide_iterations : int
        Where no first attempt converged, the wider search (:func:`_wide_search`): at most
        ``wide_rounds`` rounds of ``round_starts`` random starts at larger scales, each
        with ``wide_iterations`` iterations.
    time_budget : float
        Seconds after which no further round of the wider search or of the search is started
        (the first attempts always run).
    kkt_iterations : int
        Most minimum-norm (Newton-KKT) iterations per attempt.
    """

    tolerance: float = 1e-10
    max_iterations: int = 200
    random_starts: int = 6
    seed: int = 0
    start_scale: float | None = None
    continuation_stages: int = 6
    mu0: float = 0.1
    stall_window: int = 25
    stall_decrease: float = 1e-3
    stationarity_tolerance: float = 1e-10
    kkt_iterations: int = 50
    search_rounds: int = 4
    round_starts: int = 8
    patience: int = 2
    wide_rounds: int = 4
    wide_iterations: int = 1000
    time_budget: float = 300.0
