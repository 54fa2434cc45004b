"""Result files read back what was written."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from underact_cli.storage import read_result, save_plan

from .conftest import CONFIGS, paper_plan


def test_a_plan_without_attempts_round_trips(tmp_path):
    """A feedforward given without its search (no attempts, no local solutions), as one built in Python is."""
    config, plan = paper_plan("paper_vi_b_2link.yaml")
    bare = replace(plan, feedforward=replace(plan.feedforward, attempts=[], solutions=[]))
    path = tmp_path / "bare.h5"
    save_plan(path, config, str(CONFIGS / "paper_vi_b_2link.yaml"), bare)
    stored = read_result(path).feedforward
    assert stored.attempts == [] and stored.solutions == []
    np.testing.assert_array_equal(stored.u_hat, plan.u_hat)
    assert stored.residual == plan.feedforward.residual and stored.strategy == plan.feedforward.strategy


def test_the_plan_cache_plans_a_motion_once_for_every_process_that_needs_it(tmp_path, monkeypatch):
    """Processes (here threads, each with its own lock file handle) that need the same motion at once: one plans
    it, the others wait for it and read it; another motion is planned apart; no temporary file stays."""
    from concurrent.futures import ThreadPoolExecutor

    from underact_cli.plan_cache import ENVIRONMENT, cached_feedforward

    _, plan = paper_plan("paper_vi_b_2link.yaml")
    folder = tmp_path / "cache"
    monkeypatch.setenv(ENVIRONMENT, str(folder))
    made: list[str] = []

    def make(key: str):
        made.append(key)
        return plan.feedforward

    with ThreadPoolExecutor(4) as pool:
        found = list(pool.map(lambda key: cached_feedforward(key, lambda: make(key)), ["a", "a", "a", "b"]))
    assert sorted(made) == ["a", "b"]
    for feedforward in found:
        np.testing.assert_array_equal(feedforward.u_hat, plan.u_hat)
        assert [a.strategy for a in feedforward.attempts] == [a.strategy for a in plan.feedforward.attempts]
    assert len(list(folder.glob("*.pickle"))) == 2 and not list(folder.glob("*.tmp"))
    monkeypatch.delenv(ENVIRONMENT)
    assert cached_feedforward("a", lambda: make("c")) is plan.feedforward and made[-1] == "c"  # no cache: planned
