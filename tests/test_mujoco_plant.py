"""MuJoCo as the plant: its model of each arm against ours (mass matrix, bias forces, accelerations), the
feedforward replayed on both plants, and the paper's closed loops on either plant."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from underact_cli.config import load_config
from underact_cli.core.models import PlanarArm, forward_dynamics

from .conftest import CONFIGS, random_arm

mujoco = pytest.importorskip("mujoco", reason="MuJoCo is the optional extra underact[mujoco] (in test)")

from underact_cli.core.mujoco_plant import MujocoArm  # noqa: E402

DOUBLE_PENDULUM = """name: dp
robot: {kind: urdf, file: %s, inertia_about: joint}
motion: {start: [-90, 0], goal: [-60, -20]}
timing: {T: 0.2, m: 6, a: 2, m_S: 5}
controllers: {el: {mu: 0.001}, no: {mu: 0.01}}
"""


def _without_dry(arm: PlanarArm) -> PlanarArm:
    return replace(arm, links=tuple(replace(link, dry=0.0) for link in arm.links))


def _arms(tmp_path) -> dict[str, PlanarArm]:
    from .test_urdf import DATA

    config = tmp_path / "dp.yaml"
    config.write_text(DOUBLE_PENDULUM % (DATA / "pendubot.urdf"))
    return {"VI-A": load_config(CONFIGS / "paper_vi_a_3link.yaml").build_robot(),
            "VI-B": load_config(CONFIGS / "paper_vi_b_2link.yaml").build_robot().with_input_mode("torque"),
            "4-link, centres of mass off the lines, gravity": random_arm(4, np.random.default_rng(4), gravity=9.81),
            "double pendulum (URDF)": load_config(config).build_robot()}


def test_mujocos_mass_matrix_bias_and_accelerations_are_ours(tmp_path, rng):
    """At random states and torques, to 1e-10 relative (dry friction off: MuJoCo's is a constraint force)."""
    for name, arm in _arms(tmp_path).items():
        arm = _without_dry(arm)
        engine = MujocoArm(arm, 0.002)
        for _ in range(5):
            x = np.concatenate([rng.uniform(-np.pi, np.pi, arm.n), rng.normal(0.0, 2.0, arm.n)])
            tau = rng.normal(size=arm.n_u)
            M, bias, qdd = engine.dynamics(x, tau)
            q, qd = x[:arm.n], x[arm.n:]
            ours = forward_dynamics(arm, q, qd, tau)
            np.testing.assert_allclose(M, arm.mass_matrix(q), rtol=1e-10, atol=1e-10 * np.abs(M).max(), err_msg=name)
            np.testing.assert_allclose(bias, arm.bias(q, qd), rtol=1e-10, atol=1e-10 * np.abs(bias).max(),
                                       err_msg=name)
            np.testing.assert_allclose(qdd, ours, rtol=1e-10, atol=1e-10 * np.abs(ours).max(), err_msg=name)


def _dry_off(config: str) -> list[str]:
    """Overrides that take dry friction out of a paper config's model and plant."""
    n = load_config(CONFIGS / f"{config}.yaml").robot.n
    return [f"robot.links.{i}.dry=0" for i in range(n)] + ["perturbations.plant.offset.dry=0"]


@pytest.fixture(scope="module")
def plans():
    from underact_cli.experiment import plan

    return {name: plan(load_config(CONFIGS / f"{name}.yaml", _dry_off(name)))
            for name in ("paper_vi_a_3link", "paper_vi_b_2link")}


@pytest.mark.parametrize("config", ["paper_vi_a_3link", "paper_vi_b_2link"])
def test_the_feedforward_replayed_on_both_plants_gives_one_trajectory(config, plans):
    """The plan's inputs, open loop from the ideal start, on our RK4 and MuJoCo's at the same step: both are
    RK4 of the same dynamics (VI-B's acceleration input realised at every stage), so they agree to rounding."""
    from underact_cli.core.discretization import DiscreteModel

    arm, motion = load_config(CONFIGS / f"{config}.yaml", _dry_off(config)).build_robot(), plans[config]
    substeps = 16
    h = motion.timing.T_S / substeps
    cells = np.repeat(motion.u_samples, substeps, axis=0)
    ours = DiscreteModel(arm, h, 1).trajectory(motion.x_hat[0], cells)
    theirs = MujocoArm(arm, h).trajectory(motion.x_hat[0], cells)
    assert np.ptp(ours[:, 0]) > 1.0  # it moves
    np.testing.assert_allclose(theirs, ours, rtol=0, atol=1e-9)


@pytest.mark.parametrize("config", ["paper_vi_a_3link", "paper_vi_b_2link"])
def test_the_papers_closed_loops_on_mujoco_end_where_they_end_on_our_plant(config, plans):
    """FF, EL and NO with dry friction off: the same final errors to 0.01 deg, or the same divergence."""
    from underact_cli.experiment import run_experiment

    runs = {}
    for engine in ("internal", "mujoco"):
        cfg = load_config(CONFIGS / f"{config}.yaml", [*_dry_off(config), f"perturbations.plant.engine={engine}"])
        runs[engine] = run_experiment(cfg, plans[config]).runs
    for name, ours in runs["internal"].items():
        theirs = runs["mujoco"][name]
        assert theirs.diverged == ours.diverged and theirs.diverged_at == ours.diverged_at, name
        if not ours.diverged:
            np.testing.assert_allclose(np.degrees(theirs.final_error), np.degrees(ours.final_error), atol=0.01,
                                       err_msg=name)


def test_engine_mujoco_where_it_is_not_installed_is_one_line(tmp_path):
    """The check at validation, as a machine without the extra sees it (the module hidden)."""
    import subprocess
    import sys

    config = str(CONFIGS / "paper_vi_b_2link.yaml")
    code = ("import sys; sys.modules['mujoco'] = None  # import mujoco: ImportError\n"
            "from underact_cli.cli import main\n"
            f"sys.argv = ['underact', 'validate', {config!r}, '--set', 'perturbations.plant.engine=mujoco']\n"
            "main()")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.strip().endswith("perturbations.plant.engine: mujoco needs MuJoCo, not installed here: "
                                        "pip install 'underact[mujoco]'"), proc.stderr
