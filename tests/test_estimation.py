"""The Kalman filter against independent truths: on a linear system, where it is the minimum-variance
estimator, its covariance is the Riccati equation's and the error's covariance over Monte Carlo trials; on a
nonlinear arm its errors are as large as it says (normalised errors of mean nx); bad covariances refused."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

import underact_cli as ua
from underact_cli.core.estimation import (
    Estimated,
    EstimatorSettings,
    KalmanFilter,
    kalman_filter,
    measurement_matrix,
)

from .conftest import CONFIGS, paper_plan, random_arm

DT = 0.01  # s


class DoubleIntegrator:
    """A linear model with the filter's interface: ``x = [p, v]``, ``u`` an acceleration held over ``DT``."""

    A = np.array([[1.0, DT], [0.0, 1.0]])
    B = np.array([0.5 * DT**2, DT])

    def step_states(self, xs: np.ndarray, us: np.ndarray, which: np.ndarray, A: np.ndarray) -> None:
        for i in which:
            xs[i], A[i] = self.A @ xs[i] + self.B * us[i, 0], self.A


def _linear_filter(x0: np.ndarray, count: int = 1) -> KalmanFilter:
    Q = np.diag([1e-6, 1e-4])
    R = np.array([[1e-4]])
    return KalmanFilter(DoubleIntegrator(), Q, R, measurement_matrix(2, False), x0, np.diag([1e-2, 1.0]), count)


def test_on_a_linear_system_the_covariance_converges_to_the_riccati_equations():
    kf = _linear_filter(np.zeros(2))
    for _ in range(2000):
        kf.predict(np.zeros(1))
        kf.update(np.zeros(1))  # the covariance does not depend on the data
    A, H, Q, R = DoubleIntegrator.A, kf.H, kf.Q, kf.R
    predicted = solve_discrete_are(A.T, H.T, Q, R)  # the a-priori steady state
    filtered = predicted - predicted @ H.T @ np.linalg.solve(H @ predicted @ H.T + R, H @ predicted)
    np.testing.assert_allclose(kf.P, filtered, rtol=1e-8)


def test_on_a_linear_system_the_errors_over_monte_carlo_trials_have_the_filters_covariance():
    """500 trials of the noisy double integrator under a known input: the estimation error's covariance after
    80 samples against the filter's P (the same in every trial), its normalised innovations of mean 1."""
    rng = np.random.default_rng(1)
    trials, steps = 500, 80
    Q, R = np.diag([1e-6, 1e-4]), 1e-4
    errors, nis = [], []
    for _ in range(trials):
        P0 = np.diag([1e-2, 1.0])
        x = rng.multivariate_normal(np.zeros(2), P0)
        kf = _linear_filter(np.zeros(2))
        for k in range(steps):
            kf.update(np.array([x[0] + rng.normal(0, np.sqrt(R))]))
            nis.append(kf.nis)
            u = np.array([np.sin(0.1 * k)])
            kf.predict(u)
            x = DoubleIntegrator.A @ x + DoubleIntegrator.B * u[0] + rng.multivariate_normal(np.zeros(2), Q)
        errors.append(x - kf.x)
    empirical = np.cov(np.array(errors).T)
    np.testing.assert_allclose(np.diag(empirical), np.diag(kf.P), rtol=0.2)  # 500 samples: 6 % standard error
    assert np.mean(nis) == pytest.approx(1.0, abs=0.05)


def test_on_a_nonlinear_arm_the_filter_knows_its_errors_and_beats_the_backward_difference():
    """A 2-link arm under gravity swinging from rest, its encoders noisy, the filter on the model itself: over
    60 trials the normalised estimation errors have mean close to nx = 4 (a consistent filter), and its velocity
    error is a fraction of the backward difference's."""
    rng = np.random.default_rng(2)
    arm = random_arm(2, rng, gravity=9.81, friction=False)
    model = ua.DiscreteModel(arm, DT, 2)
    settings = EstimatorSettings(process_position=1e-6, process_velocity=1e-5, measurement_position=1e-3,
                                 initial_position=1e-2, initial_velocity=1e-2)
    nees, filtered, differenced = [], [], []
    for _ in range(60):
        start = np.array([-1.2, 0.4, 0.0, 0.0])
        x = start + np.r_[rng.normal(0, 1e-2, 2), rng.normal(0, 1e-2, 2)]
        kf = kalman_filter(model, settings, start)
        previous = None
        for k in range(100):
            y = x[:2] + rng.normal(0, 1e-3, 2)
            kf.update(y)
            if k >= 50:
                e = x - kf.x
                nees.append(e @ np.linalg.solve(kf.P, e))
                filtered.append(e[2:])
                differenced.append(x[2:] - (y - previous) / DT)
            previous = y
            u = 0.2 * np.sin(0.3 * k) * np.ones(model.n_u)
            kf.predict(u)
            x = model.step(x, u)
    assert 3.2 < np.mean(nees) < 4.8
    assert np.sqrt(np.mean(np.square(filtered))) < 0.05 * np.sqrt(np.mean(np.square(differenced)))


@pytest.mark.parametrize(("Q", "message"), [
    (np.diag([1e-6, -1e-4]), "Q: not positive definite"),
    (np.array([[1e-6, 1e-7], [0.0, 1e-4]]), "Q: not a finite symmetric matrix"),
    (np.eye(3), r"Q: shape \(3, 3\), expected \(2, 2\)"),
])
def test_a_covariance_that_is_not_symmetric_positive_definite_is_refused_by_name(Q, message):
    with pytest.raises(ValueError, match=message):
        KalmanFilter(DoubleIntegrator(), Q, np.array([[1e-4]]), measurement_matrix(2, False), np.zeros(2),
                     np.eye(2))


# -- the estimator in an experiment --------------------------------------------------------
VI_B_LAB = ["simulation.controllers=[no]", "perturbations.encoder.counts_per_rev=4096",
            "perturbations.velocity.estimate=difference"]


def test_the_papers_vi_b_under_a_real_encoder_runs_no_on_an_estimate_by_default_and_reaches():
    """Only perturbation keys changed (a 4096-count encoder, velocities differenced over T_S): the config gets
    the estimator by default, NO on its estimate reaches the goal to a tenth of a degree; on the raw measurement,
    as before, it diverges."""
    from underact_cli.runtime.experiment import make_controller

    config, plan = paper_plan("paper_vi_b_2link.yaml")
    lab = ua.load_config(CONFIGS / "paper_vi_b_2link.yaml", VI_B_LAB)
    assert config.estimator_kind == "none" and lab.estimator_kind == "ekf"
    assert not isinstance(make_controller("no", config, plan), Estimated)  # the paper's tables do not move
    estimated = ua.run_experiment(lab, plan).runs["no"]
    assert not estimated.diverged and np.abs(np.degrees(estimated.final_error)).max() < 0.2
    assert np.isfinite(estimated.statistics["estimate_4"]).all() and estimated.statistics["estimator_nis"][1] > 0
    raw = ua.run_experiment(ua.load_config(CONFIGS / "paper_vi_b_2link.yaml", [*VI_B_LAB, "estimator.kind=none"]),
                            plan).runs["no"]
    assert raw.diverged and "estimate_1" not in raw.statistics


def test_a_filter_that_loses_the_plant_says_so_and_hands_the_raw_measurement_on():
    """A plant far heavier than the model, a filter that trusts its model (tiny process noise) and a tight
    divergence bound: the normalised innovation crosses it, the sample is recorded, and from there the
    controller sees the measurement itself."""
    from underact_cli.core.plant import Plant
    from underact_cli.runtime.experiment import controller_model, make_controller

    config, plan = paper_plan("paper_vi_b_2link.yaml")
    model = controller_model(config)
    settings = EstimatorSettings(process_position=1e-8, process_velocity=1e-8, measurement_position=1e-5,
                                 divergence=50.0)
    controller = Estimated(make_controller("el", config, plan, model), model, settings, plan.x_hat[0])
    heavy = ua.DiscreteModel(config.build_robot().perturbed(
        {"mass": np.array([3.0, 3.0]), "inertia": np.array([3.0, 3.0]), "length": np.ones(2), "com": np.ones(2),
         "viscous": np.ones(2), "dry": np.ones(2)}, {k: np.zeros(2) for k in ("mass", "inertia", "length", "com",
                                                                          "viscous", "dry")}), model.dt, 4)
    run = ua.simulate(plan, controller, Plant(heavy, np.zeros((len(plan.u_samples) + 1, 4))), plan.x_hat[0])
    k = controller.diverged_at
    assert k > 0 and run.statistics["estimator_nis"][k] > 50.0 >= np.nanmax(run.statistics["estimator_nis"][:k])
    np.testing.assert_array_equal(controller.estimates[k + 1], run.y[k + 1])


@pytest.mark.parametrize(("override", "message"), [
    ("estimator.kind=ukf", "estimator.kind: Input should be 'auto', 'ekf' or 'none'"),
    ("estimator.measurement_position=0", "estimator.measurement_position: Input should be greater than 0"),
    ("controllers.no.assumed_delay=0.01", "controllers.no.assumed_delay: not with an estimator"),
    ("estimator.delays=[0, 0.01]", "estimator.delays: 0.01 s is not a whole number of controller samples"),
    ("estimator.delays=[64]", "estimator.delays: 64 s is not shorter than the motion"),
    ("estimator.delays=[]", "estimator.delays: List should have at least 1 item"),
    ("estimator.compensate=true", "estimator.compensate: needs estimator.disturbance > 0"),
    ("estimator.disturbance=-0.1", "estimator.disturbance: Input should be greater than or equal to 0"),
    ("estimator.measurement_velocity=0", "estimator.measurement_velocity: Input should be greater than 0"),
])
def test_an_estimator_the_config_cannot_have_is_one_line_naming_the_key(override, message):
    with pytest.raises(ua.UnderactError, match=message):
        ua.load_config(CONFIGS / "paper_vi_b_2link.yaml", [*VI_B_LAB, override])


def test_a_bank_of_filters_is_as_many_filters_each_fed_alone():
    """Three filters in one bank, started apart and some of them predicted and corrected only at times: each is
    the filter that alone saw its own sequence (no filter's numbers leak into another's)."""
    starts = [np.zeros(2), np.array([0.5, -1.0]), np.array([-0.2, 0.3])]
    bank = _linear_filter(starts[0], 3)
    bank.xs[:] = starts
    alone = [_linear_filter(x) for x in starts]
    rng = np.random.default_rng(3)
    for k in range(40):
        y, u = rng.normal(size=1), rng.normal(size=(3, 1))
        which = np.array([0, 2]) if k % 3 else np.arange(3)
        bank.update(y, which)
        bank.predict(u, which)
        for i in which:
            alone[i].update(y)
            alone[i].predict(u[i])
            np.testing.assert_allclose(bank.nis[i], alone[i].nis[0], rtol=1e-12)
    for i in range(3):
        np.testing.assert_allclose(bank.xs[i], alone[i].x, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(bank.Ps[i], alone[i].P, rtol=1e-12, atol=1e-18)


def test_a_delay_the_plant_does_not_tell_is_found_among_the_candidates_and_compensated():
    """VI-B with its measurements two samples (64 ms) late, on an exact plant; the config's own plant has no delay,
    so nothing tells the controller. NO on a filter that assumes none diverges; on a filter that assumes the
    delay, or on a bank of 0 to 4 samples that finds it (from the first quarter of the run on, every sample picks
    64 ms), it ends on the goal."""
    from underact_cli.runtime.experiment import build_plant, initial_state, make_controller

    _, plan = paper_plan("paper_vi_b_2link.yaml")
    base = ["simulation.controllers=[no]", "estimator.kind=ekf"]
    T_S = ua.load_config(CONFIGS / "paper_vi_b_2link.yaml", base).build_timing().T_S
    delayed = ua.load_config(CONFIGS / "paper_vi_b_2link.yaml", [f"perturbations.delay.measurement={2 * T_S}"])

    def run(delays: list[float]) -> tuple[ua.RunResult, Estimated]:
        own = ua.load_config(CONFIGS / "paper_vi_b_2link.yaml", [*base, f"estimator.delays={delays}"])
        controller = make_controller("no", own, plan)
        assert isinstance(controller, Estimated)
        return ua.simulate(plan, controller, build_plant(delayed), initial_state(delayed, plan)), controller

    assert run([0.0])[0].diverged
    known, _ = run([2 * T_S])
    found, bank = run([i * T_S for i in range(5)])
    for result in (known, found):
        assert not result.diverged and np.abs(np.degrees(result.final_error)).max() < 0.01
    np.testing.assert_allclose(bank.delay[len(bank.delay) // 4:], 2 * T_S)


def test_a_large_initial_error_is_taken_from_the_first_measurement_not_counted_against_the_filter():
    """The plant starts 20 deg off the plan's start: the first measurement places the filter there, its first
    normalised innovation is that of the encoder's rounding, and it does not count the start as lost."""
    from underact_cli.runtime.experiment import build_plant, initial_state, make_controller

    _, plan = paper_plan("paper_vi_b_2link.yaml")
    lab = ua.load_config(CONFIGS / "paper_vi_b_2link.yaml", [*VI_B_LAB, "perturbations.initial_error=[20, -20]"])
    controller = make_controller("no", lab, plan)
    ua.simulate(plan, controller, build_plant(lab), initial_state(lab, plan))
    assert controller.diverged_at == -1 and controller.nis[0] < 1.0


def test_a_run_whose_estimator_lost_the_plant_says_so_in_its_outcome(tmp_path):
    """An encoder far coarser (256 counts, steps of 1.4 deg) than the filter's noise model (0.05 deg) and a tight
    divergence bound (3, for two positions): the innovations cross it, and the run's outcome names the time from
    which the controller had the raw measurement."""
    from .conftest import invoke

    proc = invoke("simulate", str(CONFIGS / "paper_vi_b_2link.yaml"), "--controllers", "no",
                  "--set", "perturbations.encoder.counts_per_rev=256",
                  "--set", "perturbations.velocity.estimate=difference", "--set", "estimator.divergence=3",
                  "-o", str(tmp_path / "lost.h5"))
    assert proc.returncode == 0, proc.stderr
    assert "the estimator lost the plant at t = " in " ".join(proc.stdout.split())


def test_the_bank_keeps_its_likeliest_delay_alone_from_the_motions_end(tmp_path):
    """The pendubot balancing upright from 2 deg off, its measurements one sample late, a bank of 0 to 3 samples:
    during the motion it finds the sample's delay; from the motion's end on one filter is left, and a push while
    holding (which no delay explains) does not change the delay it assumes."""
    from underact_cli.runtime.experiment import build_plant, initial_state, make_controller

    from .test_lqr import balance_config

    config = balance_config(tmp_path, "no+lqr", error=(0, 2))
    T_S = config.build_timing().T_S
    own = [f"estimator.delays=[{', '.join(str(i * T_S) for i in range(4))}]", "estimator.kind=ekf",
           "estimator.prune=1e9"]  # none dropped by its score: the motion's end alone decides
    lab = [f"perturbations.delay.measurement={T_S}",
           "perturbations.pushes.pulses=[{joint: 1, start: 1.1, width: 0.05, amplitude: 0.3}]"]
    path = tmp_path / "balance.yaml"
    controller_config, plant_config = ua.load_config(path, own), ua.load_config(path, lab)
    motion_plan = ua.plan(controller_config)
    controller = make_controller("no+lqr", controller_config, motion_plan)
    run = ua.simulate(motion_plan, controller, build_plant(plant_config), initial_state(plant_config, motion_plan))
    end = motion_plan.motion_samples
    assert not run.diverged and np.abs(np.degrees(run.final_error)).max() < 0.5
    np.testing.assert_allclose(controller.delay[end // 2:], T_S)
    assert len(controller.alive) == 1 and controller.lags[controller.alive[0]] == 1


def test_the_disturbance_augmented_model_has_the_finite_difference_jacobian():
    """``[x, d]+ = [f(x, u + d), d]`` on a 3-link arm with two inputs, three states in a bank of which two step:
    each stepped state and its Jacobian in ``[x, d]`` against central differences of the augmented map, the
    state left out untouched."""
    rng = np.random.default_rng(4)
    model = ua.DiscreteModel(random_arm(3, rng, gravity=9.81), DT, 2)
    nz = model.nx + model.n_u
    zs, us = rng.normal(size=(3, nz)), rng.normal(size=(3, model.n_u))
    stepped, A = zs.copy(), np.full((3, nz, nz), np.nan)
    model.step_states(stepped, us, np.array([0, 2]), A)

    for i in (0, 2):
        def f(z: np.ndarray, u: np.ndarray = us[i]) -> np.ndarray:
            return np.r_[model.step(z[:model.nx], u + z[model.nx:]), z[model.nx:]]

        h = 1e-6
        numeric = np.array([(f(zs[i] + h * e) - f(zs[i] - h * e)) / (2 * h) for e in np.eye(nz)]).T
        np.testing.assert_allclose(stepped[i], f(zs[i]), rtol=1e-13)
        np.testing.assert_allclose(A[i], numeric, rtol=1e-6, atol=1e-8)
    np.testing.assert_array_equal(stepped[1], zs[1])
    assert np.isnan(A[1]).all()


def test_a_bank_step_without_the_disturbance_is_the_models_rollout():
    """Without the disturbance's columns a state steps as :meth:`DiscreteModel.rollout` does, Jacobian and all,
    to the last bit."""
    rng = np.random.default_rng(5)
    model = ua.DiscreteModel(random_arm(2, rng, gravity=9.81), DT, 3)
    xs, us = rng.normal(size=(2, model.nx)), rng.normal(size=(2, model.n_u))
    stepped, A = xs.copy(), np.empty((2, model.nx, model.nx))
    model.step_states(stepped, us, np.array([0, 1]), A)
    for i in range(2):
        expected = model.rollout(xs[i], us[i][None, :])
        np.testing.assert_array_equal(stepped[i], expected.x)
        np.testing.assert_array_equal(A[i], expected.A)


def test_a_disturbance_observer_holds_a_pushed_arm_without_offset(tmp_path):
    """The pendubot balancing upright under LQR, a constant 0.3 N m pushing its driven joint from 0.5 s to the
    end: LQR on the raw state settles off upright (a proportional law), so does a filter that ignores the push
    (it settles further off); one that estimates the disturbance finds 0.3 N m, and taking it off the torque
    sent brings the arm back upright (the integral action of a disturbance observer)."""
    from underact_cli.runtime.experiment import plan, run_experiment

    from .test_lqr import balance_config

    balance_config(tmp_path, "lqr", m=10, hold=1.0)
    push = "perturbations.pushes.pulses=[{joint: 1, start: 0.5, width: 2.5, amplitude: 0.3}]"

    def run(*estimator: str) -> ua.RunResult:
        config = ua.load_config(tmp_path / "balance.yaml", [push, *estimator])
        return run_experiment(config, plan(config)).runs["lqr"]

    offsets = [np.abs(np.degrees(run(*e).final_error)).max() for e in (["estimator.kind=none"],
                                                                        ["estimator.kind=ekf"])]
    observed = run("estimator.kind=ekf", "estimator.disturbance=0.2", "estimator.compensate=true")
    assert min(offsets) > 1.0 and np.abs(np.degrees(observed.final_error)).max() < 1e-3
    np.testing.assert_allclose(observed.statistics["disturbance_1"][-1], 0.3, rtol=1e-3)
