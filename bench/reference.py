"""Plain-numpy reference of the discrete map with finite-difference Jacobians.

The baseline that the benchmarks here measure the compiled kernels against:
the same model equations (:func:`underact_cli.core.models.forward_dynamics`),
RK4 in a Python loop, and ``A``, ``S`` by central differences
(``2 (2n + m n_u)`` extra rollouts). Slow by construction; not part of the
library.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from underact_cli.core.models import Robot, forward_dynamics
from underact_cli.core.pseudoinverse import regularized_solve

Array = NDArray[np.float64]


def rollout(robot: Robot, x0: Array, u: Array, dt: float, substeps: int) -> Array:
    """``f^[m](x0, u)`` by RK4 in numpy, u of shape (m, n_u)."""
    n, h = robot.n, dt / substeps

    def fc(x: Array, uk: Array) -> Array:
        return np.concatenate([x[n:], forward_dynamics(robot, x[:n], x[n:], uk)])

    x = np.array(x0, dtype=float)
    for uk in np.asarray(u, dtype=float).reshape(len(u), -1):
        for _ in range(substeps):
            k1 = fc(x, uk)
            k2 = fc(x + 0.5 * h * k1, uk)
            k3 = fc(x + 0.5 * h * k2, uk)
            k4 = fc(x + h * k3, uk)
            x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def rollout_fd(robot: Robot, x0: Array, u: Array, dt: float, substeps: int,
               eps: float = 1e-6) -> tuple[Array, Array, Array]:
    """``f^[m]``, ``A`` and ``S`` with central finite differences."""
    u = np.asarray(u, dtype=float)
    xm = rollout(robot, x0, u, dt, substeps)
    A = np.empty((x0.size, x0.size))
    for i in range(x0.size):
        e = np.zeros(x0.size)
        e[i] = eps
        A[:, i] = (rollout(robot, x0 + e, u, dt, substeps) - rollout(robot, x0 - e, u, dt, substeps)) / (2 * eps)
    S = np.empty((x0.size, u.size))
    for i in range(u.size):
        e = np.zeros(u.size)
        e[i] = eps
        up, um = (u.ravel() + e).reshape(u.shape), (u.ravel() - e).reshape(u.shape)
        S[:, i] = (rollout(robot, x0, up, dt, substeps) - rollout(robot, x0, um, dt, substeps)) / (2 * eps)
    return xm, A, S


def lm_step_fd(robot: Robot, x0: Array, r: Array, target: Array, mu: float, dt: float,
               substeps: int) -> Array:
    """One Levenberg-Marquardt step (eq. 15) with the finite-difference ``S``."""
    xm, _, S = rollout_fd(robot, x0, r, dt, substeps)
    e = xm - target
    return r - regularized_solve(S, e, mu).reshape(r.shape)
