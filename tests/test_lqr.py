"""The discrete LQR about the goal: its gain against the Riccati recursion, the equilibrium it holds, and the
balance of the double-pendulum benchmark's pendubot upright, where the paper's controllers let it fall."""

from __future__ import annotations

import numpy as np
import pytest

from underact_cli.core.discretization import DiscreteModel, equilibrium_input
from underact_cli.core.lqr import lqr_gain
from underact_cli.core.models import Link, PlanarArm

#: The benchmark's double pendulum (design C.1, model 1.0), friction off, as a pendubot.
PENDUBOT = PlanarArm((Link(0.2, 0.5234602302310271, 0.2, 0.010948790382272026, True),
                      Link(0.3, 0.6255677234174437, 0.25569305436052964, 0.009970894693799519, False)),
                     gravity=9.81)
UPRIGHT = np.array([np.pi / 2, 0.0])


def test_the_upright_pendubot_is_held_by_the_shoulders_share_of_gravity():
    model = DiscreteModel(PENDUBOT, 0.01, 5)
    u = equilibrium_input(model.robot, UPRIGHT)
    x = np.r_[UPRIGHT, 0.0, 0.0]
    np.testing.assert_allclose(model.step(x, u), x, atol=1e-14)  # it stays: an equilibrium of the map
    assert np.abs(model.step(x, u + 0.01) - x).max() > 1e-6  # and not for any input


def test_a_goal_where_gravity_turns_the_passive_joint_is_refused():
    with pytest.raises(ValueError, match="the goal is no equilibrium: gravity turns the passive joint"):
        equilibrium_input(PENDUBOT, np.array([np.pi / 2, 0.5]))


def test_the_gain_is_the_limit_of_the_riccati_recursion_and_stabilises():
    """scipy's DARE against the backward recursion P <- Q + A^T P A - A^T P B (R + B^T P B)^-1 B^T P A, run to
    its fixed point; the closed loop A - B K has every eigenvalue inside the unit circle (the upright arm's
    open loop has one outside)."""
    model = DiscreteModel(PENDUBOT, 0.01, 5)
    u = equilibrium_input(model.robot, UPRIGHT)
    step = model.rollout(np.r_[UPRIGHT, 0.0, 0.0], u[None, :])
    A, B = step.A, step.S
    Q, R = np.diag([100.0, 100.0, 1.0, 1.0]), np.eye(1)
    K = lqr_gain(A, B, Q, R)
    P = Q.copy()
    for _ in range(20000):
        P = Q + A.T @ P @ A - A.T @ P @ B @ np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    np.testing.assert_allclose(K, np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A), rtol=1e-8)
    assert np.abs(np.linalg.eigvals(A)).max() > 1.0 > np.abs(np.linalg.eigvals(A - B @ K)).max()


def balance_config(tmp_path, controllers: str, m: int = 5, hold: float = 1.0, error: tuple[float, float] = (0, 1)):
    """The benchmark's pendubot balancing upright: a motion from upright to upright of m periods T = 0.2 s, the
    hold, the passive joint's initial error [deg]."""
    from underact_cli.config.experiment import load_config

    links = "".join(f"\n  - {{joint: {j}, length: {k.length!r}, mass: {k.mass!r}, com: {k.com!r}, "
                    f"inertia: {k.inertia!r}}}" for j, k in zip(("active", "passive"), PENDUBOT.links))
    path = tmp_path / "balance.yaml"
    path.write_text(f"name: balance\nrobot:\n  kind: planar_arm\n  gravity: 9.81\n  input_limit: 6.0\n"
                    f"  links:{links}\nmotion: {{start: [90, 0], goal: [90, 0], hold: {hold}}}\n"
                    f"timing: {{T: 0.2, m: {m}, a: 2, m_S: 10, substeps: 5}}\n"
                    "controllers: {el: {mu: 1.0e-3}, no: {mu: 0.01}}\n"
                    f"simulation: {{controllers: [{controllers}]}}\n"
                    f"perturbations: {{initial_error: [{error[0]}, {error[1]}], plant: {{substeps: 5}}}}\n")
    return load_config(path)


def test_lqr_balances_the_upright_pendubot_where_the_papers_controllers_let_it_fall(tmp_path):
    from underact_cli.runtime.experiment import plan, run_experiment

    cfg = balance_config(tmp_path, "ff, lqr", m=10, hold=0.0, error=(0, 3))
    runs = run_experiment(cfg, plan(cfg)).runs
    assert runs["ff"].diverged
    assert not runs["lqr"].diverged and np.abs(np.degrees(runs["lqr"].final_error)).max() < 0.01


def test_lqr_on_a_horizontal_arm_is_one_line(tmp_path):
    """In the horizontal plane a passive joint at rest is not controllable to first order: no gain exists."""
    from .conftest import CONFIGS, run_cli

    proc = run_cli("simulate", str(CONFIGS / "paper_vi_b_2link.yaml"), "--controllers", "lqr", "-o",
                   str(tmp_path / "lqr.h5"))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    (line,) = proc.stderr.strip().splitlines()[-1:]
    assert "simulation.controllers: lqr: the linearisation at the goal is not stabilisable" in line


def test_lqr_takes_each_angle_within_half_a_turn_of_the_goal(tmp_path, rng):
    """The upright goal repeats every turn: a state whole turns away on either joint gets the same input (an
    arm knocked over the top is caught there, not unwound), and a deviation past half a turn is pushed the
    short way round."""
    from underact_cli import plan
    from underact_cli.runtime.experiment import make_controller

    config = balance_config(tmp_path, "lqr")
    lqr = make_controller("lqr", config, plan(config))
    for _ in range(5):
        y = lqr.x_goal + rng.normal(0.0, 0.3, 4)
        for turns in ([1, 0], [0, -1], [2, 3]):
            np.testing.assert_allclose(lqr.step(0, y + np.r_[2 * np.pi * np.array(turns), 0, 0]), lqr.step(0, y),
                                       rtol=1e-12, atol=1e-12)
    past = lqr.x_goal + np.r_[0.0, np.pi + 0.1, 0, 0]  # the elbow just past half a turn: the short way is -(pi - 0.1)
    np.testing.assert_allclose(lqr.step(0, past), lqr.step(0, lqr.x_goal + np.r_[0.0, 0.1 - np.pi, 0, 0]), rtol=1e-12)


def test_a_catch_hands_over_to_lqr_at_the_first_sample_within_its_box(tmp_path):
    """NO tracking the balance from 2 deg off, LQR allowed to take over from the motion's start where the state is
    within 1 deg and 60 deg/s of upright: it does at the first measured state inside that box (found here from the
    run's own measurements), NO's inputs before it are those of the run without a catch to the bit, and from it on
    every input is LQR's law."""
    from underact_cli.runtime.experiment import make_controller, plan, run_experiment

    cfg = balance_config(tmp_path, "no+lqr", error=(0, 2))
    caught = cfg.model_copy(update={"controllers": cfg.controllers.model_copy(update={
        "lqr": cfg.controllers.lqr.model_copy(update={"catch_angle": 1.0, "catch_lead": 1.0})})})
    motion_plan = plan(cfg)
    plain, early = (run_experiment(c, motion_plan).runs["no+lqr"] for c in (cfg, caught))
    lqr = make_controller("lqr", cfg, motion_plan)
    deviation = np.abs(early.y[:-1] - lqr.x_goal)
    inside = np.all(deviation[:, :2] <= np.radians(1.0), axis=1) & np.all(deviation[:, 2:] <= np.radians(60.0), axis=1)
    k = int(np.argmax(inside))
    assert 0 < k < motion_plan.motion_samples and early.statistics["holding"][k] == 1.0 > early.statistics[
        "holding"][k - 1]
    np.testing.assert_array_equal(early.u[:k], plain.u[:k])
    assert not np.array_equal(early.u[k:motion_plan.motion_samples], plain.u[k:motion_plan.motion_samples])
    np.testing.assert_allclose(early.u[k:], [lqr.step(0, y) for y in early.y[k:-1]], rtol=1e-12, atol=1e-12)
    assert not early.diverged and np.abs(np.degrees(early.final_error)).max() < 0.01
