"""The first-order hold and the weighted objective: the hold is linear between the values, the Jacobians are
the finite differences', the objective is the running cost summed by hand, and the weighted plan is a KKT point
of it within the input limits that lowers it below the minimum-norm plan's."""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
import pytest

import underact_cli as ua
from underact_cli.core.discretization import DiscreteModel, feedforward_rollout
from underact_cli.core.errors import PlanningError
from underact_cli.core.limits import InputLimits
from underact_cli.core.planning import MotionProblem, PlanningSettings, WeightedProblem, Weights, plan_feedforward
from underact_cli.core.timing import Timing

from .conftest import CONFIGS, assert_one_line_error, invoke, random_arm

VI_B = CONFIGS / "paper_vi_b_2link.yaml"
WEIGHTED = ("planning.weight_input=1", "planning.weight_rate=0.01", "planning.weight_velocity=2")


@functools.cache
def vi_b(*overrides: str):
    config = ua.load_config(VI_B, list(overrides))
    return config, ua.plan(config)


def test_first_order_hold_runs_linearly_from_value_to_value():
    timing = Timing(0.1, 3, 2, 2, 1, "first")
    u_hat, u_end = np.array([[1.0], [3.0], [-2.0]]), np.array([0.5])
    knots_t, knots = np.arange(4) * timing.T, np.concatenate([u_hat[:, 0], u_end])
    midpoints = (np.arange(timing.n_samples) + 0.5) * timing.T_S
    np.testing.assert_allclose(timing.hold(u_hat, u_end)[:, 0], np.interp(midpoints, knots_t, knots), atol=1e-15)
    zero = replace(timing, input_hold="zero")
    assert np.array_equal(zero.hold(u_hat), np.repeat(u_hat, timing.samples_per_T, axis=0))
    L, end = zero.hold_weights()
    assert np.array_equal(L @ u_hat, zero.hold(u_hat)) and not end.any()
    with pytest.raises(ValueError, match="u_end"):
        timing.hold(u_hat)


def test_first_order_hold_map_jacobian_is_the_finite_differences(rng):
    robot = random_arm(2, rng)
    timing = Timing(0.1, 5, 1, 4, 2, "first")
    model = DiscreteModel(robot, timing.T_S, timing.substeps)
    x0, u, u_end = rng.normal(size=4) * 0.3, rng.normal(size=(5, 1)), np.zeros(1)
    x, A, S = feedforward_rollout(model, timing, x0, u, u_end)
    np.testing.assert_array_equal(x, model.trajectory(x0, timing.hold(u, u_end))[-1])
    h = 1e-6
    for j in range(u.size):
        du = np.zeros(u.size)
        du[j] = h
        fd = (feedforward_rollout(model, timing, x0, u + du.reshape(u.shape), u_end, False)[0]
              - feedforward_rollout(model, timing, x0, u - du.reshape(u.shape), u_end, False)[0]) / (2 * h)
        np.testing.assert_allclose(S[:, j], fd, rtol=1e-6, atol=1e-8)
    for j in range(4):
        dx = np.zeros(4)
        dx[j] = h
        fd = (feedforward_rollout(model, timing, x0 + dx, u, u_end, False)[0]
              - feedforward_rollout(model, timing, x0 - dx, u, u_end, False)[0]) / (2 * h)
        np.testing.assert_allclose(A[:, j], fd, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("hold", ["zero", "first"])
def test_objective_is_the_running_cost_and_its_jacobian_the_finite_differences(rng, hold):
    robot = random_arm(2, rng)
    timing = Timing(0.2, 4, 1, 5, 2, hold)
    problem = MotionProblem.rest_to_rest(robot, timing, np.zeros(2), np.array([0.5, -0.3]))
    weights = Weights(input=0.7, rate=0.05, velocity=3.0)
    wp = WeightedProblem(problem, weights, InputLimits())
    u = rng.normal(size=(4, 1))
    ev = wp.evaluate(u)
    # by hand: the samples' inputs, the states after each sample, the rate from and to rest (zero input)
    samples = timing.hold(u, np.zeros(1))
    X = problem.model.trajectory(problem.x_start, samples)
    rates = np.diff(np.concatenate([[0.0], samples[:, 0], [0.0]])) / timing.T_S
    by_hand = (weights.input * np.sum(samples**2) + weights.rate * np.sum(rates**2)
               + weights.velocity * np.sum(X[1:, 2:] ** 2)) * timing.T_S
    assert ev.cost == pytest.approx(by_hand, rel=1e-12)
    np.testing.assert_allclose(ev.it.e, X[-1] - problem.x_goal, atol=1e-14)
    h = 1e-6
    for j in range(u.size):
        du = np.zeros(u.size)
        du[j] = h
        plus, minus = wp.evaluate(u.ravel() + du), wp.evaluate(u.ravel() - du)
        np.testing.assert_allclose(ev.J[:, j], (plus.r - minus.r) / (2 * h), rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(ev.it.S[:, j], (plus.it.e - minus.it.e) / (2 * h), rtol=1e-6, atol=1e-8)


def _cost(config, u_hat) -> float:
    timing = config.build_timing()
    problem = MotionProblem.rest_to_rest(config.build_robot(), timing, config.q_start, config.q_goal)
    return WeightedProblem(problem, Weights.of(config.planning.settings()), config.build_limits()).evaluate(u_hat).cost


@pytest.mark.parametrize("hold", ["zero", "first"])
def test_weighted_plan_is_a_kkt_point_below_the_minimum_norm_plan(hold):
    config, plan = vi_b(*WEIGHTED, f"timing.input_hold={hold}")
    ff, timing = plan.feedforward, config.build_timing()
    assert ff.attempts[-1].kind == "weighted objective" and ff.attempts[-1].converged
    # reaches the goal at rest, re-simulated under the hold
    model = DiscreteModel(config.build_robot(), timing.T_S, timing.substeps)
    X = model.trajectory(ff.x_start, timing.hold(ff.u_hat, np.zeros(1)))
    assert np.linalg.norm(X[-1] - ff.x_goal) < 1e-9
    assert ff.stationarity < 1e-6
    assert ff.objective == pytest.approx(_cost(config, ff.u_hat), rel=1e-12)
    # the minimum-norm plan reaches the same goal under the zero-order hold: its cost is no lower
    _, paper = vi_b()
    if hold == "zero":
        assert ff.objective < _cost(config, paper.u_hat)
    # a local minimum on the solution set: feasible neighbours (projected back onto it) cost more
    problem = MotionProblem.rest_to_rest(config.build_robot(), timing, config.q_start, config.q_goal)
    wp = WeightedProblem(problem, Weights.of(config.planning.settings()), InputLimits())
    S = wp.evaluate(ff.u_hat).it.S
    Z = np.linalg.svd(S)[2][S.shape[0]:].T
    rng = np.random.default_rng(3)
    for _ in range(4):
        v = ff.u_hat.ravel() + 1e-3 * np.linalg.norm(ff.u_hat) * Z @ rng.normal(size=Z.shape[1])
        for _ in range(6):  # minimum-norm Newton corrections back onto the solution set
            ev = wp.evaluate(v)
            v = v - np.linalg.lstsq(ev.it.S, ev.it.e, rcond=None)[0]
        neighbour = wp.evaluate(v)
        assert neighbour.it.residual < 1e-10
        assert neighbour.cost > ff.objective


def test_a_heavier_velocity_weight_trades_effort_for_speed():
    """Each plan is optimal for its weights, so raising the velocity weight lowers the velocities' share of the
    cost and raises the rest's (J_1(p_1) <= J_1(p_2) and J_2(p_2) <= J_2(p_1))."""
    plans = [vi_b(*WEIGHTED[:2], f"planning.weight_velocity={w}") for w in (2, 20)]
    parts = {name: [_cost(ua.load_config(VI_B, list(overrides)), p.u_hat) for _, p in plans]
             for name, overrides in (("velocity", ["planning.weight_velocity=1"]), ("effort", list(WEIGHTED[:2])))}
    assert parts["velocity"][1] < parts["velocity"][0]
    assert parts["effort"][1] > parts["effort"][0]


def test_weighted_plan_keeps_the_input_limit_at_a_kkt_point():
    config, plan = vi_b(*WEIGHTED)
    _, paper = vi_b()
    peaks = [float(np.max(np.abs(p.u_hat))) for p in (paper, plan)]
    assert peaks[1] > 1.02 * peaks[0]  # a limit between them binds the weighted plan, not the search's
    limit = 0.5 * sum(peaks)
    limited_config, limited = vi_b(*WEIGHTED, f"robot.input_limit={limit}")
    u = limited.u_hat
    assert np.max(np.abs(u)) <= limit * (1 + 1e-12)
    assert np.isclose(np.max(np.abs(u)), limit, rtol=1e-9)  # the bound is active
    assert limited.feedforward.stationarity < 1e-6
    assert limited.feedforward.objective > plan.feedforward.objective


def test_first_order_hold_to_a_goal_that_is_no_equilibrium_is_refused():
    config = ua.load_config(CONFIGS / "benchmarks" / "pendubot_swingup.yaml", ["timing.input_hold=first"])
    with pytest.raises(PlanningError, match="no equilibrium"):
        plan_feedforward(config.build_robot(), config.build_timing(), config.q_start, np.array([0.0, 0.0]),
                         PlanningSettings(), limits=config.build_limits())


@pytest.mark.parametrize("overrides, fragments", [
    (["planning.weight_input=0", "planning.weight_rate=0"], ["planning.weight_input", "all-zero weights"]),
    (["planning.weight_velocity=-1"], ["planning.weight_velocity"]),
    (["planning.weight_input=1", "planning.solver=ipopt"], ["planning.weight_input", "ipopt"]),
    (["timing.input_hold=first", "robot.torque_limit=5"], ["timing.input_hold", "robot.torque_limit"]),
    (["timing.input_hold=third"], ["timing.input_hold"]),
])
def test_bad_objective_settings_are_one_line(tmp_path, overrides, fragments):
    proc = invoke("plan", str(VI_B), *[a for o in overrides for a in ("--set", o)], "-o", str(tmp_path / "p.h5"))
    assert_one_line_error(proc, *fragments)
    assert not (tmp_path / "p.h5").exists()


def test_configs_that_differ_in_weights_share_the_search(tmp_path, monkeypatch):
    """With a plan cache, the zero-order-hold search runs once for configs that differ only in the hold and the
    weights: its plan is cached under its own key, beside each config's weighted plan."""
    monkeypatch.setenv("UNDERACT_PLAN_CACHE", str(tmp_path))
    plans = [ua.plan(ua.load_config(VI_B, [*WEIGHTED[:2], f"planning.weight_velocity={w}"])) for w in (2, 5)]
    assert len(list(tmp_path.glob("*.pickle"))) == 3
    searched = [p.feedforward.attempts[:-1] for p in plans]
    assert all(np.array_equal(a.u, b.u) for a, b in zip(*searched, strict=True))
    assert not np.array_equal(plans[0].u_hat, plans[1].u_hat)
    paper = ua.plan(ua.load_config(VI_B))  # the paper's config is the search's: its plan is the one cached
    assert len(list(tmp_path.glob("*.pickle"))) == 3
    assert [a.u.tobytes() for a in paper.feedforward.attempts] == [a.u.tobytes() for a in searched[0]]


def test_a_fine_grid_planned_from_a_coarse_search_is_stored_and_read_back(tmp_path):
    """``planning.search_values``: the search plans 6 values, the weighted problem goes on to the motion's 12 (each
    half as long); the plan file keeps every attempt in the motion's values and reads back as it was written."""
    out = tmp_path / "fine.h5"
    fine = ["timing.T=0.192", "timing.m=12", "timing.a=1", "planning.search_values=6", *WEIGHTED]
    proc = invoke("plan", str(VI_B), *[a for o in fine for a in ("--set", o)], "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    data = ua.load_result(out)
    ff = data.feedforward
    assert ff.u_hat.shape == (12, 1) and all(a.u.shape == (12, 1) for a in ff.attempts)
    config = ua.load_config(VI_B, fine)
    timing = config.build_timing()
    X = DiscreteModel(config.build_robot(), timing.T_S, timing.substeps).trajectory(ff.x_start, timing.hold(ff.u_hat))
    assert np.linalg.norm(X[-1] - ff.x_goal) < 1e-9 and ff.stationarity < 1e-6
    searched = [a for a in ff.attempts if a.kind != "weighted objective" and a.converged]
    # a converged search attempt, its 6 values each held twice, reaches the goal on the fine grid too
    X = DiscreteModel(config.build_robot(), timing.T_S, timing.substeps).trajectory(ff.x_start,
                                                                                   timing.hold(searched[0].u))
    assert np.linalg.norm(X[-1] - ff.x_goal) < 1e-8
    assert_one_line_error(invoke("plan", str(VI_B), "--set", "planning.search_values=4", "-o",
                                 str(tmp_path / "bad.h5")), "planning.search_values", "does not divide")


def test_the_plan_report_names_the_objective_and_the_hold(tmp_path):
    out = tmp_path / "p.h5"
    proc = invoke("plan", str(VI_B), *[a for o in (*WEIGHTED, "timing.input_hold=first") for a in ("--set", o)],
                  "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    objective = ua.load_result(out).feedforward.objective
    assert f"J = {objective:.6g} (KKT stationarity" in proc.stdout and "first order" in proc.stdout
    paper = invoke("plan", str(VI_B), "-o", str(tmp_path / "paper.h5"))
    assert "min-norm stationarity" in paper.stdout and "J = " not in paper.stdout


def test_the_hold_homotopy_reaches_the_goal_under_the_first_order_hold():
    """From samples that reach the goal (the paper's zero-order hold) to values whose first-order hold does:
    the stages' shifted samples are the hold's plus ``(1 - s)`` of the fit's remainder, so at ``s = 0`` they are
    the search's own and reach the goal; the end, re-simulated under the hold alone, reaches it too."""
    from underact_cli.core.planning.weighted import _hold_homotopy

    config, paper = vi_b()
    timing = replace(config.build_timing(), input_hold="first")
    robot, settings = config.build_robot(), PlanningSettings()
    wp = WeightedProblem(MotionProblem.rest_to_rest(robot, timing, config.q_start, config.q_goal), Weights(),
                         InputLimits())
    samples = config.build_timing().hold(paper.u_hat)
    fit = wp.fitted(samples)
    rest = samples - wp.samples(fit)
    assert np.abs(rest).max() > 0.1 * np.abs(samples).max()  # the hold's fit is no plan by itself
    assert wp.terminal(fit, rest).residual < 1e-9
    assert wp.terminal(fit).residual > 1e-3
    reached, iterations = _hold_homotopy(wp, fit, rest, settings)
    assert reached is not None and iterations > 0
    model = DiscreteModel(robot, timing.T_S, timing.substeps)
    X = model.trajectory(wp.problem.x_start, timing.hold(reached.u, wp.u_after))
    assert np.linalg.norm(X[-1] - wp.problem.x_goal) < 1e-9


def test_a_hold_that_cannot_reach_the_goal_within_the_bounds_is_one_error():
    """An input bound far below the search's plan: neither Levenberg-Marquardt from the hold's fit nor the homotopy
    (whose stages are unbounded) ends within it; the error says so, with the direct attempt's residual."""
    from underact_cli.core.planning.weighted import weighted_solve

    config, paper = vi_b()
    timing = replace(config.build_timing(), input_hold="first")
    limit = InputLimits(input=np.array([0.05 * np.abs(paper.u_hat).max()]))
    wp = WeightedProblem(MotionProblem.rest_to_rest(config.build_robot(), timing, config.q_start, config.q_goal),
                         Weights(), limit)
    with pytest.raises(PlanningError, match=r"reaches the goal only to .* nor by a homotopy from the search's samples"):
        weighted_solve(wp, config.build_timing().hold(paper.u_hat), PlanningSettings())
