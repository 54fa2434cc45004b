"""The cart-pole: a cart on a rail (the active joint) with a pendulum on a passive revolute joint.

The numpy methods of :class:`CartPole` are the closed-form model; :func:`mass_bias` and :func:`id_jacobians`
its compiled inverse dynamics with exact derivatives (see :mod:`.planar_arm` for the pattern).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from .base import Array, InputMode, RigidBodyModel, smoothed_friction
from .scratch import BIAS, DFRIC, JQ, JQD, MASS, add_friction, inline

#: The cart-pole's model id in the compiled kernels.
KIND_CART_POLE = 1

#: The fields of each parameter a plant mismatch may change: (cart field, pole field), None where there is none.
MISMATCH_FIELDS = {
    "mass": ("cart_mass", "pole_mass"),
    "inertia": (None, "pole_inertia"),
    "length": (None, "pole_length"),
    "com": (None, "pole_com"),
    "viscous": ("cart_viscous", "pole_viscous"),
    "dry": ("cart_dry", "pole_dry"),
}


@dataclass(frozen=True)
class CartPole(RigidBodyModel):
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

    def perturbed(self, factors: Mapping[str, Array], offsets: Mapping[str, Array]) -> CartPole:
        return replace(self, **{name: factors[p][i] * getattr(self, name) + offsets[p][i]
                                for p, fields in MISMATCH_FIELDS.items()
                                for i, name in enumerate(fields) if name is not None})

    def mismatch_values(self) -> Iterator[tuple[str, str, float]]:
        for parameter, fields in MISMATCH_FIELDS.items():
            for joint, name in zip(("cart", "pole"), fields):
                if name is not None:
                    yield parameter, joint, float(getattr(self, name))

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
        return smoothed_friction(qd, viscous, dry, self.friction_smoothing)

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



# -- compiled inverse dynamics (scratch layout: see .scratch) ------------------------
@inline
def mass_bias(params, n, x, mats, vec, first):
    """Cart-pole: q = [s, phi], phi from upright (both rows, whatever ``first``)."""
    mc, mp, lc, Ip, g = params[5], params[6], params[7], params[8], params[9]
    c, s = np.cos(x[1]), np.sin(x[1])
    mats[MASS, 0, 0] = mc + mp
    mats[MASS, 0, 1] = mp * lc * c
    mats[MASS, 1, 0] = mp * lc * c
    mats[MASS, 1, 1] = mp * lc * lc + Ip
    vec[BIAS, 0] = -mp * lc * s * x[3] * x[3]
    vec[BIAS, 1] = -mp * g * lc * s
    add_friction(params, 2, x, vec, 0)


@inline
def id_jacobians(params, n, x, mats, vec, D, first):
    mp, lc, g = params[6], params[7], params[9]
    c, s = np.cos(x[1]), np.sin(x[1])
    mats[JQ, 0, 0] = 0.0
    mats[JQ, 1, 0] = 0.0
    mats[JQ, 0, 1] = -mp * lc * (s * D[1, 0] + c * x[3] * x[3])
    mats[JQ, 1, 1] = -mp * lc * (s * D[0, 0] + g * c)
    mats[JQD, 0, 0] = vec[DFRIC, 0]
    mats[JQD, 0, 1] = -2.0 * mp * lc * s * x[3]
    mats[JQD, 1, 0] = 0.0
    mats[JQD, 1, 1] = vec[DFRIC, 1]


