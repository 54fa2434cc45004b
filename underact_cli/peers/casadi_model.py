"""The robots and their discrete map as CasADi expressions (the peers' model).

The same equations as :mod:`underact_cli.core.models` (paper section II), each robot kind's
(:attr:`underact_cli.robots.RobotKind.symbolic_terms`),

    M(q) q'' + c(q, q') + g(q) + d(q') = B tau,

for a planar arm with any number of links and any active/passive pattern, and
for the cart-pole; viscous plus smoothed dry friction ``b q' + c tanh(q'/eps)``;
torque or active-joint acceleration as input. One controller sample ``f(x, u)``
is ``substeps`` classical RK4 steps with the input held (paper section III),
exactly as the compiled kernels integrate it, so the two agree to rounding
(tested). CasADi's algorithmic differentiation then gives the Jacobians of any
composition, e.g. the m-step map ``f^[m]`` with ``A`` and ``S`` (eq. 3).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..core.models import Robot
from ..robots import kind_of
from . import require_casadi


def _accelerations(ca: Any, robot: Robot, q: Any, qd: Any, u: Any) -> Any:
    """``q''`` in the robot's input mode (as :func:`underact_cli.core.models.forward_dynamics`)."""
    M, h = kind_of(robot).symbolic_terms(ca, robot, q, qd)
    act = [int(i) for i in robot.active]
    pas = [i for i in range(robot.n) if i not in act]
    if robot.input_mode == "torque":
        tau = ca.SX(robot.n, 1)
        for k, i in enumerate(act):
            tau[i] = u[k]
        return ca.solve(M, tau - h)
    qdd = ca.SX(robot.n, 1)
    for k, i in enumerate(act):
        qdd[i] = u[k]
    if pas:
        qdd_p = ca.solve(M[pas, pas], -h[pas] - M[pas, act] @ u)
        for k, i in enumerate(pas):
            qdd[i] = qdd_p[k]
    return qdd


@dataclass(frozen=True)
class SymbolicModel:
    """A robot's zero-order-hold map as CasADi functions.

    Parameters
    ----------
    robot : PlanarArm or CartPole
        The continuous-time model.
    dt : float
        Sample time [s] of one step of ``f``.
    substeps : int
        RK4 steps per sample.

    Attributes
    ----------
    xdot : casadi.Function
        ``(x, u) -> x'`` (the state derivative, (2n,)).
    f : casadi.Function
        ``(x, u) -> f(x, u)``: one sample (eq. 2).
    """

    robot: Robot
    dt: float
    substeps: int = 4

    def __post_init__(self) -> None:
        ca = require_casadi()
        n, n_u = self.robot.n, self.robot.n_u
        x, u = ca.SX.sym("x", 2 * n), ca.SX.sym("u", n_u)
        xdot = ca.vertcat(x[n:], _accelerations(ca, self.robot, x[:n], x[n:], u))
        object.__setattr__(self, "xdot", ca.Function("xdot", [x, u], [xdot], ["x", "u"], ["xdot"]))
        h = self.dt / self.substeps
        y = x
        for _ in range(self.substeps):  # classical RK4, the input held
            k1 = self.xdot(y, u)
            k2 = self.xdot(y + h / 2 * k1, u)
            k3 = self.xdot(y + h / 2 * k2, u)
            k4 = self.xdot(y + h * k3, u)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        object.__setattr__(self, "f", ca.Function("f", [x, u], [y], ["x", "u"], ["x_next"]))

    @property
    def nx(self) -> int:
        """State dimension ``2 n``."""
        return 2 * self.robot.n

    @property
    def n_u(self) -> int:
        """Inputs per sample."""
        return self.robot.n_u

    def block(self, block_len: int) -> Any:
        """``(x, u) -> x`` after ``block_len`` samples with ``u`` held: one feedforward interval.

        Parameters
        ----------
        block_len : int
            Samples per input value.

        Returns
        -------
        casadi.Function
        """
        ca = require_casadi()
        x, u = ca.SX.sym("x", self.nx), ca.SX.sym("u", self.n_u)
        y = x
        for _ in range(block_len):
            y = self.f(y, u)
        return ca.Function(f"f_block{block_len}", [x, u], [y], ["x", "u"], ["x_next"])

    def rollout(self, m: int, block_len: int = 1) -> Any:
        """``(x0, U) -> (x_m, A, S)``: the m-step map and its exact Jacobians (eq. 3).

        Parameters
        ----------
        m : int
            Input values; each held for ``block_len`` samples.
        block_len : int
            Samples per input value.

        Returns
        -------
        casadi.Function
            Inputs ``x0`` (2n,) and ``U`` (n_u, m), column ``b`` the value of block ``b``; outputs ``x_m``
            (2n,), ``A`` (2n, 2n) and ``S`` (2n, m n_u), column ``b n_u + i`` input ``i`` of block ``b``
            (the layout of :meth:`DiscreteModel.rollout`).
        """
        ca = require_casadi()
        F = self.block(block_len)
        x0, U = ca.MX.sym("x0", self.nx), ca.MX.sym("U", self.n_u, m)
        x = x0
        for b in range(m):
            x = F(x, U[:, b])
        S = ca.jacobian(x, ca.vec(U))  # vec stacks the columns: block b, then input i
        return ca.Function("rollout", [x0, U], [x, ca.jacobian(x, x0), S], ["x0", "U"], ["x_m", "A", "S"])
