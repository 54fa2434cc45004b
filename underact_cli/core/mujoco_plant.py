"""MuJoCo as the plant: a planar arm's rigid-body dynamics computed and integrated by an engine no one here
wrote (``perturbations.plant.engine: mujoco``; the optional extra ``underact[mujoco]``).

The arm becomes an MJCF model (:func:`arm_mjcf`): one body per link, a hinge about ``z`` at its joint,
the link's centre of mass and inertia in ``<inertial>``, gravity along ``-y``; MuJoCo integrates it with its
RK4 at the plant's step ``h`` (``T_S`` / plant substeps). What carries over and what does not:

- viscous friction is the joint's ``damping``: the same term ``b q'``;
- dry friction is the joint's ``frictionloss``, a constraint force MuJoCo's solver finds (Coulomb friction
  with its default softness), not the model's smoothed ``c tanh(q'/eps)``: the two plants differ there, by
  design (docs/your_own_robot.md gives the measured difference);
- torque input is the active joints' generalised force (``qfrc_applied``), held over each step;
- acceleration input is realised at every RK4 stage: the control callback, called with the stage's mass
  matrix and bias forces, solves the passive joints' rows for their accelerations and gives the active
  joints the torques of MuJoCo's inverse dynamics for the commanded ones (so the active joints follow the
  command as the model's acceleration input does; the passive rows see the dry friction only through the
  constraint, after the torque is set);
- forces on the joints (pushes) are added to it.

With ``perturbations.plant.model: file`` the plant is instead the robot's own URDF or MJCF as MuJoCo compiles
it (:class:`FileModel`), in the file's own joint angles (``q_file = (q - offset) * sign``): its actuators are
switched off and the torques applied as ``qfrc_applied``, its bodies' masses and inertias scaled by the plant's
factors, its joints' damping and frictionloss the plant's.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import RolloutError
from .models import PlanarArm
from .models.base import commanded_accelerations

Array = NDArray[np.float64]

#: The smallest inertia MuJoCo takes for a moving body [kg m^2] (its mjMINVAL); a point mass gets it.
MIN_INERTIA = 1e-15


def load_mujoco() -> Any:
    """The ``mujoco`` module.

    Raises
    ------
    ImportError
        With the line to install it.
    """
    try:
        import mujoco
    except ImportError:
        raise ImportError("perturbations.plant.engine: mujoco needs MuJoCo: pip install 'underact[mujoco]'") from None
    return mujoco


def arm_mjcf(arm: PlanarArm, h: float) -> str:
    """The MJCF of ``arm`` in the ``x``-``y`` plane, integrated by RK4 at step ``h`` [s].

    Returns
    -------
    str
        The model as XML text.
    """
    body, close = "", ""
    tip = f'<site name="tip" pos="{_num(arm.links[-1].length)} 0 0"/>'  # where the last link's line ends
    for i, link in enumerate(arm.links):
        at = 0.0 if i == 0 else arm.links[i - 1].length
        inertia = _num(max(link.inertia, MIN_INERTIA))
        body += (f'<body name="link{i + 1}" pos="{_num(at)} 0 0">'
                 f'<joint name="q{i + 1}" type="hinge" axis="0 0 1" damping="{_num(link.viscous)}" '
                 f'frictionloss="{_num(link.dry)}"/>'
                 f'<inertial pos="{_num(link.com)} {_num(link.com_offset)} 0" mass="{_num(link.mass)}" '
                 f'diaginertia="{inertia} {inertia} {inertia}"/>' + (tip if i == arm.n - 1 else ""))
        close += "</body>"
    motors = "".join(f'<motor joint="q{i + 1}" gear="1"/>' for i in arm.active)  # say which are driven
    return (f'<mujoco model="planar_arm"><compiler angle="radian"/>'
            f'<option timestep="{_num(h)}" integrator="RK4" gravity="0 {_num(-arm.gravity)} 0"/>'
            f'<worldbody>{body}{close}</worldbody><actuator>{motors}</actuator></mujoco>')


def _num(value: float) -> str:
    """A number as MJCF takes it, every digit kept (the shortest repr that reads back the same float)."""
    return repr(float(value))


@dataclass(frozen=True)
class FileModel:
    """The robot's own description as MuJoCo compiled it, and how its joints map to the arm's.

    Attributes
    ----------
    model : mujoco.MjModel
        The compiled file (not changed: the plant works on a copy).
    joints : tuple of str
        The chain's joint names, base to tip.
    signs, offsets : ndarray, shape (n,)
        The arm's angle is ``offset + sign * q_file`` [rad].
    mass_scale, inertia_scale : ndarray, shape (n,)
        The plant's factors on the masses and inertias of the bodies each joint moves.
    """

    model: Any
    joints: tuple[str, ...]
    signs: Array
    offsets: Array
    mass_scale: Array
    inertia_scale: Array


class MujocoArm:
    """A planar arm integrated by MuJoCo, one RK4 step of ``h`` per row of input (as
    :meth:`~.discretization.DiscreteModel.trajectory` with one substep).

    Parameters
    ----------
    arm : PlanarArm
        The plant's robot.
    h : float
        The step [s].
    pushed : bool
        Whether each row of input carries forces on every joint after the active joints' inputs.
    own : FileModel, optional
        The robot's own file as the plant's model (see the module docstring); by default :func:`arm_mjcf`.
    """

    def __init__(self, arm: PlanarArm, h: float, pushed: bool = False, own: FileModel | None = None) -> None:
        mujoco = load_mujoco()
        self._mujoco = mujoco
        self.arm, self.pushed = arm, pushed
        if own is None:
            self.model = mujoco.MjModel.from_xml_string(arm_mjcf(arm, h))
            self._qpos, self._dof = np.arange(arm.n), np.arange(arm.n)
            self._sign, self._offset = np.ones(arm.n), np.zeros(arm.n)
        else:
            self.model = _own_model(mujoco, own, arm, h)
            ids = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in own.joints]
            self._qpos, self._dof = self.model.jnt_qposadr[ids], self.model.jnt_dofadr[ids]
            self._sign, self._offset = np.asarray(own.signs, dtype=float), np.asarray(own.offsets, dtype=float)
        self.data = mujoco.MjData(self.model)
        self.n, self._n_active = arm.n, arm.n_u
        self.n_u = arm.n_u + (arm.n if pushed else 0)  # columns of an input row
        self._active = arm.active
        self._command = np.zeros(arm.n_u)
        self._push = np.zeros(arm.n)

    def trajectory(self, x0: Array, inputs: Array) -> Array:
        """The states after each step, each row of ``inputs`` held over one step.

        Parameters
        ----------
        x0 : ndarray, shape (2n,)
        inputs : ndarray, shape (K, n_u) or (K, n_u + n) when pushed

        Returns
        -------
        ndarray, shape (K + 1, 2n)

        Raises
        ------
        RolloutError
            When MuJoCo finds the accelerations non-finite (it would reset the state).
        """
        mujoco, data, n = self._mujoco, self.data, self.n
        X = np.empty((len(inputs) + 1, 2 * n))
        X[0] = x0
        self._set_state(x0)
        acceleration = self.arm.input_mode == "acceleration"
        if acceleration:
            mujoco.set_mjcb_control(self._servo)
        try:
            for k, row in enumerate(inputs):
                self._push[:] = row[self._n_active:] if self.pushed else 0.0
                self._command[:] = row[:self._n_active]
                if not acceleration:
                    self._apply(self._command)
                mujoco.mj_step(self.model, data)
                if data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
                    raise RolloutError(f"MuJoCo's accelerations became non-finite at step {k + 1}")
                X[k + 1] = self._state()
        finally:
            if acceleration:
                mujoco.set_mjcb_control(None)
        return X

    def _set_state(self, x: Array) -> None:
        data, n = self.data, self.n
        data.qpos[self._qpos] = (x[:n] - self._offset) * self._sign
        data.qvel[self._dof] = x[n:] * self._sign
        data.qfrc_applied[:] = 0.0
        data.time = 0.0

    def _state(self) -> Array:
        data = self.data
        return np.concatenate([self._offset + self._sign * data.qpos[self._qpos], self._sign * data.qvel[self._dof]])

    def _apply(self, torques: Array) -> None:
        """The active joints' torques (the arm's sign) and the pushes, as the file's joint forces."""
        force = self._push.copy()
        force[self._active] += torques
        self.data.qfrc_applied[self._dof] = self._sign * force

    def _terms(self, model: Any, data: Any) -> tuple[Array, Array]:
        """The mass matrix and ``c + g`` plus the viscous friction at MuJoCo's current stage, in the arm's signs."""
        M = np.zeros((model.nv, model.nv))
        self._mujoco.mj_fullM(model, data, M)
        S, dof = self._sign, self._dof
        M = S[:, None] * M[np.ix_(dof, dof)] * S[None, :]
        return M, S * (data.qfrc_bias - data.qfrc_passive)[dof]

    def _servo(self, model: Any, data: Any) -> None:
        """MuJoCo's control callback at each RK4 stage: the active joints' torques that give them the commanded
        accelerations (inverse dynamics, the passive rows solved for theirs, the pushes on them included)."""
        a = self._active
        M, h = self._terms(model, data)
        h = h - self._push
        qdd = commanded_accelerations(M, h, a, self._command)
        self._apply(M[a] @ qdd + h[a])

    def dynamics(self, x: Array, tau: Array) -> tuple[Array, Array, Array]:
        """MuJoCo's mass matrix, bias forces (``c + g`` and the viscous friction, not the dry) and accelerations
        under the active joints' torques ``tau`` at the state ``x`` (dry friction off), in the arm's angles, for
        checks.

        Returns
        -------
        M : ndarray, shape (n, n)
        bias : ndarray, shape (n,)
        qdd : ndarray, shape (n,)
        """
        self._set_state(x)
        self._push[:] = 0.0
        self._apply(np.asarray(tau, dtype=float))
        self._mujoco.mj_forward(self.model, self.data)
        M, bias = self._terms(self.model, self.data)
        return M, bias, self._sign * self.data.qacc[self._dof]


def _own_model(mujoco: Any, own: FileModel, arm: PlanarArm, h: float) -> Any:
    """A copy of the file's compiled model as the plant: RK4 at ``h``, its actuators off, its bodies' masses and
    inertias scaled, its joints' friction the plant arm's."""
    model = copy.copy(own.model)
    model.opt.timestep, model.opt.integrator = h, mujoco.mjtIntegrator.mjINT_RK4
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION
    for i, name in enumerate(own.joints):
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        body, dof = model.jnt_bodyid[j], model.jnt_dofadr[j]
        for b in range(model.nbody):
            if model.body_weldid[b] == body:
                model.body_mass[b] *= own.mass_scale[i]
                model.body_inertia[b] *= own.inertia_scale[i]
        model.dof_damping[dof], model.dof_frictionloss[dof] = arm.links[i].viscous, arm.links[i].dry
    return model
