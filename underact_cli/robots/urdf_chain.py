"""A planar serial chain read from a URDF: the links' planar parameters of :class:`~..core.models.PlanarArm`.

The URDF is read with the standard library's XML parser. The chain is a sequence of revolute (or
continuous) joints with parallel axes; links fixed to a moving link (frames, a tip weight) are lumped into
it. At the URDF's zero configuration, with every pose in the root link's frame:

- the plane is the one normal to the first joint's axis ``n``; its ``y`` axis points up (the projection of
  the root's ``+z``, URDF's up) and ``x = y x n``, so that turning about ``n`` turns from ``x`` to ``y``; the
  in-plane gravity is ``g`` times the length of that projection (0 for a vertical axis: a horizontal plane);
- link ``i``'s line runs from joint ``i``'s axis to joint ``i + 1``'s (its ``length``); the last link's runs
  to the farthest frame fixed to it, or else to its centre of mass;
- a link's centre of mass is split into ``com`` along the line and ``com_offset`` across it, and its
  inertia is taken about the axis ``n`` through the centre of mass (the tensor turned into the root frame);
  ``inertia_about="joint"`` reads the tensor as about the joint's axis (files that store it so), and moves
  it to the centre of mass;
- a joint whose axis is ``-n`` turns the other way: our angle is ``offset + sign * q_urdf``, ``offset`` the
  angle of the link's line against the previous one at the URDF's zero (:class:`PlanarJoint`).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..core.models import Link

Array = NDArray[np.float64]

#: Joint types that turn about an axis; the others (prismatic, floating, planar) cannot be an arm's joints.
REVOLUTE = ("revolute", "continuous")
#: Largest angle between joint axes still taken as parallel [rad].
PARALLEL_TOLERANCE = 1e-6


class UrdfError(ValueError):
    """A URDF that cannot be read as a planar serial chain; the message names the file and the element."""


@dataclass(frozen=True)
class PlanarJoint:
    """How a URDF joint's angle maps to the planar arm's relative angle ``q = offset + sign * q_urdf``.

    Attributes
    ----------
    name : str
        The joint's name in the URDF.
    sign : float
        +1 where the joint's axis is the plane's normal, -1 where it points the other way.
    offset : float
        The arm's angle of this joint at the URDF's zero configuration [rad].
    active : bool
        Whether the joint is driven.
    """

    name: str
    sign: float
    offset: float
    active: bool


@dataclass(frozen=True)
class PlanarChain:
    """A URDF's planar serial chain.

    Attributes
    ----------
    links : tuple of Link
        The arm's links from base to tip.
    joints : tuple of PlanarJoint
        The URDF's joints, one per link.
    gravity : float
        In-plane gravitational acceleration [m/s^2].
    plane : ndarray, shape (3, 3)
        Rows: the plane's ``x``, ``y`` and normal ``n`` in the root link's frame.
    """

    links: tuple[Link, ...]
    joints: tuple[PlanarJoint, ...]
    gravity: float
    plane: Array = field(repr=False)

    def to_planar(self, q_urdf: Array) -> Array:
        """The arm's joint angles of URDF joint angles ``q_urdf`` (n,) [rad]."""
        return np.array([j.offset + j.sign * q for j, q in zip(self.joints, q_urdf)])

    def to_urdf(self, q: Array) -> Array:
        """The URDF's joint angles of the arm's ``q`` (n,) [rad]."""
        return np.array([(qi - j.offset) * j.sign for j, qi in zip(self.joints, q)])


@dataclass
class _Body:
    """A URDF link's inertial data in its own frame."""

    mass: float
    com: Array
    inertia: Array  # about the centre of mass, axes of the link frame


@dataclass
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    origin: Array  # 4x4, the child frame in the parent's at zero
    axis: Array
    damping: float
    friction: float


def read_chain(path: Path, joints: list[str] | None = None, tip: str | None = None,
               passive: list[str] | None = None, inertia_about: str = "com", gravity: float = 9.81) -> PlanarChain:
    """The planar serial chain of the URDF at ``path``.

    Parameters
    ----------
    path : Path
        The URDF file.
    joints : list of str, optional
        The chain's joints from the base; by default the chain from the root to the tip (or the only one).
    tip : str, optional
        The link that ends the chain.
    passive : list of str, optional
        The joints without actuator; by default those without a ``<transmission>`` (where the file has any).
    inertia_about : {"com", "joint"}
        What the files' inertia tensors are about (see the module docstring).
    gravity : float
        The magnitude of the URDF's gravity, along its root's ``-z`` [m/s^2].

    Raises
    ------
    UrdfError
        One line naming the file and the element.
    """
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise UrdfError(f"{path}: not XML ({exc})") from None
    except OSError as exc:
        raise UrdfError(f"{path}: cannot be read ({exc.strerror})") from None
    if root.tag != "robot":
        raise UrdfError(f"{path}: not a URDF (its root element is <{root.tag}>, not <robot>)")
    bodies = {link.get("name", ""): _body(path, link) for link in root.findall("link")}
    by_child = {j.child: j for j in (_joint(path, e, bodies) for e in root.findall("joint"))}
    chain = _chain_joints(path, by_child, bodies, joints, tip)
    return _planar(path, chain, by_child, bodies, _passive(path, root, chain, passive), inertia_about, gravity)


def _where(path: Path, element: ET.Element) -> str:
    return f"{path}: {element.tag} {element.get('name', '')!r}"


def _floats(path: Path, element: ET.Element, attribute: str, count: int, default: str) -> Array:
    text = element.get(attribute, default)
    try:
        values = np.array([float(v) for v in text.split()])
    except ValueError:
        values = np.array([])
    if values.size != count or not np.all(np.isfinite(values)):
        raise UrdfError(f"{path}: <{element.tag}> {attribute}={text!r}: expected {count} finite numbers")
    return values


def _pose(path: Path, origin: ET.Element | None) -> Array:
    """The 4x4 transform of an ``<origin xyz rpy>`` (roll about x, pitch about y, yaw about z, fixed axes)."""
    T = np.eye(4)
    if origin is None:
        return T
    xyz = _floats(path, origin, "xyz", 3, "0 0 0")
    roll, pitch, yaw = _floats(path, origin, "rpy", 3, "0 0 0")
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    T[:3, :3] = Rz @ Ry @ Rx
    T[:3, 3] = xyz
    return T


def _body(path: Path, link: ET.Element) -> _Body | None:
    inertial = link.find("inertial")
    if inertial is None:
        return None
    mass_tag, tensor_tag = inertial.find("mass"), inertial.find("inertia")
    if mass_tag is None or tensor_tag is None:
        missing = "<mass>" if mass_tag is None else "<inertia>"
        raise UrdfError(f"{_where(path, link)}: its <inertial> has no {missing}")
    mass = float(_floats(path, mass_tag, "value", 1, "")[0])
    if mass < 0:
        raise UrdfError(f"{_where(path, link)}: mass {mass:g} kg; a mass is positive")
    names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    ixx, ixy, ixz, iyy, iyz, izz = (float(_floats(path, tensor_tag, k, 1, "0")[0]) for k in names)
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    smallest = float(np.linalg.eigvalsh(tensor)[0])
    if smallest < -1e-12 * max(1.0, float(np.abs(tensor).max())):
        raise UrdfError(f"{_where(path, link)}: its inertia tensor is not positive semidefinite (an eigenvalue "
                        f"of {smallest:.3g} kg m^2)")
    pose = _pose(path, inertial.find("origin"))
    R = pose[:3, :3]
    return _Body(mass, pose[:3, 3], R @ tensor @ R.T)


def _joint(path: Path, element: ET.Element, bodies: dict[str, _Body | None]) -> _Joint:
    where = _where(path, element)
    parent, child = element.find("parent"), element.find("child")
    if parent is None or child is None:
        raise UrdfError(f"{where}: no <{'parent' if parent is None else 'child'}>")
    names = parent.get("link", ""), child.get("link", "")
    for name in names:
        if name not in bodies and name != "world":
            raise UrdfError(f"{where}: no link {name!r} in the file")
    axis_tag, dynamics = element.find("axis"), element.find("dynamics")
    axis = _floats(path, axis_tag, "xyz", 3, "1 0 0") if axis_tag is not None else np.array([1.0, 0.0, 0.0])
    values = []
    for key in ("damping", "friction"):
        value = float(_floats(path, dynamics, key, 1, "0")[0]) if dynamics is not None else 0.0
        if value < 0:
            raise UrdfError(f"{where}: <dynamics> {key}={value:g}; it is not negative")
        values.append(value)
    return _Joint(element.get("name", ""), element.get("type", ""), names[0], names[1],
                  _pose(path, element.find("origin")), axis, *values)


def _moving(joint: _Joint) -> bool:
    return joint.type != "fixed"


def _chain_joints(path: Path, by_child: dict[str, _Joint], bodies: dict[str, _Body | None],
                  names: list[str] | None, tip: str | None) -> list[_Joint]:
    """The chain's joints from the base, checked: revolute, one after another, no branch off it."""
    by_name = {j.name: j for j in by_child.values()}
    if names is not None:
        for name in names:
            if name not in by_name:
                raise UrdfError(f"{path}: no joint {name!r} in the file (its joints: {', '.join(by_name)})")
        chain = [by_name[name] for name in names]
    elif tip is not None:
        if tip not in bodies:
            raise UrdfError(f"{path}: no link {tip!r} in the file")
        chain, link = [], tip
        while link in by_child:
            joint = by_child[link]
            if _moving(joint):
                chain.insert(0, joint)
            link = joint.parent
    else:
        chain, link = [], _root(path, by_child, bodies)
        while True:
            moving = [j for j in _attached(link, by_child) if _moving(j)]
            if len(moving) > 1:
                raise UrdfError(f"{path}: the chain branches at link {link!r} (joints "
                                f"{', '.join(repr(j.name) for j in moving)}): choose one with robot.joints or "
                                "robot.tip")
            if not moving:
                break
            chain.append(moving[0])
            link = moving[0].child
    for joint in chain:
        if joint.type not in REVOLUTE:
            raise UrdfError(f"{path}: joint {joint.name!r} is {joint.type or 'untyped'}; an arm's joints are "
                            f"{' or '.join(REVOLUTE)}")
    for before, after in zip(chain, chain[1:]):
        if after.parent not in _fixed_to(before.child, by_child):
            raise UrdfError(f"{path}: joint {after.name!r} does not follow joint {before.name!r} (its parent "
                            f"link {after.parent!r} is not moved by {before.name!r} alone)")
    if len(chain) < 2:
        raise UrdfError(f"{path}: the chain has {len(chain)} revolute joint{'s' * (len(chain) != 1)}; an arm "
                        "needs at least 2")
    for joint in chain:
        for other in _moving_off(joint.child, by_child):
            if other not in chain:
                raise UrdfError(f"{path}: joint {other.name!r} branches off the chain at link {other.parent!r}; "
                                "a planar arm is one serial chain")
    return chain


def _root(path: Path, by_child: dict[str, _Joint], bodies: dict[str, _Body | None]) -> str:
    roots = [name for name in bodies if name not in by_child]
    roots += sorted({j.parent for j in by_child.values() if j.parent not in bodies})  # "world"
    if len(roots) != 1:
        raise UrdfError(f"{path}: {len(roots)} root links ({', '.join(roots) or 'a loop'}); a URDF is one tree")
    return roots[0]


def _attached(link: str, by_child: dict[str, _Joint]) -> list[_Joint]:
    """The joints whose parent is ``link`` or a link fixed to it."""
    links = _fixed_to(link, by_child)
    return [j for j in by_child.values() if j.parent in links and not (j.type == "fixed" and j.child in links)]


def _moving_off(link: str, by_child: dict[str, _Joint]) -> list[_Joint]:
    return [j for j in _attached(link, by_child) if _moving(j)]


def _fixed_to(link: str, by_child: dict[str, _Joint]) -> list[str]:
    """``link`` and the links fixed to it, below it."""
    links, k = [link], 0
    while k < len(links):
        links += [j.child for j in by_child.values() if j.parent == links[k] and j.type == "fixed"]
        k += 1
    return links


def _passive(path: Path, root: ET.Element, chain: list[_Joint], passive: list[str] | None) -> set[str]:
    names = {j.name for j in chain}
    if passive is not None:
        unknown = [p for p in passive if p not in names]
        if unknown:
            raise UrdfError(f"{path}: robot.passive: {unknown[0]!r} is not a joint of the chain "
                            f"({', '.join(sorted(names))})")
        return set(passive)
    driven = {e.get("name") for t in root.findall("transmission") for e in t.iter("joint")}
    if not driven:
        raise UrdfError(f"{path}: no <transmission> says which joints are driven: name the passive ones in "
                        "robot.passive")
    return names - driven


def _poses(chain: list[_Joint], by_child: dict[str, _Joint]) -> dict[str, Array]:
    """Every link's pose in the root frame at zero, from the links above the chain down."""
    poses: dict[str, Array] = {}

    def pose(link: str) -> Array:
        if link not in poses:
            joint = by_child.get(link)
            poses[link] = np.eye(4) if joint is None else pose(joint.parent) @ joint.origin
        return poses[link]

    for joint in chain:
        for link in _fixed_to(joint.child, by_child):
            pose(link)
    return poses


def _planar(path: Path, chain: list[_Joint], by_child: dict[str, _Joint], bodies: dict[str, _Body | None],
            passive: set[str], inertia_about: str, gravity: float) -> PlanarChain:
    poses = _poses(chain, by_child)
    axes = [poses[j.child][:3, :3] @ (j.axis / np.linalg.norm(j.axis)) for j in chain]
    normal = axes[0]
    for joint, axis in zip(chain, axes):
        angle = float(np.arcsin(min(1.0, np.linalg.norm(np.cross(axis, normal)))))
        if angle > PARALLEL_TOLERANCE:
            raise UrdfError(f"{path}: joint {joint.name!r}: its axis is {np.degrees(angle):.3g} deg off that of "
                            f"joint {chain[0].name!r}; a planar arm's axes are parallel")
    up = np.array([0.0, 0.0, 1.0]) - normal[2] * normal
    if np.linalg.norm(up) > 1e-9:
        y = up / np.linalg.norm(up)
        g = gravity * float(np.linalg.norm(up))
    else:  # a vertical axis: the horizontal plane, x from the root's x
        x0 = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
        x0 = x0 / np.linalg.norm(x0) if np.linalg.norm(x0) > 1e-9 else np.array([0.0, 1.0, 0.0])
        y, g = np.cross(normal, x0), 0.0
    plane = np.vstack([np.cross(y, normal), y, normal])
    joint_points = [plane[:2] @ poses[j.child][:3, 3] for j in chain]
    lumped = [_lumped(path, j, by_child, bodies, poses, plane, inertia_about) for j in chain]
    ends = joint_points[1:] + [_tip(chain[-1], by_child, poses, plane, joint_points[-1], lumped[-1][1])]
    links, joints, before = [], [], 0.0
    for k, joint in enumerate(chain):
        line = ends[k] - joint_points[k]
        length = float(np.linalg.norm(line))
        if length < 1e-12:
            raise UrdfError(f"{path}: joint {joint.name!r}: the link it moves has no length in the plane (the "
                            "next joint lies on its axis)")
        theta = float(np.arctan2(line[1], line[0]))
        mass, com, inertia = lumped[k]
        e = line / length
        r = com - joint_points[k]
        along, across = float(r @ e), float(e[0] * r[1] - e[1] * r[0])
        if ends[k] is com:  # a last link's line drawn to its centre of mass
            along, across = length, 0.0
        if inertia_about == "joint":  # the parallel-axis theorem, from the joint's axis to the centre of mass
            inertia -= mass * (along**2 + across**2)
            if inertia < -1e-12:
                raise UrdfError(f"{path}: link {joint.child!r}: its inertia about the joint axis is less than "
                                "m r^2 (it cannot be about the joint: inertia_about: com?)")
        links.append(Link(length, mass, along, max(inertia, 0.0), joint.name not in passive, joint.damping,
                          joint.friction, across))
        joints.append(PlanarJoint(joint.name, float(np.sign(axes[k] @ normal)), _wrap(theta - before),
                                  joint.name not in passive))
        before = theta
    if not any(link.active for link in links):
        raise UrdfError(f"{path}: no joint of the chain is driven; at least one must be active")
    return PlanarChain(tuple(links), tuple(joints), g, plane)


def _lumped(path: Path, joint: _Joint, by_child: dict[str, _Joint], bodies: dict[str, _Body | None],
            poses: dict[str, Array], plane: Array, inertia_about: str) -> tuple[float, Array, float]:
    """Mass, in-plane centre of mass and inertia about the plane's normal, of the links the joint moves alone
    (its child and the links fixed to it): the inertia through the centre of mass, or with
    ``inertia_about="joint"`` the sum of the tensors' (each then about the joint's axis)."""
    parts = []
    for name in _fixed_to(joint.child, by_child):
        body = bodies.get(name)
        if body is not None and body.mass > 0:
            R, p = poses[name][:3, :3], poses[name][:3, 3]
            parts.append((body.mass, plane[:2] @ (p + R @ body.com), float(plane[2] @ R @ body.inertia @ R.T
                                                                            @ plane[2])))
    if not parts:
        missing = bodies.get(joint.child) is None
        raise UrdfError(f"{path}: link {joint.child!r}: " + ("no <inertial>" if missing else "mass 0 kg")
                        + f" (joint {joint.name!r} moves it); a link's mass is positive")
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    if inertia_about == "joint":
        return mass, com, sum(i for _, _, i in parts)
    return mass, com, sum(i + m * float((c - com) @ (c - com)) for m, c, i in parts)


def _tip(joint: _Joint, by_child: dict[str, _Joint], poses: dict[str, Array], plane: Array, start: Array,
         com: Array) -> Array:
    """Where the last link's line ends: the farthest frame fixed to it, else its centre of mass."""
    frames = [plane[:2] @ poses[name][:3, 3] for name in _fixed_to(joint.child, by_child)]
    far = max(frames, key=lambda p: float(np.linalg.norm(p - start)))
    return far if np.linalg.norm(far - start) > 1e-9 else com


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)
