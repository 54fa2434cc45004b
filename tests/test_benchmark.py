"""The double-pendulum benchmark end to end: the shipped pendubot swing-up swings up and balances by the
benchmark's rule, `underact score` scores its runs as the criteria of its written trajectory CSV, and the
command's bad inputs are one line each."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import underact_cli as ua
from underact_cli.analysis.report import outcome
from underact_cli.analysis.scoring import benchmark_trajectory
from underact_cli.core import leaderboard as lb
from underact_cli.core.discretization import DiscreteModel
from underact_cli.storage import read_result
from underact_cli.storage.leaderboard_csv import read_trajectory

from .conftest import CONFIGS, assert_one_line_error, invoke
from .test_benchmark_controller import benchmark_loop

PENDUBOT = CONFIGS / "benchmarks" / "pendubot_swingup.yaml"
#: The best published v2 score of each robot's simulation leaderboard (History SAC on both).
BEST_PUBLISHED = {"pendubot": 0.682, "acrobot": 0.655}
LENGTHS = np.array([0.2, 0.3])


@pytest.mark.slow
@pytest.mark.long
@pytest.mark.parametrize("robot", ["pendubot", "acrobot"])
def test_the_shipped_swingup_swings_up_balances_and_is_scored(tmp_path, robot):
    """One simulation of the shipped config, five checks:

    1. NO (holding itself, or with LQR holding) and EL with LQR end upright by the benchmark's rule, the run
       10 s on its 2 ms grid; FF's open loop falls in the hold.
    2. The 2 ms grid rebuilt from a run passes through its stored states: each controller sample's row, in the
       benchmark's angles, with the run's torques; its torque does not jump where LQR takes over.
    3. `underact score RESULT --controller no+lqr --csv OUT -f json` and `underact score OUT --robot CONFIG`
       agree to the last digit, both are the criteria computed here from the CSV read back, and its v2 score is
       above every published entry's (History SAC's 0.682 on the pendubot, 0.655 on the acrobot).
    4. The CSV's torques replayed through the plant from its first state give its states.
    5. `ua.benchmark_controller`, called as the benchmark's simulator calls an entry, runs the same trajectory
       and gets the same score.
    """
    config = CONFIGS / "benchmarks" / f"{robot}_swingup.yaml"
    out = tmp_path / f"{robot}.h5"
    proc = invoke("simulate", str(config), "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    data = read_result(out)
    reached = {r for r in data.runs if outcome(data.config, data.runs[r]) == "reached"}
    assert {"no", "no+lqr", "el+lqr"} <= reached and data.runs["ff"].diverged
    assert "the end effector above 0.9 (l1 + l2)" in proc.stdout
    tr = benchmark_trajectory(data.config, data.runs["no+lqr"], str(out))
    assert len(tr.t) == 5001 and tr.t[-1] == pytest.approx(10.0, abs=1e-12)
    c = lb.criteria(tr.t, tr.x, tr.tau, LENGTHS)
    assert c.success and c.swingup_time < data.config.timing.m * data.config.timing.T and c.max_tau <= 6.0

    run, cells = data.runs["no"], data.config.perturbations.plant.substeps
    tr = benchmark_trajectory(data.config, run, str(out))
    stored = run.x.copy()
    stored[:, 0] += np.pi / 2
    np.testing.assert_allclose(tr.x[::cells], stored, rtol=0, atol=1e-12)
    (active,) = data.config.build_robot().active
    assert np.array_equal(tr.tau[:-1:cells, active], run.u[:, 0]) and not tr.tau[:, 1 - active].any()
    handover = data.runs["no+lqr"].u[:, 0]
    k = round(data.config.timing.m * data.config.timing.T / data.config.build_timing().T_S)
    assert abs(handover[k] - handover[k - 1]) < 0.01 * np.max(np.abs(handover))

    csv_out = tmp_path / "no_lqr.csv"
    first = invoke("score", str(out), "--controller", "no+lqr", "--csv", str(csv_out), "-f", "json")
    assert first.returncode == 0, first.stderr
    again = invoke("score", str(csv_out), "--robot", str(config), "-f", "json")
    a, b = json.loads(first.stdout)["runs"][0], json.loads(again.stdout)["runs"][0]
    assert {k: v for k, v in a.items() if k != "run"} == {k: v for k, v in b.items() if k != "run"}
    tr = read_trajectory(csv_out)
    c = lb.criteria(tr.t, tr.x, tr.tau, LENGTHS)
    assert a["score_v2"] == lb.score_v2(c, lb.SIMULATION_V2_WEIGHTS, lb.SIMULATION_V2_NORMALIZE)
    assert a["success"] is True and BEST_PUBLISHED[robot] < a["score_v2"] < 1.0
    robot = data.config.build_robot()
    step = DiscreteModel(robot, tr.t[1] - tr.t[0], 1)
    replayed = tr.x[0] - np.array([np.pi / 2, 0, 0, 0])
    for i in range(len(tr.t) - 1):
        replayed = step.step(replayed, tr.tau[i][robot.active])
    np.testing.assert_allclose(replayed + np.array([np.pi / 2, 0, 0, 0]), tr.x[-1], rtol=0, atol=1e-9)

    ctrl = ua.benchmark_controller(config, "no+lqr", plan_file=out)
    t, x, tau = benchmark_loop(ctrl)
    np.testing.assert_allclose(x, tr.x, rtol=0, atol=1e-9)
    ours = lb.criteria(t, x, tau, LENGTHS)
    assert lb.score_v2(ours, lb.SIMULATION_V2_WEIGHTS, lb.SIMULATION_V2_NORMALIZE) == pytest.approx(
        a["score_v2"], abs=1e-9)
    table = invoke("score", str(out))
    assert table.returncode == 0 and "no+lqr" in table.stdout and "RealAI v2" in table.stdout
    weights = {**lb.SIMULATION_V2_WEIGHTS, "energy": 0.0, "max_tau": 2.0}
    custom = invoke("score", str(csv_out), "--robot", str(config), "-f", "json", "--weights", "energy=0,max_tau=2",
                    "--normalize", "max_tau=6")
    assert json.loads(custom.stdout)["runs"][0]["score_v2"] == lb.score_v2(
        c, weights, {**lb.SIMULATION_V2_NORMALIZE, "max_tau": 6.0})
    assert_one_line_error(invoke("score", str(out), "--csv", str(tmp_path / "all.csv")),
                          "--csv: ", "holds 5 runs; choose one with --controller")


@pytest.mark.parametrize("args, says", [
    (["score", "{csv}"], "--robot: {csv} is a trajectory CSV; give the config of its arm"),
    (["score", "{csv}", "--robot", str(CONFIGS / "paper_vi_a_3link.yaml")],
     "robot: a 3-link arm; the leaderboard's criteria are for a two-link arm under gravity"),
    (["score", "{csv}", "--robot", str(CONFIGS / "paper_vi_b_2link.yaml")],
     "robot: an arm in the horizontal plane; the leaderboard's criteria are for a two-link arm"),
    (["score", "{csv}", "--robot", str(PENDUBOT), "--weights", "speed=1"], "--weights: unknown criterion 'speed'"),
    (["score", "{csv}", "--robot", str(PENDUBOT), "--normalize", "energy=0"], "--normalize: energy=0 must be above 0"),
    (["score", "{csv}", "--robot", str(PENDUBOT), "-f", "xml"], "--format: expected one of table, json, csv"),
    (["score", "{bad}", "--robot", str(PENDUBOT)], "no column tau_con2"),
])
def test_bad_score_inputs_are_one_line(tmp_path, args, says):
    csv_file = tmp_path / "run.csv"
    csv_file.write_text("time,pos_meas1,pos_meas2,vel_meas1,vel_meas2,tau_con1,tau_con2\n" +
                        "".join(f"{0.002 * k},0,0,0,0,0,0\n" for k in range(5)))
    bad = tmp_path / "bad.csv"
    bad.write_text("time,pos_meas1,pos_meas2,vel_meas1,vel_meas2,tau_con1\n0,0,0,0,0,0\n")
    proc = invoke(*(a.format(csv=csv_file, bad=bad) for a in args))
    assert_one_line_error(proc, says.format(csv=csv_file))


def test_swingup_success_is_refused_for_a_robot_it_cannot_judge():
    with pytest.raises(ua.ConfigError, match="simulation.success: swingup is the double-pendulum benchmark's rule"):
        ua.load_config(CONFIGS / "paper_vi_a_3link.yaml", ["simulation.success=swingup"])


def test_our_end_effector_height_is_the_benchmarks_in_its_angles(rng):
    """Ours (from the horizontal) l1 sin q1 + l2 sin(q1 + q2) at q1 is theirs at q1 + 90 deg."""
    q = rng.uniform(-np.pi, np.pi, (50, 2))
    ours = LENGTHS[0] * np.sin(q[:, 0]) + LENGTHS[1] * np.sin(q[:, 0] + q[:, 1])
    np.testing.assert_allclose(lb.end_effector_height(q + [np.pi / 2, 0.0], LENGTHS), ours, atol=1e-15)


@pytest.mark.parametrize("error, velocity, velocity_bound, final_state, final_error", [
    ([2 * np.pi + 0.1, -0.05], [0.0, 0.0], 57.3, True, False),   # a whole turn off counts as there
    ([0.1, -0.05], [2.0, 0.0], 57.3, False, True),               # too fast at the end
    ([0.1, -0.05], [2.0, 0.0], None, True, True),                # velocities unchecked
    ([0.4, 0.0], [0.0, 0.0], 57.3, False, False),                # 22.9 deg off
    ([-2 * np.pi - 0.3, 0.0], [0.0, 0.0], 57.3, True, False),
])
def test_the_final_state_rule_takes_angles_within_a_turn_and_bounds_the_velocities(error, velocity,
                                                                                  velocity_bound, final_state,
                                                                                  final_error):
    """The benchmark's robustness rule: every final angle within 20 deg (0.35 rad) of the goal up to whole turns,
    every final velocity below 57.3 deg/s (1 rad/s); the plain rule takes the error as it is."""
    from underact_cli.analysis.scoring import succeeded
    from underact_cli.core.simulation import RunResult

    x = np.array([[np.pi / 2 + error[0], error[1], *velocity]])
    run = RunResult("no", np.zeros(1), x, x, np.zeros((0, 1)), np.array(error), False, -1, "")
    keys = ["simulation.success_bound=20"] + ([f"simulation.success_velocity_bound={velocity_bound}"]
                                              if velocity_bound else [])
    rule = ua.load_config(PENDUBOT, ["simulation.success=final_state", *keys])
    plain = ua.load_config(PENDUBOT, ["simulation.success=final_error", *keys])
    assert succeeded(rule, run) is final_state and succeeded(plain, run) is final_error


def test_a_run_is_scored_and_drawn_against_published_ones(tmp_path):
    """`underact score CSV --against NAME=CSV --plots DIR`: the published run's row is the one its file scores
    alone, and the figure's lines are the runs' driven torque and velocities as the files hold them."""
    from underact_cli.analysis.figures.benchmark import against_published
    from underact_cli.storage.leaderboard_csv import read_trajectory

    data = Path(__file__).parent / "data" / "leaderboard"
    ours, theirs = data / "pendubot_mcpilco_sim_v2.csv", data / "acrobot_ilqr_tvlqr_sim_v2.csv"
    plots = tmp_path / "figs"
    both = invoke("score", str(ours), "--robot", str(PENDUBOT), "--against", f"tvlqr={theirs}", "--plots",
                  str(plots), "-f", "json")
    assert both.returncode == 0, both.stderr
    alone = invoke("score", str(theirs), "--robot", str(PENDUBOT), "-f", "json")
    rows = json.loads(both.stdout)["runs"]
    assert [r["run"] for r in rows] == ["pendubot_mcpilco_sim_v2", "tvlqr"]
    assert {k: v for k, v in rows[1].items() if k != "run"} == \
        {k: v for k, v in json.loads(alone.stdout)["runs"][0].items() if k != "run"}
    assert (plots / "against_published.png").stat().st_size > 0
    a, b = read_trajectory(ours), read_trajectory(theirs)
    spec = against_published({"no": a}, {"tvlqr": b}, "t")
    torque, v1, v2 = spec.axes
    np.testing.assert_array_equal(torque.series[0].y, a.tau[:, 0])  # the pendubot's shoulder
    np.testing.assert_array_equal(torque.series[1].y, b.tau[:, 1])  # the acrobot's elbow
    for axes, column in ((v1, 2), (v2, 3)):
        for s, tr in zip(axes.series, (a, b)):
            np.testing.assert_array_equal(s.x, tr.t)
            np.testing.assert_array_equal(s.y, tr.x[:, column])
    assert_one_line_error(invoke("score", str(ours), "--robot", str(PENDUBOT), "--against", str(theirs),
                                 "--against", f"{tmp_path}/x/{theirs.name}"), "--against",
                          "two runs named 'acrobot_ilqr_tvlqr_sim_v2'")
    assert_one_line_error(invoke("score", str(ours), "--robot", str(PENDUBOT), "--against",
                                 str(tmp_path / "none.csv")), "none.csv")
