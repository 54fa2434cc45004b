"""Robot kinds, one module each (:mod:`.planar_arm`, :mod:`.cart_pole`, :mod:`.urdf`, :mod:`.mjcf`): the
``robot:`` section of a config, the model it builds, and how the tool names, draws, symbolically
differentiates and exports the robot.

Adding a kind is adding a module that defines ``KIND`` (a :class:`RobotKind`) and listing it in
:data:`KINDS`; docs/robot_kinds.md shows how.
"""

from __future__ import annotations

from typing import Annotated, Union

from pydantic import Field

from ..core.models import Robot
from . import cart_pole, mjcf, planar_arm, urdf
from .base import Coordinate, InputQuantity, Rectangle, RobotConfigBase, RobotKind

#: Every robot kind by its ``robot.kind`` name.
KINDS: dict[str, RobotKind] = {k.name: k for k in (planar_arm.KIND, cart_pole.KIND, urdf.KIND, mjcf.KIND)}

#: The config's ``robot:`` section: one of the kinds' schemas, chosen by ``kind``.
RobotConfig = Annotated[Union[tuple(k.config for k in KINDS.values())], Field(discriminator="kind")]  # noqa: UP007


def kind_of(robot: Robot) -> RobotKind:
    """The kind of a built model (the first kind that builds its class).

    Raises
    ------
    TypeError
        For a model no kind builds.
    """
    for kind in KINDS.values():
        if isinstance(robot, kind.model):
            return kind
    raise TypeError(f"no robot kind builds a {type(robot).__name__}")


__all__ = ["KINDS", "Coordinate", "InputQuantity", "Rectangle", "RobotConfig", "RobotConfigBase", "RobotKind",
           "kind_of"]
