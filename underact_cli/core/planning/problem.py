"""The planning problem and its constraints at an input sequence.

A rest-to-rest motion is planned as the minimum-norm problem

    min ||u||^2   subject to   f^[m](x_start, u) = x_goal,

``u`` of shape (m, n_u), each value held for ``T`` (``samples_per_T`` controller samples). Both planners
(Levenberg-Marquardt with Newton-KKT iterations, and IPOPT) solve one :class:`MotionProblem` and measure
their results by its :meth:`~MotionProblem.terminal` constraint.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ..discretization import DiscreteModel, feedforward_rollout
from ..errors import RolloutError
from ..models import Robot
from ..timing import Timing

Array = NDArray[np.float64]

#: Stationarity up to which a converged attempt counts as a first-order optimal (KKT) point.
KKT_TOLERANCE = 1e-8


@dataclass
class Iterate:
    """An input sequence with the values ``e`` of the constraints ``e(u) = 0`` there and their Jacobian ``S``
    (the terminal error and ``S`` of eq. (3); with actuator limits also the bounds the sequence is at)."""

    u: Array
    e: Array
    S: Array

    @property
    def residual(self) -> float:
        """``||e||``."""
        return float(np.linalg.norm(self.e))


#: The constraints of a minimum-norm problem at an input sequence (None where they cannot be evaluated).
Constraints = Callable[[Array], "Iterate | None"]


class Constrained(Protocol):
    """A problem with a terminal constraint (:class:`MotionProblem`, or the weighted problem under its hold)."""

    def terminal(self, u: Array) -> Iterate | None:
        """The terminal constraint and its Jacobian at ``u``; None where the rollout fails."""


@dataclass(frozen=True)
class MotionProblem:
    """A rest-to-rest motion to plan: ``min ||u||^2`` s.t. ``f^[m](x_start, u) = x_goal``.

    Attributes
    ----------
    robot : PlanarArm or CartPole
        The controller's model.
    timing : Timing
        The motion's time grid.
    x_start, x_goal : ndarray, shape (2n,)
        The rest states [rad, rad/s; m, m/s for a cart].
    model : DiscreteModel
        ``robot`` at ``T_S`` (derived).
    """

    robot: Robot
    timing: Timing
    x_start: Array
    x_goal: Array
    model: DiscreteModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "model", DiscreteModel(self.robot, self.timing.T_S, self.timing.substeps))

    @classmethod
    def rest_to_rest(cls, robot: Robot, timing: Timing, q_start: Array, q_goal: Array) -> MotionProblem:
        """The motion from rest at ``q_start`` to rest at ``q_goal`` (shape (n,), rad; m for a cart)."""
        rest = np.zeros(robot.n)
        return cls(robot, timing, np.concatenate([np.asarray(q_start, float), rest]),
                   np.concatenate([np.asarray(q_goal, float), rest]))

    @property
    def shape(self) -> tuple[int, int]:
        """``(m, n_u)``: the shape of an input sequence."""
        return self.timing.m, self.robot.n_u

    @property
    def block_len(self) -> int:
        """Controller samples per input value."""
        return self.timing.samples_per_T

    def toward(self, goal: Array) -> MotionProblem:
        """The same motion to another final state (a stage of a continuation in the goal)."""
        return replace(self, x_goal=goal)

    def with_robot(self, robot: Robot) -> MotionProblem:
        """The same motion of another model (a stage of a continuation in the dry friction)."""
        return replace(self, robot=robot)

    def terminal(self, u: Array, u_end: Array | None = None, shift: Array | None = None) -> Iterate | None:
        """The terminal constraint ``f^[m](x_start, u) - x_goal`` and its Jacobian ``S`` at ``u``, shape (m, n_u),
        under the timing's hold (a first-order hold runs to ``u_end``, :func:`~.discretization.end_input`; the
        samples' inputs plus ``shift`` where given); None where the rollout fails."""
        try:
            xm, _, S = feedforward_rollout(self.model, self.timing, self.x_start, u, u_end, shift=shift)
        except RolloutError:
            return None
        if not np.all(np.isfinite(xm)):
            return None
        return Iterate(u, xm - self.x_goal, S)


def stationarity(S: Array, u: Array) -> float:
    """First-order optimality of ``min ||u||^2 s.t. f^[m](x_0, u) = x_goal`` at a feasible ``u``.

    At a KKT point ``u = -S^T lambda`` lies in the row space of ``S``; the
    measure is the part of ``u`` outside it, relative to ``u``.

    Parameters
    ----------
    S : ndarray, shape (2n, m n_u)
        ``d f^[m] / d u`` at ``u`` (with actuator limits also the rows of the active bounds).
    u : ndarray, shape (m, n_u)
        The input sequence.

    Returns
    -------
    float
        ``||(I - S^+ S) u|| / ||u||`` (0 at a KKT point).
    """
    u = np.ravel(u)
    return float(np.linalg.norm(u - np.linalg.pinv(S) @ (S @ u)) / max(np.linalg.norm(u), 1e-300))
