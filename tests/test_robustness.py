"""The double-pendulum benchmark's robustness score (core/robustness.py): against the published robustness
leaderboard v2 (tests/data/leaderboard/robustness_v2.json, SOURCE.md) and the rule's edge cases."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from underact_cli.core import robustness as rb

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
