"""The plant: the real robot that the controllers act on (paper section VI).

It differs from the controller's model by declared parameter mismatch, is
integrated with a finer RK4 step, starts with initial errors, has its sampled
state corrupted by measurement noise, and may saturate the input.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from .discretization import DiscreteModel
from .limits import InputLimits
from .models import MISMATCH_PARAMETERS, PlanarArm, Robot

Array = NDArray[np.float64]

VelocityEstimate = Literal["exact", "difference", "filtered"]
PlantEngine = Literal["internal", "mujoco"]
InertiaAbout = Literal["com", "joint"]


@dataclass(frozen=True)
class Sensing:
    """How the controller measures the plant.

    Attributes
    ----------
    position_step : ndarray, shape (n,), or None
        The encoders' quantum [rad; m for a cart]: ``2 pi / counts per revolution``; a measured position is
        the nearest whole multiple of it. None: positions as they are.
    velocity : {"exact", "difference", "filtered"}
        ``exact``: the plant's velocity; ``difference``: the backward difference of the measured positions over
        ``T_S`` (0 at the first sample, which has no earlier one); ``filtered``: that difference through a
        first-order low-pass of ``cutoff``, from 0.
    cutoff : float
        The low-pass's cutoff frequency [Hz] (``filtered``).
    delay : float
        The controller sees the measurement of this long ago [s], rounded to the plant's grid.
    """

    position_step: Array | None = None
    velocity: VelocityEstimate = "exact"
    cutoff: float = np.inf
    delay: float = 0.0


@dataclass(frozen=True)
class Actuation:
    """How the actuators apply the controller's input.

    Attributes
    ----------
    delay : float
        The plant applies an input this long after it was computed [s], rounded to the plant's grid; before the
        first input arrives it applies none.
    time_constant : float
        The applied input follows the command through a first-order lag of this time constant [s] (0: at once),
        starting from none; each grid cell applies the lag's exact mean output over it.
    gain : float
        The applied input is ``gain`` times the command.
    responsiveness : float
        The double-pendulum benchmark's motor responsiveness ``r``: each grid cell applies ``u_last + r (u -
        u_last)``, ``u_last`` the cell before's (after the lag, before noise and pushes; none before the first
        command). 1: as commanded; below 1 it lags, above 1 it overshoots.
    noise : ndarray, shape (N, n_u), or None
        Added to the applied input, one value per controller sample [input units]; None: none.
    pushes : ndarray, shape (N substeps, n), or None
        Generalised forces on the joints [N m; N], the mean over each grid cell (:func:`pulse_forces`), passive
        joints included; added to an active joint's torque in torque mode (in acceleration mode its servo takes
        them). None: none.
    """

    delay: float = 0.0
    time_constant: float = 0.0
    gain: float = 1.0
    noise: Array | None = None
    pushes: Array | None = None
    responsiveness: float = 1.0

    @property
    def ideal(self) -> bool:
        """Whether the actuators apply each command at once and as it is, and nothing pushes the plant."""
        return (self.delay == 0.0 and self.time_constant == 0.0 and self.gain == 1.0 and self.noise is None
                and self.pushes is None and self.responsiveness == 1.0)


def _per_joint(value: float | list[float] | None, n: int, neutral: float) -> Array:
    if value is None:
        return np.full(n, neutral)
    return np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()


def perturbed_robot(robot: Robot, scale: dict[str, float | list[float] | None],
                    offset: dict[str, float | list[float] | None], inertia_about: InertiaAbout = "com") -> Robot:
    """The robot with ``p -> scale * p + offset`` for each named parameter.

    An offset on ``dry`` gives the plant dry friction that the model lacks.

    Parameters
    ----------
    robot : PlanarArm or CartPole
        The controller's model.
    scale : dict of str to float or list of float
        Factors by name of :data:`MISMATCH_PARAMETERS`: a number (every
        joint) or one value per joint; missing or None is 1.
    offset : dict of str to float or list of float
        Additions, as ``scale``; missing or None is 0.
    inertia_about : {"com", "joint"}
        Which inertia ``inertia`` changes and a change of mass or centre of mass keeps: the link's own, about
        its centre of mass, or its inertia about its joint, ``I + m (r^2 + o^2)`` (the double-pendulum
        benchmark's parameterisation; a planar arm's only).

    Returns
    -------
    PlanarArm or CartPole
    """
    n = robot.n
    factors = {p: _per_joint(scale.get(p), n, 1.0) for p in MISMATCH_PARAMETERS}
    offsets = {p: _per_joint(offset.get(p), n, 0.0) for p in MISMATCH_PARAMETERS}
    if inertia_about == "com":
        return robot.perturbed(factors, offsets)
    if not isinstance(robot, PlanarArm):
        raise ValueError("inertia about the joints is a planar arm's parameterisation")
    about_joints = factors["inertia"] * joint_inertias(robot) + offsets["inertia"]
    kept = {**factors, "inertia": np.ones(n)}
    moved = robot.perturbed(kept, {**offsets, "inertia": np.zeros(n)})  # its own inertias as the robot's
    own = np.array([link.inertia for link in robot.links])
    target = about_joints - (joint_inertias(moved) - own)  # I' = I_joint' - m' (r'^2 + o'^2)
    return robot.perturbed(kept, {**offsets, "inertia": target - own})


def joint_inertias(arm: PlanarArm) -> Array:
    """Each link's inertia about its joint, ``I + m (r^2 + o^2)``, (n,) [kg m^2]."""
    return np.array([link.inertia + link.mass * (link.com**2 + link.com_offset**2) for link in arm.links])


@dataclass(frozen=True)
class Plant:
    """The simulated real system, sampled at ``T_S``.

    Attributes
    ----------
    model : DiscreteModel
        The plant's robot at the controller sample time, with its own (finer) substeps.
    noise : ndarray, shape (N + 1, 2n)
        Measurement noise of every sample, drawn once so that every
        controller sees the same realisation.
    limits : InputLimits
        The actuators' limits, at which the applied input saturates.
    sensing : Sensing
        How the controller measures it (encoders, velocity estimate, delay); ideal by default.
    actuation : Actuation
        How its actuators apply the input (delay, motor lag and gain, noise); ideal by default.
    engine : {"internal", "mujoco"}
        What integrates it at ``model.h``: the model's own RK4 (``model``), or MuJoCo's model of the same
        robot and its RK4 (:mod:`.mujoco_plant`; arms only).
    own_model : FileModel, optional
        With ``engine="mujoco"``: the robot's own file as MuJoCo's model (else ``model.robot`` as MJCF).
    """

    model: DiscreteModel
    noise: Array
    limits: InputLimits = field(default_factory=InputLimits)
    sensing: Sensing = field(default_factory=Sensing)
    actuation: Actuation = field(default_factory=Actuation)
    engine: PlantEngine = "internal"
    own_model: Any = None


    def saturate(self, u: Array) -> Array:
        """The input the actuators apply.

        Parameters
        ----------
        u : ndarray, shape (n_u,)
            The controller's input.

        Returns
        -------
        ndarray, shape (n_u,)
            ``u`` clipped to the limits.
        """
        return self.limits.saturate(u)


def make_noise(n_samples: int, std: Array, seed: int) -> Array:
    """Gaussian measurement noise, reproducible for a seed.

    Parameters
    ----------
    n_samples : int
        Controller samples ``N``.
    std : ndarray, shape (2n,)
        Standard deviation per state component [rad, rad/s; m, m/s].
    seed : int
        Seed of the generator.

    Returns
    -------
    ndarray, shape (N + 1, 2n)
    """
    rng = np.random.default_rng(seed)
    return rng.standard_normal((n_samples + 1, len(std))) * np.asarray(std, dtype=float)
