"""The minimum-norm rest-to-rest feedforward by IPOPT (``planning.solver: ipopt``).

The same problem as :func:`underact_cli.core.planning.plan_feedforward`,

    min ||u||^2   subject to   f^[m](x_hat_0, u) = x_hat_m   (and the input limits),

posed by multiple shooting over the ``m`` feedforward intervals: the states at
the interval boundaries are variables too, tied by ``x_{b+1} = F(x_b, u_b)``
with ``F`` one interval of the CasADi model (:mod:`.casadi_model`), and IPOPT
solves it with exact first and second derivatives. It starts from the same
starts as the first attempts of the LM planner (zero and the seeded random
starts; the interval states from a rollout of each start). Each result is
checked with the compiled kernels: its terminal residual and stationarity are
those of the single-shooting map, as for the LM planner's attempts.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..core.errors import PlanningError, RolloutError
from ..core.limits import InputLimits
from ..core.models import Robot
from ..core.planning import (
    Attempt,
    FeedforwardPlan,
    MotionProblem,
    PlanningProgress,
    PlanningSettings,
    PlanningStages,
    first_starts,
    least_norm_plan,
    start_scale,
    stationarity,
)
from ..core.timing import Timing
from . import require_casadi
from .casadi_model import SymbolicModel

Array = NDArray[np.float64]


@dataclass(frozen=True)
class _Start:
    """One IPOPT solve: the problem and where it starts; picklable, for a process pool."""

    problem: MotionProblem
    u0: Array
    bound: tuple[float, ...] | None
    settings: PlanningSettings
    strategy: str


@functools.lru_cache(maxsize=8)
def _solver(robot: Robot, timing: Timing, settings: PlanningSettings) -> Any:
    """The multiple-shooting NLP's IPOPT solver; its parameters are ``[x_0, x_goal]``, its bounds given per
    solve. Built once per process and problem."""
    ca = require_casadi()
    model = SymbolicModel(robot, timing.T_S, timing.substeps)
    F = model.block(timing.samples_per_T)
    m, nx, n_u = timing.m, model.nx, model.n_u
    U, X, P = ca.MX.sym("U", n_u, m), ca.MX.sym("X", nx, m + 1), ca.MX.sym("P", 2 * nx)
    defects = [X[:, 0] - P[:nx]]
    defects += [X[:, b + 1] - F(X[:, b], U[:, b]) for b in range(m)]
    defects.append(X[:, m] - P[nx:])
    nlp = {"x": ca.vertcat(ca.vec(U), ca.vec(X)), "f": 0.5 * ca.sumsqr(U), "g": ca.vertcat(*defects), "p": P}
    ipopt = {"print_level": 0, "sb": "yes", "max_iter": settings.max_iterations, "tol": 1e-12,
             "constr_viol_tol": 0.1 * settings.tolerance}
    options = {"print_time": False, "expand": True, "show_eval_warnings": False, "ipopt": ipopt}
    return ca.nlpsol("plan", "ipopt", nlp, options)


def _solve(start: _Start) -> Attempt:
    """IPOPT from one start; the result measured by the problem's terminal constraint (the compiled
    single-shooting map)."""
    problem = start.problem
    t, robot = problem.timing, problem.robot
    try:
        X0 = problem.model.trajectory(problem.x_start, start.u0, t.samples_per_T)[:: t.samples_per_T]
    except RolloutError:
        X0 = np.linspace(problem.x_start, problem.x_goal, t.m + 1)
    solver = _solver(robot, t, start.settings)
    n_U = t.m * robot.n_u
    bound = np.tile(start.bound, t.m) if start.bound is not None else np.full(n_U, np.inf)
    lbx = np.concatenate([-bound, np.full(X0.size, -np.inf)])
    ubx = np.concatenate([bound, np.full(X0.size, np.inf)])
    sol = solver(x0=np.concatenate([start.u0.ravel(), X0.ravel()]), p=np.concatenate([problem.x_start, problem.x_goal]),
                 lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
    iterations = int(solver.stats()["iter_count"])
    u = np.array(sol["x"][:n_U]).reshape(t.m, robot.n_u)  # column-major vec(U): sample b, then input i
    end = problem.terminal(u) if np.all(np.isfinite(u)) else None
    if end is None or not np.all(np.isfinite(end.S)):
        return Attempt("ipopt", start.strategy, u, np.inf, iterations, False)
    active = np.flatnonzero(np.abs(u.ravel()) >= bound * (1 - 1e-9))
    rows = np.vstack([end.S, np.eye(n_U)[active]])
    return Attempt("ipopt", start.strategy, u, end.residual, iterations, end.residual < start.settings.tolerance,
                   stationarity(rows, u))


def plan_feedforward_ipopt(robot: Robot, timing: Timing, q_start: Array, q_goal: Array,
                           settings: PlanningSettings | None = None, parallel_map: Any = map,
                           limits: InputLimits | None = None,
                           progress: Callable[[PlanningProgress], None] | None = None) -> FeedforwardPlan:
    """Minimum-norm rest-to-rest feedforward ``u_hat`` by IPOPT on the multiple-shooting problem.

    Parameters
    ----------
    robot : PlanarArm or CartPole
        The controller's model.
    timing : Timing
        The motion's time grid.
    q_start, q_goal : ndarray, shape (n,)
        Start and goal positions [rad; m for a cart].
    settings : PlanningSettings, optional
        Seed, random starts, tolerance and ``max_iterations`` (IPOPT's iteration cap per start).
    parallel_map : callable
        ``map``-like; runs the starts.
    limits : InputLimits, optional
        Input limits (bounds on ``u``); torque limits are not taken.
    progress : callable, optional
        Called with a :class:`PlanningProgress` as the starts start and end (one stage, ``"ipopt starts"``).

    Returns
    -------
    FeedforwardPlan
        The least-norm solution among the converged first-order optimal ones.

    Raises
    ------
    PlanningError
        When no start reaches the terminal tolerance.
    """
    settings = settings or PlanningSettings()
    limits = limits or InputLimits()
    if limits.torque is not None:
        raise PlanningError("planning.solver ipopt does not take robot.torque_limit; use planning.solver lm")
    problem = MotionProblem.rest_to_rest(robot, timing, q_start, q_goal)
    n = robot.n
    rng = np.random.default_rng(settings.seed)
    sigma = settings.start_scale or start_scale(robot, timing, problem.x_start[:n], problem.x_goal[:n])
    bound = None if limits.input is None else tuple(np.broadcast_to(limits.input, (robot.n_u,)).astype(float))
    starts = [_Start(problem, u0 if bound is None else np.clip(u0, -np.array(bound), bound), bound, settings,
                     f"ipopt {strategy}") for u0, _, strategy in first_starts(problem.shape, sigma, settings, rng)]
    attempts = PlanningStages(parallel_map, progress, np.nan).run("ipopt starts", _solve, starts, parallel=True)
    if not any(a.converged for a in attempts):
        best = min(attempts, key=lambda a: a.residual)
        raise PlanningError(f"IPOPT reached no plan: best terminal residual {best.residual:.3e} > tolerance "
                            f"{settings.tolerance:.1e} after {len(attempts)} starts")
    return least_norm_plan(problem, attempts, limits)
