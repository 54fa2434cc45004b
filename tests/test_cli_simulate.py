"""`underact simulate`: the documented result layout, the final-error table, plan reuse and bad input."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
import yaml

import underact_cli as ua
from underact_cli.storage import save_plan

from .conftest import (
    CONFIGS,
    assert_one_line_error,
    assert_shown,
    documented_datasets,
    invoke,
    paper_plan,
    run_cli,
    shape_of,
    without_plan_cache,
)

pytestmark = pytest.mark.slow  # the command line on whole experiments

NAMES = ["paper_vi_b_2link", "paper_vi_a_3link"]


@pytest.fixture(scope="module")
def plan_files(tmp_path_factory) -> dict[str, str]:
    """Plan files of the shipped configs, written from the session's plans."""
    root = tmp_path_factory.mktemp("plans")
    files = {}
    for name in NAMES:
        config, plan = paper_plan(f"{name}.yaml")
        files[name] = str(root / f"{name}_plan.h5")
        save_plan(files[name], config, str(CONFIGS / f"{name}.yaml"), plan)
    return files


def _simulate(name: str, out, *extra: str):
    return invoke("simulate", str(CONFIGS / f"{name}.yaml"), "-o", str(out), *extra)


#: Datasets a simulation file has only where its config asks for them.
OPTIONAL = ("/plant/torque_noise", "/plant/pushes")


def _expected(dataset: str, controllers: list[str]) -> list[str]:
    if "{c}" in dataset:
        return [dataset.replace("{c}", c) for c in controllers]
    if dataset.startswith("/runs/"):  # a controller's own statistics
        return [dataset] if dataset.split("/")[2] in controllers else []
    return [] if dataset in OPTIONAL else [dataset]


@pytest.mark.parametrize("name", NAMES)
def test_simulation_file_matches_documented_layout_and_table(name, plan_files, tmp_path):
    out = tmp_path / "sim.h5"
    proc = _simulate(name, out, "--plan", plan_files[name])
    assert proc.returncode == 0, proc.stderr
    config = ua.load_config(CONFIGS / f"{name}.yaml")
    controllers = config.simulation.controllers
    t = config.build_timing()
    with h5py.File(out, "r") as f:
        assert f.attrs["kind"] == "simulation"
        sizes = dict(n=config.robot.n, nx=2 * config.robot.n, n_u=1, m=t.m, J=t.n_sub_intervals,
                     N=t.n_samples, m_S=t.m_S, P=f["plan/attempts/residual"].shape[0],
                     L=f["plan/solutions/norm"].shape[0])
        docs = {**documented_datasets("plan"), **documented_datasets("simulation")}
        expected = {d: expr for doc, expr in docs.items() for d in _expected(doc, controllers)}
        for dataset, expr in expected.items():
            assert f[dataset].shape == shape_of(expr, sizes), dataset
        found = []
        f.visititems(lambda k, obj: found.append("/" + k) if isinstance(obj, h5py.Dataset) else None)
        assert sorted(found) == sorted(expected)
        for c in controllers:
            run = f[f"runs/{c}"]
            np.testing.assert_array_equal(run["t"][()], f["plan/t"][()])  # soft links resolve
            np.testing.assert_array_equal(run["x_hat"][()], f["plan/x_hat"][()])
            final = run["final_error"][()]
            row = next(line for line in proc.stdout.splitlines() if line.strip("│ ").startswith(c + " "))
            if run.attrs["diverged"]:  # VI-B's feedforward: the passive joint swings beyond the bound
                k = run.attrs["diverged_at"]
                assert np.all(np.isnan(final)) and np.all(np.isnan(run["x"][k:])) and np.all(np.isfinite(run["x"][:k]))
                assert f"diverged at t = {f['plan/t'][k]:.3f} s" in row
                continue
            np.testing.assert_allclose(final, run["x"][-1, :config.robot.n] - f["plan/x_hat"][-1, :config.robot.n])
            # the printed table shows the stored final errors in degrees
            cells = [cell.strip() for cell in row.split("│")[2:-2]]
            for value, cell in zip(np.degrees(final), cells[::3] if config.reference else cells):
                assert_shown(cell, value)
        kept = next(c for c in controllers if not f[f"runs/{c}"].attrs["diverged"])
        np.testing.assert_array_equal(f[f"runs/{kept}/y"][()] - f[f"runs/{kept}/x"][()], f["plant/noise"][()])
    for c, values in config.reference.final_errors.items():  # the paper's numbers beside ours
        row = next(line for line in proc.stdout.splitlines() if line.strip("│ ").startswith(c + " "))
        for value in values:
            assert f"{value:.1f}" in row
    assert "NO:" in proc.stdout and "T_S = 32.0 ms" in proc.stdout


def test_reused_plan_gives_the_same_runs_as_planning_afresh(plan_files, tmp_path):
    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    afresh = run_cli("simulate", str(CONFIGS / "paper_vi_b_2link.yaml"), "-o", str(a), "--controllers", "ff,el",
                     env=without_plan_cache())
    assert afresh.returncode == 0, afresh.stderr
    proc = _simulate("paper_vi_b_2link", b, "--controllers", "ff,el", "--plan", plan_files["paper_vi_b_2link"])
    assert proc.returncode == 0, proc.stderr
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        assert sorted(fa["runs"]) == sorted(fb["runs"]) == ["el", "ff"]
        for c in ("ff", "el"):
            np.testing.assert_allclose(fa[f"runs/{c}/x"][()], fb[f"runs/{c}/x"][()], rtol=0, atol=1e-12)
        stored = yaml.safe_load(fb["config"][()].decode())
        assert stored["simulation"]["controllers"] == ["ff", "el"]


def test_reused_plan_recomputes_gains_for_a_new_mu_el(plan_files, tmp_path):
    out = tmp_path / "mu.h5"
    proc = _simulate("paper_vi_b_2link", out, "--plan", plan_files["paper_vi_b_2link"], "--controllers", "el",
                     "--set", "controllers.el.mu=0.1")
    assert proc.returncode == 0, proc.stderr
    with h5py.File(out, "r") as f, h5py.File(plan_files["paper_vi_b_2link"], "r") as p:
        assert f["gains"].attrs["mu_EL"] == 0.1
        np.testing.assert_array_equal(f["plan/u_hat"][()], p["plan/u_hat"][()])
        assert not np.allclose(f["gains/R"][()], p["gains/R"][()])


def test_plan_for_another_robot_is_refused_in_one_line(plan_files, tmp_path):
    out = tmp_path / "x.h5"
    proc = _simulate("paper_vi_b_2link", out, "--plan", plan_files["paper_vi_b_2link"],
                     "--set", "robot.links.1.mass=1.5")
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and "Traceback" not in proc.stderr
    assert "robot.links.1.mass" in lines[0] and "paper_vi_b_2link_plan.h5" in lines[0]
    proc = _simulate("paper_vi_b_2link", out, "--plan", plan_files["paper_vi_a_3link"])
    assert proc.returncode == 2 and "robot.links" in proc.stderr
    assert not out.exists()


def test_diverging_run_is_stored_and_reported(plan_files, tmp_path):
    out = tmp_path / "div.h5"
    proc = _simulate("paper_vi_b_2link", out, "--plan", plan_files["paper_vi_b_2link"], "--controllers", "el,no",
                     "--set", "controllers.el.mu=1e-6")
    assert proc.returncode == 0, proc.stderr
    assert "diverged" in proc.stdout
    with h5py.File(out, "r") as f:
        assert f["runs/el"].attrs["diverged"] and not f["runs/no"].attrs["diverged"]
        assert np.all(np.isnan(f["runs/el/final_error"][()]))
        assert "beyond the bound" in f["runs/el"].attrs["reason"]


@pytest.mark.parametrize(("args", "message"), [
    (["--controllers", "ff,pid"], "--controllers: unknown controller 'pid'"),
    (["--plan", "missing.h5"], "missing.h5: no such file"),
    (["--set", "simulation.divergence_bound=-1"], "simulation.divergence_bound"),
])
def test_bad_simulate_input_gives_one_line(args, message, tmp_path):
    out = tmp_path / "bad.h5"
    proc = _simulate("paper_vi_b_2link", out, *args)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and message in lines[0], proc.stderr
    assert not out.exists()


def test_an_unknown_controller_on_the_command_line_is_blamed_on_the_option(tmp_path):
    proc = invoke("simulate", str(CONFIGS / "paper_vi_b_2link.yaml"), "--controllers", "ff,xx",
                   "-o", str(tmp_path / "o.h5"))
    assert_one_line_error(proc, "--controllers: unknown controller 'xx'", "ff, el, el_initial, no")
    assert "paper_vi_b_2link.yaml" not in proc.stderr and list(tmp_path.iterdir()) == []


def test_gif_without_plots_fails_before_printing_the_report(tmp_path):
    proc = invoke("report", str(tmp_path / "never_read.h5"), "--gif")
    assert_one_line_error(proc, "--gif: needs --plots DIR")
    assert proc.stdout == ""
