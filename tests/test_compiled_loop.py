"""The compiled closed loop (core/closed_loop.py) against the Python loop over the samples: the same states,
measurements, inputs, final errors, divergences and NO statistics to the last bit, on points of every
shipped sweep and on the perturbations and failures the sweeps do not reach."""

from __future__ import annotations

import numpy as np
import pytest

import underact_cli as ua
from underact_cli.config.sweep import load_sweep
from underact_cli.core.simulation import RunResult, _compiled_controller, simulate
from underact_cli.runtime.experiment import build_plant, initial_state, make_controller
from underact_cli.sweep.point import _motion_plan

from .conftest import CONFIGS

VI_B = CONFIGS / "paper_vi_b_2link.yaml"
SWEEPS = sorted((CONFIGS / "sweeps").glob("*.yaml"))


def _both(config: ua.ExperimentConfig, name: str, plan: ua.MotionPlan | None = None) -> tuple[RunResult, RunResult]:
    """Controller ``name`` of ``config`` run by the compiled loop and by the Python loop, on one plant."""
    plan = plan or _motion_plan(config, None)
    plant, x0 = build_plant(config), initial_state(config, plan)
    bound = config.to_si(config.simulation.divergence_bound)
    controller = make_controller(name, config, plan)
    assert _compiled_controller(controller, plant) is not None, f"{name} has a compiled form"
    compiled = simulate(plan, controller, plant, x0, bound)
    python = simulate(plan, make_controller(name, config, plan), plant, x0, bound, compiled=False)
    return compiled, python


def _assert_same(compiled: RunResult, python: RunResult) -> None:
    for field in ("x", "y", "u", "final_error"):
        np.testing.assert_array_equal(getattr(compiled, field), getattr(python, field), err_msg=field)
    assert (compiled.diverged, compiled.diverged_at, compiled.reason, compiled.clipped) == (
        python.diverged, python.diverged_at, python.reason, python.clipped)
    assert set(compiled.statistics) == set(python.statistics)
    for key, values in python.statistics.items():
        assert compiled.statistics[key].dtype == values.dtype, key
        if key == "compute_time":  # a clock's reading: where it ran, not its value
            np.testing.assert_array_equal(np.isfinite(compiled.statistics[key]), np.isfinite(values))
        else:
            np.testing.assert_array_equal(compiled.statistics[key], values, err_msg=key)


def _sample(sweep_path) -> list[int]:
    """Points of a sweep: one per axis value block where the axes are stepped one by one (each perturbation
    at its strongest), else three drawn with a fixed seed."""
    sweep = load_sweep(sweep_path)
    if sweep.config.combine == "each":
        ends = np.cumsum([len(a.expand()) for a in sweep.config.axes]) - 1
        return [int(i) for i in ends]
    return sorted(np.random.default_rng(0).choice(len(sweep.configs), size=3, replace=False).tolist())


@pytest.mark.parametrize("sweep_path", SWEEPS, ids=[p.stem for p in SWEEPS])
def test_points_of_every_shipped_sweep_run_compiled_as_in_the_python_loop(sweep_path):
    """Every controller but NMPC, where no estimator stands between it and the sensors (an estimated run keeps
    the Python loop)."""
    sweep = load_sweep(sweep_path)
    for index in _sample(sweep_path):
        config = sweep.configs[index]
        for name in config.simulation.controllers:
            if name == "nmpc":  # NMPC has no compiled form
                continue
            if config.estimator_kind == "ekf":
                plan = _motion_plan(config, None)
                assert _compiled_controller(make_controller(name, config, plan), build_plant(config)) is None
                continue
            _assert_same(*_both(config, name))


LAB = ["perturbations.encoder.counts_per_rev=4096", "perturbations.velocity.estimate=difference",
       "perturbations.delay.measurement=0.0005", "perturbations.delay.input=0.001",
       "perturbations.motor.time_constant=0.002", "perturbations.motor.gain=0.95",
       "perturbations.motor.responsiveness=0.9", "perturbations.torque_noise=0.5",
       "perturbations.noise.position=0.01", "perturbations.noise.velocity=0.05", "perturbations.pushes.count=[1, 2]",
       "perturbations.pushes.amplitude=[0.05, 0.2]", "perturbations.pushes.shape=gaussian", "perturbations.seed=7",
       "estimator.kind=none"]  # the raw measurements: the compiled loop has no estimator


@pytest.mark.parametrize("name", ["ff", "el", "el_initial", "no"])
def test_every_lab_perturbation_at_once_runs_compiled_as_in_the_python_loop(name):
    compiled, python = _both(ua.load_config(VI_B, LAB), name)
    _assert_same(compiled, python)
    assert not compiled.diverged or compiled.diverged_at > len(compiled.u) // 3, "most of the run is compared"


def test_a_pushed_arm_under_torque_input_runs_compiled_as_in_the_python_loop():
    """VI-A's arm takes torques: a push of an active joint adds to its motor's torque, the passive joints'
    pushes are inputs of their own (VI-B's arm, above, takes accelerations)."""
    config = ua.load_config(CONFIGS / "paper_vi_a_3link.yaml", ["perturbations.pushes.count=[1, 1, 1]",
                                                               "perturbations.pushes.amplitude=[0.2, 0.5]"])
    plan = _motion_plan(config, None)
    compiled, python = _both(config, "ff", plan)
    _assert_same(compiled, python)
    unpushed = simulate(plan, make_controller("ff", config, plan),
                        build_plant(ua.load_config(CONFIGS / "paper_vi_a_3link.yaml")), compiled.x[0])
    assert np.nanmax(np.abs(compiled.x[:50] - unpushed.x[:50])) > 1e-3, "the pushes move the arm"


@pytest.mark.parametrize("name", ["ff", "el", "el_initial", "no"])
def test_clipped_inputs_and_divergences_run_compiled_as_in_the_python_loop(name):
    """An actuator limit just above the plan's inputs and a large initial error: EL clips, FF diverges."""
    base = ua.load_config(VI_B)
    limit = 1.05 * float(np.abs(_motion_plan(base, None).u_samples).max())
    config = ua.load_config(VI_B, [f"robot.input_limit={limit}", "perturbations.initial_error=[20, -20]"])
    compiled, python = _both(config, name)
    _assert_same(compiled, python)
    if name == "el":
        assert compiled.clipped > 0
    if name == "ff":
        assert compiled.diverged and "deg beyond the bound" in compiled.reason


def test_a_cart_pole_diverging_in_metres_runs_compiled_as_in_the_python_loop():
    config = ua.load_config(CONFIGS / "cart_pole_transfer.yaml",
                            ["perturbations.initial_error=[0.2, 25]", "simulation.divergence_bound=20"])
    compiled, python = _both(config, "ff")
    _assert_same(compiled, python)
    assert compiled.diverged


@pytest.mark.parametrize("name", ["ff", "no"])
def test_a_plant_whose_state_becomes_non_finite_ends_the_compiled_run_as_the_python_loop(name):
    """A start so fast that the first step's centripetal terms overflow: the rollout fails at once (NO's
    prediction of the second sample fails first)."""
    config = ua.load_config(VI_B, ["perturbations.initial_velocity_error=[1e200, 0]"])
    compiled, python = _both(config, name)
    _assert_same(compiled, python)
    assert compiled.diverged and compiled.diverged_at == 1 and compiled.reason.startswith("rollout failed")


def test_a_model_on_the_general_kernels_keeps_the_python_loop(monkeypatch):
    monkeypatch.setenv("UNDERACT_KERNELS", "general")
    config = ua.load_config(VI_B)
    plan = _motion_plan(config, None)
    assert _compiled_controller(make_controller("el", config, plan), build_plant(config)) is None


@pytest.mark.parametrize("overrides, name", [
    (["perturbations.delay.measurement=0.004", "controllers.no.assumed_delay=0.004", "estimator.kind=none"], "no"),
    (["perturbations.encoder.counts_per_rev=4096"], "no"),  # on the estimate
    (["controllers.no.time_budget=0.01"], "no"),
    ([], "nmpc")])
def test_what_has_no_compiled_form_keeps_the_python_loop(overrides, name):
    config = ua.load_config(VI_B, overrides)
    plan = _motion_plan(config, None)
    assert _compiled_controller(make_controller(name, config, plan), build_plant(config)) is None
