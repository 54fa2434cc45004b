"""A planar serial chain read from a URDF (``robot.kind: urdf``), with the standard library's XML parser.

The chain is a sequence of revolute (or continuous) joints, one after another, without a branch off it; links
fixed to a moving link (frames, a tip weight) go with it. Poses are taken at the URDF's zero configuration in
the root link's frame (joint origins ``xyz`` then ``rpy`` as roll, pitch, yaw about fixed axes, the joint's
axis in its child's frame, each ``<inertial>`` turned by its own ``rpy``); :mod:`.chain` reduces the chain
to the planar arm.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .chain import ChainJoint, PlanarChain, RobotFileError, planar_chain

Array = NDArray[np.float64]

#: Joint types that turn about an axis; the others (prismatic, floating, planar) cannot be an arm's joints.
REVOLUTE = ("revolute", "continuous")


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
    RobotFileError
        One line naming the file and the element.
    """
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise RobotFileError(f"{path}: not XML ({exc})") from None
    except OSError as exc:
        raise RobotFileError(f"{path}: cannot be read ({exc.strerror})") from None
    if root.tag != "robot":
        raise RobotFileError(f"{path}: not a URDF (its root element is <{root.tag}>, not <robot>)")
    bodies = {link.get("name", ""): _body(path, link) for link in root.findall("link")}
    by_child = {j.child: j for j in (_joint(path, e, bodies) for e in root.findall("joint"))}
    chain = _chain_joints(path, by_child, bodies, joints, tip)
    at_zero = _at_zero(chain, by_child, bodies, _passive(path, root, chain, passive))
    for joint, moving in zip(at_zero, chain):
        if not joint.bodies and bodies.get(moving.child) is None:
            raise RobotFileError(f"{path}: link {moving.child!r}: no <inertial> (joint {moving.name!r} moves it); a "
                                 "link's mass is positive")
    return planar_chain(path, at_zero, inertia_about, gravity)


def _where(path: Path, element: ET.Element) -> str:
    return f"{path}: {element.tag} {element.get('name', '')!r}"


def _floats(path: Path, element: ET.Element, attribute: str, count: int, default: str) -> Array:
    text = element.get(attribute, default)
    try:
        values = np.array([float(v) for v in text.split()])
    except ValueError:
        values = np.array([])
    if values.size != count or not np.all(np.isfinite(values)):
        raise RobotFileError(f"{path}: <{element.tag}> {attribute}={text!r}: expected {count} finite numbers")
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
        raise RobotFileError(f"{_where(path, link)}: its <inertial> has no {missing}")
    mass = float(_floats(path, mass_tag, "value", 1, "")[0])
    if mass < 0:
        raise RobotFileError(f"{_where(path, link)}: mass {mass:g} kg; a mass is positive")
    names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    ixx, ixy, ixz, iyy, iyz, izz = (float(_floats(path, tensor_tag, k, 1, "0")[0]) for k in names)
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    moments = np.linalg.eigvalsh(tensor)
    tolerance = 1e-12 * max(1.0, float(np.abs(tensor).max()))
    if moments[0] < -tolerance:
        raise RobotFileError(f"{_where(path, link)}: its inertia tensor is not positive semidefinite (an eigenvalue "
                             f"of {moments[0]:.3g} kg m^2)")
    if moments[0] + moments[1] < moments[2] - tolerance:
        raise RobotFileError(f"{_where(path, link)}: its inertia tensor is no rigid body's (principal moments "
                             f"{', '.join(f'{m:.3g}' for m in moments)} kg m^2 break A + B >= C)")
    pose = _pose(path, inertial.find("origin"))
    R = pose[:3, :3]
    return _Body(mass, pose[:3, 3], R @ tensor @ R.T)


def _joint(path: Path, element: ET.Element, bodies: dict[str, _Body | None]) -> _Joint:
    where = _where(path, element)
    parent, child = element.find("parent"), element.find("child")
    if parent is None or child is None:
        raise RobotFileError(f"{where}: no <{'parent' if parent is None else 'child'}>")
    names = parent.get("link", ""), child.get("link", "")
    for name in names:
        if name not in bodies and name != "world":
            raise RobotFileError(f"{where}: no link {name!r} in the file")
    axis_tag, dynamics = element.find("axis"), element.find("dynamics")
    axis = _floats(path, axis_tag, "xyz", 3, "1 0 0") if axis_tag is not None else np.array([1.0, 0.0, 0.0])
    values = []
    for key in ("damping", "friction"):
        value = float(_floats(path, dynamics, key, 1, "0")[0]) if dynamics is not None else 0.0
        if value < 0:
            raise RobotFileError(f"{where}: <dynamics> {key}={value:g}; it is not negative")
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
                raise RobotFileError(f"{path}: no joint {name!r} in the file (its joints: {', '.join(by_name)})")
        chain = [by_name[name] for name in names]
    elif tip is not None:
        if tip not in bodies:
            raise RobotFileError(f"{path}: no link {tip!r} in the file")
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
                raise RobotFileError(f"{path}: the chain branches at link {link!r} (joints "
                                f"{', '.join(repr(j.name) for j in moving)}): choose one with robot.joints or "
                                "robot.tip")
            if not moving:
                break
            chain.append(moving[0])
            link = moving[0].child
    for joint in chain:
        if joint.type not in REVOLUTE:
            raise RobotFileError(f"{path}: joint {joint.name!r} is {joint.type or 'untyped'}; an arm's joints are "
                            f"{' or '.join(REVOLUTE)}")
    for before, after in zip(chain, chain[1:]):
        if after.parent not in _fixed_to(before.child, by_child):
            raise RobotFileError(f"{path}: joint {after.name!r} does not follow joint {before.name!r} (its parent "
                            f"link {after.parent!r} is not moved by {before.name!r} alone)")
    if len(chain) < 2:
        raise RobotFileError(f"{path}: the chain has {len(chain)} revolute joint{'s' * (len(chain) != 1)}; an arm "
                        "needs at least 2")
    for joint in chain:
        for other in _moving_off(joint.child, by_child):
            if other not in chain:
                raise RobotFileError(f"{path}: joint {other.name!r} branches off the chain at link {other.parent!r}; "
                                "a planar arm is one serial chain")
    return chain


def _root(path: Path, by_child: dict[str, _Joint], bodies: dict[str, _Body | None]) -> str:
    roots = [name for name in bodies if name not in by_child]
    roots += sorted({j.parent for j in by_child.values() if j.parent not in bodies})  # "world"
    if len(roots) != 1:
        raise RobotFileError(f"{path}: {len(roots)} root links ({', '.join(roots) or 'a loop'}); a URDF is one tree")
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
            raise RobotFileError(f"{path}: robot.passive: {unknown[0]!r} is not a joint of the chain "
                            f"({', '.join(sorted(names))})")
        return set(passive)
    driven = {e.get("name") for t in root.findall("transmission") for e in t.iter("joint")}
    if not driven:
        raise RobotFileError(f"{path}: no <transmission> says which joints are driven: name the passive ones in "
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


def _at_zero(chain: list[_Joint], by_child: dict[str, _Joint], bodies: dict[str, _Body | None],
             passive: set[str]) -> list[ChainJoint]:
    """The chain's joints at zero in the root frame: anchors, axes and the bodies each moves alone."""
    poses = _poses(chain, by_child)
    joints = []
    for joint in chain:
        pose = poses[joint.child]
        moved = _fixed_to(joint.child, by_child)
        parts = []
        for name in moved:
            body = bodies.get(name)
            if body is not None and body.mass > 0:
                R, p = poses[name][:3, :3], poses[name][:3, 3]
                parts.append((body.mass, p + R @ body.com, R @ body.inertia @ R.T))
        joints.append(ChainJoint(joint.name, joint.child, pose[:3, 3], pose[:3, :3] @ (joint.axis / np.linalg.norm(
            joint.axis)), joint.damping, joint.friction, joint.name not in passive, parts,
            [poses[name][:3, 3] for name in moved]))
    return joints
