"""Actuator limits of the active joints.

A limit bounds each active joint's input, ``|u_i| <= input_i`` (torque [N m;
N for a cart] in torque mode, acceleration [rad/s^2; m/s^2] in acceleration
mode), and in acceleration mode optionally the torque the motion implies,
``|tau_i| <= torque_i`` [N m; N for a cart]. :meth:`InputLimits.saturate` is
what an actuator with input limits applies; the planner treats both kinds as
constraints (the torque at every sample), NO the input limits as bounds of its
optimisation (eq. 20).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class InputLimits:
    """Symmetric limits per active joint; ``None`` for none.

    Attributes
    ----------
    input : ndarray, shape (n_u,), or None
        Bound on ``|u_i|`` [input units].
    torque : ndarray, shape (n_u,), or None
        Bound on the implied torque ``|tau_i|`` [N m; N for a cart] (acceleration mode).
    """

    input: Array | None = None
    torque: Array | None = None

    def __post_init__(self) -> None:
        for name in ("input", "torque"):
            given = getattr(self, name)
            if given is not None:
                value = np.atleast_1d(np.asarray(given, dtype=float))
                if not np.all(value > 0):
                    raise ValueError(f"{name} limits must be positive, got {value}")
                object.__setattr__(self, name, value)

    @property
    def any(self) -> bool:
        """Whether any limit is set."""
        return self.input is not None or self.torque is not None

    def bounds(self, n_u: int) -> tuple[Array, Array]:
        """Lower and upper bounds on the input (infinite where there is no limit).

        Parameters
        ----------
        n_u : int
            Inputs.

        Returns
        -------
        lower, upper : ndarray, shape (n_u,)
        """
        upper = np.full(n_u, np.inf) if self.input is None else np.broadcast_to(self.input, (n_u,)).astype(float)
        return -upper, upper

    def saturate(self, u: Array) -> Array:
        """The input an actuator with these limits applies.

        Parameters
        ----------
        u : ndarray, shape (n_u,) or (N, n_u)
            Requested inputs.

        Returns
        -------
        ndarray, the shape of ``u``
        """
        if self.input is None:
            return np.array(u, dtype=float)
        return np.minimum(np.maximum(u, -self.input), self.input)  # np.clip's result, at a sample's cost

    def excess(self, u: Array) -> float:
        """The largest excess of ``|u|`` over the input limits, relative to the limit (0 within them).

        Parameters
        ----------
        u : ndarray, shape (N, n_u)
            Inputs.

        Returns
        -------
        float
        """
        return _relative_excess(u, self.input)

    def torque_excess(self, tau: Array) -> float:
        """The largest excess of ``|tau|`` over the torque limits, relative to the limit (0 within them).

        Parameters
        ----------
        tau : ndarray, shape (N, n_u)
            Implied torques [N m; N for a cart].

        Returns
        -------
        float
        """
        return _relative_excess(tau, self.torque)


def _relative_excess(values: Array, bound: Array | None) -> float:
    if bound is None:
        return 0.0
    return max(float(np.max(np.abs(values) / bound)) - 1.0, 0.0)
