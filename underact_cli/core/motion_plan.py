"""Everything computed once per motion before it runs (DESIGN.md section 1, "plan").

1. the feedforward ``u_hat`` (:mod:`.planning`),
2. the ideal trajectory ``x_hat`` at every controller sample,
3. the tracking gains ``R_j`` per sub-interval and the one-shot gain
   (:mod:`.extended_linearization`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .discretization import DiscreteModel
from .extended_linearization import Gain, initial_error_gain, tracking_gains
from .models import Robot
from .planning import FeedforwardPlan, PlanningSettings, plan_feedforward
from .timing import Timing

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MotionPlan:
    """A planned motion with its controller matrices.

    Attributes
    ----------
    timing : Timing
    feedforward : FeedforwardPlan
    t : (a m m_S + 1,) controller sample times [s].
    x_hat : (a m m_S + 1, 2n) ideal states [rad, rad/s].
    u_samples : (a m m_S, n_u) feedforward held at every controller sample.
    torque_hat : (a m m_S + 1, n_u) active-joint torque of the ideal motion at
        every sample (equal to ``u`` in torque mode) [N m].
    gains : list of Gain, one per sub-interval (a m).
    initial_gain : Gain of the one-shot controller over the whole motion.
    mu_EL : float
    G : float or array, the error dynamics.
    """

    timing: Timing
    feedforward: FeedforwardPlan
    t: Array
    x_hat: Array
    u_samples: Array
    torque_hat: Array
    gains: list[Gain]
    initial_gain: Gain
    mu_EL: float
    G: float | Array

    @property
    def u_hat(self) -> Array:
        return self.feedforward.u_hat


def ideal_torque(robot: Robot, x_hat: Array, u_samples: Array) -> Array:
    """Active-joint torque along the ideal motion, (samples + 1, n_u).

    The input of sample k acts from sample k on; the last state takes the last input.
    """
    n = robot.n
    u_at = np.vstack([u_samples, u_samples[-1:]])
    out = np.empty((len(x_hat), robot.n_u))
    for k, (x, u) in enumerate(zip(x_hat, u_at)):
        qdd = robot.accelerations(x[:n], x[n:], u)
        out[k] = robot.implied_torque(x[:n], x[n:], qdd)
    return out


def plan_motion(robot: Robot, timing: Timing, q_start: Array, q_goal: Array, mu_EL: float,
                G: float | Array = 0.0, settings: PlanningSettings | None = None,
                parallel_map: Callable[..., Any] = map) -> MotionPlan:
    """Plan the feedforward, the ideal trajectory and the EL gains of one motion.

    Parameters
    ----------
    robot : PlanarArm or CartPole (the controller's model).
    timing : Timing
    q_start, q_goal : (n,) positions [rad, m].
    mu_EL : float
        Tikhonov parameter of the gains (eq. 10).
    G : error dynamics (scalar, diagonal or matrix); 0 is dead-beat.
    settings : PlanningSettings
    parallel_map : ``map``-like callable for the independent planning attempts
        (see :func:`~.planning.plan_feedforward`).
    """
    ff = plan_feedforward(robot, timing, q_start, q_goal, settings, parallel_map)
    return complete_plan(robot, timing, ff, mu_EL, G)


def complete_plan(robot: Robot, timing: Timing, ff: FeedforwardPlan, mu_EL: float,
                  G: float | Array = 0.0) -> MotionPlan:
    """The ideal trajectory and the gains of a feedforward (steps 2 and 3).

    Cheap next to planning; used also to reuse a stored feedforward with new
    ``mu_EL`` or ``G``.
    """
    model = DiscreteModel(robot, timing.T_S, timing.substeps)
    u_samples = timing.hold(ff.u_hat)
    x_hat = model.trajectory(ff.x_start, u_samples)
    gains = tracking_gains(model, timing, x_hat, u_samples, mu_EL, G)
    initial = initial_error_gain(model, timing, ff.x_start, ff.u_hat, mu_EL, G)
    return MotionPlan(timing, ff, timing.sample_times(), x_hat, u_samples,
                      ideal_torque(robot, x_hat, u_samples), gains, initial, mu_EL, G)
