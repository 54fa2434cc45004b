"""Everything computed once per motion before it runs (DESIGN.md section 1, "plan").

1. the feedforward ``u_hat`` (:mod:`.feedforward`, planned before),
2. the ideal trajectory ``x_hat`` at every controller sample,
3. the tracking gains ``R_j`` per sub-interval and the one-shot gain
   (:mod:`.gains`).

:meth:`MotionPlan.from_feedforward` computes 2 and 3 from 1. With a hold of ``k`` periods ``T`` after the
motion, the plan goes on at the goal: ``x_hat`` is the goal and ``u_hat`` the input that holds it there
(:func:`equilibrium_input`) over ``k a m_S`` more samples, with their gains (a goal-to-goal plan), so that EL and
NO keep correcting about the goal and NO's shrinking horizons renew each sub-interval.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from .discretization import DiscreteModel, end_input, equilibrium_input, implied_torques
from .gains import Gain, initial_error_gain, tracking_gains
from .limits import InputLimits
from .models import Robot
from .planning import FeedforwardPlan
from .timing import Timing

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MotionPlan:
    """A planned motion with its controller matrices.

    Attributes
    ----------
    timing : Timing
        The run's time grid: the motion's ``m`` periods ``T`` and the hold's (``N = a (m + hold) m_S``
        samples; the arrays below span them all).
    feedforward : FeedforwardPlan
        The planned feedforward ``u_hat``.
    t : ndarray, shape (N + 1,)
        Controller sample times [s].
    x_hat : ndarray, shape (N + 1, 2n)
        Ideal states [rad, rad/s; m, m/s for a cart].
    u_samples : ndarray, shape (N, n_u)
        Feedforward held at every controller sample.
    torque_hat : ndarray, shape (N + 1, n_u)
        Active-joint torque of the ideal motion at every sample (equal to
        ``u`` in torque mode) [N m; N for a cart].
    gains : list of Gain
        One per sub-interval, ``a (m + hold)``.
    initial_gain : Gain
        The one-shot controller over the whole motion (not its hold).
    mu_EL : float
        Tikhonov parameter of the gains (eq. 10).
    G : float or ndarray
        The error dynamics of the gains (eq. 6).
    integration_error : ndarray, shape (2n,)
        The controller's integrator's share of the model error: the final
        state under ``u_hat`` integrated with :data:`FINER` times the
        substeps, minus ``x_hat`` at ``m T`` [rad, rad/s; m, m/s].
    hold_periods : int
        Periods ``T`` held at the goal after the motion (0: none).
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
    integration_error: Array
    hold_periods: int = 0

    @property
    def motion_samples(self) -> int:
        """The controller samples of the motion itself, ``a m m_S`` (the hold's follow)."""
        return (self.timing.m - self.hold_periods) * self.timing.samples_per_T

    @property
    def motion_timing(self) -> Timing:
        """The grid of the motion itself, without the hold after it."""
        return replace(self.timing, m=self.timing.m - self.hold_periods)

    @property
    def u_hat(self) -> Array:
        """The feedforward ``u_hat``, shape (m, n_u)."""
        return self.feedforward.u_hat

    @property
    def limits(self) -> InputLimits:
        """The actuator limits the motion was planned within."""
        return self.feedforward.limits

    @classmethod
    def from_feedforward(cls, robot: Robot, timing: Timing, feedforward: FeedforwardPlan, mu_EL: float,
                         G: float | Array = 0.0, hold_periods: int = 0) -> MotionPlan:
        """The ideal trajectory and the EL gains about a planned feedforward.

        Cheap next to planning the feedforward; used also to reuse a stored
        feedforward with new ``mu_EL`` or ``G``.

        Parameters
        ----------
        robot : PlanarArm or CartPole
            The controller's model.
        timing : Timing
            The motion's time grid.
        feedforward : FeedforwardPlan
            From :func:`~underact_cli.core.planning.plan_feedforward`.
        mu_EL : float
            Tikhonov parameter of the gains (eq. 10).
        G : float or ndarray
            Error dynamics (scalar, diagonal or matrix); 0 is dead-beat.
        hold_periods : int
            Periods ``T`` at the goal after the motion.

        Returns
        -------
        MotionPlan

        Raises
        ------
        ValueError
            With a hold, where the goal is no equilibrium (:func:`equilibrium_input`).
        """
        model = DiscreteModel(robot, timing.T_S, timing.substeps)
        u_end = end_input(robot, timing, feedforward.x_goal)
        u_samples = timing.hold(feedforward.u_hat, u_end)
        x_hat = model.trajectory(feedforward.x_start, u_samples)
        finer = DiscreteModel(robot, timing.T_S, FINER * timing.substeps)
        x_end = finer.rollout(feedforward.x_start, u_samples, jacobians=False)[0]
        integration_error = x_end - x_hat[-1]
        initial = initial_error_gain(model, timing, feedforward.x_start, feedforward.u_hat, mu_EL, G, u_end)
        run = timing.with_hold(hold_periods)
        if hold_periods:
            held = hold_periods * timing.samples_per_T
            u_goal = equilibrium_input(robot, feedforward.x_goal[:robot.n])
            u_samples = np.vstack([u_samples, np.tile(u_goal, (held, 1))])
            x_hat = np.vstack([x_hat, np.tile(feedforward.x_goal, (held, 1))])  # the goal itself, not a rollout
        gains = tracking_gains(model, run, x_hat, u_samples, mu_EL, G)
        return cls(run, feedforward, run.sample_times(), x_hat, u_samples, implied_torques(robot, x_hat, u_samples),
                   gains, initial, mu_EL, G, integration_error, hold_periods)


#: How many times the substeps the integrator's share of the model error is measured against.
FINER = 4
