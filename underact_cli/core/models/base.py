"""The interface every robot model implements, and what is built on it (:func:`forward_dynamics`).

A model is written in the form used throughout the paper (section II),

    M(q) q'' + c(q, q') + g(q) + d(q') = B tau,

with state ``x = [q, q']`` of dimension ``2 n``; ``B`` selects the active joints and the passive joints
carry no torque. Friction ``d`` is viscous plus smoothed dry friction per joint (:func:`smoothed_friction`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator, Mapping
from typing import Literal

import numpy as np
from numpy.typing import NDArray

InputMode = Literal["torque", "acceleration"]
INPUT_MODES: tuple[InputMode, ...] = ("torque", "acceleration")

#: Parameters that a plant mismatch may change, per joint (:meth:`RigidBodyModel.perturbed`).
MISMATCH_PARAMETERS = ("mass", "inertia", "length", "com", "viscous", "dry")

Array = NDArray[np.float64]


def smoothed_friction(qd: Array, viscous: Array, dry: Array, eps: float) -> Array:
    """Viscous plus smoothed dry friction ``b q' + c tanh(q'/eps)``."""
    return viscous * qd + dry * np.tanh(qd / eps)


class RigidBodyModel(ABC):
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
    def with_input_mode(self, input_mode: InputMode) -> RigidBodyModel:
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
    def with_dry_friction_scaled(self, scale: float) -> RigidBodyModel:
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
    def perturbed(self, factors: Mapping[str, Array], offsets: Mapping[str, Array]) -> RigidBodyModel:
        """The robot with each mismatch parameter changed, ``p -> factor * p + offset`` at every joint.

        Parameters
        ----------
        factors, offsets : dict of str to ndarray, shape (n,)
            Per joint, by every name of :data:`MISMATCH_PARAMETERS` (the model ignores the parameters that a
            joint does not have, e.g. the length of a cart).

        Returns
        -------
        PlanarArm or CartPole
        """

    @abstractmethod
    def mismatch_values(self) -> Iterator[tuple[str, str, float]]:
        """Every parameter a plant mismatch may change, as ``(parameter, joint, value)``, e.g.
        ``("mass", "link 1", 2.0)`` or ``("com", "pole", 0.25)``."""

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




def forward_dynamics(robot: RigidBodyModel, q: Array, qd: Array, u: Array) -> Array:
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
    return commanded_accelerations(M, h, act, u)


def commanded_accelerations(M: Array, h: Array, active: NDArray[np.int64], u: Array) -> Array:
    """The accelerations under acceleration input: ``u`` on the active joints, the passive rows
    ``M_pp q''_p = -h_p - M_pa u`` solved for the others, (n,).

    Parameters
    ----------
    M : ndarray, shape (n, n)
        The mass matrix.
    h : ndarray, shape (n,)
        The bias forces less any external ones on the joints.
    active : ndarray of int
        The active joints.
    u : ndarray, shape (n_u,)
        Their accelerations.
    """
    passive = np.setdiff1d(np.arange(len(h)), active)
    qdd = np.zeros(len(h))
    qdd[active] = u
    if passive.size:
        qdd[passive] = np.linalg.solve(M[np.ix_(passive, passive)], -h[passive] - M[np.ix_(passive, active)] @ u)
    return qdd
