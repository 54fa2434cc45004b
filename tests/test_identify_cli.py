"""``underact identify`` end to end: recordings of a simulated arm with known parameters and noise identified back
(held-out torques predicted to the noise, the prior far off), its config loading as a hand-written one, result
files read as recordings, and every bad input refused in one line with nothing written."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

import underact_cli as ua
from underact_cli.config.yaml_input import read_yaml
from underact_cli.core import identification as ident
from underact_cli.core.signals import FilterSettings
from underact_cli.storage import recordings, save_plan, save_simulation

from .conftest import CONFIGS, assert_one_line_error, invoke, leaves_nothing, paper_plan

HARDWARE = CONFIGS / "benchmarks" / "hardware_c1.yaml"
DT = 0.002  # s, the benchmark's recordings' sample time
TORQUE_NOISE = 0.02  # N m


def _truth() -> ua.PlanarArm:
    """The arm that made the recordings: design C.1 as model_1.0 states it, both motors driven."""
    arm = ua.load_config(HARDWARE).build_robot()
    return replace(arm, links=tuple(replace(link, active=True) for link in arm.links))


def _recording(path: Path, seed: int, seconds: float = 8.0, still: int | None = None) -> Path:
    """A generic CSV of the true arm moving along a sum of sines (joint ``still`` held at rest), its torques by
    the model's inverse dynamics with noise, its angles with encoder-like noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, DT)
    amplitude = rng.uniform(0.3, 0.8, (1, 2, 4))
    frequency = rng.uniform(0.2, 1.6, (1, 2, 4)) * 2 * np.pi
    phase = rng.uniform(0, 2 * np.pi, (1, 2, 4))
    arg = frequency * t[:, None, None] + phase
    q = np.sum(amplitude * np.sin(arg), -1) + np.array([-np.pi / 2, 0.0])
    qd = np.sum(amplitude * frequency * np.cos(arg), -1)
    qdd = -np.sum(amplitude * frequency**2 * np.sin(arg), -1)
    if still is not None:
        q[:, still], qd[:, still], qdd[:, still] = q[0, still], 0.0, 0.0
    arm = _truth()
    tau = ident.regressor(arm, q, qd, qdd) @ ident.physical_parameters(arm) + rng.normal(0, TORQUE_NOISE, q.shape)
    encoder = rng.normal(0, 1e-4, q.shape)
    if still is not None:
        encoder[:, still] = 0.0  # an encoder at rest reads one count
    columns = np.column_stack([t, q + encoder, tau])
    path.write_text("time,q1,q2,tau1,tau2\n" + "".join(",".join(f"{v:.10g}" for v in row) + "\n" for row in columns))
    return path


def _prior(folder: Path) -> Path:
    """The hardware config with the arm's masses 20 % heavier, inertias 20 % lower and friction doubled."""
    data = read_yaml(HARDWARE)
    for link in data["robot"]["links"]:
        link.update(mass=1.2 * link["mass"], inertia=0.8 * link["inertia"], viscous=2 * link["viscous"],
                    dry=2 * link["dry"])
    path = folder / "prior.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def lab(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("identify")
    return {"train": _recording(folder / "train.csv", 1), "holdout": _recording(folder / "holdout.csv", 2),
            "prior": _prior(folder), "folder": folder}


def test_a_simulated_arm_is_identified_back_and_its_config_runs_as_a_hand_written_one(lab, tmp_path):
    out = tmp_path / "identified.yaml"
    proc = invoke("identify", str(lab["train"]), "--holdout", str(lab["holdout"]), "--robot", str(lab["prior"]),
                  "-o", str(out), "--format", "json", "--plots", str(tmp_path / "plots"))
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    held = recordings.read_recording(lab["holdout"], 2)
    exact = ident.regression(_truth(), held.t, held.q, held.tau, FilterSettings())  # what the noise leaves
    truth_rms = np.sqrt(np.mean((exact.tau - exact.Y @ ident.physical_parameters(_truth())) ** 2))
    assert truth_rms < TORQUE_NOISE and report["holdout"]["torque_rms"] < 1.05 * truth_rms
    assert report["prior"]["holdout"]["torque_rms"] > 5 * report["holdout"]["torque_rms"]
    assert len(report["holdout"]["per_joint"]) == 2 and report["prior"]["train"]["torque_rms"] > 0
    assert report["holdout"]["replay_deg"]["0.5"] < report["prior"]["holdout"]["replay_deg"]["0.5"]
    assert report["parameters"]["mass_1"]["status"] == "unseen"
    assert report["parameters"]["mass_1"]["identified"] == report["parameters"]["mass_1"]["prior"]
    assert report["parameters"]["mass_2"]["status"] == "combined"
    truth = dict(zip(ident.parameter_names(_truth()), ident.physical_parameters(_truth())))
    for name in ("first_moment_2", "joint_inertia_2", "dry_1", "dry_2", "motor_inertia"):
        assert report["parameters"][name]["identified"] == pytest.approx(truth[name], rel=0.05), name
    text = out.read_text()
    assert str(lab["train"]) in text.splitlines()[1] and text.startswith("# The robot identified by underact")
    config = ua.load_config(out)  # as plan, simulate and sweep load it
    assert config.name == "hardware_c1_identified" and config.robot.motor_inertia == pytest.approx(
        truth["motor_inertia"], rel=0.05)
    arm = config.build_robot()
    r = ident.regression(arm, held.t, held.q, held.tau, FilterSettings())
    predicted = r.Y @ ident.physical_parameters(arm)
    assert np.sqrt(np.mean((r.tau - predicted) ** 2)) == pytest.approx(report["holdout"]["torque_rms"], rel=1e-6)
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == ["torques_01_train.png",
                                                                      "torques_02_holdout.png"]


def test_the_table_names_both_models_and_the_unidentifiable_parameters(lab):
    proc = invoke("identify", str(lab["train"]), "--robot", str(lab["prior"]), "--fix", "motor_inertia")
    assert proc.returncode == 0, proc.stderr
    for fragment in ("Torque error, RMS [N m]", "identified", "prior", "moves nothing: the prior's",
                     "only within", "fixed", "Base parameters (condition number"):
        assert fragment in proc.stdout, fragment
    assert "held out" not in proc.stdout


def _csv(path: Path, header: list[str], rows: np.ndarray) -> Path:
    path.write_text(",".join(header) + "\n" + "".join(",".join(f"{v:.10g}" for v in r) + "\n" for r in rows))
    return path


def _edited(lab: dict[str, Path], folder: Path, edit) -> Path:
    rows = np.loadtxt(lab["train"], delimiter=",", skiprows=1)
    header, rows = edit(["time", "q1", "q2", "tau1", "tau2"], rows)
    return _csv(folder / "bad.csv", header, rows)


@pytest.mark.parametrize(("edit", "message"), [
    (lambda h, r: (h[:-1], r[:, :-1]), "bad.csv: no column 'tau2'"),
    (lambda h, r: (h, np.where(np.arange(len(r))[:, None] == 40, np.nan, r)), "bad.csv: row 42 holds a value"),
    (lambda h, r: (h, np.vstack([r[:10], r[5:]])), "bad.csv: time runs back or stands still at row 12"),
    (lambda h, r: (h, r[:60]), "bad.csv: 60 samples; identification needs at least 100"),
    (lambda h, r: (h, r[:110]), "bad.csv: time: 0.218 s of recording leave 10 samples after trimming 0.1 s"),
], ids=["missing column", "NaN row", "time running back", "too few samples", "shorter than the trims"])
def test_a_bad_recording_is_one_line_naming_the_file_and_nothing_is_written(lab, tmp_path, edit, message):
    bad = _edited(lab, tmp_path, edit)
    with leaves_nothing(tmp_path):
        proc = invoke("identify", str(bad), "--robot", str(lab["prior"]), "-o", str(tmp_path / "out.yaml"),
                      "--plots", str(tmp_path / "plots"))
    assert_one_line_error(proc, message)


def test_a_motion_that_leaves_a_parameter_unexcited_is_refused_naming_it(lab, tmp_path):
    still = _recording(tmp_path / "still.csv", 3, still=1)  # the elbow never moves: its friction is unseen
    with leaves_nothing(tmp_path):
        proc = invoke("identify", str(still), "--robot", str(lab["prior"]), "-o", str(tmp_path / "out.yaml"))
    assert_one_line_error(proc, "still.csv: the recordings do not excite", "viscous_2", "--fix")


@pytest.mark.parametrize(("args", "message"), [
    (["--robot", str(CONFIGS / "paper_vi_a_3link.yaml")], "no column 'q3' (a generic recording of 3 joints"),
    (["--robot", str(CONFIGS / "cart_pole_transfer.yaml")], "robot.kind cart_pole: identification takes a planar"),
    (["--fix", "viscosity_1"], "--fix: no parameter 'viscosity_1'"),
    (["--cutoff", "400"], "cutoff: 400 Hz is not between 0 and the Nyquist frequency 250 Hz"),
    (["--format", "yaml"], "--format: expected one of table, json"),
], ids=["another number of joints", "not an arm", "unknown parameter", "cutoff", "format"])
def test_a_robot_or_setting_identification_cannot_take_is_one_line(lab, tmp_path, args, message):
    robot = [] if "--robot" in args else ["--robot", str(lab["prior"])]
    with leaves_nothing(tmp_path):
        proc = invoke("identify", str(lab["train"]), *robot, *args, "-o", str(tmp_path / "out.yaml"))
    assert_one_line_error(proc, message)


def test_a_simulation_result_is_read_as_one_recording_per_run(tmp_path):
    """Each run: the measured angles at the controller's samples, the applied torques on the active joints and
    zero on the passive ones; a plan file, an unknown run and another number of joints are refused."""
    config, motion_plan = paper_plan("paper_vi_a_3link.yaml")
    config = ua.load_config(CONFIGS / "paper_vi_a_3link.yaml", ["simulation.controllers=[ff, el]"])
    result = ua.run_experiment(config, motion_plan)
    path = tmp_path / "sim.h5"
    save_simulation(path, config, "paper_vi_a_3link.yaml", result.plan, result.plant, result.x0,
                    list(result.runs.values()))
    both = recordings.read_recordings(path, 3)
    assert [r.source for r in both] == [f"{path}:ff", f"{path}:el"]
    (el,) = recordings.read_recordings(f"{path}:el", 3)
    run = result.runs["el"]
    np.testing.assert_array_equal(el.q, run.y[:-1, :3])
    active = [link.active for link in config.build_robot().links]
    np.testing.assert_array_equal(el.tau[:, active], run.u)
    assert np.all(el.tau[:, [not a for a in active]] == 0.0)
    with pytest.raises(ua.UnderactError, match="no run 'no' \\(it holds ff, el\\)"):
        recordings.read_recordings(f"{path}:no", 3)
    with pytest.raises(ua.UnderactError, match="its robot has 3 joints, the --robot config 2"):
        recordings.read_recordings(path, 2)
    plan_file = tmp_path / "plan.h5"
    save_plan(plan_file, config, "paper_vi_a_3link.yaml", motion_plan)
    with pytest.raises(ua.UnderactError, match="a plan file holds no runs"):
        recordings.read_recordings(plan_file, 3)
