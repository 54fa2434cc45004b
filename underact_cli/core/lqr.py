"""A discrete linear-quadratic regulator about the goal: the controller that holds a reached equilibrium (an
upright pendubot), and the classical baseline beside EL and NO.

At the goal ``x_g = (q_g, 0)`` with the input ``u_g`` that holds it (:func:`equilibrium_input`), the model's
own discrete map at ``T_S`` gives ``A = d f / d x`` and ``B = d f / d u`` exactly (its sensitivities, one
sample); the gain minimises ``sum x_k^T Q x_k + u_k^T R u_k`` of the deviations, from the discrete algebraic
Riccati equation (scipy's ``solve_discrete_are``). The input is ``u_k = u_g - K (y_k - x_g)``, saturated at
the plan's limits, each revolute joint's deviation taken within half a turn (the goal repeats every turn: an
arm knocked over the top is caught at the nearest upright, not unwound).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solve_discrete_are

from .controllers import Controller, within_half_turn
from .discretization import DiscreteModel, equilibrium_input
from .motion_plan import MotionPlan

Array = NDArray[np.float64]


def lqr_gain(A: Array, B: Array, Q: Array, R: Array) -> Array:
    """The discrete LQR gain ``K = (R + B^T P B)^-1 B^T P A``, ``P`` the stabilising solution of the DARE.

    Parameters
    ----------
    A : ndarray, shape (2n, 2n)
    B : ndarray, shape (2n, n_u)
    Q : ndarray, shape (2n, 2n)
    R : ndarray, shape (n_u, n_u)

    Returns
    -------
    ndarray, shape (n_u, 2n)

    Raises
    ------
    ValueError
        Where no gain stabilises the pair (A, B) (the DARE has no stabilising solution).
    """
    try:
        P = solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError):
        raise ValueError("the linearisation at the goal is not stabilisable (an arm's passive joints in the "
                         "horizontal plane are not controllable to first order at rest): LQR holds arms under "
                         "gravity, a cart-pole") from None
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


class LQR(Controller):
    """The discrete LQR about the plan's goal (see the module docstring).

    Parameters
    ----------
    plan : MotionPlan
        The motion; its last ideal state is the goal.
    model : DiscreteModel
        The controller's model at ``T_S``.
    q_position, q_velocity : float
        The weights of each joint's position [1/rad^2] and velocity [s^2/rad^2] deviation in ``Q``.
    r : float
        The weight of each input's deviation in ``R`` [1/(input unit)^2].

    Raises
    ------
    ValueError
        Where the goal is no equilibrium (:func:`equilibrium_input`) or not stabilisable (:func:`lqr_gain`).
    """

    name = "lqr"

    def __init__(self, plan: MotionPlan, model: DiscreteModel, q_position: float, q_velocity: float,
                 r: float) -> None:
        super().__init__(plan)
        n = model.robot.n
        self.x_goal = np.concatenate([plan.x_hat[-1, :n], np.zeros(n)])
        self.u_goal = equilibrium_input(model.robot, self.x_goal[:n])
        step = model.rollout(self.x_goal, self.u_goal[None, :])
        Q = np.diag(np.r_[np.full(n, q_position), np.full(n, q_velocity)])
        self.K = lqr_gain(step.A, step.S, Q, r * np.eye(model.n_u))
        self._angles = np.flatnonzero(model.robot.coordinate_is_angle)  # the revolute joints' positions

    def step(self, k: int, y: Array) -> Array:
        return self._within_limits(self.u_goal - self.K @ within_half_turn(y - self.x_goal, self._angles))
