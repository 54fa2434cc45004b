"""The hold after the motion (motion.hold): the goal-to-goal plan EL and NO keep tracking, a holder taking a run
over (no+lqr), the run's arrays over motion and hold, and its bad inputs."""

from __future__ import annotations

import numpy as np
import pytest

import underact_cli as ua
from underact_cli.config.controllers import CONTROLLERS
from underact_cli.core.lqr import LQR
from underact_cli.core.motion_plan import MotionPlan
from underact_cli.core.simulation import simulate
from underact_cli.runtime.experiment import build_plant, controller_model, initial_state, make_controller

from .conftest import CONFIGS, paper_plan
from .test_lqr import balance_config

VI_B = CONFIGS / "paper_vi_b_2link.yaml"


def test_a_hold_goes_on_at_the_goal_with_the_input_that_holds_it():
    """VI-B with 3 periods held: the motion's part of the plan is the plan without a hold, bit for bit; after it
    x_hat is the goal and u_hat the input that holds it (0 under acceleration input), with one gain per
    sub-interval of the hold too."""
    config, plain = paper_plan("paper_vi_b_2link.yaml")
    timing = config.build_timing()
    held = MotionPlan.from_feedforward(config.build_robot(), timing, plain.feedforward, plain.mu_EL, plain.G, 3)
    N, k = plain.timing.n_samples, held.motion_samples
    assert k == N and held.timing.n_samples == N + 3 * timing.samples_per_T
    assert len(held.gains) == held.timing.n_sub_intervals == timing.n_sub_intervals + 3 * timing.a
    assert np.array_equal(held.x_hat[:N + 1], plain.x_hat) and np.array_equal(held.u_samples[:N], plain.u_samples)
    assert np.array_equal(held.x_hat[N + 1:], np.tile(plain.feedforward.x_goal, (len(held.x_hat) - N - 1, 1)))
    assert np.array_equal(held.u_samples[N:], np.zeros((len(held.u_samples) - N, 1)))
    for a, b in zip(held.gains, plain.gains):
        assert np.array_equal(a.R, b.R)
    np.testing.assert_allclose(held.t[-1], (timing.m + 3) * timing.T, rtol=1e-12)


@pytest.mark.parametrize("name", ["ff", "el", "el_initial", "no"])
def test_the_compiled_loop_and_the_python_loop_agree_over_a_hold(name):
    """VI-B's perturbed plant with a hold of 2 periods: both loops give the same run to the last bit."""
    config = ua.load_config(VI_B, ["motion.hold=0.768"])
    motion = ua.plan(config, paper_plan("paper_vi_b_2link.yaml")[1].feedforward)
    plant, x0 = build_plant(config), initial_state(config, motion)
    runs = [simulate(motion, make_controller(name, config, motion), plant, x0, np.pi, compiled=c)
            for c in (True, False)]
    assert np.array_equal(runs[0].x, runs[1].x, equal_nan=True) and np.array_equal(runs[0].u, runs[1].u,
                                                                                    equal_nan=True)
    assert runs[0].x.shape[0] == motion.timing.n_samples + 1


def test_el_and_no_hold_the_upright_pendubot_where_ff_lets_it_fall(tmp_path):
    """From a 1 deg error of the passive joint, a 1 s motion from upright to upright and 1 s held: FF's
    equilibrium input lets the arm fall, EL and NO go on correcting about the goal to the end."""
    runs = ua.run_experiment(balance_config(tmp_path, "ff, el, no")).runs
    assert runs["ff"].diverged
    for name in ("el", "no"):
        assert not runs[name].diverged and np.abs(np.degrees(runs[name].final_error)).max() < 1.0, name


def test_a_holder_takes_the_run_over_at_the_motions_end(tmp_path):
    """The upright pendubot from a 1 deg error: no+lqr gives NO's inputs over the motion, bit for bit, and from
    the motion's end LQR's law u_g - K (y - x_g) of the measurements; it ends upright."""
    config = balance_config(tmp_path, "no, no+lqr")
    result = ua.run_experiment(config)
    no, held = result.runs["no"], result.runs["no+lqr"]
    k = result.plan.motion_samples
    assert np.array_equal(no.u[:k], held.u[:k]) and np.array_equal(no.x[:k + 1], held.x[:k + 1])
    lqr = CONTROLLERS["lqr"].build(result.plan, controller_model(config), config.controllers.lqr)
    assert isinstance(lqr, LQR)
    law = np.array([result.plan.limits.saturate(lqr.u_goal - lqr.K @ (y - lqr.x_goal)) for y in held.y[k:-1]])
    np.testing.assert_array_equal(held.u[k:], law)
    switch_error = np.abs(held.x[k, :2] - result.plan.x_hat[k, :2]).max()
    assert not held.diverged and np.abs(held.final_error).max() < 0.5 * switch_error
    compute = held.statistics["compute_time"]
    assert np.isnan(compute[k:]).all() and np.isfinite(compute[:k]).all()


@pytest.mark.parametrize("overrides, says", [
    (["motion.hold=0.5"], "motion.hold: 0.5 s is not a whole number of periods timing.T = 0.384 s"),
    (["simulation.controllers=[no+lqr]"], "simulation.controllers: no+lqr: lqr holds the goal after the motion, "
                                          "and motion.hold is 0 s"),
    (["simulation.controllers=[no+nmpc]", "motion.hold=0.384"], "'nmpc' cannot hold the goal after another "
                                                                "controller"),
    (["motion.hold=-1"], "motion.hold: Input should be greater than or equal to 0"),
])
def test_a_bad_hold_is_one_line_naming_the_key(overrides, says):
    with pytest.raises(ua.ConfigError) as exc:
        ua.load_config(VI_B, overrides)
    assert says in str(exc.value) and "\n" not in str(exc.value)


def test_a_hold_at_a_goal_that_is_no_equilibrium_is_one_line(tmp_path):
    """The pendubot's passive link held horizontal under gravity: no input holds it."""
    balance_config(tmp_path, "el")
    config = ua.load_config(tmp_path / "balance.yaml", ["motion.goal=[90, 90]", "motion.start=[90, 90]"])
    with pytest.raises(ua.ConfigError, match="motion.hold: the goal is no equilibrium: gravity turns the passive"):
        ua.plan(config)
