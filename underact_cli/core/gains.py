"""Extended-linearisation gains (paper section IV, eq. 4-10, and IV-A).

About the ideal motion ``(x_hat, u_hat)`` the m-step error obeys, to first
order, ``e_m = (A + S R) e_0`` (eq. 6). Choosing the error dynamics ``G`` and
solving the Tikhonov-regularised problem (eq. 10) gives the gain

    R = S_mu^+ (G - A),    S_mu^+ = S^T (S S^T + mu_EL^2 I)^{-1}    (eq. 9)

``G = 0`` is dead-beat. :func:`tracking_gains` computes one gain per
controller sub-interval (the tracking controller of section IV-A), and
:func:`initial_error_gain` the one-shot gain over the whole motion (eq. 4-9).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .discretization import DiscreteModel
from .timing import Timing

Array = NDArray[np.float64]


def regularized_pinv(S: Array, mu: float) -> Array:
    """Regularised right pseudoinverse ``S^T (S S^T + mu^2 I)^{-1}``, (cols, rows)."""
    return np.linalg.solve(S @ S.T + mu**2 * np.eye(S.shape[0]), S).T


def error_dynamics(G: float | Array, nx: int) -> Array:
    """The matrix ``G`` (nx, nx) from a scalar ``g`` (``g I``), a diagonal, or a full matrix."""
    G = np.asarray(G, dtype=float)
    if G.ndim == 0:
        return float(G) * np.eye(nx)
    if G.ndim == 1:
        return np.diag(G)
    return G


@dataclass(frozen=True)
class Gain:
    """Linearisation of one horizon and its controller matrix.

    Attributes
    ----------
    A : (2n, 2n) ``d f^[m]/d x_0`` about the ideal motion.
    S : (2n, m n_u) ``d f^[m]/d u`` about the ideal motion.
    R : (m n_u, 2n) controller matrix of eq. (9) with the regularised pseudoinverse.
    singular_values : (2n,) singular values of ``S``, largest first.
    """

    A: Array
    S: Array
    R: Array
    singular_values: Array

    @property
    def condition(self) -> float:
        """Condition number ``sigma_max / sigma_min`` of ``S`` (inf if singular)."""
        smin = self.singular_values[-1]
        return float(self.singular_values[0] / smin) if smin > 0 else float("inf")


def linearization_gain(A: Array, S: Array, mu: float, G: float | Array = 0.0) -> Gain:
    """``R = S_mu^+ (G - A)`` (eq. 9-10) for given Jacobians."""
    Gm = error_dynamics(G, A.shape[0])
    return Gain(A, S, regularized_pinv(S, mu) @ (Gm - A), np.linalg.svd(S, compute_uv=False))


def tracking_gains(model: DiscreteModel, timing: Timing, x_hat: Array, u_samples: Array,
                   mu: float, G: float | Array = 0.0) -> list[Gain]:
    """One gain per sub-interval ``j`` about ``(x_hat_k, u_hat_k..k+m_S-1)``, ``k = j m_S``.

    Parameters
    ----------
    model : DiscreteModel at the controller sample time ``T_S``.
    timing : Timing
    x_hat : (a m m_S + 1, 2n) ideal states at every controller sample.
    u_samples : (a m m_S, n_u) feedforward held at every controller sample.
    mu : float
        ``mu_EL``.
    G : error dynamics, see :func:`error_dynamics`.
    """
    gains = []
    for k in timing.sub_interval_starts():
        _, A, S = model.rollout(x_hat[k], u_samples[k:k + timing.m_S])
        gains.append(linearization_gain(A, S, mu, G))
    return gains


def initial_error_gain(model: DiscreteModel, timing: Timing, x_start: Array, u_hat: Array,
                       mu: float, G: float | Array = 0.0) -> Gain:
    """The one-shot initial-error controller over the whole motion (eq. 4-9).

    ``S`` is taken with respect to the ``m`` feedforward values, each held for
    ``T``, so ``R`` is (m n_u, 2n) and corrects ``u_hat`` from one measurement
    at ``t = 0``.
    """
    _, A, S = model.rollout(x_start, u_hat, timing.samples_per_T)
    return linearization_gain(A, S, mu, G)
