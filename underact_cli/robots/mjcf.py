"""Planar arms from an MJCF model (``robot.kind: mjcf``), read through MuJoCo (the extra ``underact[mujoco]``):
the model's chain of hinges at ``qpos0``, the bodies welded to each moving body lumped into it, reduced to the
planar arm by :mod:`.chain` with the plane's up against the model's gravity.

What is read: each hinge's anchor and axis, each body's mass, centre of mass and (principal) inertia turned
into the world frame, the joint's ``damping`` and ``frictionloss``, and which joints an actuator drives (the
passive ones: the others, unless ``passive`` names them). Sites and body frames welded to the last link mark
where its line ends.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field

from .base import RobotKind
from .chain import ChainJoint, PlanarChain, RobotFileError, planar_chain
from .urdf import KIND as URDF
from .urdf import DescribedArm


def read_mjcf(path: Path, joints: list[str] | None = None, tip: str | None = None,
              passive: list[str] | None = None) -> PlanarChain:
    """The planar serial chain of the MJCF model at ``path``.

    Parameters
    ----------
    path : Path
        The MJCF (or any file MuJoCo loads).
    joints : list of str, optional
        The chain's hinges from the base; by default the chain from the world body (to ``tip``).
    tip : str, optional
        The body that ends the chain.
    passive : list of str, optional
        The hinges without actuator; by default those no actuator drives.

    Raises
    ------
    RobotFileError
        One line naming the file and the element; MuJoCo's own message for a file it cannot load.
    """
    mujoco = _mujoco()
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        raise RobotFileError(f"{path}: MuJoCo cannot load it ({' '.join(str(exc).split())})") from None
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    chain = _chain_bodies(path, mujoco, model, joints, tip)
    driven = {int(j) for j, kind in zip(model.actuator_trnid[:, 0], model.actuator_trntype)
              if kind == mujoco.mjtTrn.mjTRN_JOINT}
    names = [_name(mujoco, model, "joint", int(model.body_jntadr[b])) for b in chain]
    if passive is not None:
        unknown = [p for p in passive if p not in names]
        if unknown:
            raise RobotFileError(f"{path}: robot.passive: {unknown[0]!r} is not a joint of the chain "
                                 f"({', '.join(names)})")
    at_zero = []
    for body, name in zip(chain, names):
        j = int(model.body_jntadr[body])
        dof = int(model.jnt_dofadr[j])
        welded = [b for b in range(model.nbody) if model.body_weldid[b] == body]
        parts = []
        for b in welded:
            if model.body_mass[b] > 0:
                R = data.ximat[b].reshape(3, 3)
                inertia = R @ np.diag(model.body_inertia[b]) @ R.T
                parts.append((float(model.body_mass[b]), data.xipos[b].copy(), inertia))
        frames = [data.xpos[b].copy() for b in welded]
        frames += [data.site_xpos[s].copy() for s in range(model.nsite) if model.site_bodyid[s] in welded]
        active = name not in passive if passive is not None else j in driven
        at_zero.append(ChainJoint(name, _name(mujoco, model, "body", body), data.xanchor[j].copy(),
                                  data.xaxis[j].copy(), float(model.dof_damping[dof]),
                                  float(model.dof_frictionloss[dof]), active, parts, frames))
    g = np.asarray(model.opt.gravity, dtype=float)
    up = -g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else None
    return planar_chain(path, at_zero, "com", float(np.linalg.norm(g)), up)


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError:
        raise RobotFileError("robot.kind: mjcf needs MuJoCo, not installed here: pip install 'underact[mujoco]'") \
            from None
    return mujoco


def _name(mujoco: Any, model: Any, kind: str, index: int) -> str:
    return mujoco.mj_id2name(model, getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}"), index) or f"{kind} {index}"


def _chain_bodies(path: Path, mujoco: Any, model: Any, joints: list[str] | None, tip: str | None) -> list[int]:
    """The moving bodies of the chain from the base, each with one hinge, each moved by the one before."""
    for b in range(1, model.nbody):
        first = int(model.body_jntadr[b])
        kinds = [int(model.jnt_type[j]) for j in range(first, first + int(model.body_jntnum[b]))]
        if kinds and (len(kinds) > 1 or kinds[0] != mujoco.mjtJoint.mjJNT_HINGE):
            what = mujoco.mjtJoint(kinds[0]).name.removeprefix("mjJNT_").lower() if len(kinds) == 1 else \
                f"{len(kinds)} joints"
            raise RobotFileError(f"{path}: body {_name(mujoco, model, 'body', b)!r} has {what}; an arm's bodies "
                                 "turn on one hinge each")

    def mover(b: int) -> int:  # the moving body (or the world, 0) that carries body b
        return int(model.body_weldid[b])

    moving = [b for b in range(1, model.nbody) if model.body_jntnum[b] == 1]
    carried_by = {b: mover(int(model.body_parentid[b])) for b in moving}
    if joints is not None:
        ids = []
        for name in joints:
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0:
                raise RobotFileError(f"{path}: no joint {name!r} in the model")
            ids.append(int(model.jnt_bodyid[j]))
        for before, after in zip(ids, ids[1:]):
            if carried_by[after] != before:
                raise RobotFileError(f"{path}: joint {_name(mujoco, model, 'joint', int(model.body_jntadr[after]))!r}"
                                     " does not follow the one before it in robot.joints")
        chain = ids
    elif tip is not None:
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tip)
        if b < 0:
            raise RobotFileError(f"{path}: no body {tip!r} in the model")
        chain, b = [], mover(b)
        while b != 0:
            chain.insert(0, b)
            b = carried_by[b]
    else:
        chain, b = [], 0
        while True:
            children = [c for c in moving if carried_by[c] == b]
            if len(children) > 1:
                raise RobotFileError(f"{path}: the chain branches at body {_name(mujoco, model, 'body', b)!r}: choose "
                                     "one with robot.joints or robot.tip")
            if not children:
                break
            chain.append(children[0])
            b = children[0]
    for b in chain:
        off = [c for c in moving if carried_by[c] == b and c not in chain]
        if off:
            raise RobotFileError(f"{path}: body {_name(mujoco, model, 'body', off[0])!r} branches off the chain; a "
                                 "planar arm is one serial chain")
    if len(chain) < 2:
        raise RobotFileError(f"{path}: the chain has {len(chain)} hinge{'s' * (len(chain) != 1)}; an arm needs at "
                             "least 2")
    return chain


class MjcfArmConfig(DescribedArm):
    """A planar arm read from an MJCF model (through MuJoCo)."""

    kind: Literal["mjcf"] = Field(description="a planar serial arm read from an MJCF model (needs MuJoCo)")
    file: str = Field(description="the MJCF, relative to the config")
    joints: list[str] | None = Field(None, description="the chain's hinges from the base (default: the chain "
                                                       "from the world body, to robot.tip if given)")
    tip: str | None = Field(None, description="the body that ends the chain")
    passive: list[str] | None = Field(None, description="the hinges without actuator (default: those no "
                                                        "<actuator> drives)")

    def _read(self) -> PlanarChain:
        return read_mjcf(Path(self.file), self.joints, self.tip, self.passive)


KIND = RobotKind(
    name="mjcf", title=URDF.title, coordinates_title=URDF.coordinates_title, config=MjcfArmConfig,
    model=URDF.model, coordinates=URDF.coordinates, inputs=URDF.inputs, symbolic_terms=URDF.symbolic_terms,
    c_dynamics=URDF.c_dynamics, bodies=URDF.bodies)
