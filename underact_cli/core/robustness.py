"""The double-pendulum benchmark's robustness score, from the successes of a controller's runs.

A robustness protocol tests a controller in groups (the benchmark's ``robustness_v2``: model parameters,
velocity noise, torque noise, motor responsiveness, measurement delay, torque pulses). A group is a list of
tested values (a parameter's value, a noise level, one draw of random pulses); a value is the successes of
its repetitions (noise is drawn anew each time). A value passes where more than half of its repetitions
succeed (a single run: where it succeeds). A group's score is the fraction of its values that pass, and
the robustness score the mean of the groups' scores (each weighted 1/6 in ``robustness_v2``): the
benchmark's own rules (``analysis/benchmark_scores.py`` and the leaderboard's ``create_leaderboard.py``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

#: The groups of the benchmark's ``robustness_v2`` protocol, in its leaderboard's order.
GROUPS_V2 = ("model", "velocity_noise", "torque_noise", "responsiveness", "delay", "perturbations")
#: The leaderboard's column headings of the groups.
HEADINGS = {"model": "Model [%]", "velocity_noise": "Velocity Noise [%]", "torque_noise": "Torque Noise [%]",
            "responsiveness": "Torque Step Response [%]", "delay": "Time delay [%]",
            "perturbations": "Perturbations [%]"}


def value_passes(successes: Sequence[bool]) -> bool:
    """Whether a tested value passes: more than half of its repetitions succeed."""
    if not successes:
        raise ValueError("a tested value needs at least one run")
    return 2 * sum(bool(s) for s in successes) > len(successes)


def group_score(values: Sequence[Sequence[bool]]) -> float:
    """The fraction of a group's tested values that pass (:func:`value_passes`)."""
    if not values:
        raise ValueError("a group needs at least one tested value")
    return sum(value_passes(v) for v in values) / len(values)


def robustness_scores(groups: Mapping[str, Sequence[Sequence[bool]]]) -> tuple[dict[str, float], float]:
    """Each group's score and the robustness score, their mean.

    Parameters
    ----------
    groups : dict of str to list of list of bool
        Per group, per tested value, the successes of its repetitions.

    Returns
    -------
    scores : dict of str to float
        Per group, the fraction of its values that pass, in [0, 1].
    overall : float
        The mean of ``scores``.
    """
    if not groups:
        raise ValueError("no group to score")
    scores = {name: group_score(values) for name, values in groups.items()}
    return scores, sum(scores.values()) / len(scores)
