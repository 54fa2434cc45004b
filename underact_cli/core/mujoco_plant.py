"""MuJoCo as the plant: a planar arm's rigid-body dynamics computed and integrated by an engine no one here
wrote (``perturbations.plant.engine: mujoco``; the optional extra ``underact[mujoco]``).

The arm becomes an MJCF model (:func:`arm_mjcf`): one body per link, a hinge about ``z`` at its joint,
the link's centre of mass and inertia in ``<inertial>``, gravity along ``-y``; MuJoCo integrates it with its
RK4 at the plant's step ``h`` (``T_S`` / plant substeps). What carries over and what does not:

- viscous friction is the joint's ``damping``: the same term ``b q'``;
- dry friction is the joint's ``frictionloss``, a constraint force MuJoCo's solver finds (Coulomb friction
  with its default softness), not the model's smoothed ``c tanh(q'/eps)``: the two plants differ there, by
  design (docs/your_own_robot.md gives the measured difference);
- torque input drives motors (gear 1) on the active joints, held over each step;
- acceleration input is realised at every RK4 stage: the control callback, called with the stage's mass
  matrix and bias forces, solves the passive joints' rows for their accelerations and gives the active
  joints the torques of MuJoCo's inverse dynamics for the commanded ones (so the active joints follow the
  command as the model's acceleration input does; the passive rows see the dry friction only through the
  constraint, after the torque is set);
- forces on the joints (pushes) are ``qfrc_applied``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import RolloutError
from .models import PlanarArm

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
    motors = "".join(f'<motor joint="q{i + 1}" gear="1"/>' for i in arm.active)
    return (f'<mujoco model="planar_arm"><compiler angle="radian"/>'
            f'<option timestep="{_num(h)}" integrator="RK4" gravity="0 {_num(-arm.gravity)} 0"/>'
            f'<worldbody>{body}{close}</worldbody><actuator>{motors}</actuator></mujoco>')


def _num(value: float) -> str:
    """A number as MJCF takes it, every digit kept (the shortest repr that reads back the same float)."""
    return repr(float(value))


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
    """

    def __init__(self, arm: PlanarArm, h: float, pushed: bool = False) -> None:
        mujoco = load_mujoco()
        self._mujoco = mujoco
        self.arm, self.h, self.pushed = arm, h, pushed
        self.model = mujoco.MjModel.from_xml_string(arm_mjcf(arm, h))
        self.data = mujoco.MjData(self.model)
        self.n, self._n_active = arm.n, arm.n_u
        self.n_u = arm.n_u + (arm.n if pushed else 0)  # columns of an input row
        self._active = arm.active
        self._passive = np.setdiff1d(np.arange(arm.n), arm.active)
        self._M = np.zeros((arm.n, arm.n))
        self._command = np.zeros(arm.n_u)
        if not isinstance(arm, PlanarArm):
            raise ValueError("perturbations.plant.engine: mujoco is for planar arms")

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
        data.qpos[:], data.qvel[:], data.time = x0[:n], x0[n:], 0.0
        data.qfrc_applied[:] = 0.0
        acceleration = self.arm.input_mode == "acceleration"
        if acceleration:
            mujoco.set_mjcb_control(self._servo)
        try:
            for k, row in enumerate(inputs):
                if self.pushed:
                    data.qfrc_applied[:] = row[self._n_active:]
                self._command[:] = row[:self._n_active]
                if not acceleration:
                    data.ctrl[:] = self._command
                mujoco.mj_step(self.model, data)
                if data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
                    raise RolloutError(f"MuJoCo's accelerations became non-finite at step {k + 1}")
                X[k + 1, :n], X[k + 1, n:] = data.qpos, data.qvel
        finally:
            if acceleration:
                mujoco.set_mjcb_control(None)
        return X

    def _servo(self, model: Any, data: Any) -> None:
        """MuJoCo's control callback at each RK4 stage: the active joints' torques that give them the commanded
        accelerations (inverse dynamics, the passive rows solved for theirs)."""
        M, a, p, u = self._M, self._active, self._passive, self._command
        self._mujoco.mj_fullM(model, data, M)
        h = data.qfrc_bias - data.qfrc_passive - data.qfrc_applied
        qdd = np.empty(self.n)
        qdd[a] = u
        if p.size:
            qdd[p] = np.linalg.solve(M[np.ix_(p, p)], -h[p] - M[np.ix_(p, a)] @ u)
        data.ctrl[:] = M[a] @ qdd + h[a]

    def dynamics(self, x: Array, tau: Array) -> tuple[Array, Array, Array]:
        """MuJoCo's mass matrix, bias forces (``c + g`` and the viscous friction, not the dry) and accelerations
        under the active joints' torques ``tau`` at the state ``x`` (dry friction off), for checks.

        Returns
        -------
        M : ndarray, shape (n, n)
        bias : ndarray, shape (n,)
        qdd : ndarray, shape (n,)
        """
        mujoco, data, n = self._mujoco, self.data, self.n
        data.qpos[:], data.qvel[:] = x[:n], x[n:]
        data.ctrl[:], data.qfrc_applied[:] = tau, 0.0
        mujoco.mj_forward(self.model, data)
        M = np.zeros((n, n))
        mujoco.mj_fullM(self.model, data, M)
        return M, data.qfrc_bias - data.qfrc_passive, data.qacc.copy()
