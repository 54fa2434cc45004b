"""Actuator limits: the plan respects them as constraints at a KKT point, EL saturates and counts, NO
optimises within them, and VI-B under an input limit converges once the model knows the limit."""

from __future__ import annotations

import functools

import h5py
import numpy as np
import pytest

import underact_cli as ua
from underact_cli.core.discretization import DiscreteModel, implied_torque_sensitivities, implied_torques
from underact_cli.core.limits import InputLimits
from underact_cli.core.planning import KKT_TOLERANCE, LimitedProblem, MotionProblem, PlanningSettings, stationarity
from underact_cli.runtime.experiment import run_experiment
from underact_cli.storage import read_result

from .conftest import CONFIGS, invoke

VI_B = CONFIGS / "paper_vi_b_2link.yaml"


@functools.cache
def vi_b(*overrides: str):
    config = ua.load_config(VI_B, list(overrides))
    return config, ua.plan(config)


def test_limits_saturate_per_joint_and_measure_the_excess():
    limits = InputLimits(np.array([1.0, 2.0]))
    u = np.array([[1.5, -3.0], [0.5, 1.0]])
    assert np.array_equal(limits.saturate(u), [[1.0, -2.0], [0.5, 1.0]])
    assert limits.excess(u) == pytest.approx(0.5)
    assert limits.excess(limits.saturate(u)) == 0.0
    assert InputLimits().saturate(u) is not u and np.array_equal(InputLimits().saturate(u), u)
    with pytest.raises(ValueError):
        InputLimits(np.array([1.0, 0.0]))


def kkt_residual(config, x0, u) -> tuple[float, float]:
    """How far ``u`` is from a KKT point of ``min ||u||^2`` s.t. the terminal constraint and the config's limits,
    measured here: ``||u + G^T lambda|| / ||u||`` in least squares, ``G`` the rows of ``S`` and the signed
    gradients of the bounds ``u`` is at (its torques recomputed by the Python model along its trajectory), and the
    least multiplier of those bounds (>= 0 where they push inward)."""
    robot, timing, limits = config.build_robot(), config.build_timing(), config.build_limits()
    model = DiscreteModel(robot, timing.T_S, timing.substeps)
    _, _, S = model.rollout(x0, u, timing.samples_per_T)
    rows = [S]
    if limits.input is not None:
        flat, bound = u.ravel(), np.tile(limits.input, len(u))
        at = np.flatnonzero(np.abs(flat) >= bound * (1 - 1e-9))
        rows.append(np.sign(flat[at])[:, None] * np.eye(flat.size)[at])
    if limits.torque is not None:
        samples = timing.hold(u)
        tau = implied_torques(robot, model.trajectory(x0, samples), samples).ravel()
        _, dtau = implied_torque_sensitivities(robot, model, x0, u, timing.samples_per_T)
        at = np.flatnonzero(np.abs(tau) >= np.tile(limits.torque, tau.size // robot.n_u) * (1 - 1e-7))
        rows.append(np.sign(tau[at])[:, None] * dtau.reshape(-1, u.size)[at])
    G = np.vstack(rows)
    multipliers, *_ = np.linalg.lstsq(G.T, -u.ravel(), rcond=None)  # u + S^T lambda + sum nu_i s_i grad_i = 0
    pushes = multipliers[S.shape[0]:]
    return (float(np.linalg.norm(u.ravel() + G.T @ multipliers) / np.linalg.norm(u)),
            float(pushes.min()) if pushes.size else np.inf)


@pytest.mark.slow
@pytest.mark.reference
def test_a_binding_limit_gives_a_kkt_point_of_the_limited_problem():
    """VI-B's least-norm plan peaks at 6.70 rad/s^2; within 6.6 the plan is at the bound and satisfies the KKT
    conditions of min ||u||^2 s.t. f(u) = goal, |u| <= 6.6, with multipliers of the right sign (checked here
    from S alone, not by the planner's measure)."""
    _, free = vi_b()
    config, plan = vi_b("robot.input_limit=6.6")
    u = plan.u_hat.ravel()
    assert free.feedforward.solutions[0].peak_input > 6.6
    assert np.max(np.abs(u)) <= 6.6 and np.max(np.abs(u)) == pytest.approx(6.6, rel=1e-12)
    assert plan.feedforward.residual < 1e-10
    assert np.linalg.norm(u) >= np.linalg.norm(free.u_hat) * (1 - 1e-12)
    residual, least_multiplier = kkt_residual(config, plan.feedforward.x_start, plan.u_hat)
    assert residual <= 1e-8 and least_multiplier >= -1e-8  # the bounds push inward
    assert plan.feedforward.stationarity <= 1e-8


def test_a_limit_below_what_the_motion_needs_fails_naming_the_limit_and_the_motion(tmp_path):
    result = invoke("plan", str(VI_B), "-o", str(tmp_path / "p.h5"), "--set", "robot.input_limit=3")
    assert result.returncode == 3 and "Traceback" not in result.stderr
    message = result.stderr.strip()
    assert "\n" not in message and "no plan within the actuator limits" in message
    assert message.index("timing.m") < message.index("robot.input_limit (now 3.0)")
    assert not (tmp_path / "p.h5").exists()


@pytest.mark.slow
def test_no_and_el_stay_within_the_limit_and_vi_b_converges_once_the_model_knows_it():
    """With the plant saturating at 12 rad/s^2 but NO optimising as if the input were free, VI-B's NO fails;
    declared as robot.input_limit, NO optimises within it and converges. EL clips and counts the samples."""
    config, plan = vi_b("robot.input_limit=12")
    runs = run_experiment(config, plan, ["el", "no"]).runs
    for run in runs.values():
        assert np.max(np.abs(run.u)) <= 12.0
    no = runs["no"]
    assert not no.diverged and np.max(np.abs(np.degrees(no.final_error))) < 3.0
    assert no.clipped == 0  # NO's inputs are within the limit by construction
    unaware_config, unaware_plan = vi_b("perturbations.input_limit=12")
    unaware = run_experiment(unaware_config, unaware_plan, ["no"]).runs["no"]
    # fails either way: which way (diverging, or ending some 100 deg off) turns on rounding in u_hat
    assert unaware.diverged or np.max(np.abs(np.degrees(unaware.final_error))) > 30.0

    el_config, el_plan = vi_b("robot.input_limit=7")
    el = run_experiment(el_config, el_plan, ["el"]).runs["el"]
    at_limit = int(np.sum(np.any(np.abs(el.u) == 7.0, axis=1)))
    assert el.clipped > 0 and el.clipped == at_limit


def test_the_bounded_lm_keeps_every_iterate_within_the_bounds_and_equals_the_free_one_when_they_are_loose():
    config, plan = vi_b()
    robot, timing = config.build_robot(), config.build_timing()
    model = DiscreteModel(robot, timing.T_S, timing.substeps)
    m_S = timing.m_S
    x0 = plan.x_hat[0] + np.array([0.05, -0.05, 0.0, 0.0])
    r0, target = plan.u_samples[:m_S], plan.x_hat[m_S]
    free = model.lm_solve(x0, r0, target, 0.01, 30)
    loose = model.lm_solve(x0, r0, target, 0.01, 30, limits=InputLimits(np.array([1e6])))
    assert np.array_equal(free.r, loose.r)
    bound = 0.9 * float(np.max(np.abs(free.r)))
    tight = model.lm_solve(x0, r0, target, 0.01, 30, limits=InputLimits(np.array([bound])))
    assert np.max(np.abs(tight.r)) <= bound
    assert tight.residual_after < tight.residual_before
    assert tight.residual_after > free.residual_after  # the bound costs accuracy


@pytest.mark.slow
def test_limit_keys_are_validated_and_stored(tmp_path):
    bad = invoke("plan", str(VI_B), "-o", str(tmp_path / "p.h5"), "--set", "robot.input_limit=[1, 2]")
    assert bad.returncode != 0 and "robot.input_limit: has 2 values, the robot has 1 active joint" in bad.stderr
    out = tmp_path / "s.h5"
    assert invoke("simulate", str(VI_B), "-o", str(out), "--set", "robot.input_limit=12",
                   "--controllers", "el").returncode == 0
    with h5py.File(out) as f:
        assert np.array_equal(np.atleast_1d(f["plan"].attrs["input_limit"]), [12.0])
        assert np.array_equal(np.atleast_1d(f["plant"].attrs["input_limit"]), [12.0])
        clipped = int(f["runs/el"].attrs["clipped"])
    assert read_result(out).runs["el"].clipped == clipped
    stored = read_result(out).feedforward
    assert np.array_equal(stored.limits.input, [12.0])


@pytest.mark.slow
def test_plan_prints_the_limit_and_lists_the_unlimited_solutions_apart_from_u_hat(tmp_path):
    result = invoke("plan", str(VI_B), "-o", str(tmp_path / "p.h5"), "--set", "robot.input_limit=6.6")
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "|u| <= 6.6 rad/s^2 (robot.input_limit)" in out
    assert "local solutions without the limits" in out
    solutions = out.split("local solutions", 1)[1]
    assert "u_hat" not in solutions  # the limited u_hat is none of them
    assert "6.704" in solutions  # the least-norm solution's peak, above the limit


@pytest.mark.parametrize("name", ["paper_vi_b_2link.yaml", "cart_pole_transfer.yaml"])
def test_implied_torque_sensitivities_match_finite_differences_of_the_torques(name):
    """Against the Python model's torques (robot.accelerations, robot.implied_torque) along the sampled
    trajectory, and their central differences by the input values."""
    config = ua.load_config(CONFIGS / name)
    robot, timing = config.build_robot(), config.build_timing()
    assert robot.input_mode == "acceleration"
    model = DiscreteModel(robot, timing.T_S, timing.substeps)
    x0 = np.concatenate([config.q_start, np.zeros(robot.n)])
    u = np.random.default_rng(3).standard_normal((timing.m, robot.n_u))

    def torques(v):
        samples = timing.hold(v.reshape(u.shape))
        return implied_torques(robot, model.trajectory(x0, samples), samples)

    tau, dtau = implied_torque_sensitivities(robot, model, x0, u, timing.samples_per_T)
    np.testing.assert_allclose(tau, torques(u), rtol=0, atol=1e-12)
    h = 1e-6
    fd = np.stack([(torques(u.ravel() + h * e) - torques(u.ravel() - h * e)) / (2 * h) for e in np.eye(u.size)],
                  axis=-1)
    np.testing.assert_allclose(dtau, fd, rtol=0, atol=1e-7 * np.max(np.abs(fd)))


def test_a_torque_limit_needs_acceleration_input():
    with pytest.raises(ua.ConfigError) as exc:
        ua.load_config(CONFIGS / "paper_vi_a_3link.yaml", ["robot.torque_limit=1"])
    assert "robot.torque_limit: only with input: acceleration" in str(exc.value)


@pytest.mark.slow
@pytest.mark.reference
def test_a_binding_torque_limit_holds_at_every_sample_at_a_kkt_point():
    """VI-B's least-norm plan implies a peak torque of 2.505 N m; within 2.0 N m the plan's torques, recomputed
    from the Python model along its trajectory, stay within the bound and touch it, and the plan is a KKT point
    of the limited problem with multipliers of the right sign."""
    _, free = vi_b()
    config, plan = vi_b("robot.torque_limit=2")
    robot, timing = config.build_robot(), config.build_timing()
    model = DiscreteModel(robot, timing.T_S, timing.substeps)
    x0, u = plan.feedforward.x_start, plan.u_hat
    samples = timing.hold(u)
    tau = implied_torques(robot, model.trajectory(x0, samples), samples)
    assert free.feedforward.solutions[0].peak_torque > 2.5
    assert np.max(np.abs(tau)) <= 2.0 * (1 + 1e-9) and np.max(np.abs(tau)) == pytest.approx(2.0, rel=1e-9)
    assert plan.feedforward.residual < 1e-10 and np.linalg.norm(u) > np.linalg.norm(free.u_hat)
    residual, least_multiplier = kkt_residual(config, x0, u)
    assert residual <= 1e-8 and least_multiplier >= -1e-8  # the bounds push inward
    assert plan.feedforward.stationarity <= 1e-8
    np.testing.assert_array_equal(plan.feedforward.limits.torque, [2.0])


@pytest.mark.slow
def test_a_torque_limit_too_low_fails_naming_it_and_is_stored_when_it_holds(tmp_path):
    low = invoke("plan", str(VI_B), "-o", str(tmp_path / "low.h5"), "--set", "robot.torque_limit=0.5")
    assert low.returncode == 3 and "Traceback" not in low.stderr and "\n" not in low.stderr.strip()
    assert "needs peak |torque| 2.505" in low.stderr and "robot.torque_limit (now 0.5)" in low.stderr
    assert not (tmp_path / "low.h5").exists()
    out = tmp_path / "p.h5"  # above the least-norm plan's peak: that plan is kept
    ok = invoke("plan", str(VI_B), "-o", str(out), "--set", "robot.torque_limit=3")
    assert ok.returncode == 0, ok.stderr
    assert "|torque| <= 3 N m at every sample (robot.torque_limit)" in ok.stdout
    stored = read_result(out).feedforward
    np.testing.assert_array_equal(stored.limits.torque, [3.0])
    assert stored.strategy == "local solution 1, within the limits"


@pytest.mark.slow
@pytest.mark.reference
@pytest.mark.parametrize("limit", ["robot.torque_limit=2", "robot.input_limit=6.6"])
def test_the_limited_problem_ends_at_a_kkt_point_from_starts_a_rounding_apart(limit):
    """Where SLSQP stops turns on the last bits of its start (and of the processor's arithmetic); the Newton
    iterations on its active set take every end to a KKT point all the same: from the least-norm solution without
    the limits perturbed by 1e-12 (relative), ten times, each end keeps the limits at the terminal tolerance,
    at a KKT point measured here, with the planner's stationarity below its KKT tolerance, at one norm."""
    _, free = vi_b()
    config, _ = vi_b(limit)
    robot, timing, limits = config.build_robot(), config.build_timing(), config.build_limits()
    start = free.feedforward
    problem = LimitedProblem(MotionProblem(robot, timing, start.x_start, start.x_goal), limits, PlanningSettings())
    u0 = start.solutions[0].u
    rng = np.random.default_rng(7)
    norms = []
    for _ in range(10):
        end = problem.solve(u0 * (1 + 1e-12 * rng.standard_normal(u0.shape)))
        assert end is not None and problem.keeps(end.u) and end.residual < 1e-10
        residual, least_multiplier = kkt_residual(config, start.x_start, end.u)
        assert residual <= 1e-8 and least_multiplier >= -1e-8
        assert stationarity(np.vstack([end.S, problem.active_rows(end.u)]), end.u) <= KKT_TOLERANCE
        norms.append(np.linalg.norm(end.u))
    assert np.ptp(norms) <= 1e-10 * norms[0]
