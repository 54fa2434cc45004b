"""Planning within actuator limits: SLSQP from the unlimited local solutions, then Newton-KKT on the active set."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..discretization import implied_torque_sensitivities
from ..errors import PlanningError, RolloutError
from ..limits import InputLimits
from .local import kkt_point, project
from .problem import Iterate, MotionProblem, stationarity
from .results import FeedforwardPlan
from .settings import PlanningSettings
from .stages import PlanningStages

Array = NDArray[np.float64]

#: Local solutions tried as starts of the limited problem.
_LIMITED_STARTS = 5
#: Relative excess over an input limit that rounding may leave (the inputs are clipped to it).
_LIMIT_SLACK = 1e-12
#: Relative excess over a torque limit that SLSQP's inequality constraints may leave.
_TORQUE_SLACK = 1e-9
#: Relative distance to an input limit, and to a torque limit, within which it counts as active.
_ACTIVE_INPUT, _ACTIVE_TORQUE = 1e-9, 1e-7
#: Iterations of SLSQP on the limited problem, and its tolerance on the objective: it has to find the active
#: set; :meth:`LimitedProblem.polish` takes the point to the stationarity tolerance.
_SLSQP_ITERATIONS, _SLSQP_TOLERANCE = 300, 1e-10
#: Rounds of :meth:`LimitedProblem.polish`, each with one change of the active set.
_ACTIVE_SET_ROUNDS = 4
#: Most negative multiplier of an active bound, relative to the largest, that counts as zero.
_MULTIPLIER_SLACK = 1e-8


def within_limits(problem: MotionProblem, plan: FeedforwardPlan, limits: InputLimits, settings: PlanningSettings,
                  stages: PlanningStages) -> FeedforwardPlan:
    """The least-norm plan within actuator limits, from the local solutions found without them.

    A local solution within the limits is kept as it is; from each of the others (clipped to the
    input limits) and from zero, SLSQP solves ``min ||u||^2`` subject to the terminal constraint (with its
    exact Jacobian ``S``), the input bounds and the implied torque's bounds at every sample (with
    :func:`implied_torque_sensitivities`). The least-norm result within the limits and at the
    terminal tolerance becomes ``u_hat``; its stationarity is measured on the active set (the rows
    of ``S``, of the input bounds and of the torque bounds it is at).

    Raises
    ------
    PlanningError
        When none is within the limits at the terminal tolerance.
    """
    limited = LimitedProblem(problem, limits, settings)
    candidates: list[tuple[Array, str]] = []
    starts: list[tuple[Array, str]] = []
    for i, solution in enumerate(plan.solutions[:_LIMITED_STARTS]):
        if max(limited.excesses(solution.u)) == 0.0:
            candidates.append((solution.u, f"local solution {i + 1}, within the limits"))
        else:
            starts.append((solution.u, f"limited problem from local solution {i + 1}"))
    starts.append((np.zeros_like(plan.u_hat), "limited problem from zero"))
    kept, excesses = [np.inf], [np.inf]  # terminal residuals of the solves within the limits; excess of the others
    for (_, strategy), it in zip(starts, stages.run("limited problem", limited.solve, [u0 for u0, _ in starts])):
        if it is None:
            continue
        if limited.keeps(it.u):
            kept.append(it.residual)
            if it.residual < settings.tolerance:
                candidates.append((it.u, strategy))
        else:
            excesses.append(max(limited.excesses(it.u)))
    if not candidates:
        best = plan.solutions[0]
        needs = " and ".join(f"peak |{what}| {peak:.4g}" for what, peak, bound in
                             (("u", best.peak_input, limits.input), ("torque", best.peak_torque, limits.torque))
                             if bound is not None)
        ended = (f"the best that keeps the limits ends at terminal residual {min(kept):.2e}" if len(kept) > 1 else
                 f"none keeps the limits (the least excess over them {min(excesses):.1%})")
        raise PlanningError(f"no plan within the actuator limits reaches the goal: the least-norm plan without them "
                            f"needs {needs}; of the limited problem's solves from {len(starts)} starts, {ended}",
                            limited=True)
    u, strategy = min(candidates, key=lambda c: float(np.linalg.norm(c[0])))
    it = limited.terminal(u)
    return replace(plan, u_hat=u, residual=it.residual, strategy=strategy,
                   stationarity=stationarity(np.vstack([it.S, limited.active_rows(u)]), u), limits=limits)


class LimitedProblem:
    """``min 1/2 ||u||^2`` s.t. ``f^[m](x_0, u) = x_goal``, the input bounds and, where set, the torque
    bounds at every sample: its constraints with their exact derivatives, SLSQP on it, and Newton's method on
    the active set where SLSQP ends."""

    def __init__(self, problem: MotionProblem, limits: InputLimits, settings: PlanningSettings) -> None:
        self.problem, self.limits, self.settings = problem, limits, settings
        self._cache: dict[tuple[str, bytes], Any] = {}

    def _once(self, what: str, v: Array, compute: Callable[[], Any]) -> Any:
        """``compute()`` for the point ``v``, kept until another point is asked for."""
        key = (what, v.tobytes())
        if key not in self._cache:
            value = compute()
            self._cache = {k: c for k, c in self._cache.items() if k[1] == key[1]}
            self._cache[key] = value
        return self._cache[key]

    def terminal(self, u: Array) -> Iterate:
        """The terminal constraint at ``u`` (:meth:`MotionProblem.terminal`), kept for the point; raises
        :class:`RolloutError` where the rollout fails."""
        def compute() -> Iterate:
            it = self.problem.terminal(u)
            if it is None:
                raise RolloutError("a rollout failed inside the limited problem")
            return it
        return self._once("terminal", u, compute)

    def torques(self, u: Array) -> tuple[Array, Array]:
        """Implied torques (N + 1, n_u) and their derivatives (N + 1, n_u, m n_u)."""
        p = self.problem
        return self._once("torque", u, lambda: implied_torque_sensitivities(p.robot, p.model, p.x_start, u,
                                                                            p.block_len))

    def excesses(self, u: Array) -> tuple[float, float]:
        """The largest relative excess of ``u``, and of its torques, over the limits (0 within them)."""
        torque = 0.0 if self.limits.torque is None else self.limits.torque_excess(self.torques(u)[0])
        return self.limits.excess(u), torque

    def keeps(self, u: Array) -> bool:
        """Whether ``u`` keeps the limits up to the slack that rounding may leave."""
        inputs, torque = self.excesses(u)
        return inputs <= _LIMIT_SLACK and torque <= _TORQUE_SLACK

    def sides(self, u: Array) -> Array:
        """The bounds ``u`` is at: +1 at an upper bound, -1 at a lower one, 0 within them, for each input value (in
        the order of ``u.ravel()``) and then, with torque limits, for the torque of each sample and active joint
        (as ``tau.ravel()``); within :data:`_ACTIVE_INPUT`, :data:`_ACTIVE_TORQUE` of a bound counts as at it."""
        flat = u.ravel()
        inputs = np.sign(flat) * (np.abs(flat) >= self._input_bound(u) * (1 - _ACTIVE_INPUT))
        if self.limits.torque is None:
            return inputs
        tau = self.torques(u)[0].ravel()
        return np.concatenate([inputs, np.sign(tau) * (np.abs(tau) >= self._torque_bound(tau) * (1 - _ACTIVE_TORQUE))])

    def _input_bound(self, u: Array) -> Array:
        return np.tile(self.limits.bounds(u.shape[1])[1], len(u))

    def _torque_bound(self, tau: Array) -> Array:
        assert self.limits.torque is not None
        return np.tile(self.limits.torque, tau.size // self.limits.torque.size)

    def at_bounds(self, sides: Array, u: Array) -> Iterate | None:
        """The terminal constraint and the bounds that ``sides`` (as :meth:`sides` gives them) marks, held as
        equalities ``s v - bound = 0``: their values and gradients at ``u``, the bounds' rows signed so that the
        KKT multiplier of a bound that pushes inward is positive; None where a rollout fails."""
        flat = u.ravel()
        on = np.flatnonzero(sides)
        try:
            it = self.terminal(u)
            value, bound, grad = flat, self._input_bound(u), np.eye(flat.size)
            if sides.size > flat.size:
                tau, dtau = self.torques(u)
                value, bound = np.concatenate([value, tau.ravel()]), np.concatenate([bound, self._torque_bound(tau)])
                grad = np.vstack([grad, dtau.reshape(-1, flat.size)])
        except RolloutError:
            return None
        return Iterate(u, np.concatenate([it.e, sides[on] * value[on] - bound[on]]),
                        np.vstack([it.S, sides[on, None] * grad[on]]))

    def active_rows(self, u: Array) -> Array:
        """Gradients of the bounds that ``u`` is at: with ``S`` they span the active constraints' gradients."""
        it = self.at_bounds(self.sides(u), u)
        assert it is not None  # u is the end of a solve: its rollouts succeeded
        return it.S[self.problem.x_goal.size:]

    def polish(self, it: Iterate) -> Iterate:
        """From SLSQP's end ``it``, the KKT point of the limited problem by Newton's method on its active set.

        The bounds the point is at (:meth:`sides`) are held as equalities, and :func:`~.local.kkt_point` moves to the
        minimum-norm point of them and the terminal constraint, to the planner's stationarity tolerance. Where a
        bound's multiplier has the wrong sign (it pulls outward) the most negative one leaves the active set;
        where the point crosses another bound, that one joins it; then the iterations start again, at most
        :data:`_ACTIVE_SET_ROUNDS` times. ``it`` itself is kept where no polished point keeps the limits with
        multipliers of the right sign.
        """
        u = it.u
        released = np.zeros(self.sides(u).size, dtype=bool)  # bounds that left the active set
        for _ in range(_ACTIVE_SET_ROUNDS):
            sides = self.sides(u)
            sides[released] = 0.0
            evaluate = functools.partial(self.at_bounds, sides)
            start = evaluate(u)
            cur = None if start is None else project(evaluate, start, self.settings.tolerance)
            if cur is None:
                break
            cur, _ = kkt_point(evaluate, cur, self.settings)
            u = cur.u
            if not self.keeps(u):
                continue  # the bound it crossed is at the next round's active set
            lam = -np.linalg.lstsq(cur.S.T, u.ravel(), rcond=None)[0]
            pushes = lam[self.problem.x_goal.size:]  # the bounds' multipliers
            if pushes.size == 0 or pushes.min() >= -_MULTIPLIER_SLACK * max(1.0, float(np.max(np.abs(lam)))):
                return self.terminal(u)
            released[np.flatnonzero(sides)[int(np.argmin(pushes))]] = True
        return it

    def solve(self, u0: Array) -> Iterate | None:
        """SLSQP from ``u0`` clipped to the input bounds, then Newton's method on the active set where SLSQP
        ended (:meth:`polish`); None if a rollout fails."""
        from scipy.optimize import minimize

        shape = u0.shape
        upper = self._input_bound(u0)
        lower = -upper
        constraints = [{"type": "eq", "fun": lambda v: self.terminal(v.reshape(shape)).e,
                        "jac": lambda v: self.terminal(v.reshape(shape)).S}]
        if self.limits.torque is not None:
            bound = self.limits.torque

            def slack(v: Array) -> Array:  # bound - |tau| >= 0, as two smooth sides
                tau = self.torques(v.reshape(shape))[0]
                return np.concatenate([(bound - tau).ravel(), (bound + tau).ravel()])

            def slack_jacobian(v: Array) -> Array:
                dtau = self.torques(v.reshape(shape))[1].reshape(-1, v.size)
                return np.vstack([-dtau, dtau])

            constraints.append({"type": "ineq", "fun": slack, "jac": slack_jacobian})
        try:
            result = minimize(lambda v: 0.5 * float(v @ v), np.clip(u0.ravel(), lower, upper), jac=lambda v: v,
                              method="SLSQP", bounds=list(zip(lower, upper)), constraints=constraints,
                              options={"ftol": _SLSQP_TOLERANCE, "maxiter": _SLSQP_ITERATIONS})
            end = self.terminal(np.clip(np.asarray(result.x), lower, upper).reshape(shape))
        except RolloutError:
            return None
        return self.polish(end)
