"""The time grid of a motion (paper sections IV-A and VI; DESIGN.md section 1).

``T``    feedforward sample time [s]; the motion lasts ``m T``.
``a``    controller sub-intervals per ``T``; each lasts ``T / a``.
``m_S``  controller samples per sub-interval; ``T_S = T / (a m_S)``.

There are ``a m`` sub-intervals starting at the controller samples
``k in {0, m_S, 2 m_S, ..., (a m - 1) m_S}``, and ``a m m_S`` controller
samples in all. Under the paper's zero-order hold the feedforward value is held for the ``a m_S``
controller samples of its ``T`` interval; under a first-order hold (``input_hold="first"``) the input runs
linearly from one value to the next over the interval, the last value to the goal's equilibrium input
(``u_end``), and each controller sample holds it at the sample's midpoint:

    u_i = (1 - w_i) u_hat_k + w_i u_hat_{k+1},   w_i = (j + 1/2) / (a m_S),

for sample ``i = k a m_S + j`` (``u_hat_m = u_end``). Either way the controllers' samples see a sequence
linear in ``u_hat`` (:meth:`Timing.hold_weights`), so the m-step map's Jacobian by ``u_hat`` is the
samples' one times those weights.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Timing:
    """Sample times of one motion.

    Attributes
    ----------
    T : float
        Feedforward sample time [s].
    m : int
        Number of feedforward values.
    a : int
        Controller sub-intervals per ``T``.
    m_S : int
        Controller samples per sub-interval.
    substeps : int
        RK4 steps per controller sample in the controller's model.
    input_hold : {"zero", "first"}
        How the feedforward goes from one value to the next (module docstring).
    """

    T: float
    m: int
    a: int
    m_S: int
    substeps: int = 4
    input_hold: Literal["zero", "first"] = "zero"

    def __post_init__(self) -> None:
        if self.T <= 0 or min(self.m, self.a, self.m_S, self.substeps) < 1:
            raise ValueError("T must be > 0 and m, a, m_S, substeps >= 1")
        if self.input_hold not in ("zero", "first"):
            raise ValueError(f"input_hold must be 'zero' or 'first', got {self.input_hold!r}")

    @property
    def T_S(self) -> float:
        """Controller sample time ``T / (a m_S)`` [s]."""
        return self.T / (self.a * self.m_S)

    @property
    def sub_interval(self) -> float:
        """Length of one controller sub-interval ``T / a`` [s]."""
        return self.T / self.a

    @property
    def samples_per_T(self) -> int:
        """Controller samples per feedforward interval, ``a m_S``."""
        return self.a * self.m_S

    @property
    def n_samples(self) -> int:
        """Controller samples in the whole motion, ``a m m_S``."""
        return self.a * self.m * self.m_S

    @property
    def n_sub_intervals(self) -> int:
        """Sub-intervals in the whole motion, ``a m``."""
        return self.a * self.m

    @property
    def duration(self) -> float:
        """Motion duration ``m T`` [s]."""
        return self.m * self.T

    def with_hold(self, periods: int) -> Timing:
        """The grid of the motion followed by more periods ``T`` (a hold at the goal).

        Parameters
        ----------
        periods : int
            The periods ``T`` added, >= 0.

        Returns
        -------
        Timing
            ``m + periods`` values of ``T``.
        """
        return replace(self, m=self.m + periods)

    def sample_times(self) -> NDArray[np.float64]:
        """Times of the controller samples ``0, T_S, ..., a m m_S T_S``, (a m m_S + 1,) [s]."""
        return np.arange(self.n_samples + 1) * self.T_S

    def sub_interval_starts(self) -> NDArray[np.int64]:
        """Controller-sample index ``k`` at which each sub-interval starts, (a m,)."""
        return np.arange(self.n_sub_intervals, dtype=np.int64) * self.m_S

    def hold_weights(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The controller samples' inputs as weights of the feedforward values (module docstring); computed once
        per grid, read-only.

        Returns
        -------
        L : ndarray, shape (a m m_S, m)
            ``u_i = sum_k L[i, k] u_hat_k + end[i] u_end``.
        end : ndarray, shape (a m m_S,)
            The weight of the goal's input ``u_end`` (zero under a zero-order hold).
        """
        return _hold_weights(self)

    def hold(self, u_hat: NDArray[np.float64], u_end: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """The feedforward at every controller sample.

        Parameters
        ----------
        u_hat : ndarray, shape (m, n_u) or (m,)
            The feedforward values, one per interval ``T``.
        u_end : ndarray, shape (n_u,), optional
            The input the first-order hold's last interval runs to (the goal's equilibrium input); needed
            under ``input_hold="first"`` only.

        Returns
        -------
        ndarray, shape (a m m_S, n_u)
        """
        u_hat = np.asarray(u_hat, dtype=float).reshape(self.m, -1)
        if self.input_hold == "zero":
            return np.repeat(u_hat, self.samples_per_T, axis=0)
        if u_end is None:
            raise ValueError("a first-order hold needs the input at the motion's end (u_end)")
        L, end = self.hold_weights()
        return L @ u_hat + end[:, None] * np.asarray(u_end, dtype=float).reshape(1, -1)


@functools.lru_cache(maxsize=32)
def _hold_weights(timing: Timing) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:meth:`Timing.hold_weights`, once per grid (a planner evaluates it at every iterate)."""
    spt, N = timing.samples_per_T, timing.n_samples
    interval = np.arange(N) // spt
    L, end = np.zeros((N, timing.m)), np.zeros(N)
    if timing.input_hold == "zero":
        L[np.arange(N), interval] = 1.0
    else:
        w = (np.arange(N) % spt + 0.5) / spt
        L[np.arange(N), interval] = 1.0 - w
        inner = interval + 1 < timing.m
        L[np.arange(N)[inner], interval[inner] + 1] = w[inner]
        end[~inner] = w[~inner]
    L.flags.writeable = end.flags.writeable = False
    return L, end
