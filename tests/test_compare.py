"""``underact compare``: several result files side by side, their config differences, overlaid trajectories."""

from __future__ import annotations

import json

import numpy as np
import pytest

import underact_cli as ua
from underact_cli.analysis.compare import compare_content, config_differences, labels
from underact_cli.storage import read_result, save_plan, save_simulation

from .conftest import CONFIGS, invoke, one_line, paper_plan

VI_B = CONFIGS / "paper_vi_b_2link.yaml"


def _simulation(path, overrides: list[str]) -> None:
    config = ua.load_config(VI_B, ["simulation.controllers=[el, no]", *overrides])
    result = ua.run_experiment(config, paper_plan("paper_vi_b_2link.yaml")[1])
    save_simulation(path, config, str(VI_B), result.plan, result.plant, result.x0, list(result.runs.values()))


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("compare")
    a, b = folder / "mu_003.h5", folder / "mu_001.h5"
    _simulation(a, [])
    _simulation(b, ["controllers.el.mu=0.01"])
    return a, b


def test_two_vi_b_runs_side_by_side_with_what_differs_in_their_configs(two_runs):
    a, b = two_runs
    files = [read_result(a), read_result(b)]
    content = compare_content(files)
    assert [(r["controller"], r["file"]) for r in content["runs"]] == [
        ("el", "mu_003"), ("el", "mu_001"), ("no", "mu_003"), ("no", "mu_001")]
    for row, f in zip(content["runs"], [files[0], files[1]] * 2):
        run = f.runs[row["controller"]]
        np.testing.assert_allclose(row["final_error"], np.degrees(run.final_error), rtol=1e-15)
    assert content["runs"][2]["iterations_median"] > 0 and "compute_median_ms" in content["runs"][3]
    differences = config_differences(files, ["a", "b"])
    assert differences[0] == {"key": "controllers.el.mu", "a": 0.03, "b": 0.01}
    # the rest: the paper's reference, which a config keeps only where nothing it depends on changed
    assert all(d["key"].startswith("reference.") and d["b"] is None for d in differences[1:])
    proc = invoke("compare", str(a), str(b))
    assert proc.returncode == 0, proc.stderr
    assert "mu_003" in proc.stdout and "mu_001" in proc.stdout and "controllers.el.mu" in proc.stdout
    parsed = json.loads(invoke("compare", str(a), str(b), "--format", "json").stdout)
    assert parsed["config_differences"][0] == {"key": "controllers.el.mu", "mu_003": 0.03, "mu_001": 0.01}
    assert "| EL | mu_001 |" in invoke("compare", str(a), str(b), "-f", "markdown").stdout


def test_overlaid_trajectories_one_figure_per_controller(two_runs, tmp_path):
    a, b = two_runs
    proc = invoke("compare", str(a), str(b), "--plots", str(tmp_path / "figs"))
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == ["compare_el.png", "compare_no.png"]


def test_compare_refuses_one_file_a_sweep_file_and_an_unknown_format(two_runs, tmp_path):
    a, _ = two_runs
    assert one_line(invoke("compare", str(a))) == "error: compare: needs two or more result files"
    sweep = tmp_path / "s.h5"
    from underact_cli.sweep import load_sweep, run_sweep

    run_sweep(load_sweep(CONFIGS / "sweeps" / "mu_vi_b.yaml"), sweep, workers=1)
    assert "a sweep file; compare takes plan and simulation files" in one_line(invoke("compare", str(a), str(sweep)))
    assert "--format: expected one of table, markdown, json" in one_line(invoke("compare", str(a), str(a), "-f", "csv"))


def test_a_plan_file_compares_by_its_config_and_labels_tell_repeated_names_apart(two_runs, tmp_path):
    config, plan = paper_plan("paper_vi_b_2link.yaml")
    (tmp_path / "x").mkdir()
    p = tmp_path / "x" / "mu_003.h5"
    save_plan(p, config, str(VI_B), plan)
    a, _ = two_runs
    assert labels([a, p]) == [str(a), str(p)]
    content = compare_content([read_result(a), read_result(p)])
    assert {r["file"] for r in content["runs"]} == {str(a)}  # the plan file has no runs
    assert any(d["key"] == "simulation.controllers" for d in content["config_differences"])
