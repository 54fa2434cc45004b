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

    from underact_cli.runtime.plan_cache import ENVIRONMENT, cached_feedforward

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


# -- units ----------------------------------------------------------------------------------------------
def _documented_units() -> dict[str, str]:
    """Dataset pattern -> units column, from every table of docs/hdf5_layout.md."""
    import re

    from .conftest import ROOT

    text = (ROOT / "docs" / "hdf5_layout.md").read_text()
    return dict(re.findall(r"^\| `(/[\w/{}]+)` \| \([^)]*\) \| ([^|]+?) \|", text, flags=re.M))


def _matches(pattern: str, path: str) -> bool:
    import re

    return re.fullmatch(re.sub(r"\\\{[a-z]\\\}", r"[^/]+", re.escape(pattern)), path) is not None


#: The units column's words for an arm under acceleration input, as the files spell them per column.
ARM_UNITS = {"rad, rad/s": "rad, rad, rad/s, rad/s", "rad, m": "rad, rad", "deg, m": "deg, deg", "input": "rad/s^2",
             "N m, N": "N m, N m"}


def test_every_dataset_carries_the_unit_its_documented_row_gives(tmp_path):
    """A VI-B simulation with every statistic and the lab's datasets, and a sweep with its signals: each dataset
    has a row on the layout page (the page is complete) and the `units` attribute that row gives."""
    import h5py

    import underact_cli as ua
    from underact_cli.storage import save_simulation
    from underact_cli.sweep import load_sweep, run_sweep

    from .conftest import CONFIGS, paper_plan

    config = ua.load_config(CONFIGS / "paper_vi_b_2link.yaml", [
        "perturbations.torque_noise=0.01", "perturbations.pushes.pulses=[{joint: 2, start: 0.5, width: 0.02, "
        "amplitude: 0.1}]", "simulation.controllers=[ff, el, no, nmpc]"])
    result = ua.run_experiment(config, paper_plan("paper_vi_b_2link.yaml")[1])
    simulation = tmp_path / "sim.h5"
    save_simulation(simulation, config, "x", result.plan, result.plant, result.x0, list(result.runs.values()))
    sweep = tmp_path / "sweep.h5"
    run_sweep(load_sweep(CONFIGS / "sweeps" / "mu_vi_b.yaml"), sweep, workers=1, keep_signals=True)
    documented = _documented_units()
    for path in (simulation, sweep):
        with h5py.File(path, "r") as f:
            datasets: list[str] = []
            f.visititems(lambda k, obj: datasets.append("/" + k) if isinstance(obj, h5py.Dataset) else None)
            for name in datasets:
                rows = [unit for pattern, unit in documented.items() if _matches(pattern, name)]
                assert rows, f"{path.name}: {name} is not on the layout page"
                assert f[name].attrs["units"] == ARM_UNITS.get(rows[0], rows[0]), (path.name, name)


def test_a_cart_poles_units_name_metres_for_its_cart():
    from underact_cli.config.experiment import load_config
    from underact_cli.storage.units import resolve

    from .conftest import CONFIGS

    cart = load_config(CONFIGS / "cart_pole_transfer.yaml")
    assert resolve("state", cart) == "m, rad, m/s, rad/s" and resolve("position", cart) == "m, rad"
    assert resolve("position_in_config_units", cart) == "m, deg" and resolve("force", cart) == "N, N m"
    assert resolve("input", cart) == "m/s^2" and resolve("s", cart) == "s"
