"""Recovery: a new motion planned online when the arm leaves the controller's reach (a push, a slip).

A run's controller tracks its plan and holds the goal after it. :class:`Recovering` watches the state it is
given (the estimate where an estimator runs) from the end of the motion on. Where the state leaves a box about
the reference (the goal while holding, the recovery motion's ``x_hat`` while tracking one), it first asks
whether the holder catches the arm by itself: a copy of the holder run in closed loop on the model from the
state, within the input limits, for :attr:`RecoverySettings.horizon` samples, must end in the goal's box. Where
it does not (the state has left the holder's region of attraction, as the model sees it), or while a recovery
motion is being tracked, it plans a motion from the state predicted one sample ahead, ``x~_{k+1} = f(y_k,
u_k)`` (as NO predicts, section V-B), to the goal in the nearest whole turn of each angle, rest to rest, and from
``k + 1`` on a fresh controller of the same kind tracks that motion and holds the goal after it.

The planning is the paper's feasibility problem (:func:`~.planning.local.feasibility`: Levenberg-Marquardt on
``f^[m](x~, u) = x_goal``, eq. 15) under a zero-order hold at the run's ``T``, for each duration of
:attr:`RecoverySettings.durations` in turn (shortest first) from zero and then from seeded random starts, ending
on counts; the first within the input limits is kept. Where none is, the controller goes on and tries again
:attr:`RecoverySettings.retry` samples later. Its cost per sample (LM steps and seconds) is in the run's
statistics.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .controllers import Controller, within_half_turn
from .discretization import DiscreteModel
from .errors import RolloutError
from .motion_plan import MotionPlan
from .planning.local import feasibility
from .planning.problem import MotionProblem
from .planning.results import FeedforwardPlan
from .planning.settings import PlanningSettings
from .timing import Timing

Array = NDArray[np.float64]


@dataclass(frozen=True)
class RecoverySettings:
    """When and how a run re-plans.

    Attributes
    ----------
    angle : ndarray, shape (n,)
        Half-widths of the box about the reference on the joints' positions [rad; m for a cart].
    velocity : ndarray, shape (n,)
        Half-widths on the joints' velocities [rad/s; m/s].
    durations : tuple of float
        The recovery motions' lengths tried, in order [s] (each rounded to whole periods ``T``).
    starts : int
        Attempts per duration: from zero, then from random inputs.
    spread : float
        Standard deviation of the random starts [input units].
    iterations : int
        LM steps per attempt at most.
    retry : int
        Samples after a failed re-plan before the next is tried.
    failures : int
        Failed re-plans after which a run tries no more (what a run may spend on an arm out of reach).
    horizon : int
        Samples over which the holder's own recovery is predicted before a re-plan is made.
    check : int
        Samples between two such predictions while the holder is predicted to catch the arm.
    seed : int
        Seed of the random starts (the same at every re-plan).
    """

    angle: Array
    velocity: Array
    durations: tuple[float, ...] = (0.5, 1.0, 1.5)
    starts: int = 4
    spread: float = 2.0
    iterations: int = 200
    retry: int = 50
    failures: int = 5
    horizon: int = 500
    check: int = 10
    seed: int = 0


class Recovering(Controller):
    """A run's controller that re-plans from the state to the goal where the state leaves the reference's box
    (module docstring).

    Parameters
    ----------
    inner : Controller
        The run's controller (``no``, ``no+lqr``, ...) on the run's plan.
    track : callable
        ``track(plan)``: a fresh controller of the same kind on a recovery plan.
    model : DiscreteModel
        The controllers' model at ``T_S``.
    settings : RecoverySettings
    mu_EL : float
        The gains' Tikhonov parameter of the recovery plans.
    G : float or ndarray
        The gains' error dynamics.
    """

    def __init__(self, inner: Controller, track: Callable[[MotionPlan], Controller], model: DiscreteModel,
                 settings: RecoverySettings, mu_EL: float, G: float | Array = 0.0) -> None:
        super().__init__(inner.plan)
        self.inner, self.name, self.track, self.model, self.settings = inner, inner.name, track, model, settings
        self.mu_EL, self.G = mu_EL, G
        self.active, self.since = inner, 0  # the controller giving the inputs and the sample its plan starts at
        self.x_goal = inner.plan.x_hat[-1].copy()
        self._angles = np.flatnonzero(model.robot.coordinate_is_angle)
        self._next_try = inner.plan.motion_samples
        N = len(inner.plan.u_samples)
        self.failed = 0  # re-plans that found no motion
        self._stats = {"recovery_steps": np.zeros(N, dtype=np.int64), "recovery_time": np.zeros(N)}

    @property
    def clipped(self) -> int:  # type: ignore[override]
        return self._clipped + self.active.clipped

    @clipped.setter
    def clipped(self, value: int) -> None:
        self._clipped = value

    def warm_up(self) -> None:
        self.inner.warm_up()

    def statistics(self) -> dict[str, Array]:
        """The run's first controller's statistics, with the LM steps (``recovery_steps``) and seconds
        (``recovery_time``) that re-planning took per sample."""
        return {**self.inner.statistics(), **self._stats}

    def step(self, k: int, y: Array) -> Array:
        u = np.asarray(self.active.step(k - self.since, y), dtype=float)
        if k >= self._next_try and k + 1 < len(self.plan.u_samples) and self._outside(self._reference(k), y):
            t0 = time.perf_counter()
            if self._holding(k) and self._caught(k, y, u):
                self._next_try = k + self.settings.check
            else:
                self._replan(k, y, u)
            self._stats["recovery_time"][k] += time.perf_counter() - t0
        return u

    def _reference(self, k: int) -> Array:
        """The active plan's reference state at ``k`` (its goal after its end)."""
        x_hat = self.active.plan.x_hat
        return x_hat[min(k - self.since, len(x_hat) - 1)]

    def _holding(self, k: int) -> bool:
        """Whether the active controller holds the goal at ``k`` (its motion over)."""
        return k - self.since >= self.active.plan.motion_samples

    def _caught(self, k: int, y: Array, u: Array) -> bool:
        """Whether the holder, left alone, brings the arm back into the goal's box within
        :attr:`RecoverySettings.horizon` samples, as the model predicts from ``y`` under ``u`` (a copy of the
        holder run in closed loop on the model, its inputs within the limits)."""
        plan = self.active.plan
        ahead = copy.deepcopy(self.active, {id(plan): plan, id(self.model): self.model})
        j = k - self.since + 1
        try:
            x = self.model.step(y, u)
            for i in range(j, min(j + self.settings.horizon, len(plan.u_samples))):
                x = self.model.step(x, plan.limits.saturate(ahead.step(i, x)))
        except RolloutError:
            return False
        return not self._outside(self.x_goal, x)

    def _outside(self, reference: Array, y: Array) -> bool:
        """Whether ``y`` lies outside the box about ``reference`` (angles in their nearest turn)."""
        e = within_half_turn(y - reference, self._angles)
        n = len(e) // 2
        return bool(np.any(np.abs(e[:n]) > self.settings.angle) or np.any(np.abs(e[n:]) > self.settings.velocity))

    def _replan(self, k: int, y: Array, u: Array) -> None:
        try:
            x_start = self.model.step(y, u)
        except RolloutError:
            x_start = None
        plan, steps = (None, 0) if x_start is None else self._plan(x_start, len(self.plan.u_samples) - k - 1)
        self._stats["recovery_steps"][k] = steps
        if plan is None:
            self.failed += 1
            out_of_tries = self.failed >= self.settings.failures
            self._next_try = len(self.plan.u_samples) if out_of_tries else k + self.settings.retry
        else:
            self._clipped += self.active.clipped  # the samples the replaced controller clipped
            self.active, self.since, self._next_try = self.track(plan), k + 1, k + 1

    def _plan(self, x_start: Array, samples: int) -> tuple[MotionPlan | None, int]:
        """A recovery plan from ``x_start`` over the run's remaining ``samples`` (the motion, then the goal
        held), or None; and the LM steps spent."""
        s, run = self.settings, self.plan.timing
        goal = self.x_goal.copy()
        turns = np.round((x_start[self._angles] - goal[self._angles]) / (2 * np.pi))
        goal[self._angles] += 2 * np.pi * turns
        period = run.a * run.m_S  # samples per T
        limits = self.plan.feedforward.limits
        lower, upper = limits.bounds(self.model.n_u)
        settings = PlanningSettings(max_iterations=s.iterations, stall_decrease=0.0)
        rng = np.random.default_rng(s.seed)
        steps = 0
        for duration in s.durations:
            m = max(1, round(duration / run.T))
            if m * period > samples:
                break
            timing = Timing(run.T, m, run.a, run.m_S, run.substeps, "zero")
            problem = MotionProblem(self.model.robot, timing, x_start, goal)
            for i in range(s.starts):
                u0 = np.zeros(problem.shape) if i == 0 else rng.normal(0.0, s.spread, problem.shape)
                it = problem.terminal(np.clip(u0, lower, upper))
                if it is None or not np.all(np.isfinite(it.S)):
                    continue
                try:
                    it, taken = feasibility(problem, it, settings)
                except np.linalg.LinAlgError:  # the sensitivities of a state far out of the model's range
                    steps += settings.max_iterations
                    continue
                steps += taken
                if it.residual < settings.tolerance and np.all(it.u >= lower) and np.all(it.u <= upper):
                    feedforward = FeedforwardPlan(it.u, x_start, goal, it.residual, f"recovery from start {i + 1}",
                                                  np.nan, limits=limits)
                    hold = -(-(samples - m * period) // period)  # whole periods T to the run's end
                    return MotionPlan.from_feedforward(self.model.robot, timing, feedforward, self.mu_EL, self.G,
                                                       hold), steps
        return None, steps


__all__ = ["Recovering", "RecoverySettings"]
