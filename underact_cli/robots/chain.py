"""A serial chain of parallel revolute joints, as a robot description file gives it at its zero configuration,
reduced to the planar arm's parameters (:class:`~..core.models.PlanarArm`); the readers of URDF
(:mod:`.urdf_chain`) and MJCF (:mod:`.mjcf`) give it the chain in their root frame.

- The plane is the one normal to the first joint's axis ``n``; its ``y`` axis points up (the projection of
  the root's ``+z``, URDF's up, or of the direction against an MJCF's gravity) and ``x = y x n``, so that
  turning about ``n`` turns from ``x`` to ``y``; the in-plane gravity is ``g`` times the length of that
  projection (0 for a vertical axis: a horizontal plane).
- Link ``i``'s line runs from joint ``i``'s axis to joint ``i + 1``'s (its ``length``); the last link's runs
  to the farthest frame fixed to it, or else to its centre of mass.
- The bodies a joint moves alone (its link and the bodies fixed to it) are lumped: their mass, centre of mass,
  and inertia about the axis ``n`` through it (each tensor turned into the root frame, the parallel-axis
  theorem between them); the centre of mass is split into ``com`` along the line and ``com_offset`` across it.
  ``inertia_about="joint"`` reads each tensor as about the joint's axis (files that store it so) and moves
  the sum to the centre of mass.
- A joint whose axis is ``-n`` turns the other way: our angle is ``offset + sign * q_file``, ``offset`` the
  angle of the link's line against the previous one at the file's zero (:class:`PlanarJoint`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..core.models import Link

Array = NDArray[np.float64]

#: Largest angle between joint axes still taken as parallel [rad].
PARALLEL_TOLERANCE = 1e-6


class RobotFileError(ValueError):
    """A robot description that cannot be read as a planar serial chain; the message names the file and the
    element."""


@dataclass(frozen=True)
class PlanarJoint:
    """How a file's joint angle maps to the planar arm's relative angle ``q = offset + sign * q_file``.

    Attributes
    ----------
    name : str
        The joint's name in the file.
    sign : float
        +1 where the joint's axis is the plane's normal, -1 where it points the other way.
    offset : float
        The arm's angle of this joint at the file's zero configuration [rad].
    active : bool
        Whether the joint is driven.
    """

    name: str
    sign: float
    offset: float
    active: bool


@dataclass(frozen=True)
class PlanarChain:
    """A file's planar serial chain.

    Attributes
    ----------
    links : tuple of Link
        The arm's links from base to tip.
    joints : tuple of PlanarJoint
        The file's joints, one per link.
    gravity : float
        In-plane gravitational acceleration [m/s^2].
    plane : ndarray, shape (3, 3)
        Rows: the plane's ``x``, ``y`` and normal ``n`` in the root frame.
    """

    links: tuple[Link, ...]
    joints: tuple[PlanarJoint, ...]
    gravity: float
    plane: Array = field(repr=False)

    def to_planar(self, q_file: Array) -> Array:
        """The arm's joint angles of the file's joint angles ``q_file`` (n,) [rad]."""
        return np.array([j.offset + j.sign * q for j, q in zip(self.joints, q_file)])

    def to_file(self, q: Array) -> Array:
        """The file's joint angles of the arm's ``q`` (n,) [rad]."""
        return np.array([(qi - j.offset) * j.sign for j, qi in zip(self.joints, q)])


@dataclass(frozen=True)
class ChainJoint:
    """One joint of the chain at the file's zero configuration, in its root frame.

    Attributes
    ----------
    name, link : str
        The joint's name and that of the link it moves (for messages).
    anchor, axis : ndarray, shape (3,)
        A point of its axis, and the axis (unit) [m].
    damping, friction : float
        Its viscous [N m s/rad] and dry [N m] friction.
    active : bool
        Whether it is driven.
    bodies : list of (float, ndarray (3,), ndarray (3, 3))
        Mass [kg], centre of mass [m] and inertia tensor [kg m^2] (about the centre of mass, or about the
        joint's axis where the file says so) of each massive body it moves alone.
    frames : list of ndarray (3,)
        The origins of those bodies' frames [m].
    """

    name: str
    link: str
    anchor: Array
    axis: Array
    damping: float
    friction: float
    active: bool
    bodies: list[tuple[float, Array, Array]]
    frames: list[Array]


def planar_chain(path: Path, chain: list[ChainJoint], inertia_about: str, gravity: float,
                 up: Array | None = None) -> PlanarChain:
    """The planar arm of ``chain`` (see the module docstring); ``gravity`` [m/s^2] against ``up`` (the root's
    ``+z`` by default).

    Raises
    ------
    RobotFileError
        Axes not parallel, a link of no length, a moving link without mass, an inertia about the joint less than
        ``m r^2``, no driven joint.
    """
    normal = chain[0].axis
    for joint in chain:
        angle = float(np.arcsin(min(1.0, np.linalg.norm(np.cross(joint.axis, normal)))))
        if angle > PARALLEL_TOLERANCE:
            raise RobotFileError(f"{path}: joint {joint.name!r}: its axis is {np.degrees(angle):.3g} deg off that "
                                 f"of joint {chain[0].name!r}; a planar arm's axes are parallel")
        if not joint.bodies:
            raise RobotFileError(f"{path}: link {joint.link!r}: no mass (joint {joint.name!r} moves it); a link's "
                                 "mass is positive")
    plane, g = _plane(normal, gravity, np.array([0.0, 0.0, 1.0]) if up is None else up)
    points = [plane[:2] @ j.anchor for j in chain]
    lumped = [_lumped(j, plane, inertia_about) for j in chain]
    ends = points[1:] + [_tip(chain[-1], plane, points[-1], lumped[-1][1])]
    links, joints, before = [], [], 0.0
    for k, joint in enumerate(chain):
        line = ends[k] - points[k]
        length = float(np.linalg.norm(line))
        if length < 1e-12:
            raise RobotFileError(f"{path}: joint {joint.name!r}: the link it moves has no length in the plane "
                                 "(the next joint lies on its axis)")
        theta = float(np.arctan2(line[1], line[0]))
        mass, com, inertia = lumped[k]
        e = line / length
        r = com - points[k]
        along, across = float(r @ e), float(e[0] * r[1] - e[1] * r[0])
        if ends[k] is com:  # a last link's line drawn to its centre of mass
            along, across = length, 0.0
        if inertia_about == "joint":  # the parallel-axis theorem, from the joint's axis to the centre of mass
            inertia -= mass * (along**2 + across**2)
            if inertia < -1e-12:
                raise RobotFileError(f"{path}: link {joint.link!r}: its inertia about the joint axis is less than "
                                     "m r^2 (it cannot be about the joint: inertia_about: com?)")
        links.append(Link(length, mass, along, max(inertia, 0.0), joint.active, joint.damping, joint.friction,
                          across))
        joints.append(PlanarJoint(joint.name, float(np.sign(joint.axis @ normal)), _wrap(theta - before),
                                  joint.active))
        before = theta
    if not any(link.active for link in links):
        raise RobotFileError(f"{path}: no joint of the chain is driven; at least one must be active")
    return PlanarChain(tuple(links), tuple(joints), g, plane)


def _plane(normal: Array, gravity: float, up: Array) -> tuple[Array, float]:
    """The plane's axes (rows x, y, n) and its in-plane gravity."""
    up = up - (up @ normal) * normal
    if np.linalg.norm(up) > 1e-9:
        y = up / np.linalg.norm(up)
        g = gravity * float(np.linalg.norm(up))
    else:  # a vertical axis: the horizontal plane, x from the root's x
        x0 = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
        x0 = x0 / np.linalg.norm(x0) if np.linalg.norm(x0) > 1e-9 else np.array([0.0, 1.0, 0.0])
        y, g = np.cross(normal, x0), 0.0
    return np.vstack([np.cross(y, normal), y, normal]), g


def _lumped(joint: ChainJoint, plane: Array, inertia_about: str) -> tuple[float, Array, float]:
    """Mass, in-plane centre of mass and inertia about the plane's normal of the bodies the joint moves alone:
    through the centre of mass, or with ``inertia_about="joint"`` the sum of the tensors' (each then about
    the joint's axis)."""
    n = plane[2]
    parts = [(m, plane[:2] @ c, float(n @ inertia @ n)) for m, c, inertia in joint.bodies]
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    if inertia_about == "joint":
        return mass, com, sum(i for _, _, i in parts)
    return mass, com, sum(i + m * float((c - com) @ (c - com)) for m, c, i in parts)


def _tip(joint: ChainJoint, plane: Array, start: Array, com: Array) -> Array:
    """Where the last link's line ends: the farthest frame fixed to it, else its centre of mass."""
    frames = [plane[:2] @ p for p in joint.frames]
    far = max(frames, key=lambda p: float(np.linalg.norm(p - start)))
    return far if np.linalg.norm(far - start) > 1e-9 else com


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)
