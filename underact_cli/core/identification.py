"""Identifying a planar arm's parameters from recordings: the inverse dynamics linear in its parameters.

A rigid arm's inverse dynamics is linear in each link's mass ``m_i``, first moments ``m_i r_i`` (along the
link) and ``m_i o_i`` (off its line), and inertia about its joint ``J_i = I_i + m_i (r_i^2 + o_i^2)``, and in
the joints' friction and the motors' rotor inertia, the lengths ``l_i`` known:

    tau = Y(q, q', q'') p                                           (n,) = (n, n_p) (n_p,)

:func:`regressor` gives ``Y`` from :class:`~.models.PlanarArm`'s own model (its coupling matrices in absolute
angles, ``theta = cumsum(q)``): with ``D_jk = theta_j - theta_k``, ``omega = cumsum(q')``,
``alpha = cumsum(q'')``, the generalised force on absolute angle ``j`` is

    f_j = sum_k C_jk (cos D_jk alpha_k + sin D_jk omega_k^2) + S_jk (sin D_jk alpha_k - cos D_jk omega_k^2)
          + G_j cos theta_j - H_j sin theta_j

with ``C_jj = J_j + l_j^2 sum_{i>j} m_i``, ``C_jk = l_a m_b r_b + l_a l_b sum_{i>b} m_i`` (``a < b`` the two
of ``j, k``), ``S_ab = -S_ba = l_a m_b o_b``, ``G_j = g (m_j r_j + l_j sum_{i>j} m_i)``, ``H_j = g m_j o_j``;
then ``tau = L^T f + I_r V^T V q'' + b q' + c tanh(q'/eps)`` (``L^T``: suffix sums over the joints, ``V`` the
rotors' kinematics of :meth:`~.models.PlanarArm.rotor_matrix`, the gear ratio and ``eps`` known).

Not every parameter is seen: the first link's mass moves nothing (its joint is fixed to the base), and
without gravity the first moments enter only in combinations. :func:`base_parameters` finds the
identifiable combinations (the base parameters) from the regressor itself, by a QR decomposition with column
pivoting of ``Y`` stacked over random states (Gautier's numerical method); :func:`fit` solves the least
squares with physical bounds for the parameters, the unseen ones held at a prior, and reports the base
parameters with their standard errors and the condition number.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import qr
from scipy.optimize import lsq_linear

from .discretization import DiscreteModel
from .models import PlanarArm
from .models.base import smoothed_friction
from .signals import Derivatives, FilterSettings, derivatives, lowpass, shortest

Array = NDArray[np.float64]

#: Each link's inertial parameters, in the order of :func:`parameter_names`.
LINK_PARAMETERS = ("mass", "first_moment", "offset_moment", "joint_inertia")
#: Each joint's friction parameters.
JOINT_PARAMETERS = ("viscous", "dry")
#: Columns of a regressor whose norm relative to the largest is below this are unseen by the data.
UNSEEN = 1e-9
#: A base parameter is not excited by data where its share of the base regressor's column, independent of
#: the others, is below this (:func:`unexcited`).
EXCITATION = 1e-3


def parameter_names(arm: PlanarArm) -> list[str]:
    """The names of the parameters ``p``, (n_p,): per link ``mass_i`` [kg], ``first_moment_i`` (``m r``,
    [kg m]), ``offset_moment_i`` (``m o``, [kg m]), ``joint_inertia_i`` (``I + m (r^2 + o^2)``, [kg m^2]);
    per joint ``viscous_i`` [N m s/rad], ``dry_i`` [N m]; then ``motor_inertia`` [kg m^2]."""
    n = range(1, arm.n + 1)
    return ([f"{p}_{i}" for i in n for p in LINK_PARAMETERS] + [f"{p}_{i}" for i in n for p in JOINT_PARAMETERS]
            + ["motor_inertia"])


def physical_parameters(arm: PlanarArm) -> Array:
    """The arm's parameters ``p`` in the order of :func:`parameter_names`, (n_p,)."""
    inertial = [[link.mass, link.mass * link.com, link.mass * link.com_offset,
                 link.inertia + link.mass * (link.com**2 + link.com_offset**2)] for link in arm.links]
    friction = [[link.viscous, link.dry] for link in arm.links]
    return np.array([*np.ravel(inertial), *np.ravel(friction), arm.motor_inertia])


def arm_with_parameters(arm: PlanarArm, p: Array) -> PlanarArm:
    """``arm`` with the parameters ``p`` (:func:`parameter_names`): each link's mass, centre of mass
    ``r = (m r) / m``, offset ``o = (m o) / m`` and inertia about it ``I = J - m (r^2 + o^2)``.

    Raises
    ------
    ValueError
        Naming the first link whose mass is not positive.
    """
    p = np.asarray(p, dtype=float)
    links = []
    for i, link in enumerate(arm.links):
        m, mr, mo, J = p[4 * i:4 * i + 4]
        b, c = p[4 * arm.n + 2 * i:4 * arm.n + 2 * i + 2]
        if not m > 0:
            raise ValueError(f"mass_{i + 1}: a link's mass must be positive (got {m:g})")
        r, o = mr / m, mo / m
        links.append(replace(link, mass=m, com=r, com_offset=o, inertia=J - m * (r**2 + o**2), viscous=b, dry=c))
    return replace(arm, links=tuple(links), motor_inertia=float(p[-1]))


def regressor(arm: PlanarArm, q: Array, qd: Array, qdd: Array) -> Array:
    """``Y`` of ``tau = Y p`` at each sample (see the module docstring).

    Parameters
    ----------
    arm : PlanarArm
        Its lengths, gravity, friction smoothing and gear ratio are used; its other parameters are not.
    q, qd, qdd : ndarray, shape (N, n)
        Joint angles [rad], velocities [rad/s] and accelerations [rad/s^2].

    Returns
    -------
    ndarray, shape (N, n, n_p)
        Every joint's torque per unit of each parameter [N m per unit].
    """
    q, qd, qdd = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (q, qd, qdd))
    N, n = q.shape
    lengths = np.array([link.length for link in arm.links])
    theta, omega, alpha = np.cumsum(q, 1), np.cumsum(qd, 1), np.cumsum(qdd, 1)
    delta = theta[:, :, None] - theta[:, None, :]  # (N, j, k)
    w2 = omega[:, None, :] ** 2
    c_term = np.cos(delta) * alpha[:, None, :] + np.sin(delta) * w2  # coefficient of C_jk in f_j
    s_term = np.sin(delta) * alpha[:, None, :] - np.cos(delta) * w2  # coefficient of S_jk in f_j
    g = arm.gravity
    f = np.zeros((N, n, 4 * n))  # the generalised forces on the absolute angles per inertial parameter
    for i in range(n):
        column = 4 * i
        for j in range(i):  # mass_i: C_jk for j, k < i and G_j for j < i
            f[:, j, column] = lengths[j] * (c_term[:, j, :i] @ lengths[:i]) + g * lengths[j] * np.cos(theta[:, j])
        for a in range(i):  # first_moment_i: C_ai, C_ia; offset_moment_i: S_ai, S_ia
            f[:, a, column + 1] += lengths[a] * c_term[:, a, i]
            f[:, i, column + 1] += lengths[a] * c_term[:, i, a]
            f[:, a, column + 2] += lengths[a] * s_term[:, a, i]
            f[:, i, column + 2] -= lengths[a] * s_term[:, i, a]
        f[:, i, column + 1] += g * np.cos(theta[:, i])  # G_i
        f[:, i, column + 2] -= g * np.sin(theta[:, i])  # H_i
        f[:, i, column + 3] = alpha[:, i]  # joint_inertia_i: C_ii
    Y = np.zeros((N, n, 6 * n + 1))
    Y[:, :, :4 * n] = np.cumsum(f[:, ::-1], axis=1)[:, ::-1]  # L^T f: suffix sums over the joints
    for i in range(n):  # the model's own friction law per unit of each coefficient
        Y[:, i, 4 * n + 2 * i] = smoothed_friction(qd[:, i], 1.0, 0.0, arm.friction_smoothing)
        Y[:, i, 4 * n + 2 * i + 1] = smoothed_friction(qd[:, i], 0.0, 1.0, arm.friction_smoothing)
    rotors = replace(arm, motor_inertia=1.0).rotor_matrix()
    Y[:, :, -1] = qdd @ rotors.T
    return Y


@dataclass(frozen=True)
class Regression:
    """One recording made ready to fit: ``tau = Y p`` sample by sample (:func:`regression`).

    Attributes
    ----------
    signals : Derivatives
        The filtered motion and torques (of ``signal_cutoff`` with parallel filtering), for a replay.
    Y : ndarray, shape (N, n, n_p)
        The regressor, its columns filtered as the torques are.
    tau : ndarray, shape (N, n)
        The torques, filtered as the regressor is [N m].
    """

    signals: Derivatives
    Y: Array
    tau: Array


def regression(arm: PlanarArm, t: Array, q: Array, tau: Array, settings: FilterSettings) -> Regression:
    """The regression of one recording, filtered as ``settings`` say (:class:`~.signals.FilterSettings`: with
    ``parallel``, the regressor of the positions low-passed at ``signal_cutoff`` and then its columns and the
    torques low-passed at ``cutoff``, else the regressor of the signals low-passed at ``cutoff``).

    Raises
    ------
    ValueError
        As :func:`~.signals.derivatives`.
    """
    if not settings.parallel:
        d = derivatives(t, q, tau, settings)
        return Regression(d, regressor(arm, d.q, d.qd, d.qdd), d.tau)
    d = derivatives(t, q, tau, replace(settings, cutoff=settings.signal_cutoff))  # the ends cut off here: the
    if len(d.t) < shortest(settings):
        raise ValueError(f"time: {t[-1] - t[0]:.3g} s of recording leave {len(d.t)} samples after trimming "
                         f"{settings.trim:g} s at each end, too few for the order-{settings.order} filter (at least "
                         f"{shortest(settings)})")
    Y = regressor(arm, d.q, d.qd, d.qdd)  # signals' filter starts from rest there, and the regressor is not linear
    dt = float(np.median(np.diff(d.t)))  # in them; the regression's low-pass is linear and alike on both sides
    Y_f = lowpass(Y.reshape(len(Y), -1), dt, settings).reshape(Y.shape)
    return Regression(d, Y_f, lowpass(d.tau, dt, settings))


@dataclass(frozen=True)
class BaseParameters:
    """The identifiable combinations of the parameters (see :func:`base_parameters`).

    Attributes
    ----------
    independent : ndarray of int, shape (n_b,)
        The parameters that stand for the base parameters.
    combination : ndarray, shape (n_b, n_p)
        ``p_base = combination @ p``: each base parameter is its own parameter plus the multiples of the
        dependent ones that the data cannot tell from it.
    unseen : ndarray of int
        Parameters whose column of the regressor is zero: nothing moves them.
    names : list of str
        Each base parameter as its combination, ``joint_inertia_1 - 0.2 first_moment_1``.
    """

    independent: NDArray[np.int64]
    combination: Array
    unseen: NDArray[np.int64]
    names: list[str]


def base_parameters(Y: Array, names: list[str], tolerance: float = 1e-8) -> BaseParameters:
    """The base parameters of a stacked regressor (QR with column pivoting, Gautier's numerical method).

    Parameters
    ----------
    Y : ndarray, shape (rows, n_p)
        A regressor stacked over samples and joints, rich enough to show every combination (random states).
    names : list of str
        The parameters' names (:func:`parameter_names`).
    tolerance : float
        Relative size of ``R``'s diagonal below which a column depends on those before it.

    Returns
    -------
    BaseParameters
    """
    scale = np.linalg.norm(Y, axis=0)
    unseen = np.flatnonzero(scale <= UNSEEN * scale.max())
    _, R, order = qr(Y / np.where(scale > 0, scale, 1.0), mode="economic", pivoting=True)
    rank = int(np.sum(np.abs(np.diag(R)) > tolerance * abs(R[0, 0])))
    independent, dependent = order[:rank], order[rank:]
    beta = np.linalg.solve(R[:rank, :rank], R[:rank, rank:])  # Y_dep = Y_ind beta (in scaled columns)
    beta = beta * scale[dependent][None, :] / scale[independent][:, None]
    combination = np.zeros((rank, Y.shape[1]))
    combination[np.arange(rank), independent] = 1.0
    combination[:, dependent] = np.where(np.abs(beta) > tolerance, beta, 0.0)
    keep = np.argsort(independent)
    combination, independent = combination[keep], independent[keep]
    labels = [names[i] + "".join(f" {'-' if combination[b, j] < 0 else '+'} {abs(combination[b, j]):.6g} {names[j]}"
                                 for j in dependent if combination[b, j] != 0.0 and j not in unseen)
              for b, i in enumerate(independent)]
    return BaseParameters(independent, combination, np.sort(unseen), labels)


def structural_base(arm: PlanarArm, names: list[str] | None = None, free: NDArray[np.bool_] | None = None,
                    samples: int = 200, seed: int = 0) -> BaseParameters:
    """The base parameters the arm's structure allows: those of its regressor at random states (angles over
    the whole circle, velocities and accelerations of a few rad/s and rad/s^2), of the ``free`` parameters
    (default: all)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (samples, arm.n))
    qd, qdd = rng.normal(0.0, 3.0, (samples, arm.n)), rng.normal(0.0, 10.0, (samples, arm.n))
    Y = stacked(regressor(arm, q, qd, qdd))
    free = np.ones(Y.shape[1], bool) if free is None else free
    names = parameter_names(arm) if names is None else names
    return base_parameters(Y[:, free], [n for n, f in zip(names, free) if f])


def unexcited(Y: Array, structural: BaseParameters, tolerance: float = EXCITATION) -> list[str]:
    """The base parameters that the arm's structure lets data identify but the data ``Y`` do not move.

    Parameters
    ----------
    Y : ndarray, shape (rows, n_free)
        The stacked regressor of the recordings, the free parameters' columns.
    structural : BaseParameters
        :func:`structural_base` of the same free parameters.
    tolerance : float
        A base parameter whose column, once those it pivots after are taken out, keeps less than this share
        of its own norm is not excited.

    Returns
    -------
    list of str
        The names (:attr:`BaseParameters.names`) of the parameters the data leave undetermined, in the order
        of the structure's base parameters.
    """
    Yb = Y[:, structural.independent]
    scale = np.linalg.norm(Yb, axis=0)
    dead = scale <= UNSEEN * max(scale.max(), 1e-300)
    _, R, order = qr(Yb / np.where(dead, 1.0, scale), mode="economic", pivoting=True)
    weak = np.abs(np.diag(R)) < tolerance
    lost = set(order[weak].tolist()) | set(np.flatnonzero(dead).tolist())
    return [structural.names[i] for i in sorted(lost)]


@dataclass(frozen=True)
class IdentificationResult:
    """What :func:`fit` found.

    Attributes
    ----------
    parameters : ndarray, shape (n_p,)
        The fitted parameters (the unseen ones and those fixed at the prior's values).
    base : BaseParameters
        The identifiable combinations.
    base_values, standard_errors : ndarray, shape (n_b,)
        The base parameters and their standard errors (``sigma^2 (Y_b^T Y_b)^-1``, ``sigma`` the residual's
        RMS), of the base parameters the fit was free to move.
    condition : float
        Condition number of the base regressor (its columns scaled to unit norm).
    residual_rms : float
        RMS of ``tau - Y p`` over every sample and joint [N m].
    """

    parameters: Array
    base: BaseParameters
    base_values: Array
    standard_errors: Array
    condition: float
    residual_rms: float


#: Lower bounds of the parameters by kind: a centre of mass on its link's forward side (as a robot config
#: declares it), either side of its line.
_LOWER = {"mass": 0.0, "first_moment": 0.0, "offset_moment": -np.inf, "joint_inertia": 0.0, "viscous": 0.0,
          "dry": 0.0, "motor_inertia": 0.0}


def fit(arm: PlanarArm, Y: Array, tau: Array, fixed: set[str] = frozenset(), prior_weight: float = 1e-9,
        base: BaseParameters | None = None) -> IdentificationResult:
    """The least-squares parameters of ``tau = Y p`` within physical bounds.

    Masses, inertias about the joints, friction and the rotor inertia are kept non-negative; the parameters
    named in ``fixed`` keep ``arm``'s values; the combinations the data cannot see stay at ``arm``'s values
    (a weight ``prior_weight`` relative to the data on the distance to them, which moves nothing the data
    determine).

    Parameters
    ----------
    arm : PlanarArm
        The prior: its lengths and smoothing define ``Y``, its parameters the values held.
    Y : ndarray, shape (rows, n_p)
        The regressor stacked over samples and joints (:func:`regressor`, reshaped).
    tau : ndarray, shape (rows,)
        The measured torques in the same order [N m].
    fixed : set of str
        Parameter names (:func:`parameter_names`) held at the prior's values.
    prior_weight : float
        See above.
    base : BaseParameters, optional
        The base parameters of the free parameters to report (:func:`structural_base`: named as the arm's
        structure allows); default: those of ``Y`` itself.

    Returns
    -------
    IdentificationResult
    """
    names = parameter_names(arm)
    unknown = set(fixed) - set(names)
    if unknown:
        raise ValueError(f"fixed: no parameter {sorted(unknown)[0]!r}; the parameters: {', '.join(names)}")
    prior = physical_parameters(arm)
    free = np.array([name not in fixed for name in names])
    rhs = tau - Y[:, ~free] @ prior[~free]
    Yf = Y[:, free]
    scale = np.linalg.norm(Yf, axis=0)
    seen = scale > UNSEEN * scale.max()
    scale = np.where(seen, scale, scale.max())
    lam = prior_weight * scale.max()
    A = np.vstack([Yf / scale, lam * np.eye(free.sum()) / scale])  # the unknowns are p * scale
    b = np.concatenate([rhs, lam * prior[free]])
    lower = np.array([_LOWER[name.rsplit("_", 1)[0] if name != "motor_inertia" else name] for name in names])
    solution = lsq_linear(A, b, bounds=(lower[free] * scale, np.full(free.sum(), np.inf)), method="bvls")
    p = prior.copy()
    p[free] = np.where(seen, solution.x / scale, prior[free])  # what nothing moves stays at the prior exactly
    residual = tau - Y @ p
    base = base if base is not None else base_parameters(Yf, [n for n, f in zip(names, free) if f])
    Yb = Yf[:, base.independent]  # Y_f p = Y_ind (p_ind + beta p_dep): the base parameters' regressor
    unit = Yb / np.linalg.norm(Yb, axis=0)
    sigma2 = float(residual @ residual) / max(len(tau) - len(base.independent), 1)
    covariance = sigma2 * np.linalg.inv(Yb.T @ Yb)
    return IdentificationResult(p, base, base.combination @ p[free], np.sqrt(np.diag(covariance)),
                                float(np.linalg.cond(unit)), float(np.sqrt(np.mean(residual**2))))


def replay_error(arm: PlanarArm, t: Array, q: Array, qd: Array, tau: Array,
                 horizons: tuple[float, ...] = (0.1, 0.5, 1.0), every: float = 0.5) -> dict[float, Array]:
    """How far the model drifts replayed open loop: from the measured state at the start of each window (one every
    ``every`` seconds), the arm integrated under the measured torques (each held over its sample, one RK4 step
    per sample), its angles against the measured ones after each horizon.

    Parameters
    ----------
    arm : PlanarArm
        The model; every joint is driven by its measured torque (its active/passive pattern is not used).
    t : ndarray, shape (N,)
        Uniformly sampled times [s].
    q, qd, tau : ndarray, shape (N, n)
        Measured (filtered) angles [rad], velocities [rad/s] and torques [N m].
    horizons : tuple of float
        [s].
    every : float
        Time between two windows' starts [s].

    Returns
    -------
    dict
        Horizon [s] -> the largest joint's angle error [rad] at that horizon of each window that the record
        holds, (n_windows,) (empty where the record is shorter than the longest horizon).
    """
    driven = replace(arm, links=tuple(replace(link, active=True) for link in arm.links), input_mode="torque")
    dt = float(np.median(np.diff(t)))
    steps = [int(round(h / dt)) for h in horizons]
    model = DiscreteModel(driven, dt, 1)
    errors: dict[float, list[float]] = {h: [] for h in horizons}
    for start in range(0, len(t) - max(steps), max(1, int(round(every / dt)))):
        X = model.trajectory(np.concatenate([q[start], qd[start]]), tau[start:start + max(steps)])
        for h, k in zip(horizons, steps):
            errors[h].append(float(np.max(np.abs(X[k, :arm.n] - q[start + k]))))
    return {h: np.array(e) for h, e in errors.items()}


def stacked(Y: Array) -> Array:
    """A regressor of shape (N, n, n_p) as (N n, n_p), joint by joint within each sample."""
    return Y.reshape(-1, Y.shape[-1])


__all__ = ["BaseParameters", "IdentificationResult", "Regression", "arm_with_parameters", "base_parameters", "fit",
           "parameter_names", "physical_parameters", "regression", "regressor", "replay_error", "stacked",
           "structural_base", "unexcited"]
