"""The local solver: Levenberg-Marquardt to the goal, then Newton-KKT iterations to a minimum-norm point.

Each iteration of :func:`feasibility` takes the Levenberg-Marquardt step of eq. (15) on the terminal
error ``e``,

    u <- u - S_mu^+ e,    S_mu^+ = S^T (S S^T + mu^2 I)^{-1},

accepting it when it lowers the terminal residual ``||e||`` and adapting ``mu``; once the goal is
reached, Newton's method on the solution set (:func:`kkt_point`) moves to a first-order optimal point of
least norm (``u`` in the row space of ``S``). :func:`continuation` runs one attempt: a sequence of
problems, each from the previous one's solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..pseudoinverse import regularized_solve
from .problem import Constrained, Constraints, Iterate, MotionProblem, stationarity
from .results import Attempt
from .settings import Damping, PlanningSettings
from .shooting import shooting_start

Array = NDArray[np.float64]

#: Minimum-norm Newton corrections that :func:`project` takes at most.
_PROJECTION_STEPS = 8
#: Relative step of the forward differences of the Lagrangian's gradient (about the root of the rounding unit).
_HESSIAN_STEP = 1e-8
#: Smallest curvature kept in the reduced Hessian, relative to its largest.
_MIN_CURVATURE = 1e-3
#: Longest KKT step, relative to ``||u||``.
_MAX_STEP = 0.5
#: Relative change of ``||u||`` below which it is rounding.
_ROUNDING = 1e-13
#: Step halvings of a KKT iteration before it gives up.
_STEP_HALVINGS = 20


def feasibility(problem: Constrained, it0: Iterate, settings: PlanningSettings) -> tuple[Iterate, int]:
    """Levenberg-Marquardt on the terminal error from ``it0``, steps ``-S_mu^+ e`` (eq. 15), at most
    :attr:`PlanningSettings.max_iterations`; the end and the iterations taken."""
    cur = it0
    damping = Damping(cur.S, settings.mu0)
    it = 0
    history = [cur.residual]
    while it < settings.max_iterations and cur.residual >= settings.tolerance and not damping.exhausted:
        if len(history) > settings.stall_window and \
                cur.residual > (1.0 - settings.stall_decrease) * history[-1 - settings.stall_window]:
            break  # stalled at a local minimum of the residual
        it += 1
        step = -regularized_solve(cur.S, cur.e, damping.mu).reshape(cur.u.shape)  # eq. (15)
        new = problem.terminal(cur.u + step)
        if new is not None and new.residual < cur.residual:
            cur = new
            damping.accepted()
        else:
            damping.rejected()
        history.append(cur.residual)
    return cur, it


def min_norm_solve(problem: MotionProblem, u0: Array, settings: PlanningSettings, kind: str,
                   strategy: str, segments: int = 1) -> Attempt:
    """Reach the goal from ``u0`` (:func:`feasibility`; with ``segments`` > 1 first by multiple shooting,
    :func:`~.shooting.shooting_start`), then a minimum-norm point of the solution set (:func:`kkt_point`); the
    attempt of that ``kind`` and ``strategy`` (:class:`Attempt`)."""
    shooting = 0
    if segments > 1:
        u0, shooting = shooting_start(problem, u0, settings, segments)
    cur = problem.terminal(u0)
    if cur is None:
        return Attempt(kind, strategy, u0, np.inf, shooting, False, np.nan)
    cur, iterations = feasibility(problem, cur, settings)
    iterations += shooting
    if cur.residual < settings.tolerance:
        cur, kkt_iterations = kkt_point(problem.terminal, cur, settings)
        iterations += kkt_iterations
    converged = cur.residual < settings.tolerance
    return Attempt(kind, strategy, cur.u, cur.residual, iterations, converged, stationarity(cur.S, cur.u))


def project(evaluate: Constraints, it: Iterate, tolerance: float) -> Iterate | None:
    """Back onto the solution set ``e(u) = 0`` (``f^[m](x_0, u) = x_goal``) by minimum-norm Newton corrections
    ``u <- u - S^+ e`` (quadratic near it); None if they do not get there."""
    for _ in range(_PROJECTION_STEPS):
        if it.residual < tolerance:
            return it
        step = np.linalg.lstsq(it.S, it.e, rcond=None)[0]
        new = evaluate(it.u - step.reshape(it.u.shape))
        if new is None or new.residual >= it.residual:
            return None
        it = new
    return it if it.residual < tolerance else None


def _reduced_hessian(evaluate: Constraints, it: Iterate, lam: Array, Z: Array) -> Array | None:
    """``Z^T (I + sum_i lambda_i d^2 e_i / du^2) Z``: the Hessian of the Lagrangian on the tangent space,
    by forward differences of its exact gradient ``u + S(u)^T lambda`` along the columns of ``Z`` (one
    rollout a column; the step balances truncation and rounding, so the Newton steps stay quadratic to
    about 1e-8)."""
    u = it.u.ravel()
    h = _HESSIAN_STEP * max(1.0, float(np.linalg.norm(u)))
    HZ = Z.copy()
    for j in range(Z.shape[1]):
        side = evaluate((u + h * Z[:, j]).reshape(it.u.shape))
        if side is None:
            return None
        HZ[:, j] += (side.S - it.S).T @ lam / h
    M = Z.T @ HZ
    return 0.5 * (M + M.T)


def kkt_point(evaluate: Constraints, cur: Iterate, settings: PlanningSettings) -> tuple[Iterate, int]:
    """From a feasible ``cur``, a KKT point of ``min 1/2 ||u||^2 s.t. e(u) = 0`` (``f^[m](x_0, u) = x_goal``,
    and the active bounds of a limited problem, :meth:`~.limited.LimitedProblem.polish`).

    Newton's method on the solution set (SQP with a second-order correction):
    the multipliers ``lambda`` solve ``u + S^T lambda = 0`` in least squares,
    the step ``d = -Z M^{-1} Z^T u`` lies in the null space ``Z`` of ``S``
    with ``M`` the reduced Hessian of the Lagrangian (its eigenvalues kept
    positive, so that ``d`` descends, and its length at most half of
    ``||u||``), and the trial ``u + alpha d`` is
    projected back onto the solution set (:func:`project`); where no step
    length of it helps, steepest descent on the solution set is tried. A trial is
    accepted when it lowers ``||u||`` (:func:`_better`); the iterations stop at a stationarity
    (:func:`stationarity`) of :attr:`PlanningSettings.stationarity_tolerance`.
    Every iterate stays feasible, so ``||u||`` is the merit function.
    """
    iterations = 0
    while iterations < settings.kkt_iterations and stationarity(cur.S, cur.u) > settings.stationarity_tolerance:
        iterations += 1
        u = cur.u.ravel()
        _, sv, Vt = np.linalg.svd(cur.S)
        rank = int(np.sum(sv > sv[0] * 1e-13))
        Z = Vt[rank:].T  # null space of S: the tangent space of the solution set
        lam = -np.linalg.lstsq(cur.S.T, u, rcond=None)[0]  # multipliers: u + S^T lambda = 0
        M = _reduced_hessian(evaluate, cur, lam, Z)
        if M is None:
            break
        w, V = np.linalg.eigh(M)  # negative curvature: the step follows it with the curvature's magnitude
        w = np.maximum(np.abs(w), _MIN_CURVATURE * max(1.0, float(np.max(np.abs(w)))))
        newton = -Z @ (V @ ((V.T @ (Z.T @ u)) / w))
        accepted = None
        for d in (newton, -Z @ (Z.T @ u)):  # the Newton step, else steepest descent on the solution set
            d = d * min(1.0, _MAX_STEP * float(np.linalg.norm(u)) / max(float(np.linalg.norm(d)), 1e-300))
            accepted = _line_search(evaluate, cur, d, settings.tolerance)
            if accepted is not None:
                break
        if accepted is None:
            break
        cur = accepted
    return cur, iterations


def _line_search(evaluate: Constraints, cur: Iterate, d: Array, tolerance: float) -> Iterate | None:
    """The first of ``u + d, u + d / 2, ...`` that, projected back onto the solution set, is
    :func:`_better`; None if none of :data:`_STEP_HALVINGS` is."""
    for alpha in 0.5 ** np.arange(_STEP_HALVINGS):
        trial = evaluate((cur.u.ravel() + alpha * d).reshape(cur.u.shape))
        if trial is not None:
            trial = project(evaluate, trial, tolerance)
        if trial is not None and _better(trial, cur):
            return trial
    return None


def _better(trial: Iterate, cur: Iterate) -> bool:
    """A lower ``||u||``; or, where the decrease is below rounding (near a KKT point), a lower
    stationarity at a norm that rounding cannot tell apart."""
    norm, cur_norm = float(np.linalg.norm(trial.u)), float(np.linalg.norm(cur.u))
    if norm < cur_norm * (1.0 - _ROUNDING):
        return True
    return norm <= cur_norm * (1.0 + _ROUNDING) and stationarity(trial.S, trial.u) < stationarity(cur.S, cur.u)


@dataclass
class AttemptSpec:
    """One independent solver run: a sequence of problems (one: a direct solve; more: a continuation), from
    ``u0``; picklable, for a process pool.

    Attributes
    ----------
    problems : list of MotionProblem
        The stages, the last the motion to plan.
    u0 : ndarray, shape (m, n_u)
        The start of the first stage.
    settings : PlanningSettings
        The solver's settings.
    kind, strategy : str
        The attempt's :attr:`Attempt.kind` and :attr:`Attempt.strategy`.
    segments : int
        Multiple-shooting segments of each stage's first iterations (1: single shooting alone).
    """

    problems: list[MotionProblem]
    u0: Array
    settings: PlanningSettings
    kind: str
    strategy: str
    segments: int = 1


def continuation(spec: AttemptSpec) -> Attempt:
    """Solve the stages of ``spec`` in turn, each started from the previous one's solution; stops at the first
    stage that does not converge, with the residual to the last stage's goal."""
    u, total = spec.u0, 0
    attempt = None
    for problem in spec.problems:
        attempt = min_norm_solve(problem, u, spec.settings, spec.kind, spec.strategy, spec.segments)
        total += attempt.iterations
        if not attempt.converged:  # the path of solutions is lost: later stages start from a non-solution
            break
        u = attempt.u
    assert attempt is not None
    if not attempt.converged and len(spec.problems) > 1:
        final = spec.problems[-1].terminal(attempt.u)
        attempt.residual = final.residual if final is not None else np.inf  # against the final goal
    attempt.iterations = total
    return attempt
