"""State estimation: an extended Kalman filter on the controllers' own discrete model.

The filter predicts with the model's zero-order-hold map and its exact Jacobian ``A = d f / d x`` (the same
sensitivities the controllers use, eq. 3) under the inputs the controller actually sent, and corrects with what
the sensors measure (the positions, and the velocities where a sensor gives them):

    x-  = f(x+, u),                    P-  = A P+ A^T + Q                         (predict)
    nu  = y - H x-,                    S   = H P- H^T + R,   K = P- H^T S^-1
    x+  = x- + K nu,                   P+  = (I - K H) P- (I - K H)^T + K R K^T   (update, Joseph form)

``nu^T S^-1 nu`` (the normalised innovation, chi-square with ``len(y)`` degrees of freedom for a consistent
filter) tells when the filter has lost the plant: :class:`Estimated` stops trusting it there and says so.
On a linear model with Gaussian noises this is the Kalman filter, the minimum-variance estimator
(tests/test_estimation.py checks its covariance against the Riccati equation's and against Monte Carlo).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .controllers import Controller, Wrapped
from .discretization import DiscreteModel

Array = NDArray[np.float64]


@dataclass(frozen=True)
class EstimatorSettings:
    """The filter's own noise model, per sample of ``T_S`` (standard deviations; its covariances are diagonal).

    Attributes
    ----------
    process_position, process_velocity : float or ndarray, shape (n,)
        What the model misses in one sample: position [rad, m] and velocity [rad/s, m/s] noise.
    measurement_position : float or ndarray, shape (n,)
        The position sensor's noise [rad, m] (an encoder's quantum ``q`` gives ``q / sqrt(12)``).
    measurement_velocity : float, ndarray of shape (n,), or None
        The velocity sensor's noise [rad/s, m/s]; None: velocities are not measured, only estimated.
    initial_position, initial_velocity : float or ndarray, shape (n,)
        The initial state's uncertainty.
    divergence : float
        A normalised innovation above this (chi-square, far in its tail) marks the filter as diverged.
    """

    process_position: float | Array = 1e-4
    process_velocity: float | Array = 1e-2
    measurement_position: float | Array = 1e-3
    measurement_velocity: float | Array | None = None
    initial_position: float | Array = 1e-2
    initial_velocity: float | Array = 1e-1
    divergence: float = 1e4


def measurement_matrix(nx: int, velocities: bool) -> Array:
    """``H``: the positions, and the velocities too where measured, (n or 2n, 2n)."""
    n = nx // 2
    return np.eye(nx) if velocities else np.eye(nx)[:n]


class KalmanFilter:
    """The extended Kalman filter of the module docstring on ``model``.

    Parameters
    ----------
    model : DiscreteModel or object
        ``rollout(x, u[None, :])`` giving ``f(x, u)`` and ``A`` (any model with that method: a linear one in
        the tests).
    Q, R : ndarray, shape (nx, nx), (ny, ny)
        Process and measurement noise covariances, positive definite.
    H : ndarray, shape (ny, nx)
        What is measured.
    x0 : ndarray, shape (nx,)
        The initial estimate.
    P0 : ndarray, shape (nx, nx)
        Its covariance.

    Raises
    ------
    ValueError
        Naming the covariance that is not symmetric positive definite, or a shape that does not fit.
    """

    def __init__(self, model: object, Q: Array, R: Array, H: Array, x0: Array, P0: Array) -> None:
        nx = len(x0)
        for name, M, size in (("Q", Q, nx), ("R", R, H.shape[0]), ("P0", P0, nx)):
            positive_definite(name, M, size)
        if H.shape[1] != nx:
            raise ValueError(f"H: {H.shape[1]} columns for a state of {nx}")
        self.model, self.Q, self.R, self.H = model, np.asarray(Q, float), np.asarray(R, float), np.asarray(H, float)
        self.x, self.P = np.array(x0, float), np.array(P0, float)
        self.nis = 0.0

    def predict(self, u: Array) -> None:
        """The estimate and its covariance one sample on.

        Parameters
        ----------
        u : ndarray, shape (n_u,)
            The input sent, held over the sample.
        """
        rollout = self.model.rollout(self.x, np.atleast_1d(np.asarray(u, float))[None, :])  # type: ignore[attr-defined]
        A = rollout.A
        self.x = np.asarray(rollout.x, float)
        self.P = A @ self.P @ A.T + self.Q

    def update(self, y: Array) -> None:
        """The estimate corrected by a measurement; sets :attr:`nis`, its normalised innovation.

        Parameters
        ----------
        y : ndarray, shape (ny,)
            What ``H`` measures of the state.
        """
        H, P = self.H, self.P
        nu = np.asarray(y, float) - H @ self.x
        S = H @ P @ H.T + self.R
        K = np.linalg.solve(S, H @ P).T  # P H^T S^-1 (S, P symmetric)
        self.x = self.x + K @ nu
        I_KH = np.eye(len(self.x)) - K @ H
        self.P = I_KH @ P @ I_KH.T + K @ self.R @ K.T
        self.nis = float(nu @ np.linalg.solve(S, nu))


def positive_definite(name: str, M: Array, size: int) -> None:
    """Check that ``M`` is a symmetric positive definite (size, size) matrix.

    Raises
    ------
    ValueError
        Naming ``name`` and what is wrong.
    """
    M = np.asarray(M, float)
    if M.shape != (size, size):
        raise ValueError(f"{name}: shape {M.shape}, expected ({size}, {size})")
    if not np.all(np.isfinite(M)) or not np.allclose(M, M.T, rtol=1e-12, atol=0.0):
        raise ValueError(f"{name}: not a finite symmetric matrix")
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        raise ValueError(f"{name}: not positive definite (smallest eigenvalue "
                         f"{np.linalg.eigvalsh(M).min():.3g})") from None


def kalman_filter(model: DiscreteModel, settings: EstimatorSettings, x0: Array) -> KalmanFilter:
    """The filter of ``settings`` on the controllers' ``model``, started at ``x0``."""
    n = model.nx // 2
    velocities = settings.measurement_velocity is not None

    def variances(*stds: float | Array | None) -> Array:
        return np.diag(np.concatenate([np.broadcast_to(np.asarray(s, float) ** 2, n) for s in stds
                                       if s is not None]))

    return KalmanFilter(model, variances(settings.process_position, settings.process_velocity),
                        variances(settings.measurement_position, settings.measurement_velocity),
                        measurement_matrix(model.nx, velocities), x0,
                        variances(settings.initial_position, settings.initial_velocity))


class Estimated(Wrapped):
    """A controller fed the filter's estimate instead of the raw measurement: at each sample the measurement
    corrects the prediction, ``inner`` acts on the estimate, and the filter predicts the next sample under the
    input sent. Where the normalised innovation exceeds ``settings.divergence`` the filter is marked diverged
    (:attr:`diverged_at`) and the raw measurement is passed on from there.

    Parameters
    ----------
    inner : Controller
        Any controller (FF, EL, NO, LQR, a holder after another).
    model : DiscreteModel
        The controllers' model at ``T_S``.
    settings : EstimatorSettings
        The filter's noise model.
    x0 : ndarray, shape (2n,)
        The state the filter starts from (the plan's start); its positions are replaced by the first
        measurement's.
    """

    def __init__(self, inner: Controller, model: DiscreteModel, settings: EstimatorSettings, x0: Array) -> None:
        super().__init__(inner)
        self.filter = kalman_filter(model, settings, x0)
        self.divergence = settings.divergence
        self.n = model.nx // 2
        samples = len(inner.plan.u_samples)
        self.estimates = np.full((samples, model.nx), np.nan)
        self.nis = np.full(samples, np.nan)
        self.diverged_at = -1

    def statistics(self) -> dict[str, Array]:
        """The inner controller's, with the estimate (``estimate_1`` ... ``estimate_2n``, the state's order) and
        the normalised innovation (``estimator_nis``) per sample."""
        out = dict(super().statistics())
        out.update({f"estimate_{i + 1}": self.estimates[:, i] for i in range(self.estimates.shape[1])})
        out["estimator_nis"] = self.nis
        return out

    def step(self, k: int, y: Array) -> Array:
        y = np.asarray(y, float)
        if k == 0:  # the first measurement places the arm; its velocities are the start's (at rest)
            self.filter.x[:self.n] = y[:self.n]
        if self.diverged_at < 0:
            self.filter.update(y[:len(self.filter.H)])  # what the filter measures: the positions first
            self.nis[k] = self.filter.nis
            if not self.filter.nis <= self.divergence:
                self.diverged_at = k
        x = self.filter.x.copy() if self.diverged_at < 0 else y
        self.estimates[k] = x
        u = np.asarray(self.inner.step(k, x), dtype=float)
        if self.diverged_at < 0:
            self.filter.predict(u)
        return u


__all__ = ["Estimated", "EstimatorSettings", "KalmanFilter", "kalman_filter", "measurement_matrix",
           "positive_definite"]
