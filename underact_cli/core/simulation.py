"""Closed-loop simulation of a controller on the plant (paper section VI)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .controllers import Controller
from .discretization import RolloutError
from .offline import MotionPlan
from .plant import Plant

Array = NDArray[np.float64]


@dataclass
class RunResult:
    """One closed-loop run.

    Attributes
    ----------
    controller : str
    t : (N + 1,) sample times [s].
    x : (N + 1, 2n) plant states; NaN after a divergence.
    y : (N + 1, 2n) measured states.
    u : (N, n_u) inputs applied (after saturation); NaN after a divergence.
    final_error : (n,) ``q(m T) - q_hat(m T)`` [rad, m]; NaN if diverged.
    diverged : bool
    diverged_at : int
        First sample at which the run diverged, -1 if it did not.
    reason : str
        Why it diverged ("" otherwise).
    statistics : dict of per-sample arrays (NO: iterations, residuals, compute time).
    wall_time : float
        Wall time of the whole run [s].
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


def _divergence(x: Array, x_hat: Array, n: int, bound: float) -> str:
    if not math.isfinite(float(x.sum())):  # a NaN or an infinity anywhere makes the sum non-finite
        return "non-finite state"
    err = float(np.abs(x[:n] - x_hat[:n]).max())
    return f"position error {np.degrees(err):.1f} deg beyond the bound" if err > bound else ""


def simulate(plan: MotionPlan, controller: Controller, plant: Plant, x0: Array,
             divergence_bound: float = np.pi) -> RunResult:
    """Run ``controller`` on ``plant`` from the plant state ``x0`` over the whole motion.

    Parameters
    ----------
    plan : MotionPlan
    controller : Controller
    plant : Plant
    x0 : (2n,) initial plant state (the ideal start plus the initial error).
    divergence_bound : float
        A run whose position error leaves ``|q - q_hat| <= bound`` [rad], or
        whose state becomes non-finite, stops and is reported as diverged.
    """
    t_start = time.perf_counter()
    N, nx = plan.timing.n_samples, len(x0)
    n = nx // 2
    X = np.full((N + 1, nx), np.nan)
    Y = np.full((N + 1, nx), np.nan)
    U = np.full((N, plan.u_samples.shape[1]), np.nan)
    X[0] = x0
    diverged_at, reason = -1, ""
    for k in range(N):
        Y[k] = plant.measure(k, X[k])
        try:
            U[k] = plant.saturate(np.asarray(controller.step(k, Y[k]), dtype=float))
            X[k + 1] = plant.step(X[k], U[k])
        except RolloutError as exc:
            reason = str(exc)
        reason = reason or _divergence(X[k + 1], plan.x_hat[k + 1], n, divergence_bound)
        if reason:
            diverged_at = k + 1
            X[k + 1] = np.nan
            break
    else:
        Y[N] = plant.measure(N, X[N])
    diverged = diverged_at >= 0
    final = np.full(n, np.nan) if diverged else X[N, :n] - plan.x_hat[N, :n]
    return RunResult(controller.name, plan.t, X, Y, U, final, diverged, diverged_at, reason,
                     controller.statistics(), time.perf_counter() - t_start)
