"""What every robot kind declares (:class:`RobotKind`), and the config fields all kinds share.

A robot kind is one module of this package: its config schema (the ``robot:`` section, a subclass of
:class:`RobotConfigBase`), the core model it builds, and what the rest of the tool asks of a robot: the
names and units of its coordinates and input, its symbolic (CasADi) dynamics for the peers, the C of its
dynamics for an export, and the bodies drawn beside its links. See docs/robot_kinds.md.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field, PositiveFloat, model_validator

from ..core.limits import InputLimits
from ..core.models import InputMode, Robot
from ..schema import Strict

Array = NDArray[np.float64]

InputModeName = Literal["torque", "acceleration"]
INPUT_MODE_FIELD = "torque: u is the active joints' torques (force on a cart); acceleration: their accelerations"

PerActive = PositiveFloat | list[PositiveFloat]

INPUT_LIMIT = Field(None, description="bound on |input| per active joint, one value for all or one each [N m, "
                    "N in torque mode; rad/s^2, m/s^2 in acceleration mode]; the plan, EL and NO respect it and "
                    "the plant saturates at it")
TORQUE_LIMIT = Field(None, description="acceleration mode only: bound on the implied |torque| per active joint, "
                     "one value for all or one each [N m; N for a cart]; the plan respects it at every sample")


class RobotConfigBase(Strict):
    """The ``robot:`` section of every kind: its input mode and the actuator limits of its active joints.

    A kind's schema declares ``kind`` (a literal, its name), its own fields, and ``input``, ``input_limit``
    and ``torque_limit`` (after its own, with :data:`INPUT_MODE_FIELD`, :data:`INPUT_LIMIT` and
    :data:`TORQUE_LIMIT`), and implements :meth:`build`, :attr:`n` and :attr:`n_active`.
    """

    if TYPE_CHECKING:  # fields of each subclass, declared there to follow its own fields
        kind: str
        input: InputModeName
        input_limit: PerActive | None
        torque_limit: PerActive | None

    @model_validator(mode="after")
    def _limits(self) -> RobotConfigBase:
        for key in ("input_limit", "torque_limit"):
            value = getattr(self, key)
            if isinstance(value, list) and len(value) != self.n_active:
                raise ValueError(f"robot.{key}: has {len(value)} values, the robot has "
                                 f"{self.n_active} active joint{'s' if self.n_active > 1 else ''}")
        if self.torque_limit is not None and self.input != "acceleration":
            raise ValueError("robot.torque_limit: only with input: acceleration (with torque input, "
                             "robot.input_limit bounds the torque)")
        return self

    @property
    def n(self) -> int:
        """Number of joints."""
        raise NotImplementedError

    @property
    def n_active(self) -> int:
        """Number of active joints (inputs)."""
        raise NotImplementedError

    def build(self) -> Robot:
        """The controller's model of this robot (SI units)."""
        raise NotImplementedError

    def build_limits(self) -> InputLimits:
        """The :class:`InputLimits` of the active joints."""
        def per_active(value: PerActive | None) -> np.ndarray | None:
            return None if value is None else np.broadcast_to(value, (self.n_active,)).astype(float)
        return InputLimits(per_active(self.input_limit), per_active(self.torque_limit))


@dataclass(frozen=True)
class Coordinate:
    """One generalised coordinate as tables and figures name it.

    Attributes
    ----------
    name : str
        In words: ``"joint 1 (active)"``, ``"cart position"``.
    symbol : str
        ``"q1"``, ``"s"``.
    unit : str
        The config's and the tables' unit: ``"deg"`` or ``"m"`` (velocities per second).
    """

    name: str
    symbol: str
    unit: str


@dataclass(frozen=True)
class InputQuantity:
    """What the input ``u`` is in one input mode.

    Attributes
    ----------
    unit : str
        ``"N m"``, ``"rad/s^2"``.
    quantity : str
        ``"torque"``, ``"force"`` or ``"acceleration"``.
    description : str
        In words with the unit, for exports: ``"the active joints' torques [N m]"``.
    """

    unit: str
    quantity: str
    description: str


#: A rectangle to draw in the plane: (x, y, width, height) [m], from its lower left corner.
Rectangle = tuple[float, float, float, float]


@dataclass(frozen=True)
class RobotKind:
    """One robot kind: what the config reads, what it builds, and how the tool shows and exports it.

    Attributes
    ----------
    name : str
        The config's ``robot.kind``.
    title : str
        The robot in words, for figure titles: ``"the arm"``.
    coordinates_title : str
        Its coordinates in words: ``"joint angles"``.
    config : type of RobotConfigBase
        The schema of the ``robot:`` section.
    model : type
        The core model class that ``config.build()`` returns.
    coordinates : callable (Robot) -> list of Coordinate
        Name, symbol and unit of each coordinate of a built model.
    inputs : dict of str to InputQuantity
        What ``u`` is, by input mode.
    symbolic_terms : callable (casadi, Robot, q, qd) -> (M, h)
        The mass matrix and ``h = c + g + d`` as CasADi expressions (the peers' model).
    c_dynamics : str
        The file of ``underact_cli/export/c`` with the C of the model's inverse dynamics.
    bodies : callable (Robot, ndarray (p, 2)) -> list of Rectangle
        What to draw besides the line through :meth:`~underact_cli.core.models.RigidBodyModel.joint_positions`
        (a cart's box), given those points.
    """

    name: str
    title: str
    coordinates_title: str
    config: type[RobotConfigBase]
    model: type
    coordinates: Callable[[Any], list[Coordinate]]
    inputs: Mapping[InputMode, InputQuantity]
    symbolic_terms: Callable[[Any, Any, Any, Any], tuple[Any, Any]]
    c_dynamics: str
    bodies: Callable[[Any, Array], list[Rectangle]]


def no_bodies(robot: Robot, points: Array) -> list[Rectangle]:
    """Nothing but the links (:attr:`RobotKind.bodies` of an arm)."""
    return []
