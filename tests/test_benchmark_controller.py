"""The benchmark's controller interface: built from a config, called as the double-pendulum benchmark's simulator
calls its entries (every 2 ms, its angles), holding the input between the controller's samples, refusing what it
cannot serve. The whole swing-up through it equals `underact simulate` (tests/test_benchmark.py)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import underact_cli as ua
from underact_cli.core.discretization import DiscreteModel

from .conftest import CONFIGS

PENDUBOT = CONFIGS / "benchmarks" / "pendubot_swingup.yaml"
#: A short motion from hanging to hanging (its plan is instant), the controllers at 10 ms, 1 s in all.
SHORT = ("motion.goal=[-90, 0]", "timing.m=4", "motion.hold=0.8", "timing.m_S=5", "timing.substeps=5")
DT = 0.002


@functools.cache
def short(controller: str = "no+lqr") -> ua.BenchmarkController:
    return ua.benchmark_controller(PENDUBOT, controller, SHORT)


def test_it_holds_the_input_between_samples_and_steps_at_each():
    ctrl = short("el+lqr")
    ctrl.init()
    rng = np.random.default_rng(0)
    x_theirs = np.array([0.05, -0.1, 0.2, 0.0])  # near hanging, their q1 = 0 down
    outputs = [ctrl.get_control_output(x_theirs + 0.01 * rng.normal(size=4), i * DT) for i in range(20)]
    assert all(u.shape == (2,) and u[1] == 0.0 for u in outputs)  # the elbow is passive
    for first in range(0, 20, 5):  # a sample every T_S = 5 dt, held in between
        assert all(np.array_equal(outputs[first], outputs[i]) for i in range(first, first + 5))
    assert not np.array_equal(outputs[0], outputs[5])
    # init() starts afresh: the same calls give the same inputs
    ctrl.reset()
    again = [ctrl.get_control_output(x_theirs + 0.01 * np.random.default_rng(0).normal(size=4), 0.0)]
    assert np.array_equal(again[0], outputs[0])


def test_the_state_is_taken_in_the_benchmarks_angles():
    """Hanging at rest is q = 0 theirs (q1 = -90 deg ours): there the plan's own input comes out, and a state off
    by our angle convention does not give it."""
    ctrl = short("el")
    ctrl.init()
    planned = ctrl.motion_plan.u_samples[0]
    u = ctrl.get_control_output(np.zeros(4), 0.0)
    np.testing.assert_allclose(u[0], planned[0], atol=1e-12)
    ctrl.init()
    off = ctrl.get_control_output(np.array([-np.pi / 2, 0.0, 0.0, 0.0]), 0.0)
    assert abs(off[0] - planned[0]) > 1e-3


@pytest.mark.parametrize("x, says", [(np.zeros(3), "x: the state"), (np.array([0.0, np.nan, 0.0, 0.0]), "x: not "),
                                     (np.zeros((2, 2)), "x: the state")])
def test_a_bad_state_is_a_value_error_naming_it(x, says):
    ctrl = short()
    ctrl.init()
    with pytest.raises(ValueError, match=says):
        ctrl.get_control_output(x, 0.0)
    with pytest.raises(ValueError, match="t: "):
        ctrl.get_control_output(np.zeros(4), float("nan"))


def test_a_config_it_cannot_serve_is_refused_when_built():
    with pytest.raises(ua.ConfigError, match="two-link arm under gravity"):
        ua.benchmark_controller(CONFIGS / "paper_vi_b_2link.yaml")
    with pytest.raises(ua.ConfigError, match="controller: Input should be 'ff'.*did you mean 'nmpc'"):
        ua.benchmark_controller(PENDUBOT, "mpc", SHORT)


def benchmark_loop(ctrl: ua.BenchmarkController, duration: float = 10.0, dt: float = DT) -> tuple:
    """The benchmark simulator's loop, written here: from rest hanging down, each step the controller's torques
    from the state, then one RK4 step of dt with them held, to ``duration``; the states and torques in the
    benchmark's angles."""
    robot = ctrl.config.build_robot()
    plant = DiscreteModel(robot, dt, 1)
    n = int(round(duration / dt))
    x = np.zeros((n + 1, 4))
    tau = np.zeros((n + 1, 2))
    ctrl.init()
    for i in range(n):
        tau[i] = ctrl.get_control_output(x[i], i * dt)
        ours = x[i].copy()
        ours[0] -= np.pi / 2
        nxt = plant.step(ours, tau[i][robot.active])
        nxt[0] += np.pi / 2
        x[i + 1] = nxt
    tau[-1] = tau[-2]
    return np.arange(n + 1) * dt, x, tau


def test_its_reference_is_the_plan_in_the_benchmarks_angles():
    ctrl = short()
    t, x, tau = ctrl.get_init_trajectory()
    np.testing.assert_allclose(x[0], np.zeros(4), atol=1e-12)  # hanging at rest, q = 0 theirs
    np.testing.assert_array_equal(t, ctrl.motion_plan.t)
    assert tau.shape == (len(t), 2) and not tau[:, 1].any()
    assert ctrl.get_forecast() == ([], [], [])
