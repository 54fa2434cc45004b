"""The time grid of a motion (paper sections IV-A and VI; DESIGN.md section 1).

``T``    feedforward sample time [s]; the motion lasts ``m T``.
``a``    controller sub-intervals per ``T``; each lasts ``T / a``.
``m_S``  controller samples per sub-interval; ``T_S = T / (a m_S)``.

There are ``a m`` sub-intervals starting at the controller samples
``k in {0, m_S, 2 m_S, ..., (a m - 1) m_S}``, and ``a m m_S`` controller
samples in all. Within a ``T`` interval the feedforward value is held for
``a m_S`` controller samples.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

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
    """

    T: float
    m: int
    a: int
    m_S: int
    substeps: int = 4

    def __post_init__(self) -> None:
        if self.T <= 0 or min(self.m, self.a, self.m_S, self.substeps) < 1:
            raise ValueError("T must be > 0 and m, a, m_S, substeps >= 1")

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

    def hold(self, u_hat: NDArray[np.float64]) -> NDArray[np.float64]:
        """Feedforward values held at every controller sample.

        Parameters
        ----------
        u_hat : ndarray, shape (m, n_u) or (m,)
            One value per feedforward interval ``T``.

        Returns
        -------
        ndarray, shape (a m m_S, n_u)
        """
        return np.repeat(np.asarray(u_hat, dtype=float).reshape(self.m, -1), self.samples_per_T, axis=0)
