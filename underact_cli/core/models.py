"""Robot models: planar serial arms with passive joints and a cart-pole.

Both models are written in the form used throughout the paper (section II),

    M(q) q'' + c(q, q') + g(q) + d(q') = B tau,

with state ``x = [q, q']`` of dimension ``2 n``. ``B`` selects the active
joints. The passive joints carry no torque.

Friction ``d`` is viscous plus dry (Coulomb) friction per joint. The dry part
is smoothed so that the discrete map is differentiable::

    d_i(q'_i) = b_i q'_i + c_i tanh(q'_i / eps)

with the smoothing velocity ``eps`` [rad/s or m/s]. As ``eps -> 0`` this
tends to ``c_i sign(q'_i)``.

Input modes
-----------
``torque``
    ``u`` holds the torques [N m] (forces [N] for a prismatic joint) of the
    active joints.
``acceleration``
    ``u`` holds the accelerations [rad/s^2] of the active joints; the passive
    accelerations follow from the passive rows of the dynamics, and the torque
    that realises them is available from :meth:`implied_torque`.

The numpy methods here are the readable, closed-form statement of the models.
The compiled kernels in :mod:`underact_cli.core.kernels` evaluate the same
equations (and their exact derivatives) at speed; tests check one against the
other.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray

InputMode = Literal["torque", "acceleration"]
INPUT_MODES: tuple[InputMode, ...] = ("torque", "acceleration")

#: Kernel model identifiers, see :mod:`underact_cli.core.kernels`.
KIND_PLANAR_ARM = 0
KIND_CART_POLE = 1

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Link:
    """One link of a planar arm and the revolute joint that drives it.

    Attributes
    ----------
    length : float
        Distance from this link's joint to the next joint [m].
    mass : float
        Link mass [kg].
    com : float
        Distance of the centre of mass from this link's joint, along the link [m].
    inertia : float
        Moment of inertia about the centre of mass, perpendicular to the plane [kg m^2].
    active : bool
        True if the joint has an actuator, False for a passive joint.
    viscous : float
        Viscous friction coefficient of the joint [N m s/rad].
    dry : float
        Dry (Coulomb) friction torque of the joint [N m].
    """

    length: float
    mass: float
    com: float
    inertia: float
    active: bool
    viscous: float = 0.0
    dry: float = 0.0


def _smoothed_friction(qd: Array, viscous: Array, dry: Array, eps: float) -> Array:
    """Viscous plus smoothed dry friction ``b q' + c tanh(q'/eps)``."""
    return viscous * qd + dry * np.tanh(qd / eps)


class _RigidBodyDynamics(ABC):
    """The interface of the models (documented once, here) and the methods built on it."""

    @property
    @abstractmethod
    def n(self) -> int:
        """Number of joints (degrees of freedom)."""

    @property
    @abstractmethod
    def active(self) -> NDArray[np.int64]:
        """Indices of the active joints, shape (n_u,)."""

    @property
    @abstractmethod
    def n_u(self) -> int:
        """Number of inputs (one per active joint)."""

    @property
    @abstractmethod
    def coordinate_is_angle(self) -> NDArray[np.bool_]:
        """True for revolute coordinates, False for the cart's position, shape (n,)."""

    @abstractmethod
    def with_input_mode(self, input_mode: InputMode) -> Robot:
        """The same robot with another input mode.

        Parameters
        ----------
        input_mode : {"torque", "acceleration"}
            What the input ``u`` is.

        Returns
        -------
        PlanarArm or CartPole
        """

    @abstractmethod
    def with_dry_friction_scaled(self, scale: float) -> Robot:
        """The same robot with every dry friction multiplied by ``scale``.

        Parameters
        ----------
        scale : float
            Factor on the dry friction of every joint (0 removes it).

        Returns
        -------
        PlanarArm or CartPole
        """

    @abstractmethod
    def mass_matrix(self, q: Array) -> Array:
        """The mass matrix ``M(q)``.

        Parameters
        ----------
        q : ndarray, shape (n,)
            Joint positions [rad; m for a cart].

        Returns
        -------
        ndarray, shape (n, n)
            [kg m^2; kg m, kg for a cart].
        """

    @abstractmethod
    def coriolis(self, q: Array, qd: Array) -> Array:
        """Centrifugal and Coriolis torques ``c(q, q')``.

        Parameters
        ----------
        q, qd : ndarray, shape (n,)
            Joint positions [rad; m] and velocities [rad/s; m/s].

        Returns
        -------
        ndarray, shape (n,)
            [N m; N for a cart].
        """

    @abstractmethod
    def gravity_torque(self, q: Array) -> Array:
        """Gravity torques ``g(q)`` (zero in the horizontal plane).

        Parameters
        ----------
        q : ndarray, shape (n,)
            Joint positions [rad; m].

        Returns
        -------
        ndarray, shape (n,)
            [N m; N for a cart].
        """

    @abstractmethod
    def friction(self, qd: Array) -> Array:
        """Viscous plus smoothed dry friction ``d(q')`` (module docstring).

        Parameters
        ----------
        qd : ndarray, shape (n,)
            Joint velocities [rad/s; m/s].

        Returns
        -------
        ndarray, shape (n,)
            [N m; N for a cart].
        """

    @abstractmethod
    def joint_positions(self, q: Array) -> Array:
        """Points to draw the robot in the plane.

        Parameters
        ----------
        q : ndarray, shape (n,)
            Joint positions [rad; m].

        Returns
        -------
        ndarray, shape (p, 2)
            A planar arm: the base, every joint and the tip (p = n + 1); a
            cart-pole: the cart centre and the pole tip (p = 2) [m].
        """

    @abstractmethod
    def kernel_params(self) -> Array:
        """Flat parameter vector read by the compiled kernels (:mod:`.kernels`).

        Returns
        -------
        ndarray, shape (p,)
        """

    @abstractmethod
    def kernel_param_names(self) -> list[str]:
        """What each entry of :meth:`kernel_params` is, with its unit.

        Returns
        -------
        list of str, length p
        """

    def kinetic_energy(self, q: Array, qd: Array) -> float:
        """Kinetic energy ``1/2 q'^T M(q) q'``.

        Parameters
        ----------
        q, qd : ndarray, shape (n,)
            Joint positions [rad; m] and velocities [rad/s; m/s].

        Returns
        -------
        float
            [J].
        """
        return 0.5 * float(qd @ self.mass_matrix(q) @ qd)

    def bias(self, q: Array, qd: Array) -> Array:
        """``c(q, q') + g(q) + d(q')``.

        Parameters
        ----------
        q, qd : ndarray, shape (n,)
            Joint positions [rad; m] and velocities [rad/s; m/s].

        Returns
        -------
        ndarray, shape (n,)
        """
        return self.coriolis(q, qd) + self.gravity_torque(q) + self.friction(qd)

    def accelerations(self, q: Array, qd: Array, u: Array) -> Array:
        """Joint accelerations ``q''`` for input ``u`` in this model's input mode.

        Parameters
        ----------
        q, qd : ndarray, shape (n,)
            Joint positions [rad; m] and velocities [rad/s; m/s].
        u : ndarray, shape (n_u,)
            Input (torques or active accelerations).

        Returns
        -------
        ndarray, shape (n,)
        """
        return forward_dynamics(self, q, qd, u)  # type: ignore[arg-type]

    def implied_torque(self, q: Array, qd: Array, qdd: Array) -> Array:
        """Torques (forces) of the active joints that produce the accelerations ``qdd``.

        Parameters
        ----------
        q, qd : ndarray, shape (n,)
            Joint positions [rad; m] and velocities [rad/s; m/s].
        qdd : ndarray, shape (n,)
            Joint accelerations [rad/s^2; m/s^2].

        Returns
        -------
        ndarray, shape (n_u,)
            [N m; N for a cart].
        """
        return (self.mass_matrix(q) @ qdd + self.bias(q, qd))[self.active]


@dataclass(frozen=True)
class PlanarArm(_RigidBodyDynamics):
    """Planar serial arm with ``n >= 2`` revolute joints (relative angles).

    Joint angle ``q_i`` is the angle of link ``i`` relative to link ``i - 1``
    (``q_1`` relative to the base x axis), so the absolute angle of link ``i``
    is ``theta_i = q_1 + ... + q_i``. Gravity, if any, acts in the plane along
    ``-y``; the default 0 is the paper's horizontal plane.

    Attributes
    ----------
    links : tuple of Link
        Links from base to tip.
    friction_smoothing : float
        Smoothing velocity ``eps`` of the dry friction [rad/s].
    gravity : float
        In-plane gravitational acceleration [m/s^2]; 0 for a horizontal plane.
    input_mode : {"torque", "acceleration"}
        What the input ``u`` is, see the module docstring.
    """

    links: tuple[Link, ...]
    friction_smoothing: float = 0.05
    gravity: float = 0.0
    input_mode: InputMode = "torque"
    kind: int = field(default=KIND_PLANAR_ARM, init=False)

    def __post_init__(self) -> None:
        if len(self.links) < 2:
            raise ValueError("a planar arm needs at least 2 links")
        if not any(link.active for link in self.links):
            raise ValueError("a planar arm needs at least one active joint")
        if self.input_mode not in INPUT_MODES:
            raise ValueError(f"unknown input mode {self.input_mode!r}")

    # -- structure -------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.links)

    @property
    def active(self) -> NDArray[np.int64]:
        return np.array([i for i, link in enumerate(self.links) if link.active], dtype=np.int64)

    @property
    def n_u(self) -> int:
        return sum(link.active for link in self.links)

    @property
    def coordinate_is_angle(self) -> NDArray[np.bool_]:
        return np.ones(self.n, dtype=bool)

    def with_input_mode(self, input_mode: InputMode) -> PlanarArm:
        return replace(self, input_mode=input_mode)

    def with_dry_friction_scaled(self, scale: float) -> PlanarArm:
        return replace(self, links=tuple(replace(link, dry=scale * link.dry) for link in self.links))

    # -- closed-form dynamics ---------------------------------------------
    def coupling_matrix(self) -> Array:
        """Constant coefficients ``C`` of the mass matrix in absolute angles, (n, n) [kg m^2].

        In absolute angles ``theta`` the kinetic energy is
        ``1/2 sum_jk C_jk cos(theta_j - theta_k) theta'_j theta'_k`` with
        ``C_jk = sum_{i >= max(j,k)} m_i a_ij a_ik + delta_jk I_j``, where
        ``a_ij`` is ``l_j`` for ``j < i``, the centre-of-mass distance for
        ``j = i`` and 0 otherwise.
        """
        lever, masses = self._lever_arms(), self._masses()
        inertias = np.array([link.inertia for link in self.links])
        return lever.T @ (masses[:, None] * lever) + np.diag(inertias)

    def gravity_coefficients(self) -> Array:
        """``G_j = g sum_i m_i a_ij``: gravity torque on absolute angle j is ``G_j cos(theta_j)``, (n,) [N m]."""
        return self.gravity * (self._masses() @ self._lever_arms())

    def _masses(self) -> Array:
        return np.array([link.mass for link in self.links])

    def _lever_arms(self) -> Array:
        """``a_ij``: lever of absolute angle ``j`` on the centre of mass of link ``i``, (n, n) [m]."""
        lever = np.zeros((self.n, self.n))
        for i, link in enumerate(self.links):
            lever[i, :i] = [self.links[j].length for j in range(i)]
            lever[i, i] = link.com
        return lever

    def mass_matrix(self, q: Array) -> Array:
        theta = np.cumsum(q)
        H = self.coupling_matrix() * np.cos(theta[:, None] - theta[None, :])
        L = np.tril(np.ones((self.n, self.n)))
        return L.T @ H @ L

    def coriolis(self, q: Array, qd: Array) -> Array:
        theta, omega = np.cumsum(q), np.cumsum(qd)
        s = (self.coupling_matrix() * np.sin(theta[:, None] - theta[None, :])) @ omega**2
        return np.cumsum(s[::-1])[::-1]  # L^T s

    def gravity_torque(self, q: Array) -> Array:
        g_theta = self.gravity_coefficients() * np.cos(np.cumsum(q))
        return np.cumsum(g_theta[::-1])[::-1]

    def friction(self, qd: Array) -> Array:
        viscous = np.array([link.viscous for link in self.links])
        dry = np.array([link.dry for link in self.links])
        return _smoothed_friction(qd, viscous, dry, self.friction_smoothing)

    def joint_positions(self, q: Array) -> Array:
        theta = np.cumsum(q)
        lengths = np.array([link.length for link in self.links])
        steps = lengths[:, None] * np.stack([np.cos(theta), np.sin(theta)], axis=1)
        return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])

    # -- kernel data ---------------------------------------------------------
    def kernel_param_names(self) -> list[str]:
        n = range(1, self.n + 1)
        return ([f"b_{i} viscous friction [N m s/rad]" for i in n] + [f"c_{i} dry friction [N m]" for i in n]
                + ["eps friction smoothing [rad/s]"]
                + [f"C_{j}{k} coupling of absolute angles {j}, {k} [kg m^2]" for j in n for k in n]
                + [f"G_{j} gravity on absolute angle {j} [N m]" for j in n])

    def kernel_params(self) -> Array:
        # layout: [b (n), c (n), eps, C (n*n, row-major), G (n)]
        viscous = [link.viscous for link in self.links]
        dry = [link.dry for link in self.links]
        return np.concatenate(
            [viscous, dry, [self.friction_smoothing], self.coupling_matrix().ravel(),
             self.gravity_coefficients()]
        ).astype(np.float64)


@dataclass(frozen=True)
class CartPole(_RigidBodyDynamics):
    """Cart on a rail with a pendulum on a passive revolute joint.

    Coordinates ``q = [s, phi]``: the cart position ``s`` [m] and the pole
    angle ``phi`` [rad] measured from the upright position, positive in the
    direction of positive ``s``. The cart is the active joint (a force [N] in
    torque mode, or its acceleration [m/s^2] in acceleration mode).

    Attributes
    ----------
    cart_mass, pole_mass : float
        Masses [kg].
    pole_com : float
        Distance from the pivot to the pole's centre of mass [m].
    pole_inertia : float
        Pole inertia about its centre of mass [kg m^2].
    pole_length : float
        Length of the pole, used for drawing only [m].
    gravity : float
        Gravitational acceleration [m/s^2].
    cart_viscous, pole_viscous : float
        Viscous friction [N s/m] and [N m s/rad].
    cart_dry, pole_dry : float
        Dry friction [N] and [N m].
    friction_smoothing : float
        Smoothing velocity ``eps`` of the dry friction [m/s, rad/s].
    input_mode : {"torque", "acceleration"}
    """

    cart_mass: float
    pole_mass: float
    pole_com: float
    pole_inertia: float
    pole_length: float
    gravity: float = 9.81
    cart_viscous: float = 0.0
    cart_dry: float = 0.0
    pole_viscous: float = 0.0
    pole_dry: float = 0.0
    friction_smoothing: float = 0.05
    input_mode: InputMode = "torque"
    kind: int = field(default=KIND_CART_POLE, init=False)

    @property
    def n(self) -> int:
        return 2

    @property
    def active(self) -> NDArray[np.int64]:
        return np.array([0], dtype=np.int64)

    @property
    def n_u(self) -> int:
        return 1

    @property
    def coordinate_is_angle(self) -> NDArray[np.bool_]:
        return np.array([False, True])

    def with_input_mode(self, input_mode: InputMode) -> CartPole:
        return replace(self, input_mode=input_mode)

    def with_dry_friction_scaled(self, scale: float) -> CartPole:
        return replace(self, cart_dry=scale * self.cart_dry, pole_dry=scale * self.pole_dry)

    def mass_matrix(self, q: Array) -> Array:
        mp, lc = self.pole_mass, self.pole_com
        coupling = mp * lc * np.cos(q[1])
        return np.array([[self.cart_mass + mp, coupling],
                         [coupling, mp * lc**2 + self.pole_inertia]])

    def coriolis(self, q: Array, qd: Array) -> Array:
        return np.array([-self.pole_mass * self.pole_com * np.sin(q[1]) * qd[1] ** 2, 0.0])

    def gravity_torque(self, q: Array) -> Array:
        return np.array([0.0, -self.pole_mass * self.gravity * self.pole_com * np.sin(q[1])])

    def friction(self, qd: Array) -> Array:
        viscous = np.array([self.cart_viscous, self.pole_viscous])
        dry = np.array([self.cart_dry, self.pole_dry])
        return _smoothed_friction(qd, viscous, dry, self.friction_smoothing)

    def joint_positions(self, q: Array) -> Array:
        tip = [q[0] + self.pole_length * np.sin(q[1]), self.pole_length * np.cos(q[1])]
        return np.array([[q[0], 0.0], tip])

    def kernel_param_names(self) -> list[str]:
        return ["b_cart viscous friction [N s/m]", "b_pole viscous friction [N m s/rad]", "c_cart dry friction [N]",
                "c_pole dry friction [N m]", "eps friction smoothing [m/s, rad/s]", "m_cart [kg]", "m_pole [kg]",
                "l_com pivot to pole centre of mass [m]", "I_pole about its centre of mass [kg m^2]",
                "g gravity [m/s^2]"]

    def kernel_params(self) -> Array:
        # layout: [b (2), c (2), eps, m_cart, m_pole, l_com, I_pole, g]
        return np.array([self.cart_viscous, self.pole_viscous, self.cart_dry, self.pole_dry,
                         self.friction_smoothing, self.cart_mass, self.pole_mass,
                         self.pole_com, self.pole_inertia, self.gravity], dtype=np.float64)



Robot = PlanarArm | CartPole


def forward_dynamics(robot: Robot, q: Array, qd: Array, u: Array) -> Array:
    """Accelerations ``q''`` from the closed-form model (numpy), (n,).

    Torque mode solves ``M q'' = B u - (c + g + d)``. Acceleration mode fixes
    the active accelerations to ``u`` and solves the passive rows
    ``M_pp q''_p = -(c + g + d)_p - M_pa u``.
    """
    M, h = robot.mass_matrix(q), robot.bias(q, qd)
    act = robot.active
    u = np.atleast_1d(np.asarray(u, dtype=float))
    if robot.input_mode == "torque":
        tau = np.zeros(robot.n)
        tau[act] = u
        return np.linalg.solve(M, tau - h)
    pas = np.setdiff1d(np.arange(robot.n), act)
    qdd = np.zeros(robot.n)
    qdd[act] = u
    if pas.size:
        qdd[pas] = np.linalg.solve(M[np.ix_(pas, pas)], -h[pas] - M[np.ix_(pas, act)] @ u)
    return qdd
