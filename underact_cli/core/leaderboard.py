"""The double-pendulum benchmark's criteria and its RealAI scores, for a two-link arm's swing-up.

The benchmark (the open double-pendulum benchmark of DFKI's underactuated lab, its ``leaderboard`` module) scores a
recorded run ``t`` (N,), ``x = [q1, q2, q1', q2']`` (N, 4) and ``tau`` (N, 2) in its own convention: ``q = 0`` hangs
down, ``q2`` relative to link 1, the end effector at height ``y = -l1 cos q1 - l2 cos(q1 + q2)``. Its criteria:

- swing-up time: the first time from which the end effector stays above ``height (l1 + l2)`` (``height`` = 0.9)
  to the end; the rule looks at the samples ``1 .. N - 2`` (the first and last never decide it), and a run that is
  not up at sample ``N - 2`` has swing-up time ``t[-1]``; a run shorter than 0.99 of the protocol's duration has
  none (infinity);
- success: swing-up time below ``t[-1]``;
- energy ``sum_k sum_i |(q_i[k+1] - q_i[k]) tau_i[k]|`` [J];
- max torque ``max |tau|`` [N m]; integrated torque ``sum_k sum_i |tau_i[k]| dt_k`` [N m s];
- torque cost ``sum_k tau[k]^T tau[k] dt_k`` [N^2 m^2 s]; velocity cost ``sum_k q'[k]^T q'[k] dt_k``;
- torque smoothness ``sum_i std(diff(tau_i))`` [N m] (the population standard deviation);

with ``dt_k = t[k+1] - t[k]`` over ``k = 0 .. N - 2``. The scores of ``c`` with weights ``w`` and
normalisations ``n`` (each criterion's):

    v1 = success (1 - sum_c w_c c / n_c)
    v2 = success (1 - 1 / #(w_c != 0) sum_c tanh(pi w_c c / n_c))

(0 for a run that did not succeed).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: The scored criteria, in the benchmark's order (the keys of weights and normalisations).
CRITERIA = ("swingup_time", "max_tau", "energy", "integ_tau", "tau_cost", "tau_smoothness", "velocity_cost")
#: The weights and normalisations of the simulation leaderboard, version 2 (score v2).
SIMULATION_V2_WEIGHTS = {"swingup_time": 1.0, "max_tau": 0.0, "energy": 1.0, "integ_tau": 0.0, "tau_cost": 1.0,
                         "tau_smoothness": 1.0, "velocity_cost": 1.0}
SIMULATION_V2_NORMALIZE = {"swingup_time": 20.0, "max_tau": 1.0, "energy": 60.0, "integ_tau": 1.0,
                           "tau_cost": 20.0, "tau_smoothness": 0.1, "velocity_cost": 400.0}
#: The fraction of ``l1 + l2`` the end effector must stay above.
UP_HEIGHT = 0.9
#: The protocol's duration [s] and the fraction of it a run must last to be scored.
DURATION, LEAST_FRACTION = 10.0, 0.99
#: Each criterion's short name and unit, for tables.
HEADINGS = {"swingup_time": "swing-up [s]", "max_tau": "max tau [N m]", "energy": "energy [J]",
            "integ_tau": "int tau [N m s]", "tau_cost": "tau cost [N^2 m^2 s]", "tau_smoothness": "smooth [N m]",
            "velocity_cost": "vel cost [rad^2/s]"}


@dataclass(frozen=True)
class Criteria:
    """A run's criteria (see the module docstring; units there).

    Attributes
    ----------
    success : bool
        The end effector stays up from the swing-up time to the end.
    swingup_time, max_tau, energy, integ_tau, tau_cost, tau_smoothness, velocity_cost : float
        The criteria.
    """

    success: bool
    swingup_time: float
    max_tau: float
    energy: float
    integ_tau: float
    tau_cost: float
    tau_smoothness: float
    velocity_cost: float

    def as_dict(self) -> dict[str, float | bool]:
        """The criteria by name."""
        return asdict(self)


def end_effector_height(q: Array, lengths: Array) -> Array:
    """The end effector's height above joint 1 in the benchmark's convention (``q = 0`` hangs down).

    Parameters
    ----------
    q : ndarray, shape (N, 2)
        Joint angles [rad], ``q2`` relative to link 1.
    lengths : ndarray, shape (2,)
        ``l1, l2`` [m].

    Returns
    -------
    ndarray, shape (N,)
        [m].
    """
    return -lengths[0] * np.cos(q[:, 0]) - lengths[1] * np.cos(q[:, 0] + q[:, 1])


def swingup_time(t: Array, q: Array, lengths: Array, height: float = UP_HEIGHT,
                 duration: float = DURATION) -> float:
    """The first time from which the end effector stays above ``height (l1 + l2)`` (the module's rule).

    Parameters
    ----------
    t : ndarray, shape (N,)
        Times [s], N >= 3.
    q : ndarray, shape (N, 2)
        Joint angles [rad] in the benchmark's convention.
    lengths : ndarray, shape (2,)
        ``l1, l2`` [m].
    height : float
        The fraction of ``l1 + l2``.
    duration : float
        The protocol's duration [s]: a run ending before 0.99 of it has no swing-up time.

    Returns
    -------
    float
        [s]; ``t[-1]`` where the arm is not up at the run's end, infinity for a run too short.
    """
    if t[-1] < LEAST_FRACTION * duration:
        return float(np.inf)
    up = end_effector_height(q, lengths) > height * (lengths[0] + lengths[1])
    inner = up[1:-1]  # samples 1 .. N - 2
    if not inner[-1]:
        return float(t[-1])
    down = np.flatnonzero(~inner)
    return float(t[down[-1] + 2] if down.size else t[1])


def criteria(t: Array, x: Array, tau: Array, lengths: Array, duration: float = DURATION) -> Criteria:
    """The benchmark's criteria of one run (the module docstring).

    Parameters
    ----------
    t : ndarray, shape (N,)
        Times [s], increasing, N >= 3.
    x : ndarray, shape (N, 4)
        ``[q1, q2, q1', q2']`` [rad, rad/s] in the benchmark's convention.
    tau : ndarray, shape (N, 2)
        Joint torques [N m] (the passive joint's 0).
    lengths : ndarray, shape (2,)
        ``l1, l2`` [m].
    duration : float
        The protocol's duration [s].

    Returns
    -------
    Criteria
    """
    dt = np.diff(t)
    held = tau[:-1]
    v = x[:-1, 2:]
    time = swingup_time(t, x[:, :2], lengths, duration=duration)
    return Criteria(
        success=bool(time < t[-1]),
        swingup_time=time,
        max_tau=float(np.max(np.abs(tau))),
        energy=float(np.sum(np.abs(np.diff(x[:, :2], axis=0) * held))),
        integ_tau=float(np.sum(np.abs(held) * dt[:, None])),
        tau_cost=float(np.sum(np.sum(held**2, axis=1) * dt)),
        tau_smoothness=float(np.sum(np.std(np.diff(tau, axis=0), axis=0))),
        velocity_cost=float(np.sum(np.sum(v**2, axis=1) * dt)),
    )


def score_v1(c: Criteria, weights: dict[str, float], normalize: dict[str, float]) -> float:
    """The RealAI score v1: ``success (1 - sum_c w_c c / n_c)``.

    Parameters
    ----------
    c : Criteria
        The run's criteria.
    weights, normalize : dict of str to float
        Each criterion's weight and normalisation (keys of :data:`CRITERIA`; a missing weight is 0, a missing
        normalisation 1).

    Returns
    -------
    float
    """
    return 1.0 - sum(_terms(c, weights, normalize)) if c.success else 0.0


def score_v2(c: Criteria, weights: dict[str, float], normalize: dict[str, float]) -> float:
    """The RealAI score v2: ``success (1 - mean over the weighted criteria of tanh(pi w_c c / n_c))``.

    Parameters
    ----------
    c : Criteria
        The run's criteria.
    weights, normalize : dict of str to float
        As :func:`score_v1`; the mean is over the criteria of nonzero weight.

    Returns
    -------
    float
    """
    if not c.success:
        return 0.0
    weighted = sum(1 for name in CRITERIA if weights.get(name, 0.0) != 0.0)
    return 1.0 - float(np.sum(np.tanh(np.pi * np.array(_terms(c, weights, normalize))))) / max(weighted, 1)


def _terms(c: Criteria, weights: dict[str, float], normalize: dict[str, float]) -> list[float]:
    """``w_c c / n_c`` of each criterion (0 for a weight of 0, whatever the criterion: an infinite swing-up time
    of an unweighted criterion adds nothing)."""
    values = c.as_dict()
    return [weights.get(name, 0.0) * values[name] / normalize.get(name, 1.0) if weights.get(name, 0.0) else 0.0
            for name in CRITERIA]
