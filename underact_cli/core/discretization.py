"""Zero-order-hold discrete-time map ``x_{k+1} = f(x_k, u_k)`` (paper section III).

:class:`DiscreteModel` wraps a robot model and a sample time. One sample of
length ``dt`` is integrated by ``substeps`` classical RK4 steps with the input
held constant. The m-step map ``x_{k+m} = f^[m](x_k, u_k)`` (eq. 3) and its
exact Jacobians

    A = d f^[m] / d x_k       (2n, 2n)
    S = d f^[m] / d u_k       (2n, m n_u)

come from the compiled forward-sensitivity kernel
(:func:`underact_cli.core.kernels.rollout`). :func:`implied_torques` and
:func:`implied_torque_sensitivities` give the active joints' torques that a
motion implies (acceleration input) and their exact derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from . import kernels
from .errors import ROLLOUT_FAILURE, RolloutError
from .limits import InputLimits
from .models import Robot
from .sized_kernels import KernelSet, kernels_for
from .timing import Timing

Array = NDArray[np.float64]


@dataclass(frozen=True)
class LMResult:
    """Outcome of :meth:`DiscreteModel.lm_solve`.

    Attributes
    ----------
    r : ndarray, shape (m, n_u)
        The best input sequence found.
    residual_before, residual_after : float
        ``||e||`` at the given and at the returned ``r``.
    steps : int
        Steps tried.
    mu : float
        The damping reached (to continue from).
    """

    r: Array
    residual_before: float
    residual_after: float
    steps: int
    mu: float


class Rollout(NamedTuple):
    """What :meth:`DiscreteModel.rollout` returns: the m-step map and, where asked for, its Jacobians (eq. 3).

    Attributes
    ----------
    x : ndarray, shape (2n,)
        ``f^[m](x_0, u)``.
    A : ndarray, shape (2n, 2n), or None
        ``d f^[m] / d x_0`` (None without Jacobians).
    S : ndarray, shape (2n, m n_u), or None
        ``d f^[m] / d u``, column ``b n_u + i`` input ``i`` of value ``b`` (None without Jacobians).
    """

    x: Array
    A: Array | None
    S: Array | None


class ModelArguments(NamedTuple):
    """The model as the compiled kernels take it (the *model arguments* of :mod:`.kernels`).

    Attributes
    ----------
    kind : int
        Model id (0 planar arm, 1 cart-pole).
    mode : int
        0 torque input, 1 acceleration input.
    params : ndarray, shape (p,)
        The robot's parameters, see :meth:`~underact_cli.core.models.PlanarArm.kernel_param_names`.
    free : ndarray of int, shape (n_f,)
        Joints whose accelerations are solved for.
    known : ndarray of int, shape (n_k,)
        Joints whose accelerations are the input.
    inp : ndarray of int, shape (n,)
        Each joint's input index, -1 for a passive joint.
    n : int
        Joints.
    """

    kind: int
    mode: int
    params: Array
    free: NDArray[np.int64]
    known: NDArray[np.int64]
    inp: NDArray[np.int64]
    n: int


@dataclass(frozen=True)
class DiscreteModel:
    """Discrete-time map of a robot under zero-order hold.

    Parameters
    ----------
    robot : PlanarArm or CartPole
        The continuous-time model.
    dt : float
        Sample time [s] of one step of ``f``.
    substeps : int
        RK4 steps per sample; the integration step is ``dt / substeps``.
    passive_forces : bool
        The inputs are the robot's, then a generalised force on each passive joint [N m; N] (a plant pushed
        by hand); such a model integrates only (:meth:`trajectory`, :meth:`step`).
    """

    robot: Robot
    dt: float
    substeps: int = 4
    passive_forces: bool = False
    _kernel_args: ModelArguments = field(init=False, repr=False, compare=False)
    _sizes: tuple[int, int] = field(init=False, repr=False, compare=False)  # (nx, n_u), read per call
    _kernels: KernelSet = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.dt <= 0 or self.substeps < 1:
            raise ValueError("dt must be > 0 and substeps >= 1")
        r = self.robot
        active = r.active
        passive = np.setdiff1d(np.arange(r.n), active).astype(np.int64)
        torque = r.input_mode == "torque"
        free = np.arange(r.n, dtype=np.int64) if torque else passive
        known = np.zeros(0, dtype=np.int64) if torque else active
        inp = -np.ones(r.n, dtype=np.int64)
        inp[active] = np.arange(active.size)
        if self.passive_forces:  # the inputs after the active joints' are forces on the passive joints
            inp[passive] = active.size + np.arange(passive.size)
        mode = kernels.TORQUE if torque else kernels.ACCELERATION
        args = ModelArguments(r.kind, mode, r.kernel_params(), free, known, inp, r.n)
        object.__setattr__(self, "_kernel_args", args)
        object.__setattr__(self, "_kernels", kernels_for(args.kind, args.mode, free, known, inp, r.n))
        object.__setattr__(self, "_sizes", (2 * r.n, int(active.size + (passive.size if self.passive_forces else 0))))

    def __reduce__(self) -> tuple[type[DiscreteModel], tuple[Robot, float, int, bool]]:
        # rebuilt from its settings in another process: the compiled kernels are found there again (from the
        # on-disk caches), not pickled (a dispatcher pickled by value compiles afresh)
        return DiscreteModel, (self.robot, self.dt, self.substeps, self.passive_forces)

    @property
    def model_arguments(self) -> ModelArguments:
        """The robot as the compiled kernels take it (also what ``underact export`` writes)."""
        return self._kernel_args

    @property
    def kernels(self) -> KernelSet:
        """The compiled rollout, LM iterations and NO sample for this model's joint count
        (:func:`~.sized_kernels.kernels_for`)."""
        return self._kernels

    # -- sizes -------------------------------------------------------------
    @property
    def nx(self) -> int:
        """State dimension ``2 n``."""
        return self._sizes[0]

    @property
    def n_u(self) -> int:
        """Inputs per sample."""
        return self._sizes[1]

    @property
    def h(self) -> float:
        """RK4 step length [s]."""
        return self.dt / self.substeps

    def _inputs(self, u: Array) -> Array:
        u = np.asarray(u, dtype=np.float64)
        if u.ndim == 1 and self.n_u == 1:
            u = u[:, None]
        if u.ndim != 2 or u.shape[1] != self.n_u:
            raise ValueError(f"inputs must have shape (steps, {self.n_u}), got {u.shape}")
        return np.ascontiguousarray(u)

    # -- maps ----------------------------------------------------------------
    def rollout(self, x0: Array, u: Array, block_len: int = 1, jacobians: bool = True) -> Rollout:
        """The m-step map ``f^[m]`` and its Jacobians (eq. 3).

        Parameters
        ----------
        x0 : ndarray, shape (2n,)
            Initial state.
        u : ndarray, shape (m, n_u) or (m,)
            Input sequence; each value is held for ``block_len`` samples, so
            the map spans ``m * block_len`` samples.
        block_len : int
            Samples per input value (1 for the controller's map).
        jacobians : bool
            Compute ``A`` and ``S``.

        Returns
        -------
        Rollout
            The final state ``x`` and, with ``jacobians``, ``A`` and ``S``.
        """
        X, Z = self._run(x0, u, block_len, jacobians)
        if not jacobians:
            return Rollout(X[-1], None, None)
        return Rollout(X[-1], Z[:, : self.nx], Z[:, self.nx:])

    def trajectory(self, x0: Array, u: Array, block_len: int = 1) -> Array:
        """States at every sample.

        Parameters
        ----------
        x0 : ndarray, shape (2n,)
            Initial state.
        u : ndarray, shape (m, n_u) or (m,)
            Input sequence, each value held for ``block_len`` samples.
        block_len : int
            Samples per input value.

        Returns
        -------
        ndarray, shape (m * block_len + 1, 2n)
        """
        return self._run(x0, u, block_len, False)[0]

    def step(self, x: Array, u: Array | float) -> Array:
        """One sample ``f(x, u)`` (eq. 2).

        Parameters
        ----------
        x : ndarray, shape (2n,)
            State.
        u : ndarray, shape (n_u,), or float
            Input, held over the sample.

        Returns
        -------
        ndarray, shape (2n,)
        """
        return self.rollout(x, np.atleast_1d(np.asarray(u, float))[None, :], jacobians=False)[0]

    def step_states(self, xs: Array, us: Array, which: NDArray[np.int64], A: Array) -> None:
        """One sample of each of the states ``xs[i]``, ``i`` in ``which``, in place, with its Jacobian, unchecked
        (a filter bank's prediction: :func:`~.kernels.step_states`).

        Parameters
        ----------
        xs : ndarray, shape (count, 2n) or (count, 2n + n_u)
            States, C-contiguous float64; with ``n_u`` more columns, each state's input disturbance ``d``:
            ``[x, d] -> [f(x, u + d), d]``.
        us : ndarray, shape (count, n_u)
            Each state's input, C-contiguous float64, held over the sample.
        which : ndarray of int64
            The states to step.
        A : ndarray, shape (count, nz, nz)
            Written for the states stepped: ``d f / d x`` (eq. 3), or ``[[A, B], [0, I]]`` with the disturbance.

        Raises
        ------
        RolloutError
            Where a state became non-finite on the way.
        """
        if not self._kernels.step_states(*self._kernel_args, self.substeps, self.h, xs, us, which, A):
            raise RolloutError(ROLLOUT_FAILURE)

    def _run(self, x0: Array, u: Array, block_len: int, jacobians: bool) -> tuple[Array, Array]:
        if jacobians and self.passive_forces:
            raise ValueError("a model with forces on its passive joints integrates only (no Jacobians)")
        u = self._inputs(u)
        x0 = np.ascontiguousarray(x0, dtype=np.float64)
        if x0.shape != (self.nx,):
            raise ValueError(f"state must have shape ({self.nx},), got {x0.shape}")
        X = np.empty((u.shape[0] * block_len + 1, self.nx))
        Z = np.empty((self.nx, self.nx + u.size) if jacobians else (1, 1))
        if not self._kernels.rollout(*self._kernel_args, x0, u, block_len, self.substeps, self.h, jacobians, X, Z):
            raise RolloutError(ROLLOUT_FAILURE)
        return X, Z

    @staticmethod
    def distance(x: Array, target: Array) -> float:
        """``||x - target||``, summed as the compiled LM iterations sum their residual.

        Parameters
        ----------
        x, target : ndarray, shape (2n,)
            States.

        Returns
        -------
        float
        """
        return float(kernels.distance(np.ascontiguousarray(x, dtype=np.float64),
                                      np.ascontiguousarray(target, dtype=np.float64)))

    def lm_step(self, x0: Array, r: Array, target: Array, mu: float) -> tuple[Array, float]:
        """One Levenberg-Marquardt step of eq. (15) on ``||f^[m](x0, r) - target||^2``.

        Parameters
        ----------
        x0 : ndarray, shape (2n,)
            Initial state.
        r : ndarray, shape (m, n_u)
            Current input sequence.
        target : ndarray, shape (2n,)
            Desired final state.
        mu : float
            Damping ``mu``.

        Returns
        -------
        r_new : ndarray, shape (m, n_u)
            ``r - S_mu^+ e``.
        residual : float
            ``||e||`` before the step.
        """
        r = self._inputs(r)
        X, Z = self._run(x0, r, 1, jacobians=True)
        e = (X[-1] - np.asarray(target, dtype=np.float64))[:, None]
        step = np.empty(r.size)
        kernels.regularized_solve(Z, self.nx, e, float(mu), step)  # S_mu^+ e, S = Z[:, 2n:]
        return r - step.reshape(r.shape), float(np.linalg.norm(e))

    def lm_solve(self, x0: Array, r: Array, target: Array, mu: float, max_steps: int,
                 tolerance: float = 0.0, adaptive: bool = True,
                 factor: float = 10.0, limits: InputLimits | None = None) -> LMResult:
        """Levenberg-Marquardt iterations (eq. 15) on ``||f^[m](x0, r) - target||^2``, compiled.

        At most ``max_steps`` steps are tried; a step is taken only if it lowers
        the residual. With ``limits`` every iterate stays within them: ``r`` is
        clipped to them first and every step is projected onto them. With
        ``adaptive`` (Marquardt) ``mu`` falls by ``factor`` after a successful
        step and rises by it after a failed one, which is retried; with fixed
        ``mu`` a failed step ends the iterations. A trial costs one rollout
        without sensitivities and a small solve; an accepted step also one
        rollout with ``S`` at its new point.

        Parameters
        ----------
        x0 : ndarray, shape (2n,)
            Initial state.
        r : ndarray, shape (m, n_u)
            Initial input sequence.
        target : ndarray, shape (2n,)
            Desired final state.
        mu : float
            Damping of the first step.
        max_steps : int
            Most steps tried.
        tolerance : float
            Residual at which the iterations stop.
        adaptive : bool
            Marquardt's adaptive damping (True) or a fixed ``mu`` (False).
        factor : float
            Factor of the adaptive damping.
        limits : InputLimits, optional
            Bounds on every input.

        Returns
        -------
        LMResult
        """
        limits = limits or InputLimits()
        lower, upper = limits.bounds(self.n_u)
        r = limits.saturate(self._inputs(r))
        X = np.empty((r.shape[0] + 1, self.nx))
        Z = np.empty((self.nx, self.nx + r.size))
        mu_io, out = np.array([float(mu)]), np.zeros(3)
        ok = self._kernels.lm_solve(*self._kernel_args, np.ascontiguousarray(x0, dtype=np.float64), r,
                                    np.ascontiguousarray(target, dtype=np.float64), self.substeps, self.h, mu_io,
                                    adaptive, float(factor), int(max_steps), float(tolerance), lower, upper, X, Z,
                                    np.empty_like(r), out)
        if not ok:
            raise RolloutError("rollout failed during a Levenberg-Marquardt step")
        return LMResult(r, float(out[0]), float(out[1]), int(out[2]), float(mu_io[0]))

    def inverse_dynamics(self, x: Array, qdd: Array) -> tuple[Array, Array, Array]:
        """The generalised forces ``ID(q, q', q'') = M(q) q'' + c + g + d`` of every joint, with the
        Jacobians of the compiled kernels.

        Parameters
        ----------
        x : ndarray, shape (2n,)
            State ``[q, q']``.
        qdd : ndarray, shape (n,)
            Joint accelerations [rad/s^2; m/s^2].

        Returns
        -------
        force : ndarray, shape (n,)
            [N m; N for a cart].
        dx : ndarray, shape (n, 2n)
            ``dID/dx`` at fixed ``q''``.
        mass : ndarray, shape (n, n)
            ``M(q) = dID/dq''``.
        """
        kind, _, params, _, _, _, n = self._kernel_args
        force, dx, mass = np.empty(n), np.empty((n, 2 * n)), np.empty((n, n))
        kernels.inverse_dynamics(kind, params, n, np.ascontiguousarray(x, dtype=np.float64),
                                 np.ascontiguousarray(qdd, dtype=np.float64), force, dx, mass)
        return force, dx, mass

    def continuous_jacobians(self, x: Array, u: Array) -> tuple[Array, Array, Array]:
        """``x' = f_c(x, u)`` (eq. 1) and its exact Jacobians.

        Parameters
        ----------
        x : ndarray, shape (2n,)
            State.
        u : ndarray, shape (n_u,)
            Input.

        Returns
        -------
        xdot : ndarray, shape (2n,)
        fx : ndarray, shape (2n, 2n)
            ``df_c/dx``.
        fu : ndarray, shape (2n, n_u)
            ``df_c/du``.
        """
        x = np.ascontiguousarray(x, dtype=np.float64)
        u = np.ascontiguousarray(np.atleast_1d(u), dtype=np.float64)
        xdot, fx, fu = np.empty(self.nx), np.empty((self.nx, self.nx)), np.empty((self.nx, self.n_u))
        if not kernels.continuous(*self._kernel_args, x, u, xdot, fx, fu):
            raise RolloutError("mass matrix is not positive definite")
        return xdot, fx, fu


def implied_torques(robot: Robot, x: Array, u_samples: Array) -> Array:
    """Active-joint torques along a motion (the input itself in torque mode).

    The input of sample k acts from sample k on; the last state takes the last input.

    Parameters
    ----------
    robot : PlanarArm or CartPole
        The model.
    x : ndarray, shape (N + 1, 2n)
        States at every sample.
    u_samples : ndarray, shape (N, n_u)
        Inputs at every sample.

    Returns
    -------
    ndarray, shape (N + 1, n_u)
        [N m; N for a cart].
    """
    n = robot.n
    u_at = np.vstack([u_samples, u_samples[-1:]])
    out = np.empty((len(x), robot.n_u))
    for k, (xk, u) in enumerate(zip(x, u_at)):
        qdd = robot.accelerations(xk[:n], xk[n:], u)
        out[k] = robot.implied_torque(xk[:n], xk[n:], qdd)
    return out


def implied_torque_sensitivities(robot: Robot, model: DiscreteModel, x0: Array, u: Array,
                                 block_len: int) -> tuple[Array, Array]:
    """Active-joint torques at every sample of a motion and their exact derivatives by the input values.

    The state's sensitivity ``Z_k = dx_k/du`` follows the sample maps, ``Z_{k+1} = A_k Z_k + B_k E_k``
    (``E_k`` selects the value held at sample k); at each sample the torque ``tau = ID_K(q, q', q'')``
    with ``q'' = f_c(x, u)`` differentiates as ``dID_K/dx + M_K dq''/dx`` by the state and ``M_K dq''/du``
    by the input (:meth:`DiscreteModel.inverse_dynamics`, :meth:`DiscreteModel.continuous_jacobians`).
    The last state takes the last input, as in :func:`implied_torques`.

    Parameters
    ----------
    robot : PlanarArm or CartPole
        The model.
    model : DiscreteModel
        ``robot`` at the sample time.
    x0 : ndarray, shape (2n,)
        Start state.
    u : ndarray, shape (m, n_u)
        Input values, each held for ``block_len`` samples.
    block_len : int
        Samples per value.

    Returns
    -------
    tau : ndarray, shape (N + 1, n_u)
        [N m; N for a cart], ``N = m block_len``.
    dtau : ndarray, shape (N + 1, n_u, m n_u)
        ``d tau_k / d u`` (columns as in ``S``).
    """
    n, n_u, active = robot.n, robot.n_u, robot.active
    samples = np.repeat(u, block_len, axis=0)
    N = len(samples)
    tau, dtau = np.empty((N + 1, n_u)), np.zeros((N + 1, n_u, u.size))
    x, Z = np.asarray(x0, dtype=float), np.zeros((2 * n, u.size))
    for k in range(N + 1):
        b = min(k, N - 1) // block_len
        uk = samples[min(k, N - 1)]
        xdot, fx, fu = model.continuous_jacobians(x, uk)
        force, dx, mass = model.inverse_dynamics(x, xdot[n:])
        tau[k] = force[active]
        dtau[k] = (dx[active] + mass[active] @ fx[n:]) @ Z
        dtau[k][:, b * n_u:(b + 1) * n_u] += mass[active] @ fu[n:]
        if k < N:
            x_next, A, B = model.rollout(x, uk[None, :])
            Z = A @ Z
            Z[:, b * n_u:(b + 1) * n_u] += B
            x = x_next
    return tau, dtau


def equilibrium_input(robot: Robot, q: Array) -> Array:
    """The input that holds the robot at rest at ``q``: the active joints' share of gravity under torque input,
    zero under acceleration input.

    Parameters
    ----------
    robot : PlanarArm or CartPole
        The model.
    q : ndarray, shape (n,)
        The positions [rad; m for a cart].

    Returns
    -------
    ndarray, shape (n_u,)

    Raises
    ------
    ValueError
        Where gravity turns a passive joint at ``q``: no input holds the robot there.
    """
    bias = robot.bias(np.asarray(q, dtype=float), np.zeros(robot.n))  # gravity at rest (friction is 0 there)
    passive = np.setdiff1d(np.arange(robot.n), robot.active)
    if passive.size and np.abs(bias[passive]).max() > 1e-9 * max(1.0, float(np.abs(bias).max())):
        raise ValueError(f"the goal is no equilibrium: gravity turns the passive joint{'s' * (passive.size > 1)} "
                         f"there ({', '.join(f'{t:.3g} N m' for t in bias[passive])}); no input holds it")
    if robot.input_mode == "acceleration":
        return np.zeros(robot.n_u)
    return bias[robot.active]


def end_input(robot: Robot, timing: Timing, x_goal: Array) -> Array | None:
    """The input a first-order hold's last interval runs to: the goal's :func:`equilibrium_input` (None under a
    zero-order hold, which has no such value).

    Raises
    ------
    ValueError
        Under a first-order hold, where the goal is no equilibrium.
    """
    return equilibrium_input(robot, x_goal[:robot.n]) if timing.input_hold == "first" else None


def feedforward_rollout(model: DiscreteModel, timing: Timing, x0: Array, u_hat: Array,
                        u_end: Array | None = None, jacobians: bool = True, shift: Array | None = None) -> Rollout:
    """The motion's map ``f^[m](x0, u_hat)`` and its Jacobians by the state and by the ``m`` feedforward values.

    Under a zero-order hold this is :meth:`DiscreteModel.rollout` with each value held for ``a m_S`` samples;
    under a first-order hold the samples' inputs (:meth:`~.timing.Timing.hold`) are rolled out and ``S`` by
    them is taken to the values by the hold's weights, ``S_u = S_samples (L kron I)``.

    Parameters
    ----------
    model : DiscreteModel
        The model at ``T_S``.
    timing : Timing
        The motion's grid and hold.
    x0 : ndarray, shape (2n,)
        Start state.
    u_hat : ndarray, shape (m, n_u)
        The feedforward values.
    u_end : ndarray, shape (n_u,), optional
        The first-order hold's last input (:func:`end_input`).
    jacobians : bool
        Compute ``A`` and ``S``.
    shift : ndarray, shape (a m m_S, n_u), optional
        Added to the samples' inputs (a homotopy from other samples to the hold's); ``S`` stays by the values.

    Returns
    -------
    Rollout
        ``S`` of shape (2n, m n_u).
    """
    if timing.input_hold == "zero" and shift is None:
        return model.rollout(x0, u_hat, timing.samples_per_T, jacobians)
    samples = timing.hold(u_hat, u_end)
    x, A, S = model.rollout(x0, samples if shift is None else samples + shift, 1, jacobians)
    if not jacobians:
        return Rollout(x, None, None)
    L, _ = timing.hold_weights()
    n_u = model.n_u
    S_u = np.einsum("xin,ik->xkn", S.reshape(len(x), -1, n_u), L).reshape(len(x), -1)
    return Rollout(x, A, S_u)
