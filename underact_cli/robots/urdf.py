"""Planar arms from a URDF (``robot.kind: urdf``): the file's serial chain of parallel revolute joints, its
links' parameters extracted as :mod:`.urdf_chain` says, built as :class:`~underact_cli.core.models.PlanarArm`.

Angles in the config (``motion.start``, ``goal``, initial errors) are the arm's: relative angles in the
plane, ``q_1`` from the plane's ``x`` axis (horizontal for a vertical plane); ``underact robot FILE.urdf``
shows each joint's offset and sign against the URDF's own angles.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Literal

from pydantic import Field, NonNegativeFloat, PositiveFloat, PrivateAttr, model_validator

from ..core.models import PlanarArm
from ..schema import Strict
from .base import INPUT_LIMIT, INPUT_MODE_FIELD, TORQUE_LIMIT, InputModeName, PerActive, RobotConfigBase, RobotKind
from .chain import PlanarChain, RobotFileError
from .planar_arm import KIND as PLANAR_ARM
from .urdf_chain import read_chain


class JointFriction(Strict):
    """A joint's friction, in place of the file's (a URDF's ``<dynamics damping friction>``, an MJCF's
    ``damping`` and ``frictionloss``)."""

    viscous: NonNegativeFloat = Field(0.0, description="[N m s/rad]")
    dry: NonNegativeFloat = Field(0.0, description="Coulomb friction [N m]")


class DescribedArm(RobotConfigBase):
    """What the arm kinds read from a description file share (:class:`UrdfArmConfig`, and ``mjcf``'s): their
    keys (each kind words ``kind``, ``file``, ``joints``, ``tip`` and ``passive`` and adds its own), the chain,
    read once by :meth:`_read`, and the arm it builds with ``friction`` in place of the file's."""

    kind: str  # each kind's literal, and the next four its own words, in these places
    file: str
    joints: list[str] | None = None
    tip: str | None = None
    passive: list[str] | None = None
    friction: dict[str, JointFriction] = Field(default_factory=dict, description="per joint name, in place "
                                                                                 "of the file's friction")
    friction_smoothing: PositiveFloat = Field(0.05, description="dry-friction smoothing velocity [rad/s]")
    input: InputModeName = Field("torque", description=INPUT_MODE_FIELD)
    input_limit: PerActive | None = INPUT_LIMIT
    torque_limit: PerActive | None = TORQUE_LIMIT
    _chain: PlanarChain | None = PrivateAttr(None)

    def _read(self) -> PlanarChain:
        raise NotImplementedError

    @model_validator(mode="after")
    def _known_joints(self) -> DescribedArm:
        names = [j.name for j in self.chain.joints]
        unknown = [name for name in self.friction if name not in names]
        if unknown:
            raise ValueError(f"robot.friction: {unknown[0]!r} is not a joint of the chain ({', '.join(names)})")
        return self

    @property
    def chain(self) -> PlanarChain:
        """The file's chain, read once.

        Raises
        ------
        ValueError
            ``robot.file: FILE: ...``, one line (a :class:`~.chain.RobotFileError`'s).
        """
        if self._chain is None:
            try:
                self._chain = self._read()
            except RobotFileError as exc:
                raise ValueError(f"robot.file: {exc}") from None
        return self._chain

    @property
    def n(self) -> int:
        return len(self.chain.links)

    @property
    def n_active(self) -> int:
        return sum(link.active for link in self.chain.links)

    def build(self) -> PlanarArm:
        links = tuple(replace(link, **self.friction[joint.name].model_dump()) if joint.name in self.friction
                      else link for link, joint in zip(self.chain.links, self.chain.joints))
        return PlanarArm(links, self.friction_smoothing, self.chain.gravity, self.input)


class UrdfArmConfig(DescribedArm):
    """A planar arm read from a URDF file."""

    kind: Literal["urdf"] = Field(description="a planar serial arm read from a URDF file")
    file: str = Field(description="the URDF, relative to the config")
    joints: list[str] | None = Field(None, description="the chain's joints from the base (default: the chain "
                                                       "from the root, to robot.tip if given)")
    tip: str | None = Field(None, description="the link that ends the chain")
    passive: list[str] | None = Field(None, description="the joints without actuator (default: those without a "
                                                        "<transmission>)")
    inertia_about: Literal["com", "joint"] = Field(
        "com", description="what the file's inertia tensors are about: com (URDF's rule) or joint (the axis of "
                           "the link's joint)")
    world_gravity: NonNegativeFloat = Field(9.81, description="gravity along the URDF's -z [m/s^2]; the arm "
                                                              "feels its part in the plane")

    def _read(self) -> PlanarChain:
        return read_chain(Path(self.file), self.joints, self.tip, self.passive, self.inertia_about,
                          self.world_gravity)


KIND = RobotKind(
    name="urdf", title=PLANAR_ARM.title, coordinates_title=PLANAR_ARM.coordinates_title, config=UrdfArmConfig,
    model=PlanarArm, coordinates=PLANAR_ARM.coordinates, inputs=PLANAR_ARM.inputs,
    symbolic_terms=PLANAR_ARM.symbolic_terms, c_dynamics=PLANAR_ARM.c_dynamics, bodies=PLANAR_ARM.bodies)
