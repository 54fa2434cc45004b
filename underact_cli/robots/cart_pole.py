"""The cart-pole (``robot.kind: cart_pole``): a cart on a rail, driven, with a passive pendulum; ``q = [s, phi]``,
the cart position and the pole angle from upright.

The dynamics are :class:`underact_cli.core.models.CartPole`'s; this module is what the tool reads and shows
of a cart-pole.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, NonNegativeFloat, PositiveFloat

from ..core.models import CartPole
from .base import (
    INPUT_LIMIT,
    INPUT_MODE_FIELD,
    TORQUE_LIMIT,
    Array,
    Coordinate,
    InputModeName,
    InputQuantity,
    PerActive,
    Rectangle,
    RobotConfigBase,
    RobotKind,
)

#: Half the width and the height of the cart as drawn [m].
CART_HALF_WIDTH, CART_HEIGHT = 0.06, 0.05


class CartPoleConfig(RobotConfigBase):
    """A cart-pole; the pole angle is measured from upright."""

    kind: Literal["cart_pole"] = Field(description="a cart on a rail with a passive pendulum; q = [s, phi]")
    cart_mass: PositiveFloat = Field(description="[kg]")
    pole_mass: PositiveFloat = Field(description="[kg]")
    pole_com: PositiveFloat = Field(description="pivot to centre of mass [m]")
    pole_inertia: NonNegativeFloat = Field(description="about the centre of mass [kg m^2]")
    pole_length: PositiveFloat = Field(description="for drawing [m]")
    gravity: NonNegativeFloat = Field(9.81, description="[m/s^2]")
    cart_viscous: NonNegativeFloat = Field(0.0, description="[N s/m]")
    cart_dry: NonNegativeFloat = Field(0.0, description="Coulomb friction [N]")
    pole_viscous: NonNegativeFloat = Field(0.0, description="[N m s/rad]")
    pole_dry: NonNegativeFloat = Field(0.0, description="Coulomb friction [N m]")
    friction_smoothing: PositiveFloat = Field(0.05, description="dry-friction smoothing velocity [m/s, rad/s]")
    input: InputModeName = Field("torque", description=INPUT_MODE_FIELD)
    input_limit: PerActive | None = INPUT_LIMIT
    torque_limit: PerActive | None = TORQUE_LIMIT

    @property
    def n(self) -> int:
        return 2

    @property
    def n_active(self) -> int:
        return 1

    def build(self) -> CartPole:
        return CartPole(**self.model_dump(exclude={"kind", "input", "input_limit", "torque_limit"}),
                        input_mode=self.input)


def coordinates(cart_pole: CartPole) -> list[Coordinate]:
    """The cart position ``s`` [m] and the pole angle ``phi`` [deg]."""
    return [Coordinate("cart position", "s", "m"), Coordinate("pole angle from upright", "phi", "deg")]


def symbolic_terms(ca: Any, cp: CartPole, q: Any, qd: Any) -> tuple[Any, Any]:
    """``M(q)`` and ``h = c + g + d`` as CasADi expressions (the equations of :class:`CartPole`)."""
    mp, lc = cp.pole_mass, cp.pole_com
    coupling = mp * lc * ca.cos(q[1])
    M = ca.vertcat(ca.horzcat(cp.cart_mass + mp, coupling), ca.horzcat(coupling, mp * lc**2 + cp.pole_inertia))
    coriolis = ca.vertcat(-mp * lc * ca.sin(q[1]) * qd[1] ** 2, 0)
    gravity = ca.vertcat(0, -mp * cp.gravity * lc * ca.sin(q[1]))
    viscous = ca.DM([cp.cart_viscous, cp.pole_viscous])
    dry = ca.DM([cp.cart_dry, cp.pole_dry])
    friction = viscous * qd + dry * ca.tanh(qd / cp.friction_smoothing)
    return M, coriolis + gravity + friction


def bodies(cart_pole: CartPole, points: Array) -> list[Rectangle]:
    """The cart's box, centred on the cart (``points[0]``)."""
    return [(float(points[0, 0]) - CART_HALF_WIDTH, -CART_HEIGHT / 2, 2 * CART_HALF_WIDTH, CART_HEIGHT)]


KIND = RobotKind(
    name="cart_pole", title="the cart-pole", coordinates_title="cart-pole coordinates", config=CartPoleConfig,
    model=CartPole, coordinates=coordinates,
    inputs={"torque": InputQuantity("N", "force", "the force on the cart [N]"),
            "acceleration": InputQuantity("m/s^2", "acceleration", "the cart's acceleration [m/s^2]")},
    symbolic_terms=symbolic_terms, c_dynamics="cart_pole.c", bodies=bodies)
