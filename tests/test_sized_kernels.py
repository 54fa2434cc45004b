"""A model's own kernels (constants for its structure) and NO's compiled sample compute the general
kernels' and the Python path's numbers, to the last bit."""

from __future__ import annotations

import os
import pickle
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import underact_cli as ua
from underact_cli.core import sized_kernels
from underact_cli.core.discretization import DiscreteModel
from underact_cli.core.errors import RolloutError
from underact_cli.core.limits import InputLimits
from underact_cli.runtime.experiment import make_controller, run_experiment

from .conftest import CONFIGS, cart_pole, paper_plan, random_arm


def both_rollouts(model: DiscreteModel, x0: np.ndarray, u: np.ndarray, jacobians: bool):
    """``(X, Z)`` of the model's own rollout kernel and of the general one."""
    out = []
    for rollout in (model.kernels.rollout, sized_kernels.GENERAL.rollout):
        X, Z = np.full((len(u) + 1, model.nx), np.nan), np.full((model.nx, model.nx + u.size), np.nan)
        assert rollout(*model.model_arguments, x0, u, 1, model.substeps, model.h, jacobians, X, Z)
        out.append((X, Z if jacobians else None))
    return out


@pytest.mark.parametrize("model", [
    DiscreteModel(random_arm(2, np.random.default_rng(1), "acceleration"), 0.032),
    DiscreteModel(random_arm(3, np.random.default_rng(2), "torque", gravity=9.81), 0.032),
    DiscreteModel(random_arm(4, np.random.default_rng(3), "torque"), 0.032),
    DiscreteModel(cart_pole("torque"), 0.02, 3),
    DiscreteModel(cart_pole("acceleration"), 0.02, 2, passive_forces=True),
], ids=["arm2-acceleration", "arm3-gravity", "arm4", "cart-pole", "cart-pole-pushed"])
def test_a_models_own_rollout_is_the_general_one_to_the_last_bit(model, rng):
    assert model.kernels is not sized_kernels.GENERAL
    jacobians = not model.passive_forces
    for _ in range(3):
        x0 = np.concatenate([rng.uniform(-np.pi, np.pi, model.robot.n), rng.normal(size=model.robot.n)])
        u = rng.normal(size=(7, model.n_u))
        (X, Z), (X_general, Z_general) = both_rollouts(model, x0, u, jacobians)
        np.testing.assert_array_equal(X, X_general)
        if jacobians:
            np.testing.assert_array_equal(Z, Z_general)


def test_the_general_kernels_serve_more_than_four_joints_and_on_request(rng, monkeypatch):
    assert DiscreteModel(random_arm(5, rng), 0.032).kernels is sized_kernels.GENERAL
    monkeypatch.setenv(sized_kernels.CHOICE, "general")
    assert DiscreteModel(random_arm(2, rng), 0.032).kernels is sized_kernels.GENERAL


def test_the_generated_source_fixes_the_structure_and_keeps_the_arithmetic():
    model = DiscreteModel(random_arm(3, np.random.default_rng(0), "acceleration"), 0.032)
    kind, mode, _, free, known, inp, n = model.model_arguments
    source = sized_kernels.generated_source(sized_kernels.Structure.of(kind, mode, free, known, inp, n))
    assert "kind = 0\nmode = 1\nfree = np.array([1, 2], dtype=np.int64)\nknown = np.array([0], dtype=np.int64)" \
        in source
    compile(source, "generated", "exec")  # valid Python
    assert "def rollout(_kind, _mode, params, _free, _known, _inp, _n," in source


def no_inputs(config: ua.ExperimentConfig, motion_plan, y: np.ndarray) -> tuple[np.ndarray, dict]:
    """NO's inputs from the measurements ``y`` (up to a failed prediction) and its statistics."""
    controller = make_controller("no", config, motion_plan)
    u = []
    try:
        for k in range(len(y) - 1):
            u.append(controller.step(k, y[k]))
    except RolloutError:  # the prediction f(y_k, u_k) has no rollout
        pass
    return np.array(u), controller.statistics()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_vi_b_2link.yaml", "paper_vi_a_3link.yaml"])
@pytest.mark.parametrize("limited", [False, True], ids=["shipped", "limited"])
def test_nos_compiled_sample_gives_the_python_iterations_inputs_to_the_last_bit(name, limited):
    """No time budget: one compiled call per sample; a budget too long to bind: the Python loop over
    compiled LM chunks. Replayed on the closed loop's measurements, the two give the same inputs and
    statistics, bit for bit; also with an input limit that binds and the paper's start (eq. 19 always)."""
    config, motion_plan = paper_plan(name)
    settings = ["controllers.no.start=el"] if limited else []
    if limited:  # 80 % of the plan's largest input
        bound = InputLimits(0.8 * np.abs(motion_plan.u_samples).max(axis=0))
        motion_plan = replace(motion_plan, feedforward=replace(motion_plan.feedforward, limits=bound))
    config = ua.load_config(CONFIGS / name, settings)
    y = run_experiment(config, motion_plan, ["no"]).runs["no"].y
    compiled = no_inputs(config, motion_plan, y)
    python = no_inputs(ua.load_config(CONFIGS / name, [*settings, "controllers.no.time_budget=1e9"]),
                       motion_plan, y)
    np.testing.assert_array_equal(compiled[0], python[0])
    for key in ("iterations", "residual_before", "residual_after", "horizon", "fallbacks"):
        np.testing.assert_array_equal(compiled[1][key], python[1][key], err_msg=key)
    assert compiled[1]["iterations"].sum() > len(y)  # the iterations ran
    if limited:
        assert np.isclose(np.abs(compiled[0]).max(axis=0), bound.input).all()  # the limit binds


def tampered_gains(motion_plan):
    """Infinite gains: eq. (19)'s start has no rollout at a sub-interval's first sample."""
    ys = motion_plan.x_hat[:13] + np.array([0.0, np.deg2rad(-5), 0.0, 0.0])
    return replace(motion_plan, gains=[replace(g, R=np.full_like(g.R, np.inf)) for g in motion_plan.gains]), ys


def tampered_measurement(motion_plan):
    """A measurement so fast that no start has a rollout from it."""
    ys = motion_plan.x_hat[:13].copy()
    ys[0, 2:] = 1e300
    return motion_plan, ys


@pytest.mark.parametrize("tamper, passed", [(tampered_gains, 1), (tampered_measurement, 3)])
def test_the_compiled_sample_passes_over_starts_without_rollout_as_the_python_path(tamper, passed):
    """eq. (19) unusable: its start is passed over for ``u_hat`` (one fallback at each sub-interval's first
    sample); nothing usable: the last input is held (three passed over, no iterations, infinite residuals).
    The compiled sample counts and computes as the Python path does."""
    config, motion_plan = paper_plan("paper_vi_b_2link.yaml")
    config = ua.load_config(CONFIGS / "paper_vi_b_2link.yaml", ["controllers.no.start=el"])
    motion_plan, ys = tamper(motion_plan)
    compiled = no_inputs(config, motion_plan, ys)
    python = no_inputs(ua.load_config(CONFIGS / "paper_vi_b_2link.yaml",
                                      ["controllers.no.start=el", "controllers.no.time_budget=1e9"]), motion_plan, ys)
    np.testing.assert_array_equal(compiled[0], python[0])
    for key in ("iterations", "residual_before", "residual_after", "horizon", "fallbacks"):
        np.testing.assert_array_equal(compiled[1][key], python[1][key], err_msg=key)
    fallbacks = compiled[1]["fallbacks"]
    if passed == 3:  # nor has the prediction of sample 1: the run ends
        assert len(compiled[0]) == 0 and fallbacks[0] == 3 and compiled[1]["iterations"][0] == 0
        assert np.isinf(compiled[1]["residual_after"][0])
    else:
        m_S = motion_plan.timing.m_S
        assert len(compiled[0]) == 12 and fallbacks[0] == fallbacks[m_S] == 1 and fallbacks[1] == 0


def test_a_pickled_model_finds_its_kernels_again_instead_of_carrying_them():
    """Planning's and a sweep's worker processes receive models by pickle: a dispatcher pickled by value would
    compile afresh in every worker (seconds per process); the model is rebuilt from its settings instead."""
    model = DiscreteModel(random_arm(2, np.random.default_rng(1), "acceleration"), 0.032)
    copy = pickle.loads(pickle.dumps(model))
    assert copy == model and copy.kernels.rollout is model.kernels.rollout
    assert b"no_sample" not in pickle.dumps(model)


_CACHE_FOLDER = """
from underact_cli.core.models import scratch
from numba.core.caching import CacheImpl
kernels = scratch.compiled_sources()[0]
for cls in CacheImpl._locator_classes:
    locator = cls.from_function(scratch.drop_stale_cache, str(kernels))
    if locator is not None:
        break
print(locator.get_cache_path())
"""


def test_compiled_code_cached_before_its_sources_changed_is_dropped(tmp_path):
    """numba keys a cached function by its own file only; the compiled modules' cache goes where a source it
    inlines or calls changed (a stamp of all their sources' hash beside the cache), and nothing else does."""
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}

    def run(code: str) -> str:
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
        assert proc.returncode == 0, proc.stderr
        return proc.stdout.strip()

    folder = Path(run(_CACHE_FOLDER))
    stamp = folder / "compiled_sources.sha256"
    digest = stamp.read_text()
    stale, other = folder / "kernels.rollout-1.py311.1.nbc", folder / "elsewhere.f-1.py311.nbi"
    for path in (stale, other):
        path.write_bytes(b"cached")
    run("import underact_cli.core.models.scratch")  # the stamp matches: the cache stays
    assert stale.exists()
    stamp.write_text("a hash of other sources")
    run("import underact_cli.core.models.scratch")
    assert not stale.exists() and other.exists() and stamp.read_text() == digest
