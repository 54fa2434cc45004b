"""State estimation: an extended Kalman filter on the controllers' own discrete model.

The filter predicts with the model's zero-order-hold map and its exact Jacobian ``A = d f / d x`` (the same
sensitivities the controllers use, eq. 3) under the inputs the controller actually sent, and corrects with what
the sensors measure (the positions, and the velocities where a sensor gives them):

    x-  = f(x+, u),                    P-  = A P+ A^T + Q                         (predict)
    nu  = y - H x-,                    S   = H P- H^T + R,   K = P- H^T S^-1
    x+  = x- + K nu,                   P+  = (I - K H) P- (I - K H)^T + K R K^T   (update, Joseph form)

``nu^T S^-1 nu`` (the normalised innovation, chi-square with ``len(y)`` degrees of freedom for a consistent
filter) tells when the filter has lost the plant: :class:`Estimated` stops trusting it there and says so.

A measurement that arrives ``L`` samples late is the state of ``k - L``: the filter then runs on that delayed
timeline (it is corrected by the measurement of ``x_{k-L}`` and predicted under the input sent at ``k - L``),
and its estimate is carried to the present through the inputs sent since, with the model. Where the delay is
not known, a bank of such filters, one per candidate delay, runs side by side, and the estimate is that of the
candidate whose innovations are the likeliest lately (multiple-model estimation): the score of each is its
negative log-likelihood ``nu^T S^-1 nu + ln det S``, summed with exponential forgetting.

What adds to the input sent (a push on a driven joint, a motor that lags) can be estimated with the state, as a
random walk ``d`` in the augmented state ``[x, d]``, predicted as ``[f(x, u + d), d]`` with the Jacobian
``[[A, B], [0, I]]`` (:meth:`DiscreteModel.step_states`), and taken off the input sent: a disturbance
observer, whose integral action holds an arm under a constant push without offset.
On a linear model with Gaussian noises this is the Kalman filter, the minimum-variance estimator
(tests/test_estimation.py checks its covariance against the Riccati equation's and against Monte Carlo).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .closed_loop import within
from .controllers import Controller, Wrapped
from .discretization import DiscreteModel
from .models.scratch import jit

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
    delays : tuple of float
        The measurement delays the estimator considers [s], whole multiples of ``T_S``: one is a known delay,
        several a bank that picks the likeliest online.
    memory : float
        The time constant [s] over which the bank's scores forget.
    disturbance : float
        The actuators' disturbance, what adds to the input sent (a push on a driven joint, an unmodelled
        friction, a motor that lags): a random walk of this standard deviation per sample [the input's unit,
        N m], estimated with the state (the module docstring); 0: none.
    compensate : bool
        Send the input less the estimated disturbance (a disturbance observer); else the estimate serves the
        state's prediction alone.
    prune : float
        A candidate whose score exceeds the best's by this (a likelihood ratio of ``exp(prune / 2)``) is
        dropped for the rest of the run. The delay is taken as constant: at the motion's end the bank keeps its
        likeliest candidate alone (at rest the candidates explain the measurements alike, and a push after the
        motion, which no delay explains, must not choose one), so that it costs what one filter costs there.
    """

    process_position: float | Array = 1e-4
    process_velocity: float | Array = 1e-2
    measurement_position: float | Array = 1e-3
    measurement_velocity: float | Array | None = None
    initial_position: float | Array = 1e-2
    initial_velocity: float | Array = 1e-1
    divergence: float = 1e4
    delays: tuple[float, ...] = (0.0,)
    memory: float = 0.1
    prune: float = 200.0
    disturbance: float = 0.0
    compensate: bool = False


def measurement_matrix(nx: int, velocities: bool) -> Array:
    """``H``: the positions, and the velocities too where measured, (n or 2n, 2n)."""
    n = nx // 2
    return np.eye(nx) if velocities else np.eye(nx)[:n]


class KalmanFilter:
    """The extended Kalman filter of the module docstring on ``model``; ``count`` of them side by side (a
    bank: the same model and noises, each its own estimate and covariance, updated in one vectorised step).

    Parameters
    ----------
    model : DiscreteModel or object
        Any model with :meth:`DiscreteModel.step_states` (each filter's state one sample on, in place, with its
        Jacobian; a linear model in the tests).
    Q, R : ndarray, shape (nx, nx), (ny, ny)
        Process and measurement noise covariances, positive definite.
    H : ndarray, shape (ny, nx)
        What is measured.
    x0 : ndarray, shape (nx,)
        The initial estimate (of every filter).
    P0 : ndarray, shape (nx, nx)
        Its covariance.
    count : int
        Filters in the bank.

    Attributes
    ----------
    xs, Ps : ndarray, shape (count, nx), (count, nx, nx)
        The estimates and their covariances; :attr:`x`, :attr:`P` the first's.
    nis, log_det : ndarray, shape (count,)
        Each filter's last normalised innovation ``nu^T S^-1 nu`` and ``ln det S``.

    Raises
    ------
    ValueError
        Naming the covariance that is not symmetric positive definite, or a shape that does not fit.
    """

    def __init__(self, model: object, Q: Array, R: Array, H: Array, x0: Array, P0: Array, count: int = 1) -> None:
        nx = len(x0)
        for name, M, size in (("Q", Q, nx), ("R", R, H.shape[0]), ("P0", P0, nx)):
            positive_definite(name, M, size)
        if H.shape[1] != nx:
            raise ValueError(f"H: {H.shape[1]} columns for a state of {nx}")
        self.model, self.Q, self.R, self.H = model, np.asarray(Q, float), np.asarray(R, float), np.asarray(H, float)
        self.xs = np.tile(np.asarray(x0, float), (count, 1))
        self.Ps = np.tile(np.asarray(P0, float), (count, 1, 1))
        self.nis, self.log_det = np.zeros(count), np.zeros(count)
        self._A = np.empty((count, nx, nx))

    @property
    def x(self) -> Array:
        """The first filter's estimate, shape (nx,) (a view: writing it writes the filter's)."""
        return self.xs[0]

    @property
    def P(self) -> Array:
        """The first filter's covariance, shape (nx, nx)."""
        return self.Ps[0]

    def predict(self, u: Array, which: Array | None = None) -> None:
        """The estimates and their covariances one sample on.

        Parameters
        ----------
        u : ndarray, shape (n_u,) or (count, n_u)
            The input sent, held over the sample (one for all filters, or one each).
        which : ndarray of int, optional
            The filters to predict (the others stay); all by default.
        """
        count = len(self.xs)
        u = np.asarray(u, dtype=np.float64)
        u = np.ascontiguousarray(np.tile(u, (count, 1)) if u.ndim < 2 else u)
        which = np.arange(count) if which is None else np.asarray(which, dtype=np.int64)
        self.model.step_states(self.xs, u, which, self._A)  # type: ignore[attr-defined]
        _propagate(self.Ps, self._A, self.Q, which)

    def update(self, y: Array, which: Array | None = None) -> None:
        """The estimates corrected by the same measurement; sets :attr:`nis` and :attr:`log_det` (NaN for a
        filter not corrected).

        Parameters
        ----------
        y : ndarray, shape (ny,)
            What ``H`` measures of the state.
        which : ndarray of int, optional
            The filters to correct; all by default.
        """
        count = len(self.xs)
        which = np.arange(count) if which is None else np.asarray(which, dtype=np.int64)
        self.nis, self.log_det = np.full(count, np.nan), np.full(count, np.nan)  # new: a caller may keep the last
        _update(self.xs, self.Ps, self.H, self.R, np.ascontiguousarray(y, dtype=np.float64), which, self.nis,
                self.log_det)


@jit
def _propagate(Ps: Array, A: Array, Q: Array, which: Array) -> None:  # pragma: no cover (compiled)
    """``P = A P A^T + Q`` of the filters ``which``, in place."""
    for i in which:
        Ps[i] = A[i] @ Ps[i] @ A[i].T + Q


@jit
def _update(xs: Array, Ps: Array, H: Array, R: Array, y: Array, which: Array, nis: Array,
            log_det: Array) -> None:  # pragma: no cover (compiled)
    """The update of the module docstring (Joseph form) of the filters ``which``, in place, and each one's
    ``nu^T S^-1 nu`` and ``ln det S``."""
    eye = np.eye(xs.shape[1])
    for i in which:
        P = Ps[i]
        nu = y - H @ xs[i]
        PHt = P @ H.T
        S = H @ PHt + R
        L = np.linalg.cholesky(S)
        K = np.linalg.solve(S, PHt.T).T  # P H^T S^-1 (S, P symmetric)
        xs[i] += K @ nu
        I_KH = eye - K @ H
        Ps[i] = I_KH @ P @ I_KH.T + K @ R @ K.T
        nis[i] = nu @ np.linalg.solve(S, nu)
        log_det[i] = 2.0 * np.log(np.diag(L)).sum()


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


def kalman_filter(model: DiscreteModel, settings: EstimatorSettings, x0: Array, count: int = 1) -> KalmanFilter:
    """The filter of ``settings`` on the controllers' ``model``, started at ``x0``; ``count`` of them. With
    ``settings.disturbance`` its state is ``[x, d]`` (the module docstring), ``d`` starting at 0 with the
    uncertainty of one sample's walk."""
    n = model.nx // 2
    velocities = settings.measurement_velocity is not None
    walk = [settings.disturbance] * model.n_u if settings.disturbance > 0 else []

    def variances(*stds: float | Array | None, extra: list[float] = walk) -> Array:
        return np.diag(np.concatenate([np.broadcast_to(np.asarray(s, float) ** 2, n) for s in stds
                                       if s is not None] + [np.square(extra)]))

    H = measurement_matrix(model.nx, velocities)
    return KalmanFilter(model,
                        variances(settings.process_position, settings.process_velocity),
                        variances(settings.measurement_position, settings.measurement_velocity, extra=[]),
                        np.hstack([H, np.zeros((len(H), len(walk)))]), np.r_[x0, np.zeros(len(walk))],
                        variances(settings.initial_position, settings.initial_velocity), count)


#: The largest normalised innovation a sample adds to a candidate delay's score: beyond it, the measurement is
#: an outlier of every candidate (a push, a slip: what no delay explains), not evidence for one of them.
OUTLIER = 25.0


@jit
def _scored(nis: Array, log_det: Array, alive: Array, scores: Array, forget: float, prune: float,
            keep_one: bool) -> int:  # pragma: no cover (compiled)
    """The candidates' scores updated in place, ``-2 ln(likelihood)`` of each sample summed with forgetting
    (outliers capped at :data:`OUTLIER`), and the likeliest candidate; with several alive, those beyond
    ``prune`` of the likeliest (all but it with ``keep_one``) dropped (an infinite score)."""
    for i in alive:
        surprise = nis[i] if not nis[i] > OUTLIER else OUTLIER  # np.minimum's: a NaN stays
        scores[i] = forget * scores[i] + (surprise + log_det[i])
    best = np.argmin(scores)
    if len(alive) > 1:
        bar = scores[best] + prune
        for i in range(len(scores)):
            if scores[i] > bar or (keep_one and i != best):
                scores[i] = np.inf
    return best


class Estimated(Wrapped):
    """A controller fed the filter's estimate instead of the raw measurement: at each sample the measurement
    corrects the prediction, ``inner`` acts on the estimate, and the filter predicts the next sample under the
    input sent. Where the normalised innovation exceeds ``settings.divergence`` the filter is marked diverged
    (:attr:`diverged_at`) and the raw measurement is passed on from there. With measurement delays among
    ``settings.delays`` the filters run on the delayed timelines of the module docstring. With
    ``settings.disturbance`` the filter estimates the actuators' disturbance too, and with
    ``settings.compensate`` the input sent is ``inner``'s less that estimate (within the plan's limits).

    Parameters
    ----------
    inner : Controller
        Any controller (FF, EL, NO, LQR, a holder after another).
    model : DiscreteModel
        The controllers' model at ``T_S``.
    settings : EstimatorSettings
        The filter's noise model and the delays it considers.
    x0 : ndarray, shape (2n,)
        The state the filter starts from (the plan's start); its positions are replaced by the first
        measurement's.
    """

    def __init__(self, inner: Controller, model: DiscreteModel, settings: EstimatorSettings, x0: Array) -> None:
        super().__init__(inner)
        self.model = model
        self.lags = np.array([round(d / model.dt) for d in settings.delays])  # each candidate's, in samples
        self._delays, self._longest = self.lags * model.dt, int(self.lags.max())
        self.filter = kalman_filter(model, settings, x0, len(self.lags))
        self.scores = np.zeros(len(self.lags))
        self.forget = float(np.exp(-model.dt / settings.memory))
        self.prune = settings.prune
        self.alive = np.arange(len(self.lags))  # the candidates not yet dropped
        self.decided = inner.plan.motion_samples  # the sample from which one candidate is kept
        self.divergence = settings.divergence
        self.n = model.nx // 2
        self.compensate = settings.compensate and settings.disturbance > 0
        samples = len(inner.plan.u_samples)
        self.sent = np.zeros((samples, model.n_u))
        self.estimates = np.full((samples, self.filter.H.shape[1]), np.nan)  # [x, d]
        self.nis = np.full(samples, np.nan)
        self.delay = np.full(samples, np.nan)
        self.diverged_at = -1

    def statistics(self) -> dict[str, Array]:
        """The inner controller's, with the estimate (``estimate_1`` ... ``estimate_2n``, the state's order),
        the actuators' disturbance (``disturbance_1`` ... per input, where estimated), the normalised innovation
        (``estimator_nis``) and the delay it assumes [s] (``estimator_delay``) per sample."""
        out = dict(super().statistics())
        nx = self.model.nx
        out.update({f"estimate_{i + 1}": self.estimates[:, i] for i in range(nx)})
        out.update({f"disturbance_{i + 1}": self.estimates[:, nx + i] for i in range(self.estimates.shape[1] - nx)})
        out["estimator_nis"] = self.nis
        out["estimator_delay"] = self.delay
        return out

    def _present(self, k: int, best: int) -> Array:
        """Filter ``best``'s estimate ``[x, d]`` carried from its timeline to ``t_k`` through the inputs sent
        since (and the disturbance, held)."""
        first, nx = max(k - int(self.lags[best]), 0), self.model.nx
        z = self.filter.xs[best].copy()
        if first < k:
            d = z[nx:] if len(z) > nx else 0.0
            z[:nx] = self.model.trajectory(z[:nx], self.sent[first:k] + d)[-1]
        return z

    def _correct(self, k: int, y: Array) -> int:
        """Every candidate corrected by ``y``, the scores and the bank's dropped candidates updated; the
        likeliest candidate."""
        f = self.filter
        f.update(y[:len(f.H)], self.alive)  # each filter's measurement of its timeline's present
        decided = k >= self.decided  # the motion has told the delays apart: the likeliest is kept from here on
        best = _scored(f.nis, f.log_det, self.alive, self.scores, self.forget, self.prune, decided)
        if len(self.alive) > 1:
            self.alive = np.flatnonzero(np.isfinite(self.scores))
        return best

    def step(self, k: int, y: Array) -> Array:
        y = np.asarray(y, float)
        f = self.filter
        if k == 0:  # the first measurement places the arm; its velocities are the start's (at rest)
            f.xs[:, :self.n] = y[:self.n]
        best = 0
        if self.diverged_at < 0:
            best = self._correct(k, y)
            self.nis[k], self.delay[k] = f.nis[best], self._delays[best]
            if not f.nis[best] <= self.divergence:
                self.diverged_at = k
        nx, tracking = self.model.nx, self.diverged_at < 0
        z = self._present(k, best) if tracking else np.r_[y, np.zeros(len(self.estimates[k]) - nx)]
        self.estimates[k] = z
        u = np.array(self.inner.step(k, z[:nx]), dtype=float)
        if self.compensate and tracking:
            u -= z[nx:]
            within(u, *self._bounds)  # the plan's limits
        self.sent[k] = u
        if tracking and k >= self._longest:  # every candidate's timeline has started
            f.predict(self.sent[k - self.lags], self.alive)
        elif tracking:  # a timeline not yet started rests where the arm starts
            f.predict(self.sent[np.maximum(k - self.lags, 0)], self.alive[k - self.lags[self.alive] >= 0])
        return u


__all__ = ["Estimated", "EstimatorSettings", "KalmanFilter", "kalman_filter", "measurement_matrix",
           "positive_definite"]
