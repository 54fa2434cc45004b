"""Offline feedforward planning (paper section IV; its ref. [5]).

The feedforward ``u_hat`` (m values, zero-order hold at ``T``) is the
minimum-norm rest-to-rest input sequence

    min ||u||^2   subject to   f^[m](x_hat_0, u) = x_hat_m,

with ``x_hat_0 = [q_start, 0]`` and ``x_hat_m = [q_goal, 0]``. Each iteration
takes the Levenberg-Marquardt step of eq. (15) on the terminal error ``e``,

    u <- u - S_mu^+ e,    S_mu^+ = S^T (S S^T + mu^2 I)^{-1},

accepting it when it lowers the terminal residual ``||e||`` and adapting
``mu``; once the goal is reached, minimum-norm steps
``v = S_mu^+ (S u - e)`` with a vanishing ``mu`` move along the solution set
to a point of least norm (``u`` in the row space of ``S``).

The problem is non-convex and has several local minimum-norm solutions, and
plain iterations from a cold start can fail (the 3-link 90 deg turn does).
:func:`plan_feedforward` therefore tries, in order: the direct problem from
zero and from seeded random starts, continuation in the goal (stepping the goal
from the start to its value and reusing each solution), and continuation in the
dry friction (stepping it from 0 to its value). It keeps the converged solution
of smallest norm and reports how it was found.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .discretization import DiscreteModel
from .errors import PlanningError, RolloutError
from .models import Robot
from .pseudoinverse import regularized_solve
from .timing import Timing

Array = NDArray[np.float64]


#: Factors by which the planner's LM damping ``mu`` falls after an accepted step and rises after a
#: rejected one.
_DAMPING_DOWN = np.sqrt(5.0)
_DAMPING_UP = np.sqrt(8.0)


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


@dataclass
class Attempt:
    """Outcome of one solver run."""

    strategy: str
    u: Array
    residual: float
    iterations: int
    converged: bool

    @property
    def norm(self) -> float:
        return float(np.linalg.norm(self.u))


@dataclass
class FeedforwardPlan:
    """The planned motion.

    Attributes
    ----------
    u_hat : (m, n_u) feedforward input sequence.
    x_start, x_goal : (2n,) desired start and final states.
    residual : float
        Terminal residual ``||f^[m](x_start, u_hat) - x_goal||``.
    strategy : str
        How the kept solution was found.
    stationarity : float
        ``||(I - S^+ S) u_hat|| / ||u_hat||``: 0 at an exact minimum-norm point
        (``u_hat`` in the row space of ``S``), the part of ``u_hat`` the
        solver could still remove along the solution set otherwise.
    attempts : list of Attempt
        Every solver run, in order.
    """

    u_hat: Array
    x_start: Array
    x_goal: Array
    residual: float
    strategy: str
    stationarity: float
    attempts: list[Attempt] = field(default_factory=list)

    @property
    def iterations(self) -> int:
        return sum(a.iterations for a in self.attempts)


@dataclass
class _Iterate:
    """An input sequence with its terminal error and Jacobian."""

    u: Array
    e: Array
    S: Array

    @property
    def residual(self) -> float:
        return float(np.linalg.norm(self.e))


def _evaluate(model: DiscreteModel, block_len: int, x0: Array, goal: Array, u: Array) -> _Iterate | None:
    try:
        xm, _, S = model.rollout(x0, u, block_len)
    except RolloutError:
        return None
    if not np.all(np.isfinite(xm)):
        return None
    return _Iterate(u, xm - goal, S)


def _row_scale(S: Array) -> float:
    """RMS row norm of ``S``: the unit of the planner's damping ``mu``."""
    return float(np.sqrt(np.mean(np.sum(S**2, axis=1)))) or 1.0


def _feasibility(model: DiscreteModel, block_len: int, x0: Array, goal: Array, it0: _Iterate,
                 settings: PlanningSettings, max_iterations: int) -> tuple[_Iterate, int]:
    """Levenberg-Marquardt on the terminal error, steps ``-S_mu^+ e`` (eq. 15)."""
    cur = it0
    scale = _row_scale(cur.S)
    mu = settings.mu0 * scale
    it = 0
    history = [cur.residual]
    while it < max_iterations and cur.residual >= settings.tolerance and mu < 1e6 * scale:
        if len(history) > settings.stall_window and \
                cur.residual > (1.0 - settings.stall_decrease) * history[-1 - settings.stall_window]:
            break  # stalled at a local minimum of the residual
        it += 1
        step = -regularized_solve(cur.S, cur.e, mu).reshape(cur.u.shape)  # eq. (15)
        new = _evaluate(model, block_len, x0, goal, cur.u + step)
        if new is not None and new.residual < cur.residual:
            cur = new
            mu = max(mu / _DAMPING_DOWN, 1e-7 * scale)
        else:
            mu *= _DAMPING_UP
        history.append(cur.residual)
    return cur, it


def _min_norm_solve(model: DiscreteModel, block_len: int, x0: Array, goal: Array, u0: Array,
                    settings: PlanningSettings, strategy: str) -> Attempt:
    """Reach the goal from ``u0``, then move along the solution set to a minimum-norm point.

    The second phase takes the minimum-norm Gauss-Newton step
    ``v = S_mu^+ (S u - e)`` with a vanishing ``mu`` (the point of least norm on
    the linearised solution set) and returns to the solution set by a few LM
    steps; it stops when the norm no longer decreases.
    """
    cur = _evaluate(model, block_len, x0, goal, u0)
    if cur is None:
        return Attempt(strategy, u0, np.inf, 0, False)
    cur, iterations = _feasibility(model, block_len, x0, goal, cur, settings, settings.max_iterations)
    while cur.residual < settings.tolerance and iterations < 3 * settings.max_iterations:
        v = regularized_solve(cur.S, cur.S @ cur.u.ravel() - cur.e, 1e-7 * _row_scale(cur.S)).reshape(cur.u.shape)
        direction = v - cur.u
        if np.linalg.norm(direction) <= 1e-9 * (1.0 + np.linalg.norm(cur.u)):
            break
        accepted = None
        for alpha in 0.5 ** np.arange(8):
            trial = _evaluate(model, block_len, x0, goal, cur.u + alpha * direction)
            if trial is None:
                continue
            trial, it = _feasibility(model, block_len, x0, goal, trial, settings, 10)
            iterations += it + 1
            if trial.residual < settings.tolerance and np.linalg.norm(trial.u) < np.linalg.norm(cur.u):
                accepted = trial
                break
        if accepted is None:
            break
        cur = accepted
    return Attempt(strategy, cur.u, cur.residual, iterations, cur.residual < settings.tolerance)


def _start_scale(robot: Robot, timing: Timing, q_start: Array, q_goal: Array) -> float:
    """Input scale of a bang-bang rest-to-rest motion of the active joints."""
    dq = np.max(np.abs(q_goal - q_start)[robot.active]) if robot.n_u else 1.0
    accel = 4.0 * max(dq, 1e-3) / timing.duration**2
    if robot.input_mode == "acceleration":
        return accel
    M = robot.mass_matrix(q_start)
    return accel * float(np.max(np.diag(M)[robot.active]))


@dataclass
class _AttemptSpec:
    """One independent solver run: a sequence of (model, goal) stages from ``u0``; picklable."""

    models: list[DiscreteModel]
    goals: list[Array]
    block_len: int
    x0: Array
    u0: Array
    settings: PlanningSettings
    strategy: str


def _continuation(spec: _AttemptSpec) -> Attempt:
    """Solve a sequence of problems, each started from the previous solution (one stage: a direct solve);
    stops at the first stage that does not converge, with the residual to the last stage's goal."""
    u, total = spec.u0, 0
    attempt = None
    for model, goal in zip(spec.models, spec.goals):
        attempt = _min_norm_solve(model, spec.block_len, spec.x0, goal, u, spec.settings, spec.strategy)
        total += attempt.iterations
        if not attempt.converged:  # the path of solutions is lost: later stages start from a non-solution
            break
        u = attempt.u
    assert attempt is not None
    if not attempt.converged and len(spec.goals) > 1:
        final = _evaluate(spec.models[-1], spec.block_len, spec.x0, spec.goals[-1], attempt.u)
        attempt.residual = final.residual if final is not None else np.inf  # against the final goal
    attempt.iterations = total
    return attempt


def plan_feedforward(robot: Robot, timing: Timing, q_start: Array, q_goal: Array,
                     settings: PlanningSettings | None = None,
                     parallel_map: Callable[..., Any] = map) -> FeedforwardPlan:
    """Minimum-norm rest-to-rest feedforward ``u_hat`` (m values).

    Parameters
    ----------
    robot : PlanarArm or CartPole
    timing : Timing
    q_start, q_goal : (n,) start and goal positions [rad, m].
    settings : PlanningSettings
    parallel_map : ``map``-like callable
        Runs the independent attempts (zero start, random starts, goal
        continuation), e.g. a process pool's ``map``; the result does not
        depend on it.

    Returns
    -------
    FeedforwardPlan

    Raises
    ------
    PlanningError
        When no strategy reaches the terminal tolerance; the message gives the
        best residual.
    """
    settings = settings or PlanningSettings()
    n = robot.n
    x0 = np.concatenate([np.asarray(q_start, float), np.zeros(n)])
    xg = np.concatenate([np.asarray(q_goal, float), np.zeros(n)])
    model = DiscreteModel(robot, timing.T_S, timing.substeps)
    block_len = timing.samples_per_T
    shape = (timing.m, robot.n_u)
    rng = np.random.default_rng(settings.seed)
    sigma = settings.start_scale or _start_scale(robot, timing, x0[:n], xg[:n])

    def direct(u0: Array, strategy: str) -> _AttemptSpec:
        return _AttemptSpec([model], [xg], block_len, x0, u0, settings, strategy)

    stages = np.linspace(0.0, 1.0, settings.continuation_stages + 1)[1:]
    goals = [x0 + s * (xg - x0) for s in stages]
    specs = [direct(np.zeros(shape), "direct from zero")]
    specs += [direct(sigma * rng.standard_normal(shape), f"direct from random start {i}")
              for i in range(settings.random_starts)]
    specs.append(_AttemptSpec([model] * len(goals), goals, block_len, x0, np.zeros(shape), settings,
                              f"goal continuation in {len(goals)} stages"))
    attempts = list(parallel_map(_continuation, specs))
    if not any(a.converged for a in attempts):
        # first the goal without dry friction, then the friction up to its value
        frictionless = DiscreteModel(robot.with_dry_friction_scaled(0.0), timing.T_S, timing.substeps)
        models = [frictionless] * len(stages)
        models += [DiscreteModel(robot.with_dry_friction_scaled(s), timing.T_S, timing.substeps) for s in stages]
        attempts.append(_continuation(_AttemptSpec(models, goals + [xg] * len(stages), block_len, x0,
                                                   np.zeros(shape), settings,
                                                   f"goal then dry-friction continuation in {2 * len(stages)} stages")))
    converged = [a for a in attempts if a.converged]
    if not converged:
        best = min(attempts, key=lambda a: a.residual)
        raise PlanningError(
            f"planning did not reach the goal: best terminal residual {best.residual:.3e} > tolerance "
            f"{settings.tolerance:.1e} after {len(attempts)} attempts ({best.strategy})")
    best = min(converged, key=lambda a: a.norm)
    _, _, S = model.rollout(x0, best.u, block_len)
    u = best.u.ravel()
    stationarity = float(np.linalg.norm(u - np.linalg.pinv(S) @ (S @ u)) / max(np.linalg.norm(u), 1e-300))
    return FeedforwardPlan(best.u, x0, xg, best.residual, best.strategy, stationarity, attempts)
