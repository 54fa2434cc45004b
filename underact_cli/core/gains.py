"""Extended-linearisation gains (paper section IV, eq. 4-10, and IV-A).

About the ideal motion ``(x_hat, u_hat)`` the m-step error obeys, to first
order, ``e_m = (A + S R) e_0`` (eq. 6). Choosing the error dynamics ``G`` and
solving the Tikhonov-regularised problem (eq. 10) gives the gain

    R = S_mu^+ (G - A),    S_mu^+ = S^T (S S^T + mu_EL^2 I)^{-1}    (eq. 9-10)

``G = 0`` is dead-beat. :func:`tracking_gains` computes one gain per
controller sub-interval (the tracking controller of section IV-A), and
:func:`initial_error_gain` the one-shot gain over the whole motion (eq. 4-9).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import kernels
from .discretization import DiscreteModel, feedforward_rollout
from .pseudoinverse import regularized_solve
from .timing import Timing

Array = NDArray[np.float64]


def error_dynamics(G: float | Array, nx: int) -> Array:
    """The error dynamics ``G`` of eq. (6) as a matrix.

    Parameters
    ----------
    G : float or ndarray, shape (nx,) or (nx, nx)
        A scalar ``g`` (``G = g I``), a diagonal, or a full matrix.
    nx : int
        State dimension.

    Returns
    -------
    ndarray, shape (nx, nx)
    """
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
    A : ndarray, shape (2n, 2n)
        ``d f^[m]/d x_0`` about the ideal motion.
    S : ndarray, shape (2n, m n_u)
        ``d f^[m]/d u`` about the ideal motion.
    R : ndarray, shape (m n_u, 2n)
        Controller matrix of eq. (9) with the regularised pseudoinverse.
    singular_values : ndarray, shape (2n,)
        Singular values of ``S``, largest first.
    """

    A: Array
    S: Array
    R: Array
    singular_values: Array

    def correction(self, x: Array, x_ref: Array) -> Array:
        """The input correction ``R (x - x_ref)`` (eq. 5), one value per input of the horizon.

        Summed in index order by a compiled kernel (the same sums as the exported C controller).

        Parameters
        ----------
        x : ndarray, shape (2n,)
            The (measured or predicted) state.
        x_ref : ndarray, shape (2n,)
            The ideal state it is compared with.

        Returns
        -------
        ndarray, shape (m n_u,)
        """
        out = np.empty(self.R.shape[0])
        kernels.gain_correction(np.ascontiguousarray(self.R), np.ascontiguousarray(x, dtype=np.float64),
                                np.ascontiguousarray(x_ref, dtype=np.float64), out)
        return out

    @property
    def condition(self) -> float:
        """Condition number ``sigma_max / sigma_min`` of ``S`` (inf if singular)."""
        smin = self.singular_values[-1]
        return float(self.singular_values[0] / smin) if smin > 0 else float("inf")


def linearization_gain(A: Array, S: Array, mu: float, G: float | Array = 0.0) -> Gain:
    """``R = S_mu^+ (G - A)`` (eq. 9-10) for given Jacobians.

    Parameters
    ----------
    A : ndarray, shape (2n, 2n)
        ``d f^[m]/d x_0``.
    S : ndarray, shape (2n, m n_u)
        ``d f^[m]/d u``.
    mu : float
        ``mu_EL``.
    G : float or ndarray
        Error dynamics, see :func:`error_dynamics`; 0 is dead-beat.

    Returns
    -------
    Gain
    """
    R = regularized_solve(S, error_dynamics(G, A.shape[0]) - A, mu)  # eq. (9) with S_mu^+ of eq. (10)
    return Gain(A, S, R, np.linalg.svd(S, compute_uv=False))


def tracking_gains(model: DiscreteModel, timing: Timing, x_hat: Array, u_samples: Array,
                   mu: float, G: float | Array = 0.0) -> list[Gain]:
    """One gain per sub-interval ``j`` about ``(x_hat_k, u_hat_k..k+m_S-1)``, ``k = j m_S`` (section IV-A).

    Parameters
    ----------
    model : DiscreteModel
        The controller's model at the sample time ``T_S``.
    timing : Timing
        The motion's time grid.
    x_hat : ndarray, shape (a m m_S + 1, 2n)
        Ideal states at every controller sample.
    u_samples : ndarray, shape (a m m_S, n_u)
        Feedforward held at every controller sample.
    mu : float
        ``mu_EL``.
    G : float or ndarray
        Error dynamics, see :func:`error_dynamics`.

    Returns
    -------
    list of Gain, one per sub-interval (a m)
    """
    gains = []
    for k in timing.sub_interval_starts():
        _, A, S = model.rollout(x_hat[k], u_samples[k:k + timing.m_S])
        gains.append(linearization_gain(A, S, mu, G))
    return gains


def initial_error_gain(model: DiscreteModel, timing: Timing, x_start: Array, u_hat: Array,
                       mu: float, G: float | Array = 0.0, u_end: Array | None = None) -> Gain:
    """The one-shot initial-error controller over the whole motion (eq. 4-9).

    ``S`` is taken with respect to the ``m`` feedforward values (each held for
    ``T``, or under a first-order hold the knots), so ``R`` is (m n_u, 2n) and corrects ``u_hat`` from one
    measurement at ``t = 0``.

    Parameters
    ----------
    model : DiscreteModel
        The controller's model at the sample time ``T_S``.
    timing : Timing
        The motion's time grid.
    x_start : ndarray, shape (2n,)
        Ideal start state.
    u_hat : ndarray, shape (m, n_u)
        Feedforward.
    mu : float
        ``mu_EL``.
    G : float or ndarray
        Error dynamics, see :func:`error_dynamics`.
    u_end : ndarray, shape (n_u,), optional
        A first-order hold's last input (:func:`~.discretization.end_input`).

    Returns
    -------
    Gain
    """
    _, A, S = feedforward_rollout(model, timing, x_start, u_hat, u_end)
    return linearization_gain(A, S, mu, G)
