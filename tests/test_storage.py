"""Result files read back what was written."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from underact_cli.storage import read_plan_file, save_plan

from .conftest import CONFIGS, paper_plan


def test_a_plan_without_attempts_round_trips(tmp_path):
    """A feedforward given without its search (no attempts, no local solutions), as one built in Python is."""
    config, plan = paper_plan("paper_vi_b_2link.yaml")
    bare = replace(plan, feedforward=replace(plan.feedforward, attempts=[], solutions=[]))
    path = tmp_path / "bare.h5"
    save_plan(path, config, str(CONFIGS / "paper_vi_b_2link.yaml"), bare)
    stored = read_plan_file(path).feedforward
    assert stored.attempts == [] and stored.solutions == []
    np.testing.assert_array_equal(stored.u_hat, plan.u_hat)
    assert stored.residual == plan.feedforward.residual and stored.strategy == plan.feedforward.strategy
