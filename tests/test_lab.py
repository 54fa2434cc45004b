"""Sensing and actuation as in a lab (underact_cli.core.lab): each perturbation against its definition, and
all of them off reproducing the ideal sampled loop to the last bit."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import underact_cli as ua
from underact_cli.core.lab import PlantRun, Pulse, low_pass_factor, pulse_forces, random_pulses
from underact_cli.core.plant import Actuation, Sensing
from underact_cli.errors import ConfigError
from underact_cli.runtime.experiment import build_plant, initial_state, make_controller

from .conftest import CONFIGS, paper_plan

VI_B = CONFIGS / "paper_vi_b_2link.yaml"


def _plant(*overrides: str) -> tuple[ua.ExperimentConfig, ua.MotionPlan, ua.Plant]:
    config, plan = paper_plan("paper_vi_b_2link.yaml")
    config = ua.load_config(VI_B, list(overrides))
    return config, plan, build_plant(config)


def test_every_perturbation_off_is_the_ideal_sampled_loop_to_the_last_bit():
    """The loop of paper section VI written out: y_k = x_k + noise_k, u_k = controller(y_k), x_{k+1} = f(x_k, u_k)
    with the plant's own RK4 map; the run's states, measurements and inputs are these, bit for bit."""
    config, plan, plant = _plant("perturbations.noise.position=0.1", "perturbations.noise.velocity=0.5")
    x0 = initial_state(config, plan)
    run = ua.simulate(plan, make_controller("no", config, plan), plant, x0)
    controller = make_controller("no", config, plan)
    x = x0
    for k in range(plan.timing.n_samples):
        y = x + plant.noise[k]
        np.testing.assert_array_equal(run.y[k], y)
        u = plant.limits.saturate(np.asarray(controller.step(k, y), dtype=float))
        np.testing.assert_array_equal(run.u[k], u)
        x = plant.model.step(x, u)
        np.testing.assert_array_equal(run.x[k + 1], x)


def test_a_quantised_measurement_is_a_whole_multiple_of_the_encoders_step():
    config, plan, plant = _plant("perturbations.encoder.counts_per_rev=[1000, 360]")
    run = ua.simulate(plan, make_controller("el", config, plan), plant, initial_state(config, plan))
    assert not run.diverged
    steps = 2 * np.pi / np.array([1000.0, 360.0])
    counts = run.y[:, :2] / steps
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    assert np.max(np.abs(run.y[:, :2] - run.x[:, :2])) <= steps.max() / 2 + 1e-12
    assert np.any(run.y[:, :2] != run.x[:, :2])


def _fine_run(plant: ua.Plant, plan: ua.MotionPlan, x0: np.ndarray):
    """The plant's run under the feedforward (its inputs do not depend on what is measured)."""
    run = PlantRun(plant, x0, plan.timing.n_samples)
    ys = []
    for k in range(plan.timing.n_samples):
        ys.append(run.measure(k))
        run.advance(k, plan.u_samples[k])
    return run, np.array(ys)


def test_a_measurement_delay_shifts_the_view_by_it_exactly_on_the_plants_grid():
    """Delayed by 5 grid cells, the view at sample k is the plant's state 5 of its RK4 steps before t_k: the
    state at sample k - 1 integrated over the sample's first cells; the plant's motion is not changed."""
    config, plan, plant = _plant()
    h, cells = plant.model.h, plant.model.substeps
    x0 = initial_state(config, plan)
    run, ys = _fine_run(replace(plant, sensing=Sensing(delay=5 * h)), plan, x0)
    ideal, _ = _fine_run(plant, plan, x0)
    samples = slice(None, None, cells)
    np.testing.assert_array_equal(run.X[samples], ideal.X[samples])
    cell = ua.DiscreteModel(plant.model.robot, h, 1)
    for k in range(1, len(ys)):
        x = ideal.X[(k - 1) * cells]
        for _ in range(cells - 5):
            x = cell.step(x, plan.u_samples[k - 1])
        np.testing.assert_array_equal(ys[k], x)
    np.testing.assert_array_equal(ys[0], x0)  # before the start: the arm at rest where it starts


def test_an_input_delay_applies_each_input_that_long_later():
    config, plan, plant = _plant()
    cells, h = plant.model.substeps, plant.model.h
    x0 = initial_state(config, plan)
    late = replace(plant, actuation=Actuation(delay=3 * h))
    run, _ = _fine_run(late, plan, x0)
    u = plan.u_samples[:, 0]
    applied = np.concatenate([np.zeros(3), np.repeat(u, cells)[:-3]])  # per cell, 3 cells late
    x = x0
    for j, a in enumerate(applied[:4 * cells]):
        x = ua.DiscreteModel(plant.model.robot, h, 1).step(x, a)
        np.testing.assert_array_equal(run.X[j + 1], x)


def test_the_filtered_velocity_estimate_is_the_first_order_filters_step_response():
    """Positions that start moving at a constant speed at sample 3: the differences are that speed from sample
    4 on, and the filter's output rises as 1 - (1 - alpha)^j."""
    config, plan, plant = _plant()
    T_S, cells = plant.model.dt, plant.model.substeps
    cutoff = 2.0
    run = PlantRun(replace(plant, sensing=Sensing(velocity="filtered", cutoff=cutoff)), np.zeros(4), 20)
    speed = np.array([0.5, -0.2])
    for k in range(21):
        run.X[k * cells, :2] = speed * max(k - 3, 0) * T_S
        run.X[k * cells, 2:] = 0.0
    v = np.array([run.measure(k)[2:] for k in range(21)])
    alpha = low_pass_factor(cutoff, T_S)
    j = np.arange(21) - 3
    expected = np.where(j[:, None] > 0, speed * (1 - (1 - alpha) ** np.maximum(j, 0))[:, None], 0.0)
    np.testing.assert_allclose(v, expected, rtol=1e-12, atol=1e-15)
    tau = 1 / (2 * np.pi * cutoff)
    assert alpha == pytest.approx(1 - np.exp(-T_S / tau))


def test_the_motors_lag_answers_a_step_as_a_first_order_system():
    """A command step from 0 to 1: each grid cell applies the mean of 1 - exp(-t / tau) over it; the motor's
    gain scales it."""
    config, plan, plant = _plant()
    h, cells, tau, gain = plant.model.h, plant.model.substeps, 0.01, 0.8
    run = PlantRun(replace(plant, actuation=Actuation(time_constant=tau, gain=gain)), np.zeros(4), 4)
    run.commands[:] = 1.0
    applied = np.concatenate([run._applied(k)[:, 0].copy() for k in range(4)])
    t = np.arange(4 * cells) * h
    mean = 1 - tau / h * (np.exp(-t / tau) - np.exp(-(t + h) / tau))
    np.testing.assert_allclose(applied, gain * mean, rtol=1e-12)


@pytest.mark.parametrize("r", [0.3, 1.6])
def test_the_motors_responsiveness_answers_a_step_geometrically(r):
    """The double-pendulum benchmark's motor, u_out = u_last + r (u - u_last) each grid cell: a command step from 0
    to 1 applies 1 - (1 - r)^(j + 1) in cell j, lagging below r = 1 and overshooting (alternating) above."""
    _, _, plant = _plant()
    cells = plant.model.substeps
    run = PlantRun(replace(plant, actuation=Actuation(responsiveness=r)), np.zeros(4), 3)
    run.commands[:] = 1.0
    applied = np.concatenate([run._applied(k)[:, 0].copy() for k in range(3)])
    np.testing.assert_allclose(applied, 1.0 - (1.0 - r) ** np.arange(1, 3 * cells + 1), rtol=1e-12)
    assert (applied.max() > 1.0) == (r > 1.0)


def test_torque_noise_is_drawn_per_sample_and_reproducible():
    config, plan, plant = _plant("perturbations.torque_noise=0.3", "perturbations.seed=4")
    again = build_plant(config)
    np.testing.assert_array_equal(plant.actuation.noise, again.actuation.noise)
    assert plant.actuation.noise.shape == (plan.timing.n_samples, 1)
    assert 0.2 < np.std(plant.actuation.noise) < 0.4
    run = PlantRun(plant, initial_state(config, plan), plan.timing.n_samples)
    run.commands[0] = 1.0
    np.testing.assert_array_equal(run._applied(0)[:, 0], 1.0 + plant.actuation.noise[0, 0])


@pytest.mark.parametrize(("override", "message"), [
    ("perturbations.encoder.counts_per_rev=0", "perturbations.encoder.counts_per_rev"),
    ("perturbations.encoder.counts_per_rev=[100, 200, 300]", "has 3 values, the robot has 2 joints"),
    ("perturbations.velocity.estimate=filtered", "perturbations.velocity.cutoff: needed"),
    ("perturbations.velocity.cutoff=20", "not below the Nyquist frequency 15.625 Hz"),
    ("perturbations.delay.measurement=-0.01", "perturbations.delay.measurement"),
    ("perturbations.delay.input=3", "perturbations.delay.input: 3 s is not shorter than the motion"),
    ("perturbations.motor.gain=0", "perturbations.motor.gain"),
    ("perturbations.torque_noise=[0.1, 0.2]", "has 2 values, the robot has 1 active joints"),
    ("perturbations.pushes.width=[0.05, 0.01]", "perturbations.pushes.width: the range's first value"),
    ("perturbations.pushes.width=[0.1, 3]", "perturbations.pushes.width: 3 s is not shorter than the motion"),
    ("perturbations.pushes.count=40", "perturbations.pushes.count: 40 pushes of up to 0.05 s"),
    ("perturbations.pushes.pulses=[{joint: 3, start: 0, width: 0.1, amplitude: 1}]",
     "perturbations.pushes.pulses.0.joint: 3, the robot has 2 joints"),
    ("perturbations.pushes.pulses=[{joint: 2, start: 2.3, width: 0.1, amplitude: 1}]",
     "perturbations.pushes.pulses.0: ends at 2.4 s"),
])
def test_impossible_lab_perturbations_are_one_line_naming_the_key(override, message):
    with pytest.raises(ConfigError) as exc:
        ua.load_config(VI_B, [override])
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_a_pulses_forces_on_the_grid_give_its_impulse_to_its_joint_alone():
    h = 0.002
    pulses = [Pulse(1, 0.0131, 0.0277, 2.5), Pulse(0, 0.05, 0.004, -1.0)]
    forces = pulse_forces(pulses, 3, 100, h)
    np.testing.assert_allclose(forces.sum(axis=0) * h, [-0.004, 2.5 * 0.0277, 0.0], rtol=1e-12)
    on = np.flatnonzero(forces[:, 1])
    assert h * on[0] <= 0.0131 < h * (on[0] + 1) and h * on[-1] < 0.0131 + 0.0277 <= h * (on[-1] + 1)


def test_a_gaussian_pulse_gives_the_gaussians_impulse_and_its_shape():
    """A Gaussian pulse of width 0.6 s (sigma 0.1 s, the double-pendulum benchmark's largest) on a 2 ms grid: its
    impulse is A sigma sqrt(2 pi) erf(3 / sqrt 2) (the Gaussian cut at 3 sigma), each cell's force the Gaussian
    at the cell's middle to second order in h / sigma, nothing outside its width."""
    from math import erf

    h, A, start, width = 0.002, -4.0, 0.5, 0.6
    forces = pulse_forces([Pulse(0, start, width, A)], 2, 1000, h, shape="gaussian")
    sigma = width / 6
    assert forces[:, 0].sum() * h == pytest.approx(A * sigma * np.sqrt(2 * np.pi) * erf(3 / np.sqrt(2)), rel=1e-12)
    middle = (np.arange(1000) + 0.5) * h
    inside = (middle > start + h) & (middle < start + width - h)
    gauss = A * np.exp(-(middle - start - width / 2) ** 2 / (2 * sigma**2))
    np.testing.assert_allclose(forces[inside, 0], gauss[inside], atol=abs(A) * (h / sigma) ** 2)
    outside = (np.arange(1001)[1:] * h <= start) | (np.arange(1000) * h >= start + width)
    assert not forces[outside].any() and not forces[:, 1].any()


def test_a_push_on_a_passive_joint_moves_the_plant_by_its_impulse():
    """A free horizontal arm at rest (no friction, no input), pushed on its passive joint by a short pulse of
    impulse J: its generalised momentum M(q) q' jumps by (0, J) (to the pulse's width, during which the arm
    hardly moves)."""
    arm = ua.PlanarArm((ua.Link(0.4, 2.0, 0.2, 0.03, active=True), ua.Link(0.35, 1.0, 0.17, 0.01, active=False)))
    T_S, cells, N = 0.01, 10, 6
    impulse = 0.02 * 1e-3
    forces = pulse_forces([Pulse(1, 0.01, 1e-3, 0.02)], 2, N * cells, T_S / cells)
    plant = ua.Plant(ua.DiscreteModel(arm, T_S, cells), np.zeros((N + 1, 4)), actuation=Actuation(pushes=forces))
    x0 = np.array([0.3, 0.5, 0.0, 0.0])
    run = PlantRun(plant, x0, N)
    for k in range(N):
        x = run.advance(k, np.zeros(1))
    momentum = arm.mass_matrix(x[:2]) @ x[2:]
    np.testing.assert_allclose(momentum, [0.0, impulse], atol=1e-3 * impulse)
    unpushed = PlantRun(ua.Plant(ua.DiscreteModel(arm, T_S, cells), np.zeros((N + 1, 4))), x0, N)
    for k in range(N):
        still = unpushed.advance(k, np.zeros(1))
    np.testing.assert_array_equal(still, x0)


def test_random_pushes_are_reproducible_and_kept_apart():
    config, plan, plant = _plant("perturbations.pushes.count=[3, 2]", "perturbations.pushes.spacing=0.2",
                                 "perturbations.pushes.seed=5")
    again = build_plant(config)
    np.testing.assert_array_equal(plant.actuation.pushes, again.actuation.pushes)
    rng = np.random.default_rng(5)
    pulses = random_pulses([3, 2], (0.02, 0.05), (0.5, 1.0), 0.2, plan.timing.duration, rng)
    assert [p.joint for p in pulses] == [0, 0, 0, 1, 1]
    for joint in (0, 1):
        mine = [p for p in pulses if p.joint == joint]
        assert all(b.start - (a.start + a.width) >= 0.2 for a, b in zip(mine, mine[1:]))
        assert all(0.5 <= abs(p.amplitude) <= 1.0 and p.start + p.width <= plan.timing.duration for p in mine)


@pytest.mark.parametrize("controller", ["el", "no"])
def test_a_known_delay_predicted_forward_gives_the_undelayed_inputs(controller):
    """On a plant that is the controllers' own model (same RK4 step, no noise), a measurement delay of one
    sample and a quarter changes EL's and NO's inputs; a controller that assumes that delay (its own setting,
    controllers.<c>.assumed_delay; the config's plant has no delay, the plant of the run has it: nothing tells
    the controller) predicts forward over it with its model and the inputs it sent, and its inputs are those of
    no delay, to rounding. A wrong assumption is not the remedy: half the delay leaves an error."""
    config, plan = paper_plan("paper_vi_b_2link.yaml")
    timing = config.build_timing()
    model = ua.DiscreteModel(config.build_robot(), timing.T_S, timing.substeps)
    ideal = ua.Plant(model, np.zeros((timing.n_samples + 1, 4)))
    delay = 1.25 * timing.T_S
    delayed = replace(ideal, sensing=Sensing(delay=delay))
    x0 = initial_state(config, plan)
    reference = ua.simulate(plan, make_controller(controller, config, plan), ideal, x0).u
    blind = ua.simulate(plan, make_controller(controller, config, plan), delayed, x0).u
    known = ua.load_config(VI_B, [f"controllers.{controller}.assumed_delay={delay}"])
    assert known.perturbations.delay.measurement == 0.0
    compensated = ua.simulate(plan, make_controller(controller, known, plan), delayed, x0).u
    assert np.nanmax(np.abs(blind - reference)) > 1e-2
    np.testing.assert_allclose(compensated, reference, rtol=0, atol=1e-8 * np.abs(reference).max())
    guessed = ua.load_config(VI_B, [f"controllers.{controller}.assumed_delay={delay / 2}"])
    half = ua.simulate(plan, make_controller(controller, guessed, plan), delayed, x0).u
    assert np.nanmax(np.abs(half - reference)) > 1e-3 * np.abs(reference).max()


def test_a_simulation_file_keeps_the_lab_as_realised_and_the_report_draws_the_measured_state(tmp_path):
    """The plant's group holds the encoders' step, the delays as the grid realised them and the pushes; the
    report names the lab's keys that were set, and draws each run's measured state beside the plant's."""
    import h5py

    from underact_cli.analysis.figures import figure_specs
    from underact_cli.analysis.report import summarize
    from underact_cli.storage import read_result, save_simulation

    overrides = ["perturbations.encoder.counts_per_rev=4096", "perturbations.delay.measurement=0.003",
                 "perturbations.pushes.pulses=[{joint: 2, start: 0.5, width: 0.02, amplitude: 0.1}]",
                 "simulation.controllers=[el]"]
    config, plan = ua.load_config(VI_B, overrides), paper_plan("paper_vi_b_2link.yaml")[1]
    result = ua.run_experiment(config, plan)
    out = tmp_path / "lab.h5"
    save_simulation(out, config, str(VI_B), plan, result.plant, result.x0, list(result.runs.values()))
    h = result.plant.model.h
    with h5py.File(out, "r") as f:
        g = f["plant"]
        np.testing.assert_array_equal(g.attrs["encoder_step"], [2 * np.pi / 4096] * 2)
        assert g.attrs["measurement_delay"] == round(0.003 / h) * h and g.attrs["input_delay"] == 0.0
        np.testing.assert_allclose(g["pushes"][()].sum(axis=0) * h, [0.0, 0.1 * 0.02], rtol=1e-12)
    data = read_result(out)
    lab = summarize(data)["perturbations"]
    assert lab["encoder_counts_per_rev"] == 4096 and lab["measurement_delay"] == 0.003 and "pushes" in lab
    measured = next(s for s in figure_specs(data) if s.name == "measured_el")
    np.testing.assert_array_equal(measured.axes[0].series[1].y, np.degrees(data.runs["el"].y[:, 0]))
