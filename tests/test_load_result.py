"""``ua.load_result``: every file kind back in Python as the objects that were written."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

import underact_cli as ua
from underact_cli.storage import save_plan, save_simulation
from underact_cli.sweep import load_sweep, run_sweep

from .conftest import CONFIGS, paper_plan

VI_B = CONFIGS / "paper_vi_b_2link.yaml"


def test_a_plan_file_comes_back_as_its_plan(tmp_path):
    config, plan = paper_plan("paper_vi_b_2link.yaml")
    out = tmp_path / "plan.h5"
    save_plan(out, config, str(VI_B), plan)
    data = ua.load_result(out)
    assert isinstance(data, ua.ResultData) and data.kind == "plan" and data.runs == {} and data.plant is None
    assert data.config == config
    np.testing.assert_array_equal(data.u_hat, plan.u_hat)
    np.testing.assert_array_equal(data.x_hat, plan.x_hat)
    np.testing.assert_array_equal(data.R, np.stack([g.R for g in plan.gains]))


def test_a_simulation_file_comes_back_with_its_runs_and_the_plant_they_shared(tmp_path):
    overrides = ["perturbations.torque_noise=0.01", "perturbations.encoder.counts_per_rev=4096",
                 "perturbations.pushes.pulses=[{joint: 2, start: 0.5, width: 0.02, amplitude: 0.1}]",
                 "simulation.controllers=[ff, el, no]"]
    config = ua.load_config(VI_B, overrides)
    result = ua.run_experiment(config, paper_plan("paper_vi_b_2link.yaml")[1])
    out = tmp_path / "sim.h5"
    save_simulation(out, config, str(VI_B), result.plan, result.plant, result.x0, list(result.runs.values()))
    data = ua.load_result(out)
    assert isinstance(data, ua.ResultData) and data.kind == "simulation" and list(data.runs) == ["ff", "el", "no"]
    for name, run in result.runs.items():
        back = data.runs[name]
        for field in ("x", "y", "u", "final_error"):
            np.testing.assert_array_equal(getattr(back, field), getattr(run, field), err_msg=f"{name}.{field}")
        assert (back.diverged, back.diverged_at, back.reason, back.clipped) == (
            run.diverged, run.diverged_at, run.reason, run.clipped)
        assert back.statistics.keys() == run.statistics.keys()
        for key, values in run.statistics.items():
            np.testing.assert_array_equal(back.statistics[key], values, err_msg=f"{name}.{key}")
    plant = data.plant
    assert isinstance(plant, ua.StoredPlant)
    np.testing.assert_array_equal(plant.x0, result.x0)
    np.testing.assert_array_equal(plant.noise, result.plant.noise)
    np.testing.assert_array_equal(plant.torque_noise, result.plant.actuation.noise)
    np.testing.assert_array_equal(plant.pushes, result.plant.actuation.pushes)
    np.testing.assert_array_equal(plant.attrs["encoder_step"], [2 * np.pi / 4096] * 2)


def test_a_sweep_file_comes_back_as_rows_of_plain_values(tmp_path):
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(yaml.safe_dump({"name": "t", "base": str(VI_B), "controllers": ["el", "no"], "axes": [
        {"key": "perturbations.initial_error.1", "values": [-20, 0]}]}))
    out = tmp_path / "sweep.h5"
    records = run_sweep(load_sweep(sweep), out, workers=1)
    data = ua.load_result(out)
    assert isinstance(data, ua.SweepData)
    rows = data.to_records()
    assert [r["perturbations.initial_error.1"] for r in rows] == [-20, 0]
    json.dumps(rows)  # plain values: NaN as None, numbers as floats
    for i, row in enumerate(rows):
        for c in ("el", "no"):
            errors = records[i].controllers[c].final_error
            assert [row[f"{c}.e1"], row[f"{c}.e2"]] == pytest.approx(errors, abs=1e-12)


def test_a_file_that_is_no_result_is_one_error_naming_it(tmp_path):
    other = tmp_path / "other.h5"
    other.write_bytes(b"not hdf5")
    with pytest.raises(ua.ResultFileError, match=str(other)):
        ua.load_result(other)


@pytest.mark.slow
def test_the_api_pages_reading_example_runs_on_the_files_the_commands_write(tmp_path, monkeypatch):
    import re

    from .conftest import ROOT, run_cli

    monkeypatch.chdir(tmp_path)
    assert run_cli("simulate", "paper_vi_b_2link", cwd=tmp_path).returncode == 0
    assert run_cli("sweep", "roc_vi_b", "-j", "2", cwd=tmp_path).returncode == 0
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "api.md").read_text(), flags=re.S)
    (block,) = [b for b in blocks if "ua.load_result(" in b]
    namespace: dict = {"ua": ua}
    exec(compile(block, "docs/api.md", "exec"), namespace)  # noqa: S102 (our own page)
    assert len(namespace["rows"]) == 121 and set(namespace["sim"].runs) == {"ff", "el", "no"}
