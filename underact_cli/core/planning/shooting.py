"""Multiple shooting: a start for the minimum-norm problem where single shooting cannot find one.

The terminal constraint ``f^[m](x_0, u) = x_goal`` of a long motion through an unstable region (a swing-up) is
so sensitive to the first inputs that Levenberg-Marquardt on it ends in a local minimum of the residual. Split
at the boundaries of K segments of the m feedforward values, with the states ``s_1 .. s_{K-1}`` there as
unknowns of their own, the same constraint reads

    F_k(s_k, u_k) - s_{k+1} = 0,   k = 0 .. K - 1,   s_0 = x_0, s_K = x_goal,

``F_k`` the rollout of segment k's inputs ``u_k`` from ``s_k``. Each row block depends on one segment alone, so
its Jacobian ``[dF_k/ds_k, dF_k/du_k, -I]`` (the rollout's ``A`` and ``S``) stays of moderate size however
unstable the motion. :func:`shooting_start` runs Levenberg-Marquardt on the stacked residual from the states
on the straight line from start to goal; its inputs are then a near-solution of the single-shooting problem,
from which :func:`~.local.min_norm_solve` goes on.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..errors import RolloutError
from ..pseudoinverse import regularized_solve
from .problem import MotionProblem
from .settings import Damping, PlanningSettings

Array = NDArray[np.float64]

#: Feedforward values per segment where ``planning.shooting_segments`` is 0 (automatic).
VALUES_PER_SEGMENT = 3


def segment_count(settings: PlanningSettings, m: int) -> int:
    """The segments of the multiple-shooting stage: ``planning.shooting_segments``, or where it is 0 one per
    :data:`VALUES_PER_SEGMENT` feedforward values (at least 2, at most m)."""
    wanted = settings.shooting_segments or round(m / VALUES_PER_SEGMENT)
    return int(min(max(wanted, 2), m))


class MultipleShooting:
    """The constraint of a :class:`MotionProblem` split into segments (the module docstring).

    Parameters
    ----------
    problem : MotionProblem
        The motion.
    segments : int
        K, at least 2 and at most m.
    """

    def __init__(self, problem: MotionProblem, segments: int) -> None:
        self.problem = problem
        self.bounds = [(int(b[0]), int(b[-1]) + 1) for b in np.array_split(np.arange(problem.shape[0]), segments)]

    @property
    def nx(self) -> int:
        return self.problem.x_start.size

    def initial_states(self) -> Array:
        """``s_1 .. s_{K-1}`` on the straight line from start to goal at the segments' start times, (K - 1, 2n)."""
        p = self.problem
        fractions = np.array([start for start, _ in self.bounds[1:]], dtype=float) / p.shape[0]
        return p.x_start + fractions[:, None] * (p.x_goal - p.x_start)

    def residual(self, u: Array, s: Array) -> tuple[Array, Array]:
        """The stacked residual (K 2n,) and its Jacobian (K 2n, m n_u + (K - 1) 2n) with respect to
        ``[u.ravel(), s.ravel()]``; raises :class:`RolloutError` where a rollout fails."""
        p, nx, n_u = self.problem, self.nx, self.problem.shape[1]
        K, n_inputs = len(self.bounds), u.size
        starts = [p.x_start, *s]
        ends = [*s, p.x_goal]
        r = np.empty(K * nx)
        J = np.zeros((K * nx, n_inputs + (K - 1) * nx))
        for k, (first, last) in enumerate(self.bounds):
            x_end, A, S = p.model.rollout(starts[k], u[first:last], p.block_len)
            if not np.all(np.isfinite(x_end)):
                raise RolloutError("a segment's rollout left the finite numbers")
            rows = slice(k * nx, (k + 1) * nx)
            r[rows] = x_end - ends[k]
            J[rows, first * n_u:last * n_u] = S
            if k > 0:
                J[rows, n_inputs + (k - 1) * nx:n_inputs + k * nx] = A
            if k < K - 1:
                J[rows, n_inputs + k * nx:n_inputs + (k + 1) * nx] = -np.eye(nx)
        return r, J


def shooting_start(problem: MotionProblem, u0: Array, settings: PlanningSettings,
                   segments: int) -> tuple[Array, int]:
    """Levenberg-Marquardt on the multiple-shooting residual from ``u0`` and the straight-line states, at most
    :attr:`PlanningSettings.max_iterations` iterations or until the residual is below the tolerance; the inputs
    where it ended, shape (m, n_u), and the iterations taken. Its steps are those of eq. (15) on the stacked
    residual, ``z <- z - J_mu^+ r``."""
    shooting = MultipleShooting(problem, segments)
    u, s = u0.copy(), shooting.initial_states()
    try:
        r, J = shooting.residual(u, s)
    except RolloutError:
        return u0, 0
    damping, it = Damping(J, settings.mu0), 0
    while it < settings.max_iterations and np.linalg.norm(r) >= settings.tolerance and not damping.exhausted:
        it += 1
        dz = -regularized_solve(J, r, damping.mu)
        trial_u, trial_s = u + dz[:u.size].reshape(u.shape), s + dz[u.size:].reshape(s.shape)
        try:
            trial_r, trial_J = shooting.residual(trial_u, trial_s)
        except RolloutError:
            damping.rejected()
            continue
        if np.linalg.norm(trial_r) < np.linalg.norm(r):
            u, s, r, J = trial_u, trial_s, trial_r, trial_J
            damping.accepted()
        else:
            damping.rejected()
    return u, it
