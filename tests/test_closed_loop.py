"""Closed loops: plant, FF / EL / NO controllers and the paper's closed-loop properties."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

import underact_cli as ua
from underact_cli.core.controllers import Controller, ShrinkingHorizonNO
from underact_cli.core.discretization import DiscreteModel
from underact_cli.core.plant import make_noise, perturbed_robot
from underact_cli.core.simulation import solver_statistics
from underact_cli.runtime.experiment import build_plant, initial_state, make_controller

from .conftest import CONFIGS, paper_plan

VI_B = "paper_vi_b_2link.yaml"
VI_A = "paper_vi_a_3link.yaml"
EXACT_PLANT = ["perturbations.plant.substeps=4"]  # the plant integrates exactly like the model


def _config(name: str, *overrides: str) -> ua.ExperimentConfig:
    return ua.load_config(CONFIGS / name, list(overrides))


def _replan(config: ua.ExperimentConfig, name: str) -> ua.MotionPlan:
    """The shipped plan of ``name`` with the gains of ``config`` (its mu_EL and G)."""
    return ua.plan(config, paper_plan(name)[1].feedforward)


def _errors(overrides: tuple[str, ...], plan: ua.MotionPlan, eps_deg: float) -> dict[str, ua.RunResult]:
    cfg = _config(VI_B, *overrides, f"perturbations.initial_error=[{eps_deg},{-eps_deg}]")
    return ua.run_experiment(cfg, plan, ["ff", "el", "el_initial"]).runs


def _slope(eps: list[float], err: list[float]) -> float:
    return float(np.polyfit(np.log(eps), np.log(err), 1)[0])


@pytest.mark.parametrize("name", [VI_B, pytest.param(VI_A, marks=pytest.mark.slow)])
def test_unperturbed_plant_under_u_hat_reaches_the_goal(name):
    config, plan = paper_plan(name)
    quiet = ["perturbations.plant.scale={}", "perturbations.plant.offset={}", "perturbations.initial_error=null"]

    def final_error(substeps: int) -> float:
        cfg = _config(name, *quiet, f"perturbations.plant.substeps={substeps}")
        run = ua.run_experiment(cfg, plan, ["ff"]).runs["ff"]
        assert not run.diverged
        return float(np.linalg.norm(run.x[-1] - plan.x_hat[-1]))

    # integrated like the model: the goal to planning accuracy
    assert final_error(config.timing.substeps) < 1e-8
    # integrated finer, the plant converges to the true motion; what remains is the
    # model's own RK4 error at 4 substeps, a small part of the model mismatch
    e16, e64 = final_error(16), final_error(64)
    assert abs(e64 - e16) < 0.05 * e64
    assert e64 < np.deg2rad(0.05)


def test_perturbed_robot_applies_scale_and_offset():
    robot = _config(VI_A).build_robot()
    plant = perturbed_robot(robot, {"mass": [1.0, 1.1, 1.2], "viscous": 2.0}, {"dry": [0.0, 0.01, 0.02]})
    for i, (a, b) in enumerate(zip(robot.links, plant.links)):
        assert b.mass == pytest.approx(a.mass * [1.0, 1.1, 1.2][i])
        assert b.viscous == pytest.approx(2 * a.viscous)
        assert b.dry == pytest.approx(a.dry + [0.0, 0.01, 0.02][i])
        assert (b.length, b.com, b.inertia) == (a.length, a.com, a.inertia)


def test_noise_is_reproducible_and_shared_by_all_controllers():
    cfg = _config(VI_B, "perturbations.noise.position=0.1", "perturbations.noise.velocity=1.0", "perturbations.seed=7")
    a, b = build_plant(cfg), build_plant(cfg)
    np.testing.assert_array_equal(a.noise, b.noise)
    std = np.deg2rad([0.1, 0.1, 1.0, 1.0])
    np.testing.assert_array_equal(a.noise, make_noise(len(a.noise) - 1, std, 7))  # the config's std and seed
    other_seed = make_noise(len(a.noise) - 1, std, 8)  # the seed alone changes the realisation, not its scale
    assert not np.array_equal(a.noise, other_seed)
    np.testing.assert_allclose(np.std(other_seed, axis=0), std, rtol=0.3)
    np.testing.assert_allclose(np.std(a.noise, axis=0), std, rtol=0.3)
    runs = ua.run_experiment(cfg, paper_plan(VI_B)[1], ["ff", "el"]).runs
    np.testing.assert_array_equal(runs["ff"].y[0], runs["el"].y[0])  # same start, same noise


def test_dead_beat_el_leaves_a_second_order_error_ff_a_first_order_one():
    G = 0.0
    overrides = (*EXACT_PLANT, "controllers.el.mu=1e-8", f"controllers.el.G={G}")
    plan = _replan(_config(VI_B, *overrides), VI_B)
    eps = [1e-4, 3e-4, 1e-3]  # deg
    m_S = plan.timing.m_S
    ff, el, el_initial = [], [], []
    for e in eps:
        runs = _errors(overrides, plan, e)
        ff.append(np.linalg.norm(runs["ff"].x[-1] - plan.x_hat[-1]))
        # tracking EL: dead-beat after its first sub-interval, eq. (6) with G = 0
        el.append(np.linalg.norm(runs["el"].x[m_S] - plan.x_hat[m_S]))
        el_initial.append(np.linalg.norm(runs["el_initial"].x[-1] - plan.x_hat[-1]))
    assert _slope(eps, ff) == pytest.approx(1.0, abs=0.05)
    assert _slope(eps, el) == pytest.approx(2.0, abs=0.15)
    assert _slope(eps, el_initial) == pytest.approx(2.0, abs=0.15)
    assert max(el_initial) < 1e-3 * max(ff)


def test_error_dynamics_g_contracts_each_sub_interval_by_g():
    g = 0.5
    overrides = (*EXACT_PLANT, "controllers.el.mu=1e-8", f"controllers.el.G={g}")
    plan = _replan(_config(VI_B, *overrides), VI_B)
    run = _errors(overrides, plan, 1e-5)["el"]  # small: the linearisation holds (eq. 6)
    m_S = plan.timing.m_S
    e = run.x[::m_S] - plan.x_hat[::m_S]  # error at every sub-interval start
    for j in range(4):  # eq. (6): e_{k+m_S} = G e_k for small errors
        np.testing.assert_allclose(e[j + 1], g * e[j], rtol=0, atol=0.02 * np.linalg.norm(g * e[j]))


def _no(plan: ua.MotionPlan, config: ua.ExperimentConfig, iterations: int, **kw) -> ShrinkingHorizonNO:
    t = config.build_timing()
    return ShrinkingHorizonNO(plan, DiscreteModel(config.build_robot(), t.T_S, t.substeps), config.controllers.no.mu,
                              iterations, **kw)


@pytest.mark.parametrize(("horizon", "adaptive"), [(2, True), (3, True), (4, True), (2, False)])
def test_lm_iterations_converge_to_the_least_squares_solution_of_scipy(horizon, adaptive):
    config, plan = paper_plan(VI_B)
    t = config.build_timing()
    model = DiscreteModel(config.build_robot(), t.T_S, t.substeps)
    m_S, k = t.m_S, 3 * t.m_S + (t.m_S - horizon)  # sample j = m_S - horizon of sub-interval 3
    x = plan.x_hat[k] + np.random.default_rng(horizon).normal(0, 1, 4) * [1e-3, 1e-3, 5e-3, 5e-3]
    target = plan.x_hat[4 * m_S]
    r0 = plan.u_samples[k:4 * m_S]

    def residual(r: np.ndarray) -> np.ndarray:
        return model.rollout(x, r[:, None], jacobians=False)[0] - target

    # independent: MINPACK's LM with its own finite-difference Jacobian (horizon <= nx)
    ref = least_squares(residual, r0[:, 0], method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    result = model.lm_solve(x, r0, target, config.controllers.no.mu, 2000, 1e-13, adaptive)
    r, before, after = result.r, result.residual_before, result.residual_after
    assert before == pytest.approx(np.linalg.norm(residual(r0[:, 0])))
    assert after == pytest.approx(np.linalg.norm(ref.fun), rel=1e-6, abs=1e-12)
    assert after == pytest.approx(np.linalg.norm(residual(r[:, 0])))
    if horizon < 4:  # overdetermined: one local minimum near the start; square (4 = nx): many roots
        # the same minimiser: the final states agree to first order; along the weakest direction of S
        # (singular value 1.3e-4 at horizon 3) the inputs themselves are resolved only to ~1e-5
        _, _, S = model.rollout(x, ref.x[:, None])
        assert np.linalg.norm(S @ (r[:, 0] - ref.x)) < 1e-7
        np.testing.assert_allclose(r[:, 0], ref.x, rtol=0, atol=1e-3)


def test_no_controller_with_large_budget_reaches_the_minimum_of_eq_20():
    config, plan = paper_plan(VI_B)
    m_S = plan.timing.m_S
    no = _no(plan, config, iterations=2000)
    y = plan.x_hat[0] + np.array([0.0, np.deg2rad(-0.5), 0.0, 0.0])
    r_start = no.starts(0, y, plan.x_hat[m_S], plan.u_samples[0])[0]
    no.step(0, y)
    ref = least_squares(lambda r: no.model.rollout(y, r[:, None], jacobians=False)[0] - plan.x_hat[m_S],
                        r_start[:, 0], method="trf", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    # from rest the passive error is not removable in one sub-interval: the minimum is not 0
    assert np.linalg.norm(ref.fun) > 1e-4
    assert no.statistics()["residual_after"][0] == pytest.approx(np.linalg.norm(ref.fun), rel=1e-6)


def test_no_passes_over_a_start_without_rollout_and_counts_it():
    """A start from which the model's rollout fails (here a non-finite sequence put before the regular ones)
    is passed over for the next: the inputs are those of NO without it, and every sample counts the fallback.
    The Python path (a time budget; the compiled sample's own starts: tests/test_sized_kernels.py)."""
    config, plan = paper_plan(VI_B)
    regular, tampered = _no(plan, config, 10, time_budget=1e9), _no(plan, config, 10, time_budget=1e9)
    starts = tampered.starts
    tampered.starts = lambda *args: [np.full_like(starts(*args)[0], np.inf), *starts(*args)]
    ys = plan.x_hat[:-1] + np.array([0.0, np.deg2rad(-5), 0.0, 0.0])
    u_regular = [regular.step(k, y) for k, y in enumerate(ys)]
    u_tampered = [tampered.step(k, y) for k, y in enumerate(ys)]
    np.testing.assert_array_equal(u_tampered, u_regular)
    assert np.all(tampered.statistics()["fallbacks"] == 1) and np.all(regular.statistics()["fallbacks"] == 0)
    assert solver_statistics(tampered.statistics(), plan.timing.T_S).fallbacks == len(ys)


def test_no_without_any_usable_start_holds_its_last_input_and_the_plant_decides():
    """Where no start has a rollout from the prediction, NO outputs its last input again (every start passed
    over, no iterations, infinite residuals) instead of ending the run; the simulation runs to its end or
    reports the plant's divergence. The Python path (a time budget; the compiled sample:
    tests/test_sized_kernels.py)."""
    config, plan = paper_plan(VI_B)
    no = _no(plan, config, 10, time_budget=1e9)
    no.starts = lambda k, x, target, u_last: [np.full((plan.timing.m_S - k % plan.timing.m_S, 1), np.nan)] * 2
    run = ua.simulate(plan, no, build_plant(config), initial_state(config, plan))
    ran = slice(0, run.diverged_at if run.diverged else len(run.u))
    np.testing.assert_array_equal(run.u[ran], np.broadcast_to(plan.u_samples[0], run.u[ran].shape))
    s = no.statistics()
    assert np.all(s["fallbacks"][ran] == 2) and np.all(s["iterations"][ran] == 0)  # both starts passed over
    assert np.all(np.isinf(s["residual_after"][ran]))
    assert not run.diverged or "beyond the bound" in run.reason or "non-finite" in run.reason


def test_prediction_step_input_at_k_ignores_the_measurement_at_k():
    config, plan = paper_plan(VI_B)
    k = 8
    ys = [plan.x_hat[i] + 0.01 for i in range(k + 1)]
    a, b = _no(plan, config, 10), _no(plan, config, 10)
    ua_, ub = [], []
    for i in range(k + 1):
        yb = ys[i] + (np.array([0.0, 0.2, 0.0, 1.0]) if i == k else 0.0)
        ua_.append(a.step(i, ys[i]))
        ub.append(b.step(i, yb))
    np.testing.assert_array_equal(ua_[k], ub[k])  # u_k was computed from y_{k-1}
    assert not np.array_equal(a.step(k + 1, ys[k]), b.step(k + 1, ys[k]))  # u_{k+1} sees y_k


def test_shrinking_horizon_reaches_each_sub_interval_end_on_an_exact_model():
    config = _config(VI_B, *EXACT_PLANT, "perturbations.initial_error=[0,-2]", "controllers.no.iterations=200")
    _, plan = paper_plan(VI_B)
    run = ua.run_experiment(config, plan, ["no"]).runs["no"]
    m_S = plan.timing.m_S
    # from the third sub-interval on; the first two start at or near rest, where the weakest singular
    # values of S_0 and S_1 (4.5e-6, 3.8e-5) leave part of the 2 deg (see the previous test)
    ends = np.arange(3 * m_S, plan.timing.n_samples + 1, m_S)
    assert np.max(np.abs(run.x[ends] - plan.x_hat[ends])) < 1e-6
    horizon = run.statistics["horizon"]
    np.testing.assert_array_equal(horizon, m_S - np.arange(plan.timing.n_samples) % m_S)


def test_vi_b_ordering_no_beats_el_beats_ff():
    config, plan = paper_plan(VI_B)
    runs = ua.run_experiment(config, plan).runs
    # a run that diverged (the passive joint swung beyond the bound) missed by more than any other
    e2 = {name: np.inf if run.diverged else abs(np.degrees(run.final_error[1])) for name, run in runs.items()}
    assert e2["no"] < e2["el"] < e2["ff"]
    assert np.all(np.abs(np.degrees(runs["no"].final_error)) < 2.5)  # paper: NO within about 2 deg
    assert e2["el"] > 10 and e2["ff"] > 40  # both leave large errors
    assert np.all(runs["no"].statistics["iterations"] <= config.controllers.no.iterations)


@pytest.mark.slow
def test_vi_a_ff_misses_by_tens_of_degrees_el_by_a_few():
    config, plan = paper_plan(VI_A)
    runs = ua.run_experiment(config, plan, ["ff", "el"]).runs
    ff, el = (np.abs(np.degrees(runs[c].final_error)) for c in ("ff", "el"))
    assert ff[1:].max() > 10  # a passive joint
    assert el.max() < 3


@pytest.mark.slow
def test_cart_pole_el_and_no_remove_the_swing_that_ff_leaves():
    config = _config("cart_pole_transfer.yaml")  # pole 5 deg off at t = 0, heavier and longer than modelled
    runs = ua.run_experiment(config, ua.plan(config)).runs
    pole = {c: abs(np.degrees(run.final_error[1])) for c, run in runs.items()}
    assert pole["ff"] > 3  # open loop, the pendulum still swings at the goal
    assert pole["el"] < 1 and pole["no"] < 1
    assert all(abs(run.final_error[0]) < 0.05 for run in runs.values())  # cart within 5 cm


def test_a_diverging_run_is_reported_not_raised():
    config = _config(VI_B, "controllers.el.mu=1e-6")  # the paper's value: R_0 ~ 1e5 on this arm
    run = ua.run_experiment(config, _replan(config, VI_B), ["el"]).runs["el"]
    assert run.diverged and run.diverged_at > 0 and "deg" in run.reason
    assert np.all(np.isnan(run.final_error)) and np.all(np.isnan(run.x[run.diverged_at:]))
    assert np.all(np.isfinite(run.x[:run.diverged_at]))


class _Push(Controller):
    """``u_hat`` plus a constant: a cart pushed off its path."""

    name = "push"

    def __init__(self, plan: ua.MotionPlan, extra: float) -> None:
        super().__init__(plan)
        self.extra = extra

    def step(self, k: int, y: np.ndarray) -> np.ndarray:
        return self.plan.u_samples[k] + self.extra


def test_a_cart_diverges_by_its_bound_in_metres_and_the_pole_by_its_bound_in_degrees():
    """A cart pushed some 3.8 m off (more than pi) with the pole swinging some 30 deg: within the default bound
    (180 deg for the pole, 180 m for the cart), not diverged; with a bound of 1 m on the cart, diverged when the
    cart is 1 m off, the reason in metres."""
    config, plan = paper_plan("cart_pole_transfer.yaml")
    plant = build_plant(_config("cart_pole_transfer.yaml", *EXACT_PLANT))
    free = ua.simulate(plan, _Push(plan, 3.0), plant, plan.x_hat[0], config.to_si(config.simulation.divergence_bound))
    assert not free.diverged and free.final_error[0] > np.pi and abs(np.degrees(free.final_error[1])) < 45
    tight = _config("cart_pole_transfer.yaml", "simulation.divergence_bound=[1.0, 180]")
    run = ua.simulate(plan, _Push(plan, 3.0), plant, plan.x_hat[0], tight.to_si(tight.simulation.divergence_bound))
    first = int(np.argmax(np.abs(free.x[:, 0] - plan.x_hat[:, 0]) > 1.0))
    assert run.diverged and run.diverged_at == first and run.reason.endswith("m beyond the bound")


def test_make_controller_names():
    config, plan = paper_plan(VI_B)
    for name in ("ff", "el", "el_initial", "no"):
        assert make_controller(name, config, plan).name == name


def test_time_budget_cuts_the_iterations_and_the_paper_start_is_eq_19():
    config, plan = paper_plan(VI_B)
    tight = _no(plan, config, iterations=1000, time_budget=1e-9)
    y = plan.x_hat[0] + np.array([0.0, np.deg2rad(-5), 0.0, 0.0])
    tight.step(0, y)
    from underact_cli.core.controllers import TIME_CHECK_STEPS
    assert 0 < tight.statistics()["iterations"][0] <= TIME_CHECK_STEPS
    # eq. (19) always (the paper) vs the guarded start: with the paper's mu_EL the EL value is far off
    cfg = _config(VI_B, "controllers.el.mu=1e-6")
    p6 = _replan(cfg, VI_B)
    y = p6.x_hat[0] + np.array([0.0, np.deg2rad(-20), 0.0, 0.0])
    m_S = p6.timing.m_S
    el = _no(p6, cfg, 10, guarded_start=False).starts(0, y, p6.x_hat[m_S], p6.u_samples[0])[0]
    guarded = _no(p6, cfg, 10).starts(0, y, p6.x_hat[m_S], p6.u_samples[0])[0]
    np.testing.assert_allclose(el, p6.u_samples[:m_S] + (p6.gains[0].R @ (y - p6.x_hat[0])).reshape(m_S, -1))
    assert np.abs(el).max() > 1e3  # eq. (19) asks for thousands of rad/s^2
    np.testing.assert_array_equal(guarded, p6.u_samples[:m_S])  # u_hat is closer


@pytest.mark.slow
@pytest.mark.long
def test_four_link_example_with_two_active_joints_tracks():
    import runpy

    from .conftest import ROOT

    example = runpy.run_path(str(ROOT / "examples" / "four_link_arm.py"))
    arm = example["four_link_arm"]()
    assert [link.active for link in arm.links] == [True, False, True, False]
    plan, runs = example["run"]()
    assert plan.u_hat.shape == (plan.timing.m, 2) and plan.feedforward.residual < 1e-8
    ff, el, no = (np.abs(np.degrees(runs[c].final_error)) for c in ("ff", "el", "no"))
    assert ff.max() > 10 and el.max() < 3 and no.max() < 3
