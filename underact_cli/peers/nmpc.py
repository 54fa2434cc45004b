"""Tracking nonlinear MPC, the peer of the NO controller (``nmpc`` in ``simulation.controllers``).

At every controller sample ``k`` it solves, over a horizon of ``H`` samples of the
CasADi model ``f`` (multiple shooting: the states are variables too),

    min  sum_{i<H} |x_i - x_hat_{k+i}|_Q^2 + |u_i - u_hat_{k+i}|_R^2 + |x_H - x_hat_{k+H}|_P^2
    s.t. x_0 = x~_k,   x_{i+1} = f(x_i, u_i),   |u_i| <= the input limits,

with the reference held at the goal (at rest, ``u_hat = 0``) past the motion's end,
and applies ``u_0``. ``Q``, ``R`` and ``P`` are diagonal: ``1/scale^2`` per state
(``q_position`` on the positions, ``q_velocity`` on the velocities), ``r`` on the
inputs, ``terminal`` times ``Q`` at the end. As NO does (section V-B), ``u_k`` is
computed during the previous sample from the prediction
``x~_k = f(y_{k-1}, u_{k-1})``, and every solve starts from the previous solution
shifted by a sample (warm start). Two schemes:

``ipopt``  IPOPT to convergence each sample, at most ``iterations`` iterations.
``rti``    the real-time iteration (as acados runs it): one Gauss-Newton SQP step
           per sample, a convex QP (CasADi's ``qrqp``) on the linearisation of the
           dynamics at the shifted previous solution; before the motion (the solve
           for ``k = 0``) the steps run to convergence (at most ``iterations``).
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from ..core.controllers import Controller
from ..core.discretization import DiscreteModel
from ..core.motion_plan import MotionPlan
from . import require_casadi
from .casadi_model import SymbolicModel

Array = NDArray[np.float64]

#: ``status`` statistic: solved, stopped at the iteration cap, failed (the previous plan's next input applied).
SOLVED, CAPPED, FAILED = 0, 1, 2


class TrackingNMPC(Controller):
    """Tracking NMPC over ``horizon`` samples (module docstring).

    Parameters
    ----------
    plan : MotionPlan
        The motion it tracks (``x_hat``, ``u_hat`` at every sample, the limits).
    model : DiscreteModel
        The controller's model at ``T_S`` (its prediction of the next state).
    horizon : int
        ``H`` [samples].
    scheme : {"ipopt", "rti"}
        Solved to convergence, or one SQP step per sample.
    iterations : int
        IPOPT's iteration cap per sample (``ipopt``); the Gauss-Newton steps of the first solve (``rti``).
    q_position, q_velocity, r, terminal : float
        Weights: per position, per velocity, per input, and the terminal factor on ``Q``.
    """

    name = "nmpc"

    def __init__(self, plan: MotionPlan, model: DiscreteModel, horizon: int, scheme: str, iterations: int,
                 q_position: float, q_velocity: float, r: float, terminal: float) -> None:
        super().__init__(plan)
        ca = require_casadi()
        self.model, self.H, self.scheme, self.iterations = model, horizon, scheme, iterations
        sym = SymbolicModel(model.robot, model.dt, model.substeps)
        nx, n_u, H = sym.nx, sym.n_u, horizon
        n = nx // 2
        q = np.concatenate([np.full(n, q_position), np.full(n, q_velocity)])
        self._weights = np.concatenate([np.tile(np.concatenate([q, np.full(n_u, r)]), H), terminal * q])
        # decision vector w = [x_0, u_0, x_1, u_1, ..., x_H]; parameters [x~, reference w]
        W, P = ca.MX.sym("w", (nx + n_u) * H + nx), ca.MX.sym("p", nx + (nx + n_u) * H + nx)
        xs = [W[i * (nx + n_u): i * (nx + n_u) + nx] for i in range(H + 1)]
        us = [W[i * (nx + n_u) + nx: (i + 1) * (nx + n_u)] for i in range(H)]
        g = ca.vertcat(xs[0] - P[:nx], *[xs[i + 1] - sym.f(xs[i], us[i]) for i in range(H)])
        residual = np.sqrt(self._weights) * (W - P[nx:])
        self._n_w, self._nx, self._n_u = W.shape[0], nx, n_u
        bound = self.plan.limits.input
        u_bound = np.full(n_u, np.inf) if bound is None else np.broadcast_to(bound, (n_u,)).astype(float)
        step = np.concatenate([np.full(nx, np.inf), u_bound])
        self._ubw = np.concatenate([np.tile(step, H), np.full(nx, np.inf)])
        if scheme == "ipopt":
            self._solver = ca.nlpsol("nmpc", "ipopt", {"x": W, "p": P, "f": 0.5 * ca.sumsqr(residual), "g": g},
                                     {"print_time": False, "expand": True, "show_eval_warnings": False,
                                      "ipopt": {"print_level": 0, "sb": "yes", "max_iter": iterations,
                                                "warm_start_init_point": "yes"}})
        else:
            self._linearized = ca.Function("linearized", [W, P], [g, ca.jacobian(g, W)]).expand()
            A_sparsity = ca.jacobian(g, W).sparsity()
            self._H_qp = ca.DM(ca.Sparsity.diag(self._n_w), self._weights)  # diagonal: a sparse QP
            self._qp = ca.conic("rti", "qrqp", {"h": self._H_qp.sparsity(), "a": A_sparsity},
                                {"print_iter": False, "print_header": False, "error_on_fail": False})
        N = plan.timing.n_samples
        self._stats = {"iterations": np.zeros(N, dtype=np.int64), "residual_after": np.full(N, np.nan),
                       "compute_time": np.full(N, np.nan), "status": np.zeros(N, dtype=np.int64)}
        self._w: Array | None = None
        self._pending: Array | None = None

    # -- the reference and the guess -------------------------------------------------
    def _reference(self, k: int) -> Array:
        """``[x_hat_k, u_hat_k, ..., x_hat_{k+H}]``, held at the goal at rest past the end."""
        x_hat, u = self.plan.x_hat, self.plan.u_samples
        N = len(u)
        parts = []
        for i in range(self.H):
            parts += [x_hat[min(k + i, N)], u[k + i] if k + i < N else np.zeros(self._n_u)]
        parts.append(x_hat[min(k + self.H, N)])
        return np.concatenate(parts)

    def _guess(self, k: int, x: Array) -> Array:
        """The previous solution shifted by a sample (its last input repeated), its first state ``x``; at the
        start the reference from ``x``."""
        if self._w is None:
            w = self._reference(k)
        else:
            block = self._nx + self._n_u  # drop (x_0, u_0), repeat (u_{H-1}, x_H)
            w = np.concatenate([self._w[block:], self._w[-block:]])
        w = w.copy()
        w[: self._nx] = x
        return w

    # -- the controller ------------------------------------------------------------------
    def step(self, k: int, y: Array) -> Array:
        if k == 0:
            self._pending = self._solve(0, y)
        assert self._pending is not None
        u = self._pending
        if k + 1 < self.plan.timing.n_samples:  # computed during the sample, ready at k + 1 (section V-B)
            self._pending = self._solve(k + 1, self.model.step(y, u))
        return u

    def statistics(self) -> dict[str, Array]:
        return self._stats

    def _solve(self, k: int, x: Array) -> Array:
        t0 = time.perf_counter()
        ref = self._reference(k)
        w0 = self._guess(k, x)
        p = np.concatenate([x, ref])
        try:
            if self.scheme == "ipopt":
                w, iterations, status = self._ipopt(w0, p)
            else:  # before the motion (k = 0) the iterations run to convergence, as acados initialises RTI
                w, iterations, status = self._rti(w0, p, ref, self.iterations if k == 0 else 1)
        except RuntimeError:  # CasADi refuses a problem with non-finite data (the state ran away)
            w, iterations, status = w0, 0, FAILED
        if status == FAILED or not np.all(np.isfinite(w)):
            # the previous solution's next input, else the feedforward
            fallback = w0 if np.all(np.isfinite(w0)) else self._reference(k)
            w, status = fallback, FAILED
        self._w = w
        s = self._stats
        s["iterations"][k], s["status"][k] = iterations, status
        s["residual_after"][k] = float(np.linalg.norm(w[-self._nx:] - ref[-self._nx:]))
        s["compute_time"][k] = time.perf_counter() - t0
        return self._within_limits(w[self._nx: self._nx + self._n_u])

    def _ipopt(self, w0: Array, p: Array) -> tuple[Array, int, int]:
        """IPOPT from ``w0`` to convergence or its iteration cap."""
        sol = self._solver(x0=w0, p=p, lbx=-self._ubw, ubx=self._ubw, lbg=0.0, ubg=0.0)
        stats = self._solver.stats()
        status = SOLVED if stats["success"] else CAPPED if "Maximum_Iterations" in stats["return_status"] else FAILED
        return np.array(sol["x"]).ravel(), int(stats["iter_count"]), status

    def _rti(self, w0: Array, p: Array, ref: Array, steps: int) -> tuple[Array, int, int]:
        """Gauss-Newton SQP steps from ``w0`` (one per sample): each the QP of the cost's Hessian with the
        dynamics linearised; ``steps`` of them at most, fewer once a step is below 1e-10 of ``w``."""
        w = w0
        for step in range(1, steps + 1):
            g, J = self._linearized(w, p)  # J stays sparse
            g = np.array(g).ravel()
            if not (np.all(np.isfinite(g)) and np.all(np.isfinite(J.nonzeros()))):
                return w, step, FAILED
            sol = self._qp(h=self._H_qp, g=self._weights * (w - ref), a=J, lba=-g, uba=-g,
                           lbx=-self._ubw - w, ubx=self._ubw - w)
            if not self._qp.stats()["success"]:
                return w, step, FAILED
            dw = np.array(sol["x"]).ravel()
            w = w + dw
            if np.linalg.norm(dw) <= 1e-10 * max(1.0, float(np.linalg.norm(w))):
                break
        return w, step, SOLVED
