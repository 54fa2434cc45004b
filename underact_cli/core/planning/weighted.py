"""A smooth, cost-shaped feedforward: the first-order hold and the weighted objective.

From the search's plan (the paper's zero-order hold at ``T``, :func:`~.search.plan_feedforward`), the motion
is solved once more with the input's hold of :attr:`~.timing.Timing.input_hold` and, where weights are set,
the running cost

    J(u_hat) = sum_i (u_i' R u_i + du_i' R_d du_i + qdot_i' Q qdot_i) T_S,      du_i = (u_{i+1} - u_i) / T_S,

over the controller samples ``i`` (``u_i`` the samples' inputs, :meth:`~.timing.Timing.hold`; ``qdot_i`` the
joint velocities of the state after sample i; the rate also over the step from the start's and into the
goal's equilibrium input where they are equilibria, so that the torque does not jump at the handover),
subject to the terminal constraint ``f^[m](x_start, u_hat) = x_goal`` and the input bounds. Without weights
the objective is the paper's ``||u_hat||^2``.

``J`` is a sum of squares ``||r(u_hat)||^2``, ``r`` linear in the inputs and, through the motion, in the
velocities, so the solver is a Gauss-Newton SQP that stays on the solution set: each step solves the QP

    min_d 1/2 d' H d + g' d   s.t.   S d = 0,   bounds,      H = 2 J_r' J_r,  g = 2 J_r' r,

on the free inputs (the bounds by an active set), and the trial is taken back onto ``e(u) = 0`` by
minimum-norm Newton corrections and accepted where it lowers ``J``. Its fixed points are the KKT points of the
problem; :func:`weighted_stationarity` measures the distance from one. Where the hold's least-squares fit of the
search's samples is too far from them for Levenberg-Marquardt to reach the goal (a fine first-order hold of a
coarse zero-order one on an unstable swing-up), a homotopy does: the samples ``hold(u_hat) + (1 - s) r``, ``r`` what
the fit leaves of the search's samples, reach the goal at ``s = 0`` and are followed to ``s = 1`` in stages.
The sensitivities ``dx_i / du_hat`` of every sample come from the exact step Jacobians,
``P_{i+1} = A_i P_i + B_i (L_i kron I)``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from .. import kernels
from ..discretization import equilibrium_input
from ..errors import PlanningError
from ..limits import InputLimits
from ..models import Robot
from ..timing import Timing
from .local import feasibility
from .problem import Iterate, MotionProblem
from .results import Attempt, FeedforwardPlan
from .settings import PlanningSettings

Array = NDArray[np.float64]

#: Newton corrections back onto the solution set per trial.
_PROJECTION_STEPS = 8
#: Step halvings of one SQP iteration before it gives up.
_STEP_HALVINGS = 30
#: Relative decrease of the objective below which it is rounding.
_ROUNDING = 1e-14
#: Regularisation of the QP's Hessian, relative to its mean diagonal.
_REGULARIZATION = 1e-12
#: Stationarity below which Newton's steps (the Lagrangian's reduced Hessian) are tried before Gauss-Newton's,
#: and the most free directions on the solution set for which they are (each costs one evaluation a direction).
_NEWTON_FROM, _NEWTON_DIRECTIONS = 1e-3, 64
#: Relative step of the forward differences of the Lagrangian's gradient.
_HESSIAN_STEP = 1e-7
#: Smallest curvature kept in the reduced Hessian, relative to its largest.
_MIN_CURVATURE = 1e-8


#: The settings of :class:`PlanningSettings` that weigh the objective.
WEIGHT_SETTINGS = ("weight_input", "weight_rate", "weight_velocity")


@dataclass(frozen=True)
class Weights:
    """The running cost's weights (the config's ``planning.weight_*``); all zero: the paper's minimum norm.

    Attributes
    ----------
    input : float
        ``R`` [1 / (input unit^2 s)].
    rate : float
        ``R_d`` [s / input unit^2].
    velocity : float
        ``Q`` [s / rad^2] on every joint's velocity.
    """

    input: float = 0.0
    rate: float = 0.0
    velocity: float = 0.0

    @classmethod
    def of(cls, settings: PlanningSettings) -> Weights:
        return cls(settings.weight_input or 0.0, settings.weight_rate or 0.0, settings.weight_velocity or 0.0)

    @property
    def any(self) -> bool:
        return max(self.input, self.rate, self.velocity) > 0.0


@dataclass
class Evaluation:
    """The problem at an input sequence: the objective's residual ``r`` and its Jacobian, the terminal error and
    its Jacobian (as an :class:`~.problem.Iterate`)."""

    it: Iterate
    r: Array
    J: Array

    @property
    def cost(self) -> float:
        return float(self.r @ self.r)

    @property
    def gradient(self) -> Array:
        return 2.0 * self.J.T @ self.r


def _rest_input(robot: Robot, q: Array) -> Array | None:
    """The input that holds ``q`` at rest, None where none does."""
    try:
        return equilibrium_input(robot, q)
    except ValueError:
        return None


class WeightedProblem:
    """The motion of a :class:`~.problem.MotionProblem` under its timing's hold, with the objective above.

    Parameters
    ----------
    problem : MotionProblem
        The motion (its timing's ``input_hold`` is the hold).
    weights : Weights
        The running cost; all zero for ``||u_hat||^2``.
    limits : InputLimits
        The actuator limits (input limits only).

    Raises
    ------
    PlanningError
        Under a first-order hold to a goal that is no equilibrium, or with a torque limit of an acceleration input.
    """

    def __init__(self, problem: MotionProblem, weights: Weights, limits: InputLimits) -> None:
        if limits.torque is not None:
            raise PlanningError("the weighted objective and the first-order hold keep input limits, not the torque "
                                "limits of an acceleration input")
        self.problem, self.weights, self.limits = problem, weights, limits
        robot, timing, n = problem.robot, problem.timing, problem.robot.n
        self.u_before = _rest_input(robot, problem.x_start[:n])
        self.u_after = _rest_input(robot, problem.x_goal[:n])
        if timing.input_hold == "first" and self.u_after is None:
            raise PlanningError("a first-order hold runs to the goal's equilibrium input, and the goal is no "
                                "equilibrium (gravity turns a passive joint there)")
        self.L, self.end = timing.hold_weights()
        self.n_u = robot.n_u
        # each sample's (at most two) values and their weights, for the compiled sensitivities
        order = np.argsort(-(self.L > 0).astype(np.int64), axis=1, kind="stable")[:, :2]
        self._columns = np.ascontiguousarray(order, dtype=np.int64)
        self._column_weights = np.ascontiguousarray(np.take_along_axis(self.L, order, axis=1))
        self._linear = self._linear_part()

    @property
    def shape(self) -> tuple[int, int]:
        return self.problem.shape

    def samples(self, v: Array) -> Array:
        """The controller samples' inputs, (a m m_S, n_u)."""
        return self.problem.timing.hold(v, self.u_after)

    def fitted(self, samples: Array) -> Array:
        """The values whose samples under this hold are nearest (least squares) to ``samples`` (a m m_S, n_u):
        the start from the search's plan."""
        rest = self.end[:, None] * (self.u_after if self.u_after is not None else 0.0)
        return np.linalg.lstsq(self.L, np.asarray(samples, float) - rest, rcond=None)[0]

    def _linear_part(self) -> tuple[Array, Array]:
        """``r_lin = C v + c``: the input and rate rows of the residual (or ``v`` itself without weights)."""
        w, T_S, n_u = self.weights, self.problem.timing.T_S, self.n_u
        size = self.L.shape[1] * n_u
        if not w.any:
            return np.eye(size), np.zeros(size)
        E = np.kron(self.L, np.eye(n_u))  # samples (N n_u) by values (m n_u)
        c_end = np.kron(self.end, self.u_after if self.u_after is not None else np.zeros(n_u))
        blocks, offsets = [], []
        if w.input > 0:
            blocks.append(np.sqrt(w.input * T_S) * E)
            offsets.append(np.sqrt(w.input * T_S) * c_end)
        if w.rate > 0:  # the samples' inputs between the rest inputs before and after the motion, differenced
            rows, consts = [E], [c_end]
            if self.u_before is not None:
                rows, consts = [np.zeros((n_u, size)), *rows], [self.u_before, *consts]
            if self.u_after is not None:
                rows, consts = [*rows, np.zeros((n_u, size))], [*consts, self.u_after]
            ext, ext_c = np.vstack(rows), np.concatenate(consts)
            scale = np.sqrt(w.rate / T_S)
            blocks.append(scale * (ext[n_u:] - ext[:-n_u]))
            offsets.append(scale * (ext_c[n_u:] - ext_c[:-n_u]))
        if not blocks:
            return np.zeros((0, size)), np.zeros(0)
        return np.vstack(blocks), np.concatenate(offsets)

    def terminal(self, v: Array, shift: Array | None = None) -> Iterate | None:
        """The terminal constraint and ``S`` by the values under the hold (the samples' inputs plus ``shift``
        where given), None where the rollout fails."""
        return self.problem.terminal(np.asarray(v, float).reshape(self.shape), self.u_after, shift)

    def evaluate(self, v: Array) -> Evaluation | None:
        """Everything at ``v`` (shape (m, n_u)); None where the rollout fails."""
        v = np.asarray(v, float).reshape(self.shape)
        C, c = self._linear
        r_lin = C @ v.ravel() + c
        if self.weights.velocity == 0.0:
            it = self.terminal(v)
            return None if it is None else Evaluation(it, r_lin, C)
        return self._with_velocities(v, r_lin, C)

    def _with_velocities(self, v: Array, r_lin: Array, C: Array) -> Evaluation | None:
        p, n = self.problem, self.problem.robot.n
        model, u = p.model, self.samples(v)
        N, nx, n_u = len(u), model.nx, self.n_u
        A, B, states = np.empty((N, nx, nx)), np.empty((N, nx, n_u)), np.empty((N + 1, nx))
        X, Z = np.empty((2, nx)), np.empty((nx, nx + n_u))
        states[0] = p.x_start
        step, args = model.kernels.rollout, model.model_arguments
        for i in range(N):  # each sample's exact step Jacobians (the compiled rollout of one sample)
            if not step(*args, states[i], u[i:i + 1], 1, model.substeps, model.h, True, X, Z):
                return None
            states[i + 1], A[i], B[i] = X[1], Z[:, :nx], Z[:, nx:]
        scale = np.sqrt(self.weights.velocity * p.timing.T_S)
        J_v, P = np.empty((N * n, v.size)), np.zeros((nx, v.size))
        kernels.trajectory_sensitivities(A, B, self._columns, self._column_weights, n, scale, J_v, P)
        it = Iterate(v, states[-1] - p.x_goal, P)
        return Evaluation(it, np.concatenate([r_lin, scale * states[1:, n:].ravel()]), np.vstack([C, J_v]))


def weighted_stationarity(ev: Evaluation, free: Array) -> float:
    """First-order optimality at a feasible point: the part of the objective's gradient on the free inputs that
    the constraint's multipliers do not balance, relative to the gradient, ``||g_F + S_F' lambda|| / ||g_F||``
    with ``lambda`` its least-squares multipliers (0 at a KKT point)."""
    g, S = ev.gradient[free], ev.it.S[:, free]
    lam = np.linalg.lstsq(S.T, -g, rcond=None)[0]
    return float(np.linalg.norm(g + S.T @ lam) / max(np.linalg.norm(g), 1e-300))


class _Bounds:
    """The input bounds of the values and which of them a point is at."""

    def __init__(self, limits: InputLimits, shape: tuple[int, int]) -> None:
        lower, upper = limits.bounds(shape[1])
        self.lower, self.upper = np.tile(lower, shape[0]), np.tile(upper, shape[0])

    def clip(self, v: Array) -> Array:
        return np.clip(v, self.lower, self.upper)

    def at(self, v: Array) -> Array:
        """-1 at the lower, +1 at the upper bound, 0 between."""
        tol = 1e-12 * np.maximum(1.0, np.abs(v))
        return np.where(v <= self.lower + tol, -1, np.where(v >= self.upper - tol, 1, 0))


def _qp_step(ev: Evaluation, sides: Array, bounds: _Bounds) -> tuple[Array, Array]:
    """The SQP step on the solution set's tangent with the bounds by an active set; the step and the sides of
    the bounds it ends at."""
    H = 2.0 * ev.J.T @ ev.J
    H += _REGULARIZATION * max(float(np.mean(np.diag(H))), 1e-300) * np.eye(len(H))
    g, S, v = ev.gradient, ev.it.S, ev.it.u.ravel()
    active = sides.copy()
    for _ in range(4 * len(v) + 4):
        free = active == 0
        d = np.zeros_like(v)
        d[~free] = np.where(active > 0, bounds.upper, bounds.lower)[~free] - v[~free]
        Hf, Sf = H[np.ix_(free, free)], S[:, free]
        p = Sf.shape[0]
        K = np.block([[Hf, Sf.T], [Sf, np.zeros((p, p))]])
        rhs = np.concatenate([-g[free] - H[np.ix_(free, ~free)] @ d[~free], -S[:, ~free] @ d[~free]])
        try:
            sol = np.linalg.solve(K, rhs)
        except np.linalg.LinAlgError:  # S loses rank on the free inputs: the least-squares step
            sol = np.linalg.lstsq(K, rhs, rcond=None)[0]
        d[free] = sol[:free.sum()]
        trial = v + d
        over = free & ((trial > bounds.upper) | (trial < bounds.lower))
        if over.any():
            active[over] = np.where(trial[over] > bounds.upper[over], 1, -1)
            continue
        lam = sol[free.sum():]
        push = H @ d + g + S.T @ lam  # the bounds' multipliers: -push at an upper, +push at a lower bound
        wrong = (~free) & (((active > 0) & (push > 0)) | ((active < 0) & (push < 0)))
        if not wrong.any():
            break
        worst = np.argmax(np.where(wrong, np.abs(push), -np.inf))
        active[worst] = 0
    return d, active


def _project(wp: WeightedProblem, v: Array, fixed: Array, bounds: _Bounds, tolerance: float) -> Evaluation | None:
    """Back onto ``e(u) = 0`` by minimum-norm Newton corrections on the inputs not at a bound."""
    ev = wp.evaluate(v)
    for _ in range(_PROJECTION_STEPS):
        if ev is None:
            return None
        if ev.it.residual < tolerance:
            return ev
        free = ~fixed
        step = np.zeros(v.size)
        step[free] = np.linalg.lstsq(ev.it.S[:, free], ev.it.e, rcond=None)[0]
        new = bounds.clip(ev.it.u.ravel() - step)
        trial = wp.evaluate(new)
        if trial is None or trial.it.residual >= ev.it.residual:
            return None
        ev = trial
    return ev if ev is not None and ev.it.residual < tolerance else None


def weighted_solve(wp: WeightedProblem, samples: Array,
                   settings: PlanningSettings) -> tuple[Evaluation, int, float, bool]:
    """A KKT point of the weighted problem from the controller samples' inputs ``samples`` (the search's plan,
    :meth:`WeightedProblem.fitted` to the hold): Levenberg-Marquardt to the goal under the hold (where it stalls,
    by the homotopy of :func:`_hold_homotopy` from the samples), then the SQP iterations of the module docstring,
    at most :attr:`PlanningSettings.max_iterations` of them, until the stationarity is below
    :attr:`PlanningSettings.stationarity_tolerance`; the end point, the iterations, its stationarity
    (:func:`weighted_stationarity`) and whether the homotopy reached the goal.

    Raises
    ------
    PlanningError
        Where the goal is not reached under the hold within the bounds.
    """
    bounds = _Bounds(wp.limits, wp.shape)
    fit = bounds.clip(wp.fitted(samples).ravel()).reshape(wp.shape)
    start = wp.terminal(fit)
    if start is None:
        raise PlanningError("the plan's rollout fails under the input's hold")
    direct, iterations = feasibility(wp, start, settings)
    ev = _feasible(wp, direct, bounds, settings)
    homotopy = ev is None
    if homotopy:  # the hold's fit too far from the samples: from them to the hold in stages
        reached, more = _hold_homotopy(wp, fit, samples - wp.samples(fit), settings)
        iterations += more
        ev = None if reached is None else _feasible(wp, reached, bounds, settings)
    if ev is None:
        raise PlanningError(f"under the input's hold the plan reaches the goal only to {direct.residual:.3g} "
                            f"(tolerance {settings.tolerance:.3g}), nor by a homotopy from the search's samples")

    def measured(ev: Evaluation) -> tuple[Array, float]:  # the bounds the point is at, and its stationarity
        sides = bounds.at(ev.it.u.ravel())
        return sides, weighted_stationarity(ev, sides == 0)

    sides, stat = measured(ev)
    for _ in range(settings.max_iterations):
        if stat <= settings.stationarity_tolerance:
            break
        iterations += 1
        steps = [_qp_step(ev, sides, bounds)]
        if stat < _NEWTON_FROM and np.sum(sides == 0) - ev.it.e.size <= _NEWTON_DIRECTIONS:
            # near the point: Newton's step on the active set first, Gauss-Newton's after
            newton = _newton_step(wp, ev, sides)
            steps = ([] if newton is None else [(newton, sides)]) + steps
        accepted = next((trial for d, ends in steps
                         if (trial := _line_search(wp, ev, d, ends, bounds, settings.tolerance)) is not None), None)
        if accepted is None:
            break
        ev = accepted
        sides, stat = measured(ev)
    return ev, iterations, stat, homotopy


def _feasible(wp: WeightedProblem, reached: Iterate, bounds: _Bounds, settings: PlanningSettings) -> Evaluation | None:
    """``reached`` within the bounds and back on the solution set, None where it does not get there."""
    v = bounds.clip(reached.u.ravel())
    return _project(wp, v, bounds.at(v) != 0, bounds, settings.tolerance)


@dataclass(frozen=True)
class _Shifted:
    """The weighted problem's terminal constraint with ``shift`` added to the samples' inputs."""

    wp: WeightedProblem
    shift: Array

    def terminal(self, v: Array) -> Iterate | None:
        return self.wp.terminal(v, self.shift)


def _hold_homotopy(wp: WeightedProblem, fit: Array, rest: Array,
                   settings: PlanningSettings) -> tuple[Iterate | None, int]:
    """To the goal under the hold from samples that reach it, ``wp.samples(fit) + rest``: Levenberg-Marquardt on
    the samples ``wp.samples(v) + (1 - s) rest`` for ``s`` stepped to 1 in
    :attr:`PlanningSettings.continuation_stages`, each stage from the last's end (at ``s = 0`` ``fit`` reaches the
    goal); the end (None where a stage does not reach the goal) and the iterations taken."""
    v, iterations = fit, 0
    for s in np.arange(1, settings.continuation_stages + 1) / settings.continuation_stages:
        stage = _Shifted(wp, (1.0 - s) * rest)
        start = stage.terminal(v)
        if start is None:
            return None, iterations
        reached, taken = feasibility(stage, start, settings)
        iterations += taken
        if reached.residual >= settings.tolerance:
            return None, iterations
        v = reached.u
    return reached, iterations


def _line_search(wp: WeightedProblem, ev: Evaluation, d: Array, ends: Array, bounds: _Bounds,
                 tolerance: float) -> Evaluation | None:
    """The first of ``u + d, u + d / 2, ...`` that, taken back onto the solution set, lowers the objective."""
    for alpha in 0.5 ** np.arange(_STEP_HALVINGS):
        trial = _project(wp, bounds.clip(ev.it.u.ravel() + alpha * d), ends != 0, bounds, tolerance)
        if trial is not None and trial.cost < ev.cost * (1.0 - _ROUNDING):
            return trial
    return None


def _newton_step(wp: WeightedProblem, ev: Evaluation, sides: Array) -> Array | None:
    """Newton's step on the solution set with the active bounds held: ``d = -Z M^{-1} Z' g`` on the free inputs,
    ``Z`` the null space of their ``S`` and ``M`` the reduced Hessian of the Lagrangian ``J + lambda' e`` by
    forward differences of its exact gradient (one evaluation per column of ``Z``; eigenvalues kept positive, so
    that the step descends); None where an evaluation fails."""
    free = sides == 0
    v, g, S = ev.it.u.ravel(), ev.gradient, ev.it.S
    lam = np.linalg.lstsq(S[:, free].T, -g[free], rcond=None)[0]
    _, sv, Vt = np.linalg.svd(S[:, free])
    rank = int(np.sum(sv > sv[0] * 1e-13))
    Z = np.zeros((v.size, free.sum() - rank))
    Z[free] = Vt[rank:].T
    if Z.shape[1] == 0:
        return None
    h = _HESSIAN_STEP * max(1.0, float(np.linalg.norm(v)))
    base = g + S.T @ lam
    HZ = np.empty_like(Z)
    for j in range(Z.shape[1]):
        side = wp.evaluate(v + h * Z[:, j])
        if side is None:
            return None
        HZ[:, j] = (side.gradient + side.it.S.T @ lam - base) / h
    M = Z.T @ HZ
    w, V = np.linalg.eigh(0.5 * (M + M.T))
    w = np.maximum(np.abs(w), _MIN_CURVATURE * max(float(np.max(np.abs(w))), 1e-300))
    return -Z @ (V @ ((V.T @ (Z.T @ g)) / w))


def search_timing(timing: Timing, settings: PlanningSettings) -> Timing:
    """The grid the search plans on: the motion's under a zero-order hold, or with
    :attr:`PlanningSettings.search_values` that many values over the same motion, each held for the samples of
    ``m / search_values`` of the motion's (the controllers' ``T_S`` and substeps the same).

    Raises
    ------
    ValueError
        Where ``search_values`` does not divide ``timing.m``.
    """
    values = settings.search_values
    if values is None or values == timing.m:
        return replace(timing, input_hold="zero")
    if timing.m % values:
        raise ValueError(f"planning.search_values: {values} does not divide timing.m = {timing.m}")
    per = timing.m // values
    return Timing(timing.T * per, values, 1, timing.samples_per_T * per, timing.substeps, "zero")


def smoothing_problem(robot: Robot, timing: Timing, q_start: Array, q_goal: Array, settings: PlanningSettings,
                      limits: InputLimits | None = None) -> WeightedProblem | None:
    """The weighted problem of a motion under ``timing``'s hold and ``settings``' weights; None for the paper's
    plan (zero-order hold, no weights), which the search alone makes.

    Raises
    ------
    PlanningError
        As :class:`WeightedProblem` does (checked before any search).
    """
    weights = Weights.of(settings)
    if timing.input_hold == "zero" and not weights.any and search_timing(timing, settings) == timing:
        return None
    return WeightedProblem(MotionProblem.rest_to_rest(robot, timing, q_start, q_goal), weights,
                           limits or InputLimits())


def weighted_plan(wp: WeightedProblem, plan: FeedforwardPlan, settings: PlanningSettings,
                  searched: Timing | None = None) -> FeedforwardPlan:
    """The search's plan solved again under the timing's hold and the weighted objective (module docstring),
    from its ``u_hat``; the plan with that ``u_hat``, its stationarity (:func:`weighted_stationarity`) and
    one more attempt, of kind ``"weighted objective"``.

    Parameters
    ----------
    wp : WeightedProblem
        The motion, its hold, weights and limits.
    plan : FeedforwardPlan
        The search's plan (zero-order hold, minimum norm, within the limits).
    settings : PlanningSettings
        The solver's tolerances.
    searched : Timing, optional
        The search's grid (:func:`search_timing`; by default the motion's under a zero-order hold).

    Returns
    -------
    FeedforwardPlan
    """
    searched = searched or replace(wp.problem.timing, input_hold="zero")
    ev, iterations, stat, homotopy = weighted_solve(wp, searched.hold(plan.u_hat), settings)
    what = "weighted objective" if wp.weights.any else "minimum norm"
    strategy = f"{what} under a {wp.problem.timing.input_hold}-order hold, from the {plan.strategy}" + \
        (" (reached under the hold by a homotopy from its samples)" if homotopy else "")
    attempt = Attempt("weighted objective", strategy, ev.it.u, ev.it.residual, iterations, True, stat)
    if searched.m != wp.shape[0]:  # the search's inputs in the motion's values (its samples fitted to them)
        plan = replace(plan, attempts=[replace(a, u=wp.fitted(searched.hold(a.u))) for a in plan.attempts],
                       solutions=[replace(sol, u=wp.fitted(searched.hold(sol.u))) for sol in plan.solutions])
    return replace(plan, u_hat=ev.it.u, residual=ev.it.residual, strategy=strategy, stationarity=stat,
                   attempts=[*plan.attempts, attempt], objective=ev.cost)
