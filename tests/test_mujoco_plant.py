"""MuJoCo as the plant: its model of each arm against ours (mass matrix, bias forces, accelerations), the
feedforward replayed on both plants, and the paper's closed loops on either plant."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from underact_cli.config.experiment import load_config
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
    from underact_cli.runtime.experiment import plan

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
    from underact_cli.runtime.experiment import run_experiment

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
            "from underact_cli.cli.app import main\n"
            f"sys.argv = ['underact', 'validate', {config!r}, '--set', 'perturbations.plant.engine=mujoco']\n"
            "main()")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.strip().endswith("perturbations.plant.engine: mujoco needs MuJoCo, not installed here: "
                                        "pip install 'underact[mujoco]'"), proc.stderr


# -- arms from MJCF ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("gravity", [0.0, 9.81])
def test_an_arms_own_mjcf_reads_back_as_the_arm(tmp_path, gravity):
    from underact_cli.core.mujoco_plant import arm_mjcf
    from underact_cli.robots.mjcf import read_mjcf

    arm = random_arm(4, np.random.default_rng(7), gravity=gravity)
    path = tmp_path / "arm.xml"
    path.write_text(arm_mjcf(arm, 0.002))
    chain = read_mjcf(path)
    assert chain.gravity == gravity and [j.offset for j in chain.joints] == [0.0] * 4
    for ours, read in zip(arm.links, chain.links):
        for key in ("length", "mass", "com", "com_offset", "inertia", "viscous", "dry"):
            assert getattr(read, key) == pytest.approx(getattr(ours, key), abs=1e-15), key
        assert read.active == ours.active


@pytest.mark.parametrize("name, tip, passive", [("THREE_LINK", None, "j2"), ("FOUR_LINK", "payload", "j3")])
def test_mujocos_reading_of_a_urdf_is_ours(tmp_path, rng, name, tip, passive):
    """MuJoCo loads the URDF itself (its fixed links fused into their parents, so the last link's line runs to
    its centre of mass): every parameter but that line's agrees, and the arms' M(q) and gravity agree in the
    file's angles."""
    from underact_cli.robots.mjcf import read_mjcf
    from underact_cli.robots.urdf_chain import read_chain

    from . import test_urdf

    path = tmp_path / "arm.urdf"
    path.write_text(getattr(test_urdf, name))
    ours, theirs = read_chain(path, tip=tip), read_mjcf(path, passive=[passive])
    assert theirs.gravity == pytest.approx(ours.gravity)
    for a, b in zip(ours.links[:-1], theirs.links[:-1]):
        for key in ("length", "mass", "com", "com_offset", "inertia", "viscous", "dry", "active"):
            assert getattr(b, key) == pytest.approx(getattr(a, key), abs=1e-14), key
    arms = [PlanarArm(c.links, gravity=c.gravity) for c in (ours, theirs)]
    for _ in range(3):
        q_file = rng.uniform(-np.pi, np.pi, len(ours.links))
        terms = []
        for chain, arm in zip((ours, theirs), arms):
            S, q = np.diag([j.sign for j in chain.joints]), chain.to_planar(q_file)
            terms.append((S @ arm.mass_matrix(q) @ S, S @ arm.gravity_torque(q)))
        np.testing.assert_allclose(terms[1][0], terms[0][0], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(terms[1][1], terms[0][1], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("body, expected", [
    ("<mujoco><worldbody><body><joint type='hinge'/>", "MuJoCo cannot load it"),
    ("<mujoco><worldbody><body name='a'><joint type='slide'/><inertial pos='0 0 0' mass='1' diaginertia='1 1 1'/>"
     "</body></worldbody></mujoco>", "body 'a' has slide; an arm's bodies turn on one hinge each"),
    ("<mujoco><worldbody><body name='a'><joint name='j1' axis='0 0 1'/><inertial pos='0.1 0 0' mass='1' "
     "diaginertia='1 1 1'/><body name='b' pos='0.3 0 0'><joint axis='0 0 1'/><inertial pos='0.1 0 0' mass='1' "
     "diaginertia='1 1 1'/></body><body name='c' pos='0.3 0 0'><joint axis='0 0 1'/><inertial pos='0.1 0 0' "
     "mass='1' diaginertia='1 1 1'/></body></body></worldbody></mujoco>", "the chain branches at body 'a'"),
])
def test_a_bad_mjcf_is_one_line_naming_the_file(tmp_path, body, expected):
    from underact_cli.robots.chain import RobotFileError
    from underact_cli.robots.mjcf import read_mjcf

    path = tmp_path / "arm.xml"
    path.write_text(body)
    with pytest.raises(RobotFileError) as err:
        read_mjcf(path)
    assert str(err.value).startswith(f"{path}: ") and expected in str(err.value) and "\n" not in str(err.value)


def test_a_config_of_kind_mjcf_builds_the_arm_of_its_file(tmp_path):
    from underact_cli.core.mujoco_plant import arm_mjcf

    arm = load_config(CONFIGS / "paper_vi_b_2link.yaml").build_robot()
    (tmp_path / "arm.xml").write_text(arm_mjcf(arm, 0.002))
    config = tmp_path / "arm.yaml"
    config.write_text("name: a\nrobot: {kind: mjcf, file: arm.xml, input: acceleration}\n"
                      "motion: {start: [0, 0], goal: [90, 45]}\ntiming: {T: 0.384, m: 6, a: 2, m_S: 6}\n"
                      "controllers: {el: {mu: 0.03}, no: {mu: 0.01}}\n")
    built = load_config(config).build_robot()
    q, qd = np.array([0.3, -0.7]), np.array([1.0, 0.5])
    np.testing.assert_allclose(built.mass_matrix(q), arm.mass_matrix(q), rtol=1e-14)
    np.testing.assert_allclose(built.bias(q, qd), arm.bias(q, qd), rtol=1e-14)


def test_the_robots_own_urdf_as_mujocos_plant_moves_as_our_plant(tmp_path):
    """perturbations.plant.model: file: MuJoCo compiles the URDF itself (in the file's angles, its fixed links
    fused); with dry friction off, FF and EL follow the same trajectory on it, on MuJoCo's model of the
    extracted parameters and on our plant, to 1e-9 rad."""
    from underact_cli.runtime.experiment import plan, run_experiment

    from .conftest import ROOT

    config = ROOT / "examples" / "urdf_arm" / "three_link.yaml"
    no_dry = [f"robot.friction.{joint}.viscous={b}" for joint, b in (("shoulder", 0.05), ("elbow", 0.002),
                                                                      ("wrist", 0.002))]
    motion = plan(load_config(config, no_dry))
    runs = {}
    for engine, model in (("internal", "parameters"), ("mujoco", "parameters"), ("mujoco", "file")):
        cfg = load_config(config, [*no_dry, "simulation.controllers=[ff, el]", f"perturbations.plant.engine={engine}",
                                   f"perturbations.plant.model={model}"])
        runs[engine, model] = run_experiment(cfg, motion).runs
    for name in ("ff", "el"):
        ours = runs["internal", "parameters"][name].x
        assert np.ptp(ours[:, 0]) > 1.0
        for key in (("mujoco", "parameters"), ("mujoco", "file")):
            np.testing.assert_allclose(runs[key][name].x, ours, rtol=0, atol=1e-9, err_msg=f"{name} {key}")


def test_a_plant_model_file_refuses_what_it_cannot_apply():
    from underact_cli.errors import ConfigError

    from .conftest import ROOT

    config = ROOT / "examples" / "urdf_arm" / "three_link.yaml"
    cases = {"perturbations.plant.model=file": "perturbations.plant.model: file needs engine: mujoco",
             "perturbations.plant.offset.length=0.01": "perturbations.plant.offset.length: not with plant.model: file"}
    for override, expected in cases.items():
        extra = [] if "needs engine" in expected else ["perturbations.plant.engine=mujoco",
                                                        "perturbations.plant.model=file"]
        with pytest.raises(ConfigError) as err:
            load_config(config, [*extra, override])
        assert expected in str(err.value)
    with pytest.raises(ConfigError) as err:
        load_config(CONFIGS / "paper_vi_b_2link.yaml", ["perturbations.plant.engine=mujoco",
                                                        "perturbations.plant.model=file"])
    assert "needs a robot read from one" in str(err.value)
