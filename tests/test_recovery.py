"""Recovery (``recovery.kind: replan``): a push that throws the arm out of the holder's reach is caught by a motion
planned online from where the push left it; where the holder catches the arm by itself, nothing changes."""

from __future__ import annotations

import numpy as np
import pytest

from .test_lqr import balance_config

#: An elbow push that LQR, saturating at 6 N m, cannot catch: the near-singular mass matrix upright turns 1 N m on
#: the elbow into 93 rad/s^2.
PUSH = -0.5
#: One it catches, though it leaves the box: the prediction of the holder says so and no re-plan is made.
SMALL_PUSH = 0.25


def _pushed(tmp_path, amplitude: float, joint: int, *recovery: str):
    """The pendubot balancing upright under no+lqr (a 1 s motion from upright to upright, then 3 s held), pushed
    on ``joint`` at 1.5 s by a Gaussian pulse of ``amplitude`` N m; the run, its config's recovery keys set."""
    from underact_cli.config.experiment import load_config
    from underact_cli.runtime.experiment import plan, run_experiment

    base = balance_config(tmp_path, "no+lqr", m=5, hold=3.0, error=(0, 0))
    path = tmp_path / "balance.yaml"
    keys = ["perturbations.pushes.shape=gaussian", "simulation.divergence_bound=36000",
            f"perturbations.pushes.pulses=[{{joint: {joint}, start: 1.5, width: 0.3, amplitude: {amplitude}}}]",
            *recovery]
    config = load_config(path, keys)
    return run_experiment(config, plan(base)).runs["no+lqr"]


def _upright_error(run) -> float:
    """The final state's largest angle error from upright, whole turns aside [deg] (inf after a divergence)."""
    if run.diverged:
        return np.inf
    e = run.x[-1, :2] - np.array([np.pi / 2, 0.0])
    return float(np.degrees(np.abs((e + np.pi) % (2 * np.pi) - np.pi)).max())


def test_a_push_out_of_the_holders_reach_is_caught_by_a_recovery_plan(tmp_path):
    alone = _pushed(tmp_path, PUSH, 2)
    assert _upright_error(alone) > 20.0  # LQR alone spins over
    caught = _pushed(tmp_path, PUSH, 2, "recovery.kind=replan")
    assert _upright_error(caught) < 0.5
    steps = caught.statistics["recovery_steps"]
    planned = np.flatnonzero(steps)
    assert len(planned) >= 1 and caught.t[planned[0]] >= 1.5  # after the push began, not before
    assert np.all(caught.statistics["recovery_time"][planned] > 0)


def test_without_a_push_out_of_reach_recovery_changes_nothing(tmp_path):
    """A push the holder catches by itself (the model's prediction of it says so): no re-plan, the same run."""
    alone = _pushed(tmp_path, SMALL_PUSH, 2)
    watched = _pushed(tmp_path, SMALL_PUSH, 2, "recovery.kind=replan")
    assert _upright_error(alone) < 0.5
    assert np.all(watched.statistics["recovery_steps"] == 0) and watched.statistics["recovery_time"].max() > 0
    np.testing.assert_array_equal(watched.x, alone.x)


def test_bad_recovery_settings_are_one_line_naming_the_key(tmp_path):
    from underact_cli.config.experiment import load_config
    from underact_cli.errors import ConfigError

    balance_config(tmp_path, "no+lqr")
    for key, value in (("durations", "[0.5, -1]"), ("angle", "0"), ("kind", "again"), ("horizon", "-1")):
        with pytest.raises(ConfigError, match=f"recovery.{key}"):
            load_config(tmp_path / "balance.yaml", [f"recovery.{key}={value}"])
