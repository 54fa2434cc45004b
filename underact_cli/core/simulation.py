"""Closed-loop simulation of a controller on the plant (paper section VI)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .controllers import Controller
from .errors import RolloutError
from .lab import PlantRun
from .motion_plan import MotionPlan
from .plant import Plant

Array = NDArray[np.float64]


@dataclass
class RunResult:
    """One closed-loop run of ``N = a m m_S`` samples.

    Attributes
    ----------
    controller : str
        The controller's name.
    t : ndarray, shape (N + 1,)
        Sample times [s].
    x : ndarray, shape (N + 1, 2n)
        Plant states; NaN after a divergence.
    y : ndarray, shape (N + 1, 2n)
        Measured states.
    u : ndarray, shape (N, n_u)
        Inputs applied (after saturation); NaN after a divergence.
    final_error : ndarray, shape (n,)
        ``q(m T) - q_hat(m T)`` [rad, m]; NaN if diverged.
    diverged : bool
        Whether the run diverged.
    diverged_at : int
        First sample at which the run diverged, -1 if it did not.
    reason : str
        Why it diverged ("" otherwise).
    statistics : dict of str to ndarray, shape (N,)
        Per-sample statistics of the controller (NO: iterations, residuals,
        compute time, horizon), see :func:`solver_statistics`.
    wall_time : float
        Wall time of the whole run [s].
    clipped : int
        Samples whose input the controller clipped to the plan's actuator limits.
    """

    controller: str
    t: Array
    x: Array
    y: Array
    u: Array
    final_error: Array
    diverged: bool
    diverged_at: int
    reason: str
    statistics: dict[str, Array] = field(default_factory=dict)
    wall_time: float = 0.0
    clipped: int = 0


def _divergence(x: Array, x_hat: Array, bound: Array, is_angle: NDArray[np.bool_]) -> str:
    """Why the state ``x`` has diverged from ``x_hat`` ("" where it has not): a non-finite value, or the position
    error of the coordinate furthest beyond its bound (rad; m for a cart), given in deg (m)."""
    if not math.isfinite(float(x.sum())):  # a NaN or an infinity anywhere makes the sum non-finite
        return "non-finite state"
    n = len(bound)
    excess = np.abs(x[:n] - x_hat[:n]) / bound
    worst = int(np.argmax(excess))
    if excess[worst] <= 1.0:
        return ""
    err = abs(float(x[worst] - x_hat[worst]))
    return (f"position error {np.degrees(err):.1f} deg beyond the bound" if is_angle[worst] else
            f"position error {err:.3g} m beyond the bound")


def simulate(plan: MotionPlan, controller: Controller, plant: Plant, x0: Array,
             divergence_bound: float | Array = np.pi) -> RunResult:
    """Run ``controller`` on ``plant`` from the plant state ``x0`` over the whole motion.

    Parameters
    ----------
    plan : MotionPlan
        The motion the controller tracks.
    controller : Controller
        A fresh controller for this run.
    plant : Plant
        The simulated real system.
    x0 : ndarray, shape (2n,)
        Initial plant state (the ideal start plus the initial error).
    divergence_bound : float or ndarray, shape (n,)
        A run whose position error leaves ``|q_i - q_hat_i| <= bound_i`` [rad;
        m for a cart], one bound for every joint or one per joint, or whose
        state becomes non-finite, stops and is reported as diverged.

    Returns
    -------
    RunResult
    """
    t_start = time.perf_counter()
    N, nx = plan.timing.n_samples, len(x0)
    n = nx // 2
    bound = np.broadcast_to(np.asarray(divergence_bound, dtype=float), (n,))
    is_angle = plant.model.robot.coordinate_is_angle
    X = np.full((N + 1, nx), np.nan)
    Y = np.full((N + 1, nx), np.nan)
    U = np.full((N, plan.u_samples.shape[1]), np.nan)
    X[0] = x0
    run = PlantRun(plant, x0, N)
    diverged_at, reason = -1, ""
    for k in range(N):
        Y[k] = run.measure(k)
        try:
            U[k] = plant.saturate(np.asarray(controller.step(k, Y[k]), dtype=float))
            X[k + 1] = run.advance(k, U[k])
        except RolloutError as exc:
            reason = str(exc)
        reason = reason or _divergence(X[k + 1], plan.x_hat[k + 1], bound, is_angle)
        if reason:
            diverged_at = k + 1
            X[k + 1] = np.nan
            break
    else:
        Y[N] = run.measure(N)
    diverged = diverged_at >= 0
    final = np.full(n, np.nan) if diverged else X[N, :n] - plan.x_hat[N, :n]
    return RunResult(controller.name, plan.t, X, Y, U, final, diverged, diverged_at, reason,
                     controller.statistics(), time.perf_counter() - t_start, controller.clipped)


def reached(final_error: Array, bound: float) -> bool:
    """Whether a run ended within ``bound`` on every coordinate, ``|e_i| < bound`` (False without a final error:
    a diverged run's is NaN).

    Parameters
    ----------
    final_error : ndarray, shape (n,)
        The final errors, in the unit of ``bound``.
    bound : float
        The success bound.

    Returns
    -------
    bool
    """
    return bool(np.all(np.abs(final_error) < bound))


@dataclass(frozen=True)
class SolverSummary:
    """An online controller's per-sample statistics summarised over the samples it ran (medians, maxima and
    margin NaN where no sample ran).

    Attributes
    ----------
    iterations_median : float
    iterations_max : int
        Iterations per sample.
    compute_median_ms, compute_max_ms : float
        Computation time per sample [ms].
    T_S_ms : float
        The controller sample time [ms].
    real_time_margin : float
        ``T_S`` over the longest sample.
    deadline_misses : int
        Samples whose computation took longer than ``T_S``.
    residual_after_median : float
        Median terminal residual after a sample's iterations.
    fallbacks : int
        Samples whose iterations started from a fallback because the regular start's rollout failed
        (0 for a controller that does not record ``fallbacks``).
    """

    iterations_median: float
    iterations_max: int
    compute_median_ms: float
    compute_max_ms: float
    T_S_ms: float
    real_time_margin: float
    deadline_misses: int
    residual_after_median: float
    fallbacks: int


def solver_statistics(statistics: dict[str, Array], T_S: float) -> SolverSummary:
    """Summary of an online controller's per-sample statistics over the samples it ran.

    Parameters
    ----------
    statistics : dict of str to ndarray, shape (N,)
        :attr:`RunResult.statistics` of a controller that records
        ``compute_time`` [s], ``iterations`` and ``residual_after``.
    T_S : float
        Controller sample time [s].

    Returns
    -------
    SolverSummary
    """
    done = np.isfinite(statistics["compute_time"])
    ct, it = statistics["compute_time"][done], statistics["iterations"][done]
    fallbacks = int(np.sum(statistics["fallbacks"][done] > 0)) if "fallbacks" in statistics else 0
    if not np.any(done):  # the run diverged before its first sample
        return SolverSummary(np.nan, 0, np.nan, np.nan, T_S * 1e3, np.nan, 0, np.nan, fallbacks)
    return SolverSummary(float(np.median(it)), int(np.max(it)), float(np.median(ct) * 1e3), float(np.max(ct) * 1e3),
                         T_S * 1e3, float(T_S / np.max(ct)), int(np.sum(ct > T_S)),
                         float(np.median(statistics["residual_after"][done])), fallbacks)
