"""Sensing and actuation as in a lab: encoders, velocity estimation, measurement and input delays, motor lag,
motor gain and torque noise, on the plant's own integration grid.

The plant integrates on a grid of ``h = T_S / substeps`` (its RK4 step). A run (:class:`PlantRun`) keeps the
plant's state at every grid point, so that a measurement delay need not be a whole number of controller
samples, and holds the applied input constant per grid cell, so that an input delay and the motor's lag act
within a sample. With every perturbation off the run is the ideal sampled loop of paper section VI, to the
last bit: the grid cells of a sample are the RK4 steps of one plant step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .controllers import Controller, Wrapped
from .discretization import DiscreteModel
from .plant import Plant

if TYPE_CHECKING:
    from .mujoco_plant import MujocoArm

Array = NDArray[np.float64]

@dataclass(frozen=True)
class Pulse:
    """A push: a constant generalised force on one joint for a while.

    Attributes
    ----------
    joint : int
        The joint (0-based).
    start, width : float
        When it starts and how long it lasts [s].
    amplitude : float
        The force [N m; N for a cart].
    """

    joint: int
    start: float
    width: float
    amplitude: float


def random_pulses(counts: list[int], widths: tuple[float, float], amplitudes: tuple[float, float],
                  spacing: float, duration: float, rng: np.random.Generator,
                  placement: str = "uniform") -> list[Pulse]:
    """Random pushes: per joint its count, each of a width and a magnitude drawn uniformly from their ranges,
    with a random sign, placed

    - ``uniform``: each joint's starting uniformly within the run, at least ``spacing`` apart from the joint's
      others (drawn again until they are);
    - ``staggered`` (the double-pendulum benchmark's): the N = sum(counts) centres in sequence, the first
      ``spacing`` plus a random part of ``w = (duration - (N + 1) spacing) / N`` after the start, each next one
      ``spacing`` plus a random part of ``w`` after the one before (uniform parts: every centre lies within
      ``duration - spacing``), dealt out to the joints at random.

    Parameters
    ----------
    counts : list of int, length n
        Pushes per joint.
    widths, amplitudes : (float, float)
        Ranges of the width [s] and of the magnitude [N m; N].
    spacing : float
        Least time [s] between the end of one push of a joint and the start of its next (uniform), between
        two pushes' centres and before the first (staggered).
    duration : float
        The run's length [s]; every push ends within it.
    rng : numpy.random.Generator
    placement : {"uniform", "staggered"}

    Returns
    -------
    list of Pulse
    """
    if placement == "staggered":
        return _staggered(counts, widths, amplitudes, spacing, duration, rng)
    pulses = []
    for joint, count in enumerate(counts):
        for _ in range(1000):
            width = rng.uniform(*widths, size=count)
            start = rng.uniform(0.0, duration - width)
            order = np.argsort(start)
            start, width = start[order], width[order]
            if count < 2 or np.all(start[1:] - (start[:-1] + width[:-1]) >= spacing):
                break
        else:
            raise ValueError(f"{count} pushes of joint {joint + 1} do not fit into {duration:g} s "
                             f"{spacing:g} s apart")
        magnitude = rng.uniform(*amplitudes, size=count) * rng.choice([-1.0, 1.0], size=count)
        pulses += [Pulse(joint, float(s), float(w), float(a)) for s, w, a in zip(start, width, magnitude)]
    return pulses


def _staggered(counts: list[int], widths: tuple[float, float], amplitudes: tuple[float, float], spacing: float,
               duration: float, rng: np.random.Generator) -> list[Pulse]:
    """:func:`random_pulses` placed ``staggered``."""
    total = sum(counts)
    wiggle = (duration - (total + 1) * spacing) / max(total, 1)
    if wiggle < 0:
        raise ValueError(f"{total} pushes {spacing:g} s apart do not fit into {duration:g} s")
    centres = np.cumsum(spacing + rng.uniform(0.0, wiggle, size=total))
    rng.shuffle(centres)
    joints = np.repeat(np.arange(len(counts)), counts)
    width = rng.uniform(*widths, size=total)
    magnitude = rng.uniform(*amplitudes, size=total) * rng.choice([-1.0, 1.0], size=total)
    start = centres - width / 2
    if total and (start.min() < 0.0 or (start + width).max() > duration):
        raise ValueError(f"pushes up to {widths[1]:g} s wide, {spacing:g} s apart, do not fit into {duration:g} s "
                         "(a push's width is at most twice the spacing)")
    return [Pulse(int(j), float(s), float(w), float(a)) for j, s, w, a in zip(joints, start, width, magnitude)]


#: Standard deviations of a Gaussian pulse in its width: it lasts from 3 sigma before its peak to 3 after.
GAUSSIAN_WIDTH = 6.0


def pulse_forces(pulses: list[Pulse], n: int, cells: int, h: float, shape: str = "rectangle") -> Array:
    """The pulses' mean force over each cell ``[j h, (j + 1) h)`` of the plant's grid: the force held over a cell
    gives each pulse its impulse exactly.

    Parameters
    ----------
    pulses : list of Pulse
    n : int
        Joints.
    cells : int
        Grid cells of the run.
    h : float
        The grid's step [s].
    shape : str
        ``rectangle``: ``amplitude`` from ``start`` for ``width`` (impulse ``amplitude x width``); ``gaussian``:
        ``amplitude exp(-(t - c)^2 / (2 sigma^2))`` with ``c`` the pulse's middle and ``sigma = width /``
        :data:`GAUSSIAN_WIDTH`, cut to the width (the double-pendulum benchmark's pulses).

    Returns
    -------
    ndarray, shape (cells, n)
    """
    from scipy.special import erf

    edges = np.arange(cells + 1) * h
    forces = np.zeros((cells, n))
    for p in pulses:
        lo, hi = np.maximum(edges[:-1], p.start), np.minimum(edges[1:], p.start + p.width)
        if shape == "rectangle":
            impulse = p.amplitude * np.clip(hi - lo, 0.0, None)
        else:  # the Gaussian's integral over each cell's part of the pulse
            sigma, middle = p.width / GAUSSIAN_WIDTH, p.start + p.width / 2
            scaled = np.sqrt(2.0) * sigma
            impulse = np.where(hi > lo, p.amplitude * sigma * np.sqrt(np.pi / 2) *
                               (erf((hi - middle) / scaled) - erf((lo - middle) / scaled)), 0.0)
        forces[:, p.joint] += impulse / h
    return forces


def grid_cells(duration: float, h: float) -> int:
    """``duration`` in whole cells of the plant's grid ``h`` (the nearest)."""
    return int(round(duration / h))


def quantize(q: Array, step: Array) -> Array:
    """``q`` to the nearest whole multiple of ``step``, per joint.

    Parameters
    ----------
    q : ndarray, shape (n,)
        Positions [rad; m].
    step : ndarray, shape (n,)
        Quanta [rad; m].

    Returns
    -------
    ndarray, shape (n,)
    """
    return step * np.round(q / step)


def low_pass_factor(cutoff: float, T_S: float) -> float:
    """``alpha`` of the discrete first-order low-pass ``v_k = v_{k-1} + alpha (w_k - v_{k-1})`` at sample time
    ``T_S``: ``1 - exp(-2 pi f_c T_S)``, the exact discretisation of ``tau v' = w - v`` with
    ``tau = 1 / (2 pi f_c)`` for an input held over each sample."""
    return 1.0 - float(np.exp(-2.0 * np.pi * cutoff * T_S))


def motor_lag(time_constant: float, h: float, cells: int) -> tuple[Array, Array]:
    """The first-order motor lag on the plant's grid: its memory after ``j`` cells and the weight of the
    difference in its exact mean output over cell ``j``.

    Parameters
    ----------
    time_constant : float
        The lag's time constant [s] (0: none).
    h : float
        The grid's step [s].
    cells : int
        Grid cells per controller sample.

    Returns
    -------
    ends : ndarray, shape (cells + 1,)
        ``exp(-j h / tau)`` (0 without a lag, 1 at j = 0).
    means : ndarray, shape (cells,)
        ``tau / h (1 - exp(-h / tau)) exp(-j h / tau)`` (0 without a lag).
    """
    keep = float(np.exp(-h / time_constant)) if time_constant > 0.0 else 0.0
    ends = keep ** np.arange(cells + 1)
    means = (time_constant / h * (1.0 - keep) if time_constant > 0.0 else 0.0) * ends[:-1]
    return ends, means


def _grid_integrator(plant: Plant, pushed: bool) -> DiscreteModel | MujocoArm:
    """What steps the plant one grid cell per input row (``trajectory(x0, inputs)``): its model at the step
    ``h``, or MuJoCo's (:class:`~.mujoco_plant.MujocoArm`)."""
    model = plant.model
    if plant.engine == "mujoco":
        from .mujoco_plant import MujocoArm

        return MujocoArm(model.robot, model.h, pushed, plant.own_model)
    return DiscreteModel(model.robot, model.h, 1, pushed)


class PlantRun:
    """The plant over one run: its state on the grid, the commands received, the motor's state and what the
    controller has measured.

    Parameters
    ----------
    plant : Plant
        The plant.
    x0 : ndarray, shape (2n,)
        Its initial state.
    n_samples : int
        Controller samples of the run ``N``.
    """

    def __init__(self, plant: Plant, x0: Array, n_samples: int) -> None:
        model = plant.model
        self.plant = plant
        self.cells = model.substeps
        self.T_S = model.dt
        self.pushed = plant.actuation.pushes is not None
        self.fine = _grid_integrator(plant, self.pushed)  # one RK4 step of h per grid cell
        self.n, self.n_u = model.nx // 2, model.n_u
        self.X = np.full((n_samples * self.cells + 1, model.nx), np.nan)
        self.X[0] = x0
        self.commands = np.zeros((n_samples, self.n_u))
        self.applied = np.zeros(self.n_u)  # the motor's output at the end of the last cell
        self.responded = np.zeros(self.n_u)  # the responsiveness filter's output in the last cell
        self.measured_q: Array | None = None
        self.velocity = np.zeros(self.n)
        self.measurement_cells = grid_cells(plant.sensing.delay, model.h)
        self.input_cells = grid_cells(plant.actuation.delay, model.h)
        #: Whether the plant applies each command at once and as it is, and no view is delayed: then a
        #: sample is one step of the plant's map (the same RK4 steps as its grid cells).
        self.ideal = plant.actuation.ideal and self.measurement_cells == 0 and plant.engine == "internal"
        self._alpha = low_pass_factor(plant.sensing.cutoff, self.T_S)  # of the filtered velocity estimate
        self._active = model.robot.active
        self._passive = np.setdiff1d(np.arange(self.n), self._active)
        self._lower, self._upper = plant.limits.bounds(self.n_u)
        self._buffer = np.zeros((self.cells, self.fine.n_u))
        self._lag_ends, self._lag_means = motor_lag(plant.actuation.time_constant, model.h, self.cells)

    def measure(self, k: int) -> Array:
        """What the controller measures at sample ``k``: the state ``sensing.delay`` ago, with the measurement
        noise of sample ``k``, the positions quantised, the velocities estimated.

        Returns
        -------
        ndarray, shape (2n,)
        """
        s, n = self.plant.sensing, self.n
        y = self.X[max(k * self.cells - self.measurement_cells, 0)] + self.plant.noise[k]
        if s.position_step is not None:
            y[:n] = quantize(y[:n], s.position_step)
        if s.velocity != "exact":
            difference = np.zeros(n) if self.measured_q is None else (y[:n] - self.measured_q) / self.T_S
            if s.velocity == "filtered":
                difference = self.velocity + self._alpha * (difference - self.velocity)
            self.measured_q, self.velocity = y[:n].copy(), difference
            y[n:] = difference + self.plant.noise[k, n:]
        return y

    def advance(self, k: int, u: Array) -> Array:
        """Receive the command ``u`` of sample ``k`` and integrate the plant to sample ``k + 1``.

        Parameters
        ----------
        k : int
            Sample.
        u : ndarray, shape (n_u,)
            The command (after the plant's saturation of it, :meth:`Plant.saturate`).

        Returns
        -------
        ndarray, shape (2n,)
            The plant's state at sample ``k + 1``.
        """
        self.commands[k] = u
        start, end = k * self.cells, (k + 1) * self.cells
        if self.ideal:  # the input held over the sample, and no delayed view needs the grid between samples
            self.X[end] = self.plant.model.step(self.X[start], u)
        else:
            self.X[start:end + 1] = self.fine.trajectory(self.X[start], self._applied(k))
        return self.X[end]

    def _applied(self, k: int) -> Array:
        """The input the actuators apply in each grid cell of sample ``k``, (cells, n_u), and after it the forces
        on the passive joints of a pushed plant."""
        a, cells, n_u = self.plant.actuation, self.cells, self.n_u
        out = self._buffer
        whole, part = divmod(self.input_cells, cells)  # the delay in samples and cells
        for first, last, sent in ((0, part, k - whole - 1), (part, cells, k - whole)):  # cells of one command
            if first == last:
                continue
            goal = a.gain * self.commands[sent] if sent >= 0 else np.zeros(n_u)
            if a.time_constant > 0.0:  # the lag's exact mean output over each cell: the impulse it applies
                difference = self.applied - goal
                out[first:last, :n_u] = goal + self._lag_means[:last - first, None] * difference
                self.applied = goal + self._lag_ends[last - first] * difference
            else:
                out[first:last, :n_u] = goal
        if a.responsiveness != 1.0:  # each cell u_last + r (u - u_last)
            for j in range(cells):
                self.responded = self.responded + a.responsiveness * (out[j, :n_u] - self.responded)
                out[j, :n_u] = self.responded
        if a.noise is not None:
            out[:, :n_u] += a.noise[k]
        np.clip(out[:, :n_u], self._lower, self._upper, out=out[:, :n_u])
        if self.pushed:
            forces = a.pushes[k * cells:(k + 1) * cells]
            if self.fine.robot.input_mode == "torque":
                out[:, :n_u] += forces[:, self._active]
            out[:, n_u:] = forces[:, self._passive]
        return out


class DelayCompensated(Wrapped):
    """A controller that knows its measurements are ``delay`` old: each is predicted forward to its sample's
    time with the controller's model and the inputs it sent (the paper's one-step prediction, over the delay),
    and the prediction is what ``inner`` sees.

    Parameters
    ----------
    inner : Controller
        The controller (EL, NO, ...).
    model : DiscreteModel
        The controller's model at ``T_S``.
    delay : float
        The measurement delay [s]; a measurement from before the start is the start's (as the plant gives it).
    """

    def __init__(self, inner: Controller, model: DiscreteModel, delay: float) -> None:
        super().__init__(inner)
        self.model = model
        self.whole = int(delay // model.dt)  # whole samples of the delay
        rest = delay - self.whole * model.dt
        steps = grid_cells(rest, model.h)
        #: the part of the delay within a sample, integrated with the model's own step
        self.part = DiscreteModel(model.robot, steps * model.h, steps) if steps else None
        self.sent = np.zeros((len(inner.plan.u_samples), model.n_u))

    def predict(self, k: int, y: Array) -> Array:
        """The state at ``t_k`` from the measurement of ``t_k - delay`` and the inputs sent since.

        Parameters
        ----------
        k : int
            Sample.
        y : ndarray, shape (2n,)
            The measurement received at sample ``k`` (of the state ``delay`` earlier).

        Returns
        -------
        ndarray, shape (2n,)
        """
        first = k - self.whole - (1 if self.part is not None else 0)  # the sample the measurement falls in
        x = y
        if first >= 0 and self.part is not None:
            x = self.part.step(x, self.sent[first])
        for j in range(max(first + (1 if self.part is not None else 0), 0), k):
            x = self.model.step(x, self.sent[j])
        return x

    def step(self, k: int, y: Array) -> Array:
        u = np.asarray(self.inner.step(k, self.predict(k, y)), dtype=float)
        self.sent[k] = u
        return u
