"""A config's controller behind the double-pendulum benchmark's controller interface.

The benchmark (dfki-ric-underactuated-lab/double_pendulum) runs an entry as an object with ``init()``,
``reset()`` and ``get_control_output(x, t)``: its simulator calls the last every plant step ``dt`` (2 ms) from
``t = 0`` to the end of the run with the measured state ``x = [q1, q2, dq1, dq2]`` (rad, rad/s; ``q = 0``
hanging down, counter-clockwise positive) and applies the two joints' torques it returns over the step.
:func:`benchmark_controller` builds such an object from a config: the plan is made once, when it is built (or
taken from a result file), and each ``init()`` or ``reset()`` starts a fresh run of the controller. The
controller's samples fall every ``T_S``; between them the object holds the last input, as the controller's own
zero-order hold does.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..config.controllers import check_name
from ..config.experiment import ExperimentConfig, load_config
from ..core.controllers import Controller
from ..core.motion_plan import MotionPlan
from ..errors import ConfigError
from .experiment import check_same_motion, make_controller, plan

Array = NDArray[np.float64]

#: Our q1 is measured from the horizontal, the benchmark's from hanging down: ``q1_theirs = q1_ours + pi / 2``.
Q1_OFFSET = np.pi / 2
#: Slack on the time at which a controller sample is due, relative to ``T_S`` (the caller's ``t`` is a sum of
#: steps ``dt``, rounded).
_DUE = 1e-6


class BenchmarkController:
    """One controller of a config, called as the benchmark calls its entries (module docstring).

    Parameters
    ----------
    config : ExperimentConfig
        A two-link arm under gravity with torque input.
    motion_plan : MotionPlan
        Its plan.
    controller : str
        The controller's name (``no+lqr``, ``el+lqr``, ``no``, ...).
    """

    def __init__(self, config: ExperimentConfig, motion_plan: MotionPlan, controller: str) -> None:
        self.config, self.motion_plan, self.name = config, motion_plan, controller
        self.T_S = motion_plan.timing.T_S
        self._active = config.build_robot().active
        self._controller: Controller | None = None
        self.init()

    def init(self) -> None:
        """Start a fresh run: a new controller, its warm-up, no sample taken yet."""
        self._controller = make_controller(self.name, self.config, self.motion_plan)
        self._controller.warm_up()
        self._next = 0
        self._torque = np.zeros(2)

    def reset(self) -> None:
        """As :meth:`init` (the benchmark resets an entry between runs)."""
        self.init()

    def get_control_output(self, x: Array, t: float | None = None) -> Array:
        """The torques at time ``t`` from the measured state ``x``.

        Parameters
        ----------
        x : array_like, shape (4,)
            ``[q1, q2, dq1, dq2]`` [rad, rad/s], the benchmark's angles.
        t : float
            Time since the start [s]; a controller sample is taken at each ``k T_S`` reached (beyond the run's
            end the last input is held).

        Returns
        -------
        ndarray, shape (2,)
            Both joints' torques [N m] (zero on the passive joint).

        Raises
        ------
        ValueError
            For a state of another shape or not finite, or a time that is not a finite number >= 0.
        """
        x = np.asarray(x, dtype=float)
        if x.shape != (4,):
            raise ValueError(f"x: the state [q1, q2, dq1, dq2] has shape (4,), got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError(f"x: not finite: {x}")
        if t is None or not np.isfinite(t) or t < 0:
            raise ValueError(f"t: the time since the start, a finite number >= 0, got {t}")
        ours = x.copy()
        ours[0] -= Q1_OFFSET
        assert self._controller is not None
        N = self.motion_plan.timing.n_samples
        while self._next < N and self._next * self.T_S <= t + _DUE * self.T_S:
            u = np.asarray(self._controller.step(self._next, ours), dtype=float)
            self._torque = np.zeros(2)
            self._torque[self._active] = self.motion_plan.limits.saturate(u)
            self._next += 1
        return self._torque.copy()


    def get_init_trajectory(self) -> tuple[Array, Array, Array]:
        """The planned motion in the benchmark's convention, for its animation: times (N + 1,) [s], states
        (N + 1, 4) and both joints' torques (N + 1, 2) [N m] at the controller's samples."""
        x = self.motion_plan.x_hat.copy()
        x[:, 0] += Q1_OFFSET
        tau = np.zeros((len(x), 2))
        tau[:, self._active] = self.motion_plan.torque_hat
        return self.motion_plan.t.copy(), x, tau

    def get_forecast(self) -> tuple[list[float], list[float], list[float]]:
        """No forecast (the benchmark's animation draws none): three empty lists, as its default."""
        return [], [], []


def benchmark_controller(config_path: str | Path, controller: str = "no+lqr", overrides: tuple[str, ...] = (),
                         plan_file: str | Path | None = None) -> BenchmarkController:
    """A config's controller as an entry of the double-pendulum benchmark (:class:`BenchmarkController`).

    Parameters
    ----------
    config_path : str or Path
        The experiment config (YAML).
    controller : str
        The controller to run, as in ``simulation.controllers`` (``no+lqr``: NO tracking the plan, LQR holding
        the goal).
    overrides : tuple of str
        ``KEY=VALUE`` config overrides, as ``--set`` takes them.
    plan_file : str or Path, optional
        A plan or simulation file of this config's motion whose feedforward is reused (no planning).

    Returns
    -------
    BenchmarkController

    Raises
    ------
    ConfigError
        For a config that is not a two-link arm under gravity with torque input, or a controller it does not run.
    """
    from ..storage import read_result

    config = load_config(config_path, list(overrides))
    if not config.is_benchmark_arm:
        raise ConfigError(f"{config_path}: the benchmark's controllers drive a two-link arm under gravity with "
                          "torque input (robot.kind, robot.input, robot.gravity)")
    try:
        name = check_name(controller)
    except ValueError as exc:
        raise ConfigError(f"controller: {exc}") from None
    if plan_file is None:
        motion_plan = plan(config)
    else:
        stored = read_result(Path(plan_file))
        check_same_motion(config, stored.config, str(plan_file))
        motion_plan = plan(config, stored.feedforward)
    return BenchmarkController(config, motion_plan, name)
