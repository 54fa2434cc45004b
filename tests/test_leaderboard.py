"""The double-pendulum benchmark's criteria and scores (core/leaderboard.py) and its CSV layout
(storage/leaderboard_csv.py): against the benchmark's own numbers, closed forms and bad files."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import numpy as np
import pytest

from underact_cli.core import leaderboard as lb
from underact_cli.errors import ResultFileError
from underact_cli.storage.leaderboard_csv import BenchmarkTrajectory, read_trajectory, write_trajectory

DATA = Path(__file__).parent / "data" / "leaderboard"
REFERENCE = json.loads((DATA / "reference.json").read_text())
#: The benchmark's arm (design C.1, model 1.0): l1, l2 [m].
LENGTHS = np.array([0.2, 0.3])
#: The real-system leaderboard v1's weights and normalisations.
REAL_V1 = ({"swingup_time": 0.2, "max_tau": 0.1, "energy": 0.1, "integ_tau": 0.1, "tau_cost": 0.1,
            "tau_smoothness": 0.2, "velocity_cost": 0.2},
           {"swingup_time": 10.0, "max_tau": 6.0, "energy": 100.0, "integ_tau": 60.0, "tau_cost": 360.0,
            "tau_smoothness": 12.0, "velocity_cost": 1000.0})


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_the_criteria_and_scores_of_the_benchmarks_excerpts_are_its_own_code_s(name):
    """tests/data/leaderboard: excerpts of published runs (a pendubot and an acrobot in simulation, a real
    pendubot with the real system's extra columns) and their criteria by the benchmark's code (SOURCE.md)."""
    ref = REFERENCE[name]
    tr = read_trajectory(DATA / name)
    c = lb.criteria(tr.t, tr.x, tr.tau, LENGTHS, duration=ref["duration"])
    for key, value in ref["criteria"].items():
        assert getattr(c, key) == pytest.approx(value, rel=1e-9, abs=1e-12), key
    v2 = lb.score_v2(c, lb.SIMULATION_V2_WEIGHTS, lb.SIMULATION_V2_NORMALIZE)
    assert v2 == pytest.approx(ref["scores"]["simulation_v2"], rel=1e-9, abs=1e-12)
    assert lb.score_v1(c, *REAL_V1) == pytest.approx(ref["scores"]["real_hardware_v1"], rel=1e-9, abs=1e-12)


LEADERBOARD_DATA = os.environ.get("UNDERACT_LEADERBOARD_DATA")
#: The tests of the whole published files, run where the leaderboard repository's data folder is given.
on_demand = pytest.mark.skipif(LEADERBOARD_DATA is None, reason="on demand: UNDERACT_LEADERBOARD_DATA=<the "
                               "leaderboard repository's data folder>")


def _published(pattern: str, trajectory: str):
    """Each published run under the data folder: its scores.csv, the numbers it holds, the run's criteria."""
    entries = sorted(Path(LEADERBOARD_DATA).glob(pattern))
    assert entries
    for scores in entries:
        published = [float(v) for v in scores.read_text().splitlines()[1].split(",")]
        tr = read_trajectory(scores.parent / trajectory)
        yield scores, published, tr, lb.criteria(tr.t, tr.x, tr.tau, LENGTHS)


@on_demand
def test_the_published_simulation_leaderboard_v2_is_reproduced_from_its_whole_files():
    """Every entry's whole published run against its published scores, to 1e-9 (the folder as in the
    leaderboard repository: data/{pendubot,acrobot}/simulation_v2/<entry>/{sim_swingup,scores}.csv)."""
    for scores, published, _, c in _published("*/simulation_v2/*/scores.csv", "sim_swingup.csv"):
        ours = [float(c.success), c.swingup_time, c.energy, c.tau_cost, c.tau_smoothness, c.velocity_cost,
                lb.score_v2(c, lb.SIMULATION_V2_WEIGHTS, lb.SIMULATION_V2_NORMALIZE)]
        np.testing.assert_allclose(ours, published, rtol=1e-9, err_msg=str(scores))


@on_demand
def test_the_published_real_system_scores_are_reproduced_from_their_whole_files():
    """Every published real-system run (data/{pendubot,acrobot}/real_system/<entry>/experimentNN) against its
    scores.csv, criteria and the real-system leaderboard's v1 score, to 1e-9. A run the hardware stopped early
    (before 0.99 of the 10 s) has swing-up time infinity by the current rule, where files older than the rule say
    its last time: both fail it, with score 0."""
    for scores, published, tr, c in _published("*/real_system/*/experiment*/scores.csv", "trajectory.csv"):
        ours = [float(c.success), c.swingup_time, c.energy, c.max_tau, c.integ_tau, c.tau_cost, c.tau_smoothness,
                c.velocity_cost, lb.score_v1(c, *REAL_V1)]
        if tr.t[-1] < lb.LEAST_FRACTION * lb.DURATION:
            assert c.swingup_time == np.inf and published[0] == 0.0 and published[-1] == 0.0, str(scores)
            ours[1] = published[1]
        np.testing.assert_allclose(ours, published, rtol=1e-9, err_msg=str(scores))


def test_published_leaderboard_table_matches_the_shipped_excerpts_entry():
    """The shipped published table holds the v2 scores of the excerpt's entries; the excerpt's swing-up time
    (it ends after the swing-up) is the whole run's."""
    with (DATA / "published_simulation_v2.csv").open() as f:
        rows = {(r["robot"], r["entry"]): r for r in csv.DictReader(f)}
    assert len(rows) == 14
    c = lb.criteria(*_trajectory("pendubot_mcpilco_sim_v2.csv"), LENGTHS, duration=1.3)
    assert c.swingup_time == pytest.approx(float(rows["pendubot", "mcpilco"]["Swingup Time [s]"]), rel=1e-12)


def _trajectory(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    tr = read_trajectory(DATA / name)
    return tr.t, tr.x, tr.tau


def test_criteria_of_a_closed_form_run():
    """Joint 1 turning at a constant rate w under a constant torque c over [0, T]: energy c w T, torque cost
    c^2 T, velocity cost w^2 T, integrated torque c T, smoothness 0; the arm hangs: no swing-up."""
    c_tau, w, T, N = 1.5, 2.0, 10.0, 5001
    t = np.linspace(0.0, T, N)
    x = np.column_stack([w * t, np.zeros(N), np.full(N, w), np.zeros(N)])
    tau = np.column_stack([np.full(N, c_tau), np.zeros(N)])
    c = lb.criteria(t, x, tau, LENGTHS)
    assert c.energy == pytest.approx(c_tau * w * T, rel=1e-12)
    assert c.tau_cost == pytest.approx(c_tau**2 * T, rel=1e-12)
    assert c.velocity_cost == pytest.approx(w**2 * T, rel=1e-12)
    assert c.integ_tau == pytest.approx(c_tau * T, rel=1e-12)
    assert c.tau_smoothness == pytest.approx(0.0, abs=1e-12) and c.max_tau == c_tau
    assert lb.score_v2(c, lb.SIMULATION_V2_WEIGHTS, lb.SIMULATION_V2_NORMALIZE) == 0.0


def test_the_swingup_rule_looks_at_samples_1_to_N_minus_2():
    """Up from sample 3 to the end: the swing-up time is t[3]; a dip at the last sample is not looked at, one
    at sample N - 2 fails the run (time t[-1]); up throughout gives t[1]; a run shorter than 0.99 of the
    protocol has none."""
    t = np.linspace(0.0, 10.0, 11)
    up, down = np.array([np.pi, 0.0]), np.zeros(2)
    q = np.array([down] * 3 + [up] * 8)
    assert lb.swingup_time(t, q, LENGTHS) == t[3]
    q[-1] = down
    assert lb.swingup_time(t, q, LENGTHS) == t[3]
    q[-2] = down
    assert lb.swingup_time(t, q, LENGTHS) == t[-1]
    assert lb.swingup_time(t, np.array([up] * 11), LENGTHS) == t[1]
    assert lb.swingup_time(t * 0.98, np.array([up] * 11), LENGTHS) == np.inf
    # the height threshold: 0.9 (l1 + l2), the second link alone may not reach it
    bent = np.array([np.pi, np.pi / 2])
    assert lb.end_effector_height(bent[None], LENGTHS)[0] == pytest.approx(LENGTHS[0])


def test_a_written_trajectory_reads_back_bit_for_bit(tmp_path):
    rng = np.random.default_rng(3)
    tr = BenchmarkTrajectory(np.arange(50) * 0.002, rng.standard_normal((50, 4)), rng.standard_normal((50, 2)))
    write_trajectory(tmp_path / "run.csv", tr)
    back = read_trajectory(tmp_path / "run.csv")
    assert np.array_equal(back.t, tr.t) and np.array_equal(back.x, tr.x) and np.array_equal(back.tau, tr.tau)
    assert (tmp_path / "run.csv").read_text().splitlines()[0] == \
        "time,pos_meas1,pos_meas2,vel_meas1,vel_meas2,tau_con1,tau_con2"


GOOD = ["time,pos_meas1,pos_meas2,vel_meas1,vel_meas2,tau_con1,tau_con2"] + \
    [f"{0.002 * k},0,0,0,0,0,0" for k in range(5)]


@pytest.mark.parametrize("lines, says", [
    ([GOOD[0].replace(",tau_con2", "")] + [r.rsplit(",", 1)[0] for r in GOOD[1:]], "no column tau_con2"),
    ([GOOD[0] + ",pos_meas3"] + [r + ",0" for r in GOOD[1:]], "column pos_meas3: the benchmark's criteria are "
                                                              "for a two-link arm"),
    (GOOD[:3] + ["0.001,0,0,0,0,0,0"] + GOOD[4:], "column time does not increase at row 4"),
    (GOOD[:2] + ["0.002,0,nan,0,0,0,0"] + GOOD[3:], "row 3, column pos_meas2: nan (not a finite number)"),
    (GOOD[:2] + ["0.002,0,0,0"] + GOOD[3:], "row 3 is not 7 numbers"),
    (GOOD[:3], "2 rows; the criteria need at least 3 samples"),
    ([], "empty"),
])
def test_a_bad_trajectory_csv_is_one_line_naming_the_file_and_the_place(tmp_path, lines, says):
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + ("\n" if lines else ""))
    with pytest.raises(ResultFileError) as exc:
        read_trajectory(path)
    message = str(exc.value)
    assert message.startswith(f"{path}: ") and says in message and "\n" not in message
