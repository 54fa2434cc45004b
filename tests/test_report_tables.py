"""Tables that say what they mean: reached / missed / diverged against a success bound, the paper's columns only
for the paper's experiment, a precision option, CSV at full precision, per-point sweep rows."""

from __future__ import annotations

import csv
import io
import json

import h5py
import numpy as np
import pytest
import yaml

from underact_cli.analysis.report import (
    render,
    render_points,
    run_content,
    summarize,
    sweep_summary,
)
from underact_cli.config.experiment import load_config
from underact_cli.runtime.experiment import run_experiment
from underact_cli.storage import read_result, read_sweep, save_simulation
from underact_cli.sweep import load_sweep, run_sweep

from .conftest import CONFIGS, invoke, one_line, paper_plan

VI_B = CONFIGS / "paper_vi_b_2link.yaml"


@pytest.fixture(scope="module")
def vi_b_runs():
    config, motion_plan = paper_plan("paper_vi_b_2link.yaml")
    return config, motion_plan, run_experiment(config, motion_plan, ["ff", "el", "no"])


@pytest.mark.slow
def test_outcome_is_judged_against_the_success_bound(vi_b_runs):
    config, _, result = vi_b_runs
    el_max = float(np.max(np.abs(config.from_si(result.runs["el"].final_error))))  # 28.8 deg on VI-B
    outcomes = {}
    for bound in (2.0, el_max + 1.0):
        judged = config.model_copy(update={"simulation": config.simulation.model_copy(update={"success_bound": bound})})
        outcomes[bound] = {r["controller"]: r["outcome"] for r in run_content(judged, result.runs)["runs"]}
    assert outcomes[2.0] == {"ff": "diverged", "el": "missed", "no": "reached"}
    assert outcomes[el_max + 1.0] == {"ff": "diverged", "el": "reached", "no": "reached"}


def test_the_papers_columns_belong_to_the_papers_experiment():
    assert load_config(VI_B).reference is not None
    for neutral in ("simulation.success_bound=5", "simulation.controllers=[el]", "name=mine"):
        assert load_config(VI_B, [neutral]).reference is not None, neutral
    for changing in ("controllers.el.mu=0.05", "perturbations.initial_error=[0, -10]", "timing.m=8"):
        assert load_config(VI_B, [changing]).reference is None, changing


@pytest.mark.slow
def test_precision_csv_and_the_missing_paper_columns(vi_b_runs, tmp_path):
    _, motion_plan, result = vi_b_runs
    changed = load_config(VI_B, ["controllers.el.G=0.1"])  # not the paper's experiment: no paper columns
    path = tmp_path / "vi_b.h5"
    save_simulation(path, changed, str(VI_B), motion_plan, result.plant, result.x0, list(result.runs.values()))
    content = summarize(read_result(path))
    md = render(content, "markdown", precision=4)
    assert "paper" not in md.split("## Final errors", 1)[1].split("##", 1)[0]
    el = result.runs["el"].final_error
    line = next(line for line in md.splitlines() if line.startswith("| el "))
    assert [cell.strip() for cell in line.split("|")[2:4]] == [f"{v:.4f}" for v in np.degrees(el)]
    rows = {row["key"]: row["value"] for row in csv.DictReader(io.StringIO(render(content, "csv")))
            if row["section"] == "final_errors"}
    for j, value in enumerate(np.degrees(result.runs["no"].final_error)):  # every digit: reads back exactly
        assert float(rows[f"no.e{j + 1}"]) == value
    assert "-0.00" not in render(content, "markdown")  # NO's 2.3e-6 deg is shown as such
    assert "per-point rows are of a sweep file" in one_line(invoke("report", str(path), "--points", "-f", "csv"))


@pytest.mark.slow
def test_per_point_rows_of_a_sweep(tmp_path):
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(yaml.safe_dump({"name": "t", "base": str(VI_B), "controllers": ["el", "no"], "axes": [
        {"key": "perturbations.initial_error.1", "values": [-20, 0, 2]}]}))
    out = tmp_path / "sweep.h5"
    run_sweep(load_sweep(sweep), out, workers=1)
    data = read_sweep(out)
    rows = data.to_records()
    with h5py.File(out, "r") as f:
        final = {c: f[f"points/{c}/final_error"][()] for c in ("el", "no")}
        diverged = f["points/el/diverged"][()]
    assert [r["perturbations.initial_error.1"] for r in rows] == [-20, 0, 2]
    for i, row in enumerate(rows):
        assert row["status"] == "ok" and row["no.outcome"] == "reached"
        assert row["el.outcome"] == ("diverged" if diverged[i] else "reached" if np.abs(final["el"][i]).max() < 2
                                     else "missed")
        assert [row["no.e1"], row["no.e2"]] == list(final["no"][i])
        assert row["no.compute_max_ms"] > 0
    proc = invoke("report", str(out), "--points", "--format", "csv")
    parsed = list(csv.DictReader(io.StringIO(proc.stdout)))
    assert len(parsed) == 3 and float(parsed[2]["no.e2"]) == final["no"][2][1]
    assert json.loads(invoke("report", str(out), "--points", "-f", "json").stdout) == json.loads(render_points(rows,
                                                                                                               "json"))
    assert "--points: needs --format csv" in one_line(invoke("report", str(out), "--points"))
    assert "leave out the points that diverged" in sweep_summary(data)["quantiles"]
    assert "leave out the points that diverged" in " ".join(invoke("report", str(out)).stdout.split())
