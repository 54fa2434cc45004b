"""Feedforward planning and extended-linearisation gains on the shipped paper configs."""

from __future__ import annotations

import json
import time
from dataclasses import replace

import numpy as np
import pytest

import underact_cli as ua
from underact_cli.core.discretization import DiscreteModel
from underact_cli.core.errors import PlanningError
from underact_cli.core.gains import linearization_gain
from underact_cli.core.planning import PlanningProgress, PlanningSettings, plan_feedforward
from underact_cli.core.pseudoinverse import regularized_solve
from underact_cli.core.timing import Timing
from underact_cli.runtime.workers import pool_map, worker_pool

from .conftest import CONFIGS, ROOT, paper_plan

PAPER_CONFIGS = ["paper_vi_b_2link.yaml", "paper_vi_a_3link.yaml"]


@pytest.fixture(scope="module", params=[PAPER_CONFIGS[0], pytest.param(PAPER_CONFIGS[1], marks=pytest.mark.slow)])
def planned(request):
    return paper_plan(request.param)


def test_plan_reaches_goal_rest_to_rest(planned):
    config, plan = planned
    n = config.robot.n
    timing = config.build_timing()
    assert plan.feedforward.residual < 1e-8
    # minimum norm: u_hat lies in the row space of S (a KKT point), for every converged attempt
    assert plan.feedforward.stationarity <= 1e-8
    assert all(a.stationarity <= 1e-8 for a in plan.feedforward.attempts if a.converged)
    # re-simulate independently of the planner's own bookkeeping
    model = DiscreteModel(config.build_robot(), timing.T_S, timing.substeps)
    X = model.trajectory(plan.x_hat[0], timing.hold(plan.u_hat))
    np.testing.assert_allclose(X[0], np.concatenate([config.q_start, np.zeros(n)]), atol=0)
    assert np.linalg.norm(X[-1] - np.concatenate([config.q_goal, np.zeros(n)])) < 1e-8
    assert np.max(np.abs(X[-1, n:])) < 1e-8  # at rest at the end
    np.testing.assert_allclose(plan.x_hat, X, rtol=0, atol=1e-12)
    assert plan.u_hat.shape == (timing.m, 1)
    assert plan.x_hat.shape == (timing.n_samples + 1, 2 * n)
    assert len(plan.gains) == timing.n_sub_intervals


def test_gains_solve_the_regularised_problem(planned):
    """R_j minimises ||A + S R||^2 + mu^2 ||R||^2 (eq. 10): its normal equation holds."""
    config, plan = planned
    mu = config.controllers.el.mu
    for gain in plan.gains[::5]:
        normal = gain.S.T @ (gain.A + gain.S @ gain.R) + mu**2 * gain.R
        scale = np.linalg.norm(gain.S) * (np.linalg.norm(gain.A) + np.linalg.norm(gain.S) * np.linalg.norm(gain.R))
        assert np.linalg.norm(normal) < 1e-10 * scale


def test_gains_match_the_svd_form_of_the_tikhonov_solution(planned):
    """R = V diag(s / (s^2 + mu^2)) U^T (G - A), an independent formula for eq. (9)-(10)."""
    config, plan = planned
    mu = config.controllers.el.mu
    for gain in plan.gains[::7]:
        U, s, Vt = np.linalg.svd(gain.S, full_matrices=False)
        R = Vt.T @ np.diag(s / (s**2 + mu**2)) @ U.T @ (-gain.A)
        np.testing.assert_allclose(gain.R, R, rtol=1e-6, atol=1e-9 * np.abs(R).max())


def test_gains_are_about_the_ideal_motion(planned):
    config, plan = planned
    timing = config.build_timing()
    model = DiscreteModel(config.build_robot(), timing.T_S, timing.substeps)
    j = len(plan.gains) // 2
    k = j * timing.m_S
    xk, A, S = model.rollout(plan.x_hat[k], plan.u_samples[k:k + timing.m_S])
    np.testing.assert_allclose(xk, plan.x_hat[k + timing.m_S], atol=1e-12)
    np.testing.assert_allclose(plan.gains[j].A, A, rtol=1e-12)
    np.testing.assert_allclose(plan.gains[j].S, S, rtol=1e-12)


def test_regularised_pinv_tends_to_right_pseudoinverse(rng):
    S = rng.normal(size=(4, 6))
    pinv = regularized_solve(S, np.eye(4), 1e-8)
    np.testing.assert_allclose(pinv, np.linalg.pinv(S), rtol=1e-6)
    np.testing.assert_allclose(S @ pinv, np.eye(4), atol=1e-8)


def test_dead_beat_gain_cancels_linearised_error_when_well_conditioned(rng):
    A, S = rng.normal(size=(4, 4)), rng.normal(size=(4, 6))
    gain = linearization_gain(A, S, mu=1e-9, G=0.0)
    assert np.linalg.norm(A + S @ gain.R) < 1e-7  # eq. (6) with G = 0
    g = linearization_gain(A, S, mu=1e-9, G=0.5)
    np.testing.assert_allclose(A + S @ g.R, 0.5 * np.eye(4), atol=1e-7)


def test_unreachable_goal_fails_loudly_with_the_residual():
    config = ua.load_config(CONFIGS / "paper_vi_b_2link.yaml")
    # one feedforward value cannot steer 4 states rest to rest
    timing = Timing(0.384, 1, 2, 6)
    settings = PlanningSettings(max_iterations=20, random_starts=1, continuation_stages=2)
    with pytest.raises(PlanningError, match=r"best terminal residual \d\.\d+e[+-]\d+ > tolerance"):
        plan_feedforward(config.build_robot(), timing, config.q_start, config.q_goal, settings)


@pytest.mark.slow
def test_cart_pole_transfer_plans_rest_to_rest():
    config = ua.load_config(CONFIGS / "cart_pole_transfer.yaml")
    plan = ua.plan(config)
    assert plan.feedforward.residual < 1e-8
    np.testing.assert_allclose(plan.x_hat[-1], [0.5, np.pi, 0.0, 0.0], atol=1e-8)
    # acceleration input: the cart follows the held accelerations exactly
    np.testing.assert_allclose(np.diff(plan.x_hat[:, 2]) / config.build_timing().T_S,
                               plan.u_samples[:, 0], rtol=1e-9, atol=1e-9)


def _vi_a_problem():
    config = ua.load_config(CONFIGS / "paper_vi_a_3link.yaml")
    timing = config.build_timing()
    model = DiscreteModel(config.build_robot(), timing.T_S, timing.substeps)
    n = config.robot.n
    x0 = np.concatenate([config.q_start, np.zeros(n)])
    xg = np.concatenate([config.q_goal, np.zeros(n)])
    return model, timing, x0, xg


@pytest.mark.slow
def test_a_stalled_attempt_stops_early_where_running_on_would_not_get_further():
    from underact_cli.core.planning import MotionProblem, min_norm_solve

    config = ua.load_config(CONFIGS / "paper_vi_a_3link.yaml")  # from zero, the 3-link turn sticks at a local minimum
    problem = MotionProblem.rest_to_rest(config.build_robot(), config.build_timing(), config.q_start, config.q_goal)
    u0 = np.zeros(problem.shape)
    stopped = min_norm_solve(problem, u0, PlanningSettings(), "direct from zero", "zero")
    full = min_norm_solve(problem, u0, PlanningSettings(stall_decrease=0.0), "direct from zero", "zero")
    assert not stopped.converged and not full.converged
    assert stopped.iterations < 0.5 * full.iterations == 0.5 * PlanningSettings().max_iterations
    assert stopped.residual == pytest.approx(full.residual, rel=1e-2)  # 175 more iterations: < 1 % lower


@pytest.mark.slow
def test_a_continuation_stops_at_its_first_unconverged_stage_with_the_final_goal_residual():
    config, plan = paper_plan("paper_vi_a_3link.yaml")
    (cont,) = [a for a in plan.feedforward.attempts if a.strategy.startswith("goal continuation")]
    assert not cont.converged
    assert cont.iterations <= 3 * PlanningSettings().max_iterations  # one stage, not six
    model, timing, x0, xg = _vi_a_problem()
    x_end = model.rollout(x0, cont.u, timing.samples_per_T, jacobians=False)[0]
    assert cont.residual == pytest.approx(np.linalg.norm(x_end - xg), rel=1e-12)


def _constraint(config):
    timing = config.build_timing()
    model = DiscreteModel(config.build_robot(), timing.T_S, timing.substeps)
    n = config.robot.n
    x0, xg = np.concatenate([config.q_start, np.zeros(n)]), np.concatenate([config.q_goal, np.zeros(n)])
    shape = (timing.m, config.build_robot().n_u)

    def c(u):
        return model.rollout(x0, u.reshape(shape), timing.samples_per_T, jacobians=False)[0] - xg

    def jac(u):
        return model.rollout(x0, u.reshape(shape), timing.samples_per_T)[2]

    return c, jac


def test_u_hat_is_a_local_minimum_norm_point_for_an_independent_solver():
    """SLSQP (its own quasi-Newton Hessian, the exact S as the constraint Jacobian) started at u_hat finds
    no feasible point of lower norm, and started beside it comes back to it."""
    from scipy.optimize import minimize

    config, plan = paper_plan(PAPER_CONFIGS[0])
    c, jac = _constraint(config)
    u_hat = plan.u_hat.ravel()
    for start in (u_hat, u_hat * (1 + 0.02 * np.random.default_rng(1).standard_normal(u_hat.size))):
        res = minimize(lambda u: 0.5 * u @ u, start, jac=lambda u: u, method="SLSQP",
                       constraints={"type": "eq", "fun": c, "jac": jac}, options={"ftol": 1e-14, "maxiter": 500})
        assert np.linalg.norm(c(res.x)) < 1e-7
        assert np.linalg.norm(res.x) >= np.linalg.norm(u_hat) * (1 - 1e-7)
        np.testing.assert_allclose(res.x, u_hat, rtol=0, atol=1e-4 * np.linalg.norm(u_hat))


def test_local_solutions_are_distinct_and_ordered(planned):
    from underact_cli.core.discretization import implied_torques
    from underact_cli.core.planning import SAME_SOLUTION

    config, plan = planned
    ff = plan.feedforward
    norms = [s.norm for s in ff.solutions]
    assert norms == sorted(norms) and ff.solutions[0].norm == pytest.approx(np.linalg.norm(ff.u_hat))
    np.testing.assert_array_equal(ff.solutions[0].u, ff.u_hat)
    assert sum(s.attempts for s in ff.solutions) == sum(a.converged for a in ff.attempts)
    for i, a in enumerate(ff.solutions):
        for b in ff.solutions[i + 1:]:
            assert np.linalg.norm(a.u - b.u) > SAME_SOLUTION * a.norm
    assert ff.solutions[0].peak_input == pytest.approx(np.max(np.abs(plan.u_hat)))
    assert ff.solutions[0].peak_torque == pytest.approx(np.max(np.abs(plan.torque_hat)))
    # the torque along the ideal motion, sample by sample, from the closed-form model
    robot, n = config.build_robot(), config.robot.n
    for k in (0, len(plan.u_samples) // 2, len(plan.u_samples) - 1):
        x, u = plan.x_hat[k], plan.u_samples[k]
        qdd = robot.accelerations(x[:n], x[n:], u)
        np.testing.assert_allclose(implied_torques(robot, plan.x_hat, plan.u_samples)[k],
                                   robot.mass_matrix(x[:n])[robot.active] @ qdd
                                   + robot.bias(x[:n], x[n:])[robot.active])


def test_the_integrators_share_falls_as_rk4_does():
    """The plan's integration error is the final state with 4x the substeps minus x_hat(mT). Without the
    stiff dry-friction smoothing it falls 16-fold when the substeps double (RK4 is fourth order); with it,
    4 substeps are not yet in RK4's asymptotic range on VI-B (the error halves, then falls 21-fold)."""
    config, plan = paper_plan(PAPER_CONFIGS[0])
    timing = config.build_timing()
    fine = DiscreteModel(config.build_robot(), timing.T_S, 4 * timing.substeps)
    np.testing.assert_allclose(plan.integration_error,
                               fine.trajectory(plan.x_hat[0], plan.u_samples)[-1] - plan.x_hat[-1], rtol=0, atol=1e-15)
    no_dry = [f"robot.links.{i}.dry=0" for i in range(config.robot.n)]
    errors = [np.linalg.norm(ua.plan(ua.load_config(CONFIGS / PAPER_CONFIGS[0], [*no_dry, f"timing.substeps={k}"]),
                                     plan.feedforward).integration_error) for k in (4, 8, 16)]
    for coarse, finer in zip(errors, errors[1:]):
        assert 12 < coarse / finer < 20


_LINKS = [dict(length=0.3, mass=1.0, com=0.15, inertia=0.0075, joint=j) for j in ("passive", "active")]
PASSIVE_BASE = [f"robot.links={_LINKS}",
                "perturbations.initial_error=null", "reference=null"]


def test_a_passive_base_goal_off_the_momentum_curve_is_refused_with_the_reachable_q1():
    """With a frictionless passive first joint in the horizontal plane, q1 follows from q2 (zero angular
    momentum about joint 1); the message says where q1 ends, and planning to that q1 succeeds."""
    from underact_cli.core.planning import passive_base_reach

    config = ua.load_config(CONFIGS / "paper_vi_b_2link.yaml", [*PASSIVE_BASE, "motion.goal=[30, 20]"])
    with pytest.raises(PlanningError) as exc:
        ua.plan(config)
    reach = float(np.degrees(passive_base_reach(config.build_robot(), np.zeros(2), np.radians([30.0, 20.0]))))
    message = str(exc.value)
    assert exc.value.unreachable and f"ends at q1 = {reach:.2f} deg (the goal cannot be reached)" in message
    assert "worth trying" not in message  # more iterations or starts cannot help
    reachable = ua.load_config(CONFIGS / "paper_vi_b_2link.yaml", [*PASSIVE_BASE, f"motion.goal=[{reach!r}, 20]"])
    plan = ua.plan(reachable)
    np.testing.assert_allclose(np.degrees(plan.x_hat[-1, :2]), [reach, 20.0], atol=1e-7)


def test_a_failed_plan_names_the_keys_worth_trying_in_order_and_each_strategys_best():
    config = ua.load_config(CONFIGS / "paper_vi_b_2link.yaml", ["timing.m=4", "planning.random_starts=2",
                                                               "planning.max_iterations=2", "planning.wide_rounds=1",
                                                               "planning.wide_iterations=2"])
    with pytest.raises(PlanningError) as exc:
        ua.plan(config)
    message = str(exc.value)
    assert not exc.value.unreachable and "\n" not in message
    keys = ["planning.wide_rounds (now 1)", "planning.wide_iterations (now 2)", "planning.random_starts (now 2)",
            "timing.m (now 4)"]
    assert all(k in message for k in keys) and "time_budget" not in message  # none is set: none to lengthen
    assert [message.index(k) for k in keys] == sorted(message.index(k) for k in keys)
    attempts = message.split("best of each: ", 1)[1]
    for kind in ("direct from zero", "random starts", "goal continuation", "wide search"):
        assert kind in attempts


REFERENCE = json.loads((ROOT / "tests" / "data" / "planning_reference.json").read_text())
REFERENCE_CONFIGS = {name: (CONFIGS / f"{name}.yaml" if (CONFIGS / f"{name}.yaml").exists()
                            else ROOT / "tests" / "data" / "arms" / f"{name}.yaml")
                     for name, ref in REFERENCE["configs"].items() if ref["solutions"]}


@pytest.mark.slow
@pytest.mark.long
@pytest.mark.reference
@pytest.mark.parametrize("name", sorted(REFERENCE_CONFIGS))
def test_default_planning_finds_the_best_solution_of_the_exhaustive_search(name):
    """tests/data/planning_reference.json holds the distinct local solutions of a search of hundreds of
    seeded starts (its command is in the file); a default plan reaches the best of them to 0.1 %."""
    config = ua.load_config(REFERENCE_CONFIGS[name])
    best = REFERENCE["configs"][name]["solutions"][0]["norm"]
    with worker_pool(2) as pool:  # as underact plan runs it on 2 cores
        plan = ua.plan(config, parallel_map=pool_map(pool))
    assert np.linalg.norm(plan.u_hat) <= best * 1.001
    assert plan.feedforward.stationarity <= 1e-8


def test_the_wide_search_runs_only_where_no_first_attempt_converged_and_the_budget_stops_the_rounds():
    """VI-B with 3 iterations per first attempt converges nowhere, nor do the multiple-shooting attempts with as
    few; the wide search's long attempts then find a plan, and the search that follows keeps their length.
    Without wide rounds the plan fails after the multiple-shooting attempts, with no time left after the first
    attempts it fails after those alone."""
    config = ua.load_config(CONFIGS / "paper_vi_b_2link.yaml")
    robot, timing = config.build_robot(), config.build_timing()
    settings = PlanningSettings(max_iterations=3, random_starts=2, continuation_stages=2, wide_iterations=200,
                                search_rounds=1, round_starts=4)
    first = 1 + settings.random_starts + 1 + 1  # zero, random starts, goal and friction continuation
    plan = plan_feedforward(robot, timing, config.q_start, config.q_goal, settings)
    shooting = first + settings.round_starts
    strategies = [a.strategy for a in plan.attempts]
    assert not any(a.converged for a in plan.attempts[:shooting])
    assert all(s.startswith("multiple shooting in 2 segments") for s in strategies[first:shooting])
    assert strategies[shooting].startswith("wide search round 1")
    assert plan.residual < settings.tolerance and plan.stationarity <= 1e-8
    assert max(a.iterations for a in plan.attempts[shooting:]) > settings.max_iterations  # the long attempts
    for cut, attempts in (({"wide_rounds": 0}, shooting), ({"time_budget": 1e-9}, first)):
        with pytest.raises(PlanningError) as exc:
            plan_feedforward(robot, timing, config.q_start, config.q_goal, replace(settings, **cut))
        assert f"after {attempts} attempts" in str(exc.value)


@pytest.mark.slow
def test_progress_reports_each_stage_and_run_as_the_attempts_list_them():
    """The progress callback sees every stage start (done 0) and every run end, in the order of
    ``plan.attempts``; the time budget is counted from the end of the first attempts; the best norm is
    the least of the converged attempts so far."""
    config = ua.load_config(CONFIGS / "paper_vi_b_2link.yaml")
    settings = PlanningSettings(max_iterations=3, random_starts=2, continuation_stages=2, wide_iterations=200,
                                search_rounds=1, round_starts=4, time_budget=300.0)
    reports: list[PlanningProgress] = []
    plan = plan_feedforward(config.build_robot(), config.build_timing(), config.q_start, config.q_goal, settings,
                            progress=reports.append)
    stages = list(dict.fromkeys(r.stage for r in reports))
    assert stages == ["first attempts", "dry-friction continuation", "multiple shooting", "wide search round 1",
                      "search round 1"]
    runs = []
    for stage in stages:
        done = [r.done for r in reports if r.stage == stage]
        total = {r.total for r in reports if r.stage == stage}
        assert len(total) == 1 and done == list(range(total.pop() + 1))
        runs += [r for r in reports if r.stage == stage and r.done > 0]
    assert len(runs) == len(plan.attempts)
    for i, report in enumerate(runs):
        so_far = [a.norm for a in plan.attempts[:i + 1] if a.converged]
        assert report.best_norm == min(so_far) if so_far else np.isnan(report.best_norm)
    assert all(r.budget_left is None for r in reports if r.stage in stages[:2])
    assert all(0 <= r.budget_left <= settings.time_budget for r in reports if r.stage in stages[2:])
    assert np.all(np.diff([r.elapsed for r in reports]) >= 0) and reports[0].iteration_time > 0
    assert runs[-1].stage_left == 0.0 and reports[0].stage_left is None


def test_a_plan_is_the_same_on_a_machine_of_any_speed_and_a_time_budget_that_cut_it_says_so(monkeypatch):
    """The search ends on its counts: with the clock running a million times faster (a machine as loaded as one
    can be) the plan is the same to the bit and the same attempts were run. Only a time budget, set, reads the
    clock, and a plan it cut short says so."""
    from underact_cli.core.planning import stages as stages_module

    config = ua.load_config(CONFIGS / "paper_vi_b_2link.yaml")
    robot, timing = config.build_robot(), config.build_timing()
    settings = PlanningSettings(random_starts=2, search_rounds=2, round_starts=4)
    idle = plan_feedforward(robot, timing, config.q_start, config.q_goal, settings)
    real = time.monotonic
    monkeypatch.setattr(stages_module.time, "monotonic", lambda: 1e6 * real())
    loaded = plan_feedforward(robot, timing, config.q_start, config.q_goal, settings)
    np.testing.assert_array_equal(loaded.u_hat, idle.u_hat)
    assert [a.strategy for a in loaded.attempts] == [a.strategy for a in idle.attempts] and len(idle.attempts) > 8
    assert not idle.budget_reached and not loaded.budget_reached
    cut = plan_feedforward(robot, timing, config.q_start, config.q_goal, replace(settings, time_budget=60.0))
    assert cut.budget_reached and len(cut.attempts) < len(idle.attempts)


def test_every_listed_local_solution_is_a_kkt_point(planned):
    """Measured here from S at each solution: u in the row space of S to 1e-8."""
    config, plan = planned
    robot, timing = config.build_robot(), config.build_timing()
    model = DiscreteModel(robot, timing.T_S, timing.substeps)
    for solution in plan.feedforward.solutions:
        _, _, S = model.rollout(plan.feedforward.x_start, solution.u, timing.samples_per_T)
        u = solution.u.ravel()
        assert np.linalg.norm(u - np.linalg.lstsq(S, S @ u, rcond=None)[0]) <= 1e-8 * np.linalg.norm(u)
