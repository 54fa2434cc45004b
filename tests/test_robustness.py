"""The double-pendulum benchmark's robustness score (core/robustness.py): against the published robustness
leaderboard v2 (tests/data/leaderboard/robustness_v2.json, SOURCE.md) and the rule's edge cases."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from underact_cli.core import robustness as rb
from underact_cli.core.plant import joint_inertias

PUBLISHED = json.loads((Path(__file__).parent / "data" / "leaderboard" / "robustness_v2.json").read_text())
#: The published scores.yml's names of our groups.
THEIR_NAMES = {"model": "model", "velocity_noise": "measurement_noise", "torque_noise": "u_noise",
               "responsiveness": "u_responsiveness", "delay": "delay", "perturbations": "perturbation"}
ENTRIES = [(robot, name) for robot in ("pendubot", "acrobot") for name in sorted(PUBLISHED[robot]["entries"])]


def _groups(successes: dict) -> dict[str, list[list[bool]]]:
    """The published successes as groups of tested values, each value its repetitions' successes."""
    runs = lambda text: [c == "1" for c in text]  # noqa: E731
    return {"model": [[s] for text in successes["model"].values() for s in runs(text)],
            "velocity_noise": [runs(t) for t in successes["velocity_noise"]],
            "torque_noise": [runs(t) for t in successes["torque_noise"]],
            **{g: [[s] for s in runs(successes[g])] for g in ("responsiveness", "delay", "perturbations")}}


@pytest.mark.parametrize("robot, name", ENTRIES)
def test_the_published_robustness_leaderboard_v2_is_reproduced_from_its_runs(robot, name):
    """14 entries (7 pendubot, 7 acrobot): each group's score as their scores.yml, the overall one as their
    leaderboard's (to its three decimals)."""
    entry = PUBLISHED[robot]["entries"][name]
    groups = _groups(entry["successes"])
    assert tuple(groups) == rb.GROUPS_V2 and [len(v) for v in groups.values()] == [210, 21, 21, 21, 21, 50]
    scores, overall = rb.robustness_scores(groups)
    for group, score in scores.items():
        assert score == pytest.approx(entry["scores"][THEIR_NAMES[group]], rel=1e-15), group
    assert round(overall, 3) == pytest.approx(entry["overall"], abs=1e-12)


@pytest.mark.parametrize("robot", ["pendubot", "acrobot"])
def test_the_published_scores_shown_beside_ours_are_those_of_their_runs(robot):
    """``underact score SWEEP --published ROBOT``'s rows: each entry's groups as its runs' successes score them and
    its overall score as the leaderboard's."""
    from underact_cli.analysis.robustness import published_scores

    shown = published_scores(robot)
    assert set(shown) == {f"{name} (published)" for name in PUBLISHED[robot]["entries"]}
    for name, entry in PUBLISHED[robot]["entries"].items():
        groups, overall = shown[f"{name} (published)"]
        scores, _ = rb.robustness_scores(_groups(entry["successes"]))
        assert groups == pytest.approx(scores, rel=1e-15) and overall == entry["overall"]


def test_a_value_passes_on_more_than_half_of_its_repetitions():
    assert rb.value_passes([True]) and not rb.value_passes([False])
    assert not rb.value_passes([True] * 5 + [False] * 5)  # half is not more than half
    assert rb.value_passes([True] * 6 + [False] * 4)
    assert rb.group_score([[True], [False], [True, True, False], [True, False]]) == 0.5
    scores, overall = rb.robustness_scores({"a": [[True]], "b": [[False], [True], [True], [True]]})
    assert scores == {"a": 1.0, "b": 0.75} and overall == 0.875
    for empty in ([], [[]]):
        with pytest.raises(ValueError):
            rb.group_score(empty)


# -- the protocol's model axes: the benchmark's parameterisation ------------------------------------------
BENCHMARK = Path(__file__).parents[1] / "configs" / "benchmarks" / "pendubot_swingup.yaml"
#: Each model axis as an override of ours and the parameter of theirs it changes, with their rule: their
#: m1 r1 and m2 r2 axes move the centre of mass (r = value / m), every inertia about its joint stays.
AXES = {"m1r1": ("scale.com=[{s}, 1]", "r1"), "I1": ("scale.inertia=[{s}, 1]", "I1"),
        "m2r2": ("scale.com=[1, {s}]", "r2"), "m2": ("scale.mass=[1, {s}]", "m2"),
        "I2": ("scale.inertia=[1, {s}]", "I2")}


@pytest.mark.parametrize("axis", sorted(AXES))
@pytest.mark.parametrize("s", [0.75, 1.25])
def test_the_model_axes_perturb_the_plant_as_the_benchmark_does(axis, s, rng):
    """With ``inertia_about: joint`` a plant scaled on one of the protocol's model axes has the benchmark's
    equations of motion of its parameters so changed (tests/test_urdf.py's statement of them), to 1e-12."""
    import yaml

    from underact_cli import load_config
    from underact_cli.runtime.experiment import build_plant

    from .test_urdf import DATA, _benchmark_model

    override, theirs = AXES[axis]
    cfg = load_config(BENCHMARK, ["perturbations.plant.inertia_about=joint",
                                  "perturbations.plant." + override.format(s=s)])
    arm = build_plant(cfg).model.robot
    p = dict(yaml.safe_load((DATA / "model_parameters.yml").read_text()), Ir=0.0)
    p[theirs] *= s
    for _ in range(5):
        q_theirs, qd = rng.uniform(-np.pi, np.pi, 2), rng.normal(0.0, 3.0, 2)
        M, coriolis, G, _ = _benchmark_model(p, q_theirs, qd, np.zeros(2))
        q = q_theirs + [-np.pi / 2, 0.0]
        np.testing.assert_allclose(arm.mass_matrix(q), M, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(arm.coriolis(q, qd), coriolis, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(arm.gravity_torque(q), -G, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("robot", ["pendubot", "acrobot"])
def test_the_motor_inertia_gives_the_benchmarks_equations_in_the_compiled_plant(robot, rng):
    """Its motor-inertia axis at its end (Ir = 1e-4 kg m^2, gear ratio 6): our plant's M(q) is the benchmark's
    (its rotors' term Ir [[gr^2 + 1, -gr], [-gr, gr^2]]), and one RK4 step of the compiled plant is one of the
    benchmark's equations, to 1e-12; the controllers' model keeps none of it."""
    import yaml

    from underact_cli import load_config
    from underact_cli.core.discretization import DiscreteModel
    from underact_cli.runtime.experiment import build_plant

    from .test_urdf import DATA, _benchmark_model

    cfg = load_config(BENCHMARK.with_name(f"{robot}_swingup.yaml"),
                      ["perturbations.plant.motor_inertia=1e-4", "perturbations.plant.gear_ratio=6"])
    arm = build_plant(cfg).model.robot
    assert cfg.build_robot().motor_inertia == 0.0
    p = dict(yaml.safe_load((DATA / "model_parameters.yml").read_text()), Ir=1e-4, gr=6.0)
    offsets, h, active = np.array([-np.pi / 2, 0.0]), 0.002, arm.active

    def theirs(x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return np.r_[x[2:], _benchmark_model(p, x[:2] - offsets, x[2:], tau)[3]]

    step = DiscreteModel(arm, h, 1)
    for _ in range(5):
        x = np.r_[rng.uniform(-np.pi, np.pi, 2), rng.normal(0.0, 3.0, 2)]
        tau = np.zeros(2)
        tau[active] = rng.normal(0.0, 3.0, len(active))
        np.testing.assert_allclose(arm.mass_matrix(x[:2]), _benchmark_model(p, x[:2] - offsets, x[2:], tau)[0],
                                   rtol=1e-12, atol=1e-15)
        k1 = theirs(x, tau)
        k2 = theirs(x + h / 2 * k1, tau)
        k3 = theirs(x + h / 2 * k2, tau)
        k4 = theirs(x + h * k3, tau)
        np.testing.assert_allclose(step.step(x, tau[active]), x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), rtol=1e-12,
                                   atol=1e-12)


def test_negative_friction_is_refused_unless_asked_for():
    """The protocol's damping and friction axes reach -0.1 N m s and -0.2 N m: the plant then feeds energy in,
    which a config must ask for; the friction law keeps its sign."""
    from underact_cli import load_config
    from underact_cli.errors import ConfigError
    from underact_cli.runtime.experiment import build_plant

    with pytest.raises(ConfigError, match=r"offset\.viscous: makes the plant's link 1 viscous -0\.1; it must be "
                                          r"non-negative \(or set perturbations\.plant\.negative_friction: true\)"):
        load_config(BENCHMARK, ["perturbations.plant.offset.viscous=[-0.1, 0]"])
    cfg = load_config(BENCHMARK, ["perturbations.plant.offset.viscous=[-0.1, 0.05]",
                                  "perturbations.plant.offset.dry=[0, -0.2]",
                                  "perturbations.plant.negative_friction=true"])
    arm = build_plant(cfg).model.robot
    qd = np.array([2.0, 3.0])
    np.testing.assert_allclose(arm.friction(qd), [-0.2, 0.15 - 0.2 * np.tanh(3.0 / arm.friction_smoothing)], rtol=1e-15)


def test_inertia_about_the_joints_is_refused_where_it_cannot_hold():
    from underact_cli import load_config
    from underact_cli.errors import ConfigError

    with pytest.raises(ConfigError, match="makes the plant's link 1 inertia about its joint -0.008"):
        load_config(BENCHMARK, ["perturbations.plant.inertia_about=joint",
                                "perturbations.plant.offset.inertia=[-0.04, 0]"])
    with pytest.raises(ConfigError, match="inertia_about: joint is a planar arm's parameterisation"):
        load_config(BENCHMARK.parents[1] / "cart_pole_transfer.yaml", ["perturbations.plant.inertia_about=joint"])


# -- robustness sweeps: repeated values, groups, the score of a sweep file --------------------------------
VI_B = str(Path(__file__).parents[1] / "configs" / "paper_vi_b_2link.yaml")
AXES_OF_A_SWEEP = [
    {"key": "perturbations.noise.velocity", "values": [0.0, 300.0], "repeat": 3, "group": "sensing"},
    {"key": "perturbations.motor.responsiveness", "values": [0.3, 1.7]},
    {"key": "perturbations.initial_error.1", "values": [5.0], "group": "sensing"}]


def _write_sweep(tmp_path: Path, **body) -> Path:
    import yaml

    data = {"name": "robust", "base": VI_B, "controllers": ["ff", "el"], "combine": "each",
            "axes": AXES_OF_A_SWEEP, "set": ["perturbations.initial_error=[0, 0]", "estimator.kind=none"], **body}
    path = tmp_path / "robust.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_repeated_value_runs_with_seeds_0_1_and_its_group_pools_with_others(tmp_path):
    from underact_cli.sweep import load_sweep

    sweep = load_sweep(_write_sweep(tmp_path))
    assert len(sweep.points) == 2 * 3 + 2 + 1
    assert [p.get("perturbations.seed") for p in sweep.points] == [0, 1, 2, 0, 1, 2, None, None, None]
    assert [c.perturbations.seed for c in sweep.configs[:6]] == [0, 1, 2, 0, 1, 2]
    assert sweep.config.keys[-1] == "perturbations.seed"
    assert sweep.config.tested_values() == {"sensing": [[0, 1, 2], [3, 4, 5], [8]],
                                            "perturbations.motor.responsiveness": [[6], [7]]}


@pytest.mark.parametrize("body, message", [
    ({"combine": "grid"}, "an axis's repeat needs combine: each"),
    ({"axes": [{"key": "perturbations.seed", "values": [1], "repeat": 2}]},
     "repeat_key: the axis's own key"),
])
def test_bad_robustness_sweeps_are_one_line(tmp_path, body, message):
    from underact_cli.errors import ConfigError
    from underact_cli.sweep import load_sweep

    with pytest.raises(ConfigError, match=message):
        load_sweep(_write_sweep(tmp_path, **body))


def test_underact_score_gives_a_sweeps_robustness_by_the_benchmarks_rules(tmp_path):
    """The score of a sweep file: per value the majority of its runs' stored successes, per group the share
    passing, overall their mean; as JSON and as a table; a grid, an unfinished sweep and a run's options
    refused in one line each."""
    from .conftest import run_cli

    path, out = _write_sweep(tmp_path), tmp_path / "robust.h5"
    assert run_cli("sweep", str(path), "-o", str(out)).returncode == 0
    import h5py

    with h5py.File(out, "r") as f:
        success = {c: f[f"points/{c}/success"][()] for c in ("ff", "el")}
    proc = run_cli("score", str(out), "-f", "json")
    assert proc.returncode == 0, proc.stderr
    scored = json.loads(proc.stdout)
    for c, s in success.items():
        sensing = [2 * s[0:3].sum() > 3, 2 * s[3:6].sum() > 3, bool(s[8])]
        groups = {"sensing": sum(sensing) / 3, "perturbations.motor.responsiveness": s[6:8].sum() / 2}
        assert scored[c] == {"groups": pytest.approx(groups), "robustness": pytest.approx(sum(groups.values()) / 2)}
    assert 0 < scored["el"]["robustness"] < scored["ff"]["robustness"] < 1  # EL misses the 5 deg start, as FF
    # the robustness curves: per axis (the repeat's seed none), each value's share of runs that succeed
    from underact_cli.analysis.figures import sweep_figure_specs
    from underact_cli.storage import read_sweep

    spec = next(s for s in sweep_figure_specs(read_sweep(out)) if s.name == "robustness")
    assert len(spec.axes) == 2 * len(AXES_OF_A_SWEEP)
    for series in spec.axes[0].series:  # the velocity noise: 0 and 300 deg/s, three runs each
        s = success[series.label]
        np.testing.assert_array_equal(series.x, [0.0, 300.0])
        np.testing.assert_array_equal(series.y, [s[0:3].mean(), s[3:6].mean()])
    proc = run_cli("score", str(out), "--published", "pendubot")  # its groups are not the leaderboard's
    assert proc.returncode != 0 and "--published: " in proc.stderr and "not the leaderboard's" in proc.stderr
    plots = tmp_path / "plots"
    assert run_cli("report", str(out), "--plots", str(plots)).returncode == 0
    assert (plots / "robustness.png").stat().st_size > 0
    table = run_cli("score", str(out), "--controller", "el")
    assert table.returncode == 0 and "robustness of robust" in table.stdout and "sensing [%]" in table.stdout
    for args, message in ((["--robot", VI_B], "--robot: "), (["--controller", "no"], "holds no run of 'no'")):
        proc = run_cli("score", str(out), *args)
        assert proc.returncode != 0 and message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_staggered_pushes_are_drawn_as_the_benchmarks_pulses():
    """Six pulses in 10 s, at least 1 s apart: each centre 1 s plus a uniform part of (10 - 7) / 6 s after the
    one before (the first after the start), three per joint dealt at random; widths and magnitudes in range."""
    from underact_cli.core.lab import random_pulses

    gaps, first_on_joint_1 = [], 0
    for seed in range(300):
        pulses = random_pulses([3, 3], (0.3, 0.6), (0.5, 5.0), 1.0, 10.0, np.random.default_rng(seed), "staggered")
        assert [sum(p.joint == j for p in pulses) for j in (0, 1)] == [3, 3]
        assert all(0.3 <= p.width <= 0.6 and 0.5 <= abs(p.amplitude) <= 5.0 for p in pulses)
        by_time = sorted(pulses, key=lambda p: p.start + p.width / 2)
        d = np.diff([0.0, *(p.start + p.width / 2 for p in by_time)])
        assert d.min() >= 1.0 and d.max() <= 1.5
        gaps += list(d - 1.0)
        first_on_joint_1 += by_time[0].joint == 0
    assert abs(np.mean(gaps) - 0.25) < 0.012 and abs(np.var(gaps) - 0.5**2 / 12) < 0.002
    assert 110 < first_on_joint_1 < 190  # half of 300, within 4.6 standard deviations


@pytest.mark.parametrize("robot, driven", [("pendubot", 0), ("acrobot", 1)])
def test_pushes_through_the_actuators_act_on_the_driven_joint_alone(robot, driven):
    """The benchmark's plant passes every torque, its pulses too, through its actuator selection matrix
    (``B = diag(1, 0)`` for the pendubot, ``diag(0, 1)`` for the acrobot): with ``pushes.on: actuators`` the
    forces of the same draw are those on the driven joint, and none on the passive one."""
    from underact_cli import load_config
    from underact_cli.runtime.experiment import _pushes

    config = BENCHMARK.with_name(f"{robot}_swingup.yaml")
    draw = ["perturbations.pushes.count=3", "perturbations.pushes.placement=staggered",
            "perturbations.pushes.shape=gaussian", "perturbations.pushes.width=[0.3, 0.6]",
            "perturbations.pushes.amplitude=[0.5, 5.0]", "perturbations.pushes.spacing=1.0",
            "perturbations.pushes.seed=7"]
    every = _pushes(load_config(config, draw))
    through = _pushes(load_config(config, [*draw, "perturbations.pushes.on=actuators"]))
    assert np.count_nonzero(every[:, 1 - driven]) > 0 and np.all(through[:, 1 - driven] == 0.0)
    np.testing.assert_array_equal(through[:, driven], every[:, driven])
    passive_only = [f"perturbations.pushes.pulses=[{{joint: {2 - driven}, start: 4.0, width: 0.3, amplitude: 1.0}}]",
                    "perturbations.pushes.on=actuators"]
    assert _pushes(load_config(config, passive_only)) is None


def test_staggered_pushes_that_cannot_fit_are_one_line():
    from underact_cli import load_config
    from underact_cli.errors import ConfigError

    pushes = ["perturbations.pushes.placement=staggered", "perturbations.pushes.width=[0.3, 0.6]"]
    with pytest.raises(ConfigError, match=r"pushes\.count: 10 pushes 1 s apart \(and from the start\) do not fit"):
        load_config(BENCHMARK, [*pushes, "perturbations.pushes.count=5", "perturbations.pushes.spacing=1.0"])
    with pytest.raises(ConfigError, match=r"pushes\.width: staggered pushes up to 0\.6 s wide need a spacing"):
        load_config(BENCHMARK, [*pushes, "perturbations.pushes.count=3", "perturbations.pushes.spacing=0.2"])


# -- the shipped robustness sweeps are the benchmark's protocol ---------------------------------------------
#: Our model axes by key: the benchmark's parameter, and how it reads from our plant's arm (their inertias
#: about the joints, their Coulomb coefficient cf of cf arctan(100 v) as our c = cf pi / 2).
MODEL_AXES = {
    "perturbations.plant.motor_inertia": ("Ir", lambda arm: arm.motor_inertia),
    "perturbations.plant.scale.com.0": ("m1r1", lambda arm: arm.links[0].mass * arm.links[0].com),
    "perturbations.plant.scale.inertia.0": ("I1", lambda arm: joint_inertias(arm)[0]),
    "perturbations.plant.offset.viscous.0": ("b1", lambda arm: arm.links[0].viscous),
    "perturbations.plant.offset.dry.0": ("cf1", lambda arm: arm.links[0].dry / (np.pi / 2)),
    "perturbations.plant.scale.com.1": ("m2r2", lambda arm: arm.links[1].mass * arm.links[1].com),
    "perturbations.plant.scale.mass.1": ("m2", lambda arm: arm.links[1].mass),
    "perturbations.plant.scale.inertia.1": ("I2", lambda arm: joint_inertias(arm)[1]),
    "perturbations.plant.offset.viscous.1": ("b2", lambda arm: arm.links[1].viscous),
    "perturbations.plant.offset.dry.1": ("cf2", lambda arm: arm.links[1].dry / (np.pi / 2)),
}


@pytest.mark.parametrize("robot", ["pendubot", "acrobot"])
def test_the_shipped_robustness_sweep_is_the_benchmarks_protocol(robot):
    """configs/benchmarks/<robot>_robustness.yaml against the protocol's values as the benchmark published them
    (robustness_v2.json): every model axis's plant parameter in their parameterisation, the noise levels and
    their repetitions, the step responses, the delays, the pulses' distribution, the tolerance, the run's
    length and the plant's step; to 1e-12."""
    from underact_cli.runtime.experiment import build_plant
    from underact_cli.sweep import load_sweep

    protocol = PUBLISHED[robot]["protocol"]
    sweep = load_sweep(BENCHMARK.with_name(f"{robot}_robustness.yaml"))
    tested = sweep.config.tested_values()
    assert {g: len(v) for g, v in tested.items()} == {"model": 10 * 21, "velocity_noise": 21, "torque_noise": 21,
                                                      "responsiveness": 21, "delay": 21, "perturbations": 50}
    assert {len(v) for g in ("velocity_noise", "torque_noise") for v in tested[g]} == {protocol["repetitions"]}
    values = {a.key: a.expand() for a in sweep.config.axes}
    for key, (theirs, read) in MODEL_AXES.items():
        ours = []
        for i, point in enumerate(sweep.points):
            if key in point:
                ours.append(read(build_plant(sweep.configs[i]).model.robot))
        np.testing.assert_allclose(ours, protocol["model"][theirs], rtol=1e-12, atol=1e-15, err_msg=theirs)
    np.testing.assert_allclose(np.radians(values["perturbations.noise.velocity"]), protocol["velocity_noise"],
                               rtol=1e-12, atol=1e-15)
    for key, name in (("perturbations.torque_noise", "torque_noise"), ("perturbations.delay.measurement", "delay"),
                      ("perturbations.motor.responsiveness", "responsiveness")):
        np.testing.assert_allclose(values[key], protocol[name], rtol=1e-12, atol=1e-15, err_msg=name)
    cfg = sweep.configs[-1]
    pushes = cfg.perturbations.pushes
    assert (pushes.count, pushes.placement, pushes.shape, pushes.spacing) == (3, "staggered", "gaussian",
                                                                             protocol["perturbation_min_t_dist"])
    np.testing.assert_allclose(np.array(pushes.width) / 6, protocol["perturbation_sigma_minmax"], rtol=1e-15)
    np.testing.assert_allclose(pushes.magnitudes, protocol["perturbation_amp_minmax"], rtol=1e-15)
    sim = cfg.simulation
    np.testing.assert_allclose(np.radians([sim.success_bound, sim.success_velocity_bound]), protocol["epsilon"][1:3],
                               rtol=1e-12)
    timing = cfg.run_timing()
    assert timing.duration == pytest.approx(protocol["t_final"], rel=1e-12)
    assert timing.T_S / cfg.perturbations.plant.substeps == pytest.approx(protocol["dt"], rel=1e-12)
