"""The planar serial arm (``robot.kind: planar_arm``): links from base to tip, each joint active or passive,
in the horizontal plane or under gravity (the paper's arms, a pendubot, an acrobot).

The dynamics are :class:`underact_cli.core.models.PlanarArm`'s; this module is what the tool reads and shows
of such an arm.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field, NonNegativeFloat, PositiveFloat, model_validator

from ..core.models import Link, PlanarArm
from ..schema import Strict
from .base import (
    INPUT_LIMIT,
    INPUT_MODE_FIELD,
    TORQUE_LIMIT,
    Coordinate,
    InputModeName,
    InputQuantity,
    PerActive,
    RobotConfigBase,
    RobotKind,
    no_bodies,
)


class LinkConfig(Strict):
    """One link of a planar arm and its joint."""

    length: PositiveFloat = Field(description="joint to next joint [m]")
    mass: PositiveFloat = Field(description="[kg]")
    com: NonNegativeFloat = Field(description="joint to centre of mass, along the link [m]")
    com_offset: float = Field(0.0, description="centre of mass off the link's line, + to the side of increasing "
                                               "angle [m]")
    inertia: NonNegativeFloat = Field(description="about the centre of mass [kg m^2]")
    joint: Literal["active", "passive"] = Field(description="active: driven; passive: no actuator")
    viscous: NonNegativeFloat = Field(0.0, description="[N m s/rad]")
    dry: NonNegativeFloat = Field(0.0, description="Coulomb friction [N m]")

    @model_validator(mode="after")
    def _com_on_the_link(self) -> LinkConfig:
        if self.com > self.length:
            raise ValueError(f"com: {self.com:g} m lies beyond the link's length {self.length:g} m")
        return self


class PlanarArmConfig(RobotConfigBase):
    """A planar serial arm; ``links`` from base to tip."""

    kind: Literal["planar_arm"] = Field(description="a planar serial arm, relative joint angles")
    links: list[LinkConfig] = Field(min_length=2)
    friction_smoothing: PositiveFloat = Field(0.05, description="dry-friction smoothing velocity [rad/s]")
    gravity: NonNegativeFloat = Field(0.0, description="in-plane gravity [m/s^2]; 0 = horizontal plane")
    input: InputModeName = Field("torque", description=INPUT_MODE_FIELD)
    input_limit: PerActive | None = INPUT_LIMIT
    torque_limit: PerActive | None = TORQUE_LIMIT
    motor_inertia: NonNegativeFloat = Field(0.0, description="each joint's motor's rotor inertia, on the link "
                                                             "before it (the base for the first) [kg m^2]")
    gear_ratio: PositiveFloat = Field(1.0, description="the motors' gear ratio (rotor turns per joint turn), with "
                                                       "motor_inertia")

    @model_validator(mode="after")
    def _one_active(self) -> PlanarArmConfig:
        if not any(link.joint == "active" for link in self.links):
            raise ValueError("robot.links: no active joint; at least one joint must be active")
        return self

    @property
    def n(self) -> int:
        return len(self.links)

    @property
    def n_active(self) -> int:
        return sum(link.joint == "active" for link in self.links)

    def build(self) -> PlanarArm:
        links = tuple(Link(k.length, k.mass, k.com, k.inertia, k.joint == "active", k.viscous, k.dry, k.com_offset)
                      for k in self.links)
        return PlanarArm(links, self.friction_smoothing, self.gravity, self.input, motor_inertia=self.motor_inertia,
                         gear_ratio=self.gear_ratio)


def coordinates(arm: PlanarArm) -> list[Coordinate]:
    """``joint i (active|passive)``, ``qi``, in deg."""
    return [Coordinate(f"joint {i + 1} ({'active' if link.active else 'passive'})", f"q{i + 1}", "deg")
            for i, link in enumerate(arm.links)]


def symbolic_terms(ca: Any, arm: PlanarArm, q: Any, qd: Any) -> tuple[Any, Any]:
    """``M(q)`` and ``h = c + g + d`` in relative angles as CasADi expressions (the equations of
    :class:`PlanarArm`: absolute angles ``theta = L q``,
    ``M = L^T (C o cos(theta_j - theta_k) + S o sin(theta_j - theta_k)) L``)."""
    n = arm.n
    C, G = arm.coupling_matrix(), arm.gravity_coefficients()
    S, H = arm.offset_coupling(), arm.offset_gravity()
    theta = ca.cumsum(q)
    omega = ca.cumsum(qd)
    M_theta = ca.SX(n, n)
    s = ca.SX(n, 1)
    for j in range(n):
        for k in range(n):
            delta = theta[j] - theta[k]
            M_theta[j, k] = C[j, k] * ca.cos(delta) + S[j, k] * ca.sin(delta)
            s[j] += (C[j, k] * ca.sin(delta) - S[j, k] * ca.cos(delta)) * omega[k] ** 2
    L = ca.DM(np.tril(np.ones((n, n))))
    M = L.T @ M_theta @ L + ca.DM(arm.rotor_matrix())
    coriolis = L.T @ s
    gravity = L.T @ (ca.DM(G) * ca.cos(theta) - ca.DM(H) * ca.sin(theta))
    viscous = ca.DM([link.viscous for link in arm.links])
    dry = ca.DM([link.dry for link in arm.links])
    friction = viscous * qd + dry * ca.tanh(qd / arm.friction_smoothing)
    return M, coriolis + gravity + friction


KIND = RobotKind(
    name="planar_arm", title="the arm", coordinates_title="joint angles", config=PlanarArmConfig, model=PlanarArm,
    coordinates=coordinates,
    inputs={"torque": InputQuantity("N m", "torque", "the active joints' torques [N m]"),
            "acceleration": InputQuantity("rad/s^2", "acceleration", "the active joints' accelerations [rad/s^2]")},
    symbolic_terms=symbolic_terms, c_dynamics="planar_arm.c", bodies=no_bodies)
