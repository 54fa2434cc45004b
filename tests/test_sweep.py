"""Sweeps: expansion, validation before running, failures, resume after a kill, Dask = local."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from underact_cli.analysis.figures import sweep_figure_specs
from underact_cli.analysis.report import sweep_summary
from underact_cli.errors import ConfigError, ResultFileError
from underact_cli.storage import PointRecord, read_sweep
from underact_cli.sweep import executors, load_sweep, run_sweep
from underact_cli.sweep.journal import Journal
from underact_cli.sweep.runner import _recorded, header

from .conftest import CONFIGS, damaged_copies, documented_datasets, leaves_nothing, one_line, run_cli, shape_of
from .processes import signal_group

pytestmark = pytest.mark.slow  # the command line on whole experiments

VI_B = str(CONFIGS / "paper_vi_b_2link.yaml")


def write_sweep(tmp_path: Path, **body) -> Path:
    data = {"name": "t", "base": VI_B, "controllers": ["ff", "el"], **body}
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_sweep_takes_its_base_configs_success_bound_unless_it_gives_its_own(tmp_path):
    """The base config's simulation.success_bound (here set by the sweep's overrides) is the sweep's success
    bound, in its file and its points' success, unless success.max_final_error overrides it."""
    axes = [{"key": "perturbations.initial_error.1", "values": [-1.0, 1.0]}]
    path = write_sweep(tmp_path, controllers=["el"], axes=axes, set=["simulation.success_bound=0.05"])
    sweep = load_sweep(path)
    assert sweep.success_bound == 0.05
    out = tmp_path / "bound.h5"
    records = run_sweep(sweep, out, workers=1)
    assert read_sweep(out).success_bound == 0.05
    for record in records.values():
        el = record.controllers["el"]
        assert el.success == bool(np.all(np.abs(el.final_error) < 0.05))
    assert any(not r.controllers["el"].success for r in records.values())  # EL misses 0.05 deg
    own = load_sweep(write_sweep(tmp_path, controllers=["el"], axes=axes, set=["simulation.success_bound=0.05"],
                                 success={"max_final_error": 3.0}))
    assert own.success_bound == 3.0


def test_grid_expansion_counts_and_values(tmp_path):
    sw = load_sweep(write_sweep(tmp_path, axes=[
        {"key": "perturbations.initial_error.1", "linspace": {"start": -10, "stop": 10, "num": 5}},
        {"key": "controllers.el.mu", "logspace": {"start": 1e-4, "stop": 1e-1, "num": 4}},
        {"key": "perturbations.seed", "values": [1, 2]}]))
    assert len(sw.points) == 5 * 4 * 2
    np.testing.assert_allclose(sorted({p["perturbations.initial_error.1"] for p in sw.points}), [-10, -5, 0, 5, 10])
    np.testing.assert_allclose(sorted({p["controllers.el.mu"] for p in sw.points}), [1e-4, 1e-3, 1e-2, 1e-1])
    # dotted keys reach nested list items; the rest of the base stays
    for p, cfg in zip(sw.points, sw.configs):
        assert cfg.perturbations.initial_error == [0.0, p["perturbations.initial_error.1"]]
        assert cfg.controllers.el.mu == pytest.approx(p["controllers.el.mu"])
        assert cfg.perturbations.seed == p["perturbations.seed"]
        assert cfg.simulation.controllers == ["ff", "el"]


def test_random_samples_are_reproducible_for_a_seed(tmp_path):
    body = {"random": {"samples": 200, "seed": 3, "keys": [
        {"key": "perturbations.initial_error.1", "uniform": [-5, 5]},
        {"key": "controllers.no.mu", "log_uniform": [1e-3, 1e-1]},
        {"key": "perturbations.initial_error.0", "normal": [1.0, 0.5]}]}}
    a = load_sweep(write_sweep(tmp_path, **body)).points
    b = load_sweep(write_sweep(tmp_path, **body)).points
    assert a == b and len(a) == 200
    e1 = np.array([p["perturbations.initial_error.1"] for p in a])
    mu = np.array([p["controllers.no.mu"] for p in a])
    e0 = np.array([p["perturbations.initial_error.0"] for p in a])
    assert e1.min() >= -5 and e1.max() <= 5 and mu.min() >= 1e-3 and mu.max() <= 1e-1
    assert abs(np.mean(np.log10(mu)) + 2) < 0.15  # uniform in log
    assert abs(e0.mean() - 1.0) < 0.15 and abs(e0.std() - 0.5) < 0.1
    body["random"]["seed"] = 4
    assert load_sweep(write_sweep(tmp_path, **body)).points != a
    # grid x random: the product
    body["axes"] = [{"key": "perturbations.seed", "values": [0, 1, 2]}]
    assert len(load_sweep(write_sweep(tmp_path, **body)).points) == 600


@pytest.mark.parametrize(("body", "message"), [
    ({"axes": [{"key": "perturbations.initial_eror.1", "values": [1]}]}, "perturbations.initial_eror: no such key"),
    ({"axes": [{"key": "perturbations.initial_error.5", "values": [1]}]},
     "perturbations.initial_error.5: no such item"),
    ({"axes": [{"key": "robot.links.0.mass", "values": [1.0, -1.0]}]}, "point 1: robot.links.0.mass"),
    ({"axes": [{"key": "controllers.el.mu", "linspace": {"start": 0, "stop": 1, "num": 2},
                "values": [1]}]}, "exactly one of values"),
    ({}, "give axes, random samples or both"),
    ({"base": "missing.yaml", "axes": [{"key": "perturbations.seed", "values": [0]}]}, "base: "),
    ({"axes": [{"key": "perturbations.seed", "values": [0]}], "sucess": {"max_final_error": 1}}, "sucess: unknown key"),
    ({"axes": [{"key": "perturbations.velocity.cutoff", "values": [4], "set": ["perturbations.velocity.estimate"]}],
      "combine": "each"}, "set: each entry is key=value"),
    ({"axes": [{"key": "perturbations.velocity.cutoff", "values": [4],
                "set": ["perturbations.velocity.estimate=filtered"]}]}, "an axis's set needs combine: each"),
    ({"axes": [{"key": "perturbations.velocity.cutoff", "values": [4, 20]}], "combine": "each"},
     "point 1: perturbations.velocity.cutoff: 20 Hz is not below the Nyquist frequency"),
    ({"axes": [{"key": "perturbations.delay.measurement", "values": [0.0, 0.032], "group": "delay"}],
      "combine": "each"}, "estimator.kind: auto gives some points an estimator and others none"),
])
def test_bad_sweeps_are_rejected_before_any_point_runs(tmp_path, body, message):
    path = write_sweep(tmp_path, **body)
    with pytest.raises(ConfigError, match=message):
        load_sweep(path)
    out = tmp_path / "out.h5"
    proc = run_cli("sweep", str(path), "-o", str(out))
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and message in lines[0] and str(path) in lines[0], proc.stderr
    assert not out.exists() and not list(tmp_path.glob("*.parts"))


def test_a_failing_point_is_recorded_and_the_others_complete(tmp_path):
    # VI-B's plan peaks at 6.7 rad/s^2: within 100 it plans, within 1 it cannot
    path = write_sweep(tmp_path, controllers=["el"], axes=[{"key": "robot.input_limit", "values": [100, 1]}])
    out = tmp_path / "fail.h5"
    records = run_sweep(load_sweep(path), out, workers=1)
    assert records[0].ok and records[1].status == "failed"
    data = read_sweep(out)
    assert data.status == ["ok", "failed"] and "no plan within the actuator limits" in data.error[1]
    assert np.all(np.isfinite(data.controllers["el"]["final_error"][0]))
    assert np.all(np.isnan(data.controllers["el"]["final_error"][1]))
    assert sweep_summary(data)["failures"][0]["index"] == 1
    assert not out.with_name(out.name + ".parts").exists()  # journal gone once complete


def _resume_sweep(tmp_path: Path) -> Path:
    # NO with 100 LM steps per sample: slow enough points (~0.3 s) to kill the sweep in the middle
    return write_sweep(tmp_path, controllers=["ff", "el", "no"], set=["controllers.no.iterations=100"],
                       axes=[{"key": "perturbations.initial_error.1",
                              "linspace": {"start": -20, "stop": 20, "num": 16}}])


@pytest.fixture(scope="module")
def resume_reference(tmp_path_factory) -> tuple[Path, Path]:
    """The resume tests' sweep and its uninterrupted run (one serial process)."""
    root = tmp_path_factory.mktemp("resume")
    sweep_path = _resume_sweep(root)
    ref = root / "ref.h5"
    run_sweep(load_sweep(sweep_path), ref, workers=1)
    return sweep_path, ref


def _final(path: Path) -> dict[str, np.ndarray]:
    with h5py.File(path, "r") as f:
        return {c: f[f"points/{c}/final_error"][()] for c in f["points"] if isinstance(f["points"][c], h5py.Group)} \
            | {"done": f["points/done"][()]}


@pytest.mark.long
@pytest.mark.parametrize("sig, executor", [(signal.SIGKILL, "local"), (signal.SIGINT, "local"),
                                           (signal.SIGINT, "dask")], ids=["crash", "ctrl-c", "ctrl-c-dask"])
def test_resume_after_a_kill_runs_only_the_missing_points(resume_reference, tmp_path, sig, executor):
    if executor == "dask":
        pytest.importorskip("distributed")
    sweep_path, ref = resume_reference
    out = tmp_path / "killed.h5"
    parts = out.with_name(out.name + ".parts")
    proc = subprocess.Popen([sys.executable, "-m", "underact_cli", "sweep", str(sweep_path), "-o", str(out),
                             "-j", "2", "--executor", executor], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)  # Ctrl-C: SIGINT to the process group
    deadline = time.monotonic() + 120
    while len(list(parts.glob("point_*.pkl"))) < 4 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    signal_group(proc, sig)
    stderr = proc.communicate()[1]
    done_before = {int(p.stem.split("_")[1]) for p in parts.glob("point_*.pkl")}
    assert 4 <= len(done_before) < 16, "the kill came too late to test a resume"
    if sig == signal.SIGINT:
        errors = [line for line in stderr.splitlines() if line.startswith("error:")]
        assert proc.returncode == 130 and "Traceback" not in stderr and "WARNING" not in stderr, stderr
        assert len(errors) == 1 and "--resume" in errors[0]
        with h5py.File(out, "r") as f:  # written on the way out: every journaled point, nothing else
            assert set(np.flatnonzero(f["points/done"][()])) == done_before
    pids_before = {}
    for i in done_before:
        with (parts / f"point_{i:06d}.pkl").open("rb") as f:
            pids_before[i] = __import__("pickle").load(f).pid
    resumed = run_cli("sweep", str(sweep_path), "-o", str(out), "--resume", "-j", "2")
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming: {len(done_before)} of 16 points were done" in resumed.stderr
    a, b = _final(ref), _final(out)
    assert b["done"].all()
    for c in ("ff", "el", "no"):
        np.testing.assert_allclose(b[c], a[c], rtol=0, atol=1e-10)
    with h5py.File(out, "r") as f:
        pids = f["points/pid"][()]
    for i, pid in pids_before.items():  # journaled points were not run again
        assert pids[i] == pid
    assert not set(pids[sorted(set(range(16)) - done_before)]) & set(pids_before.values())
    assert not parts.exists()


def test_a_journal_file_that_a_power_cut_left_unreadable_is_dropped_and_its_point_runs_again(tmp_path):
    """Journal files are renamed into place but not synced one by one: after a power cut one may be empty or
    cut short; reopening the journal keeps the readable points and removes the rest."""
    out = tmp_path / "x.h5"
    journal = Journal(out, "fingerprint")
    journal.open(resume=False)
    for i in range(3):
        journal.add(PointRecord(i, "ok", "", os.getpid(), 0.1))
    whole = (journal.dir / "point_000001.pkl").read_bytes()
    (journal.dir / "point_000001.pkl").write_bytes(whole[:len(whole) // 2])
    (journal.dir / "point_000002.pkl").write_bytes(b"")
    assert sorted(Journal(out, "fingerprint").open(resume=True)) == [0]
    assert sorted(p.name for p in journal.dir.glob("point_*.pkl")) == ["point_000000.pkl"]


def test_a_journal_with_points_needs_resume_and_one_without_is_started_afresh(tmp_path):
    sweep_path = write_sweep(tmp_path, axes=[{"key": "perturbations.initial_error.1", "values": [-5, 5]}])
    out = tmp_path / "x.h5"
    parts = out.with_name(out.name + ".parts")
    parts.mkdir()
    (parts / "point_000000.pkl").write_bytes(b"a completed point")
    with leaves_nothing(tmp_path):
        proc = run_cli("sweep", str(sweep_path), "-o", str(out))
    assert "a journal of an unfinished sweep exists; pass --resume to continue it" in one_line(proc)
    (parts / "point_000000.pkl").unlink()
    (parts / "sweep.json").write_text("the stamp of a sweep stopped before its first point")
    proc = run_cli("sweep", str(sweep_path), "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    assert read_sweep(out).done.all() and not parts.exists()


def test_local_workers_taking_points_in_chunks_give_every_point_once_as_one_process_does(tmp_path):
    path = write_sweep(tmp_path, controllers=["el"],
                       axes=[{"key": "perturbations.initial_error.1", "linspace": {"start": -9, "stop": 9, "num": 40}}])
    assert executors.chunk_size(40, 2) == 2
    one, two = tmp_path / "one.h5", tmp_path / "two.h5"
    run_sweep(load_sweep(path), one, workers=1)
    records = run_sweep(load_sweep(path), two, workers=2)
    assert sorted(records) == list(range(40))
    np.testing.assert_array_equal(_final(two)["el"], _final(one)["el"])


def test_dask_executor_on_a_local_cluster_matches_local(tmp_path):
    pytest.importorskip("distributed")
    path = write_sweep(tmp_path, axes=[{"key": "perturbations.initial_error.1", "values": [-5, 0, 5]}])
    local, dask = tmp_path / "local.h5", tmp_path / "dask.h5"
    run_sweep(load_sweep(path), local, workers=2)
    proc = run_cli("sweep", str(path), "-o", str(dask), "--executor", "dask", "-j", "2")
    assert proc.returncode == 0, proc.stderr
    a, b = _final(local), _final(dask)
    for c in ("ff", "el"):
        np.testing.assert_allclose(b[c], a[c], rtol=0, atol=1e-12)


def test_roc_map_shows_the_stored_success_and_errors(tmp_path):
    path = write_sweep(tmp_path, controllers=["el"], axes=[
        {"key": "perturbations.initial_error.0", "values": [-1, 1]},
        {"key": "perturbations.initial_error.1", "values": [-2, 0, 2]}])
    out = tmp_path / "roc.h5"
    run_sweep(load_sweep(path), out, workers=1)
    data = read_sweep(out)
    (spec, boxes) = sweep_figure_specs(data)
    success, error = spec.axes
    with h5py.File(out, "r") as f:
        values, ok = f["points/values"][()], f["points/el/success"][()]
        final = f["points/el/final_error"][()]
    np.testing.assert_array_equal(success.image_x, [-1, 1])
    np.testing.assert_array_equal(success.image_y, [-2, 0, 2])
    with h5py.File(out, "r") as f:
        diverged = f["points/el/diverged"][()]
    for (x, y), s, d, e in zip(values, ok, diverged, final):
        i, j = list(success.image_y).index(y), list(success.image_x).index(x)
        assert success.image[i, j] == (0.0 if d else 2.0 if s else 1.0)  # diverged, missed, reached
        assert error.image[i, j] == pytest.approx(np.max(np.abs(e)))
    np.testing.assert_allclose(np.sort(boxes.axes[0].box["el"]), np.sort(np.max(np.abs(final), axis=1)))
    proc = run_cli("report", str(out), "--plots", str(tmp_path / "plots"), "--format", "json")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == ["error_distribution.png", "roc_map.png"]


def test_sweep_file_matches_documented_layout(tmp_path):

    path = write_sweep(tmp_path, controllers=["el", "no"], axes=[
        {"key": "perturbations.initial_error.1", "values": [-1, 1]}, {"key": "perturbations.seed", "values": [0, 1]}])
    out = tmp_path / "layout.h5"
    run_sweep(load_sweep(path), out, workers=1)
    expected = {}
    for dataset, expr in documented_datasets("sweep").items():
        if dataset.startswith("/signals/"):  # with --keep-signals only
            continue
        for c in (["el", "no"] if "{c}" in dataset else ["no"] if "{o}" in dataset else [None]):
            expected[dataset.replace("{c}", c).replace("{o}", c) if c else dataset] = expr
    with h5py.File(out, "r") as f:
        assert f.attrs["kind"] == "sweep"
        found = []
        f.visititems(lambda k, obj: found.append("/" + k) if isinstance(obj, h5py.Dataset) else None)
        assert sorted(found) == sorted(expected)
        for dataset, expr in expected.items():
            assert f[dataset].shape == shape_of(expr, {"P": 4, "K": 2, "n": 2}), dataset


def test_keep_signals_stores_every_run(tmp_path):
    path = write_sweep(tmp_path, axes=[{"key": "perturbations.initial_error.1", "values": [-3, 3]}])
    out = tmp_path / "signals.h5"
    records = run_sweep(load_sweep(path), out, workers=1, keep_signals=True)
    with h5py.File(out, "r") as f:
        for i in (0, 1):
            for c in ("ff", "el"):
                x = f[f"signals/{i}/{c}/x"][()]
                np.testing.assert_array_equal(x, records[i].controllers[c].x)
                assert x.shape == (73, 4) and f[f"signals/{i}/{c}/u"].shape == (72, 1)
                # the stored final error is the stored trajectory's (x_hat(mT) is the goal to 1e-10)
                np.testing.assert_allclose(np.radians(f[f"points/{c}/final_error"][i]),
                                           x[-1, :2] - _goal(), atol=1e-9)


def _goal() -> np.ndarray:
    return np.radians([90.0, 45.0])


def test_unreachable_dask_scheduler_gives_one_line_and_leaves_nothing(tmp_path):
    pytest.importorskip("distributed")
    path = write_sweep(tmp_path, axes=[{"key": "perturbations.initial_error.1", "values": [0]}])
    out = tmp_path / "none.h5"
    proc = run_cli("sweep", str(path), "-o", str(out), "--executor", "dask", "--scheduler", "tcp://127.0.0.1:9",
                   "--connect-timeout", "1")
    lines = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert proc.returncode == 2 and len(lines) == 1 and "cannot connect" in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists() and not out.with_name(out.name + ".parts").exists()


def test_one_axis_sweep_plots_error_over_the_value(tmp_path):
    path = write_sweep(tmp_path, controllers=["el"], axes=[
        {"key": "controllers.el.mu", "logspace": {"start": 1e-3, "stop": 1e-1, "num": 3}}])
    out = tmp_path / "mu.h5"
    run_sweep(load_sweep(path), out, workers=1)
    spec = sweep_figure_specs(read_sweep(out))[0]
    (ax,) = spec.axes
    assert spec.name == "error_over_value" and ax.log_x
    with h5py.File(out, "r") as f:
        np.testing.assert_allclose(ax.series[0].x, f["points/values"][:, 0])
        np.testing.assert_allclose(ax.series[0].y, np.max(np.abs(f["points/el/final_error"][()]), axis=1))


def test_one_axis_sweep_with_no_plots_its_timing_over_the_value(tmp_path):
    path = write_sweep(tmp_path, controllers=["no"], axes=[{"key": "controllers.no.iterations", "values": [1, 100]}])
    out = tmp_path / "iterations.h5"
    run_sweep(load_sweep(path), out, workers=1)
    specs = {s.name: s for s in sweep_figure_specs(read_sweep(out))}
    assert set(specs) == {"error_over_value", "no_timing_over_value", "error_distribution"}
    time_ax, *misses = specs["no_timing_over_value"].axes
    assert time_ax.log_x and specs["error_over_value"].axes[0].log_x  # values span two decades
    with h5py.File(out, "r") as f:
        no = {k: f[f"points/no/{k}"][()] for k in f["points/no"]}
    median, longest, deadline = time_ax.series
    np.testing.assert_array_equal(median.y, no["compute_median_ms"])
    np.testing.assert_array_equal(longest.y, no["compute_max_ms"])
    np.testing.assert_array_equal(deadline.y, [32.0, 32.0])  # T_S of VI-B
    if no["deadline_misses"].max() > 0:  # the panel of deadline misses is drawn where there are any
        np.testing.assert_array_equal(misses[0].series[0].y, no["deadline_misses"])
    else:
        assert misses == []
    assert no["iterations_median"][0] == 1 and no["iterations_median"][1] <= 100  # the budget bounds the steps
    assert np.all(no["compute_median_ms"] <= no["compute_max_ms"])
    content = sweep_summary(read_sweep(out))["controllers"]["no"]
    assert content["compute_max_ms"] == pytest.approx(no["compute_max_ms"].max())
    assert content["points_missing_deadlines"] == int(np.sum(no["deadline_misses"] > 0))


SHIPPED_POINTS = {"roc_vi_b": 121, "roc_vi_b_peers": 49, "mismatch_vi_a": 60, "mu_vi_b": 11, "iterations_vi_a": 8,
                  "robustness_vi_b": 36, "roc_vi_b_fine": 10000}


@pytest.mark.parametrize(("name", "points"), SHIPPED_POINTS.items())
def test_shipped_sweeps_validate_every_point(name, points):
    sweep = load_sweep(CONFIGS / "sweeps" / f"{name}.yaml")
    assert len(sweep.points) == len(sweep.configs) == points
    assert sorted(p.stem for p in (CONFIGS / "sweeps").glob("*.yaml")) == sorted(SHIPPED_POINTS)


def _datasets(path: Path) -> dict[str, np.ndarray]:
    with h5py.File(path, "r") as f:
        out = {}
        f.visititems(lambda k, obj: out.update({k: obj[()]}) if isinstance(obj, h5py.Dataset) else None)
        return out


#: A point's datasets that differ between two runs of it: its process, its wall time, and the deadline misses
#: that follow from its compute times (a sample over T_S on a loaded machine).
RUN_DEPENDENT = ("pid", "wall_time", "deadline_misses")


def test_resume_from_a_file_without_journal_runs_only_its_missing_points(tmp_path):
    from underact_cli.storage import save_sweep
    from underact_cli.sweep.runner import header

    path = write_sweep(tmp_path, controllers=["el", "no"],
                       axes=[{"key": "perturbations.initial_error.1", "values": [-4, -1, 1, 4]}])
    sweep = load_sweep(path)
    ref = tmp_path / "ref.h5"
    records = run_sweep(sweep, ref, workers=1, keep_signals=True)
    out = tmp_path / "partial.h5"
    save_sweep(out, header(sweep), {i: records[i] for i in (0, 2)})  # as a checkpoint leaves it, no journal
    ran = []
    resumed = run_sweep(sweep, out, workers=1, keep_signals=True, resume=True,
                        on_progress=lambda p: ran.append(p.record.index) if p.record else None)
    assert ran == [1, 3] and resumed.keys() == records.keys()
    a, b = _datasets(ref), _datasets(out)
    assert a.keys() == b.keys() and any(k.startswith("signals/") for k in a)
    for k in a:
        if k in ("sweep", "config") or k.split("/")[-1] in RUN_DEPENDENT or "compute" in k:
            continue  # what differs between two runs of the same points: process and timing
        np.testing.assert_array_equal(b[k], a[k], err_msg=k)
    np.testing.assert_array_equal(b["points/pid"][[0, 2]], a["points/pid"][[0, 2]])  # kept, not rerun
    # a finished sweep resumed runs nothing and rewrites the same points
    again = []
    run_sweep(sweep, ref, workers=1, keep_signals=True, resume=True,
              on_progress=lambda p: again.append(p.record) if p.record else None)
    assert again == []
    for k, v in _datasets(ref).items():
        np.testing.assert_array_equal(v, a[k], err_msg=k)


def test_resume_from_the_file_of_another_sweep_is_refused(tmp_path):
    path = write_sweep(tmp_path, controllers=["el"], axes=[{"key": "perturbations.initial_error.1", "values": [0]}])
    out = tmp_path / "a.h5"
    run_sweep(load_sweep(path), out, workers=1)
    other = write_sweep(tmp_path, controllers=["el"], axes=[{"key": "perturbations.initial_error.1", "values": [1]}])
    proc = run_cli("sweep", str(other), "-o", str(out), "--resume")
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and "different sweep" in lines[0], proc.stderr
    assert not out.with_name(out.name + ".parts").exists()
    assert _datasets(out)["points/values"][0, 0] == 0  # the file is untouched


def test_a_rerun_does_not_replace_the_results_without_overwrite(tmp_path):
    path = write_sweep(tmp_path, controllers=["el"], axes=[{"key": "perturbations.initial_error.1", "values": [0]}])
    out = tmp_path / "a.h5"
    out.write_bytes(b"earlier results")
    proc = run_cli("sweep", str(path), "-o", str(out))
    lines = [line for line in proc.stderr.splitlines() if line.strip()]  # no progress bar before the check
    assert proc.returncode == 2 and len(lines) == 1 and "--overwrite" in lines[0], proc.stderr
    assert out.read_bytes() == b"earlier results"
    proc = run_cli("sweep", str(path), "-o", str(out), "--overwrite", "-j", "1")
    assert proc.returncode == 0, proc.stderr
    assert read_sweep(out).done.all()


def test_dry_run_lists_the_validated_points_and_writes_nothing(tmp_path):
    out = tmp_path / "dry.h5"
    proc = run_cli("sweep", str(CONFIGS / "sweeps" / "roc_vi_b.yaml"), "-o", str(out), "--dry-run")
    assert proc.returncode == 0, proc.stderr
    assert "121 points, every one valid" in proc.stdout and "and 101 more" in proc.stdout
    sweep = load_sweep(CONFIGS / "sweeps" / "roc_vi_b.yaml")
    assert all(f"perturbations.initial_error.0={p['perturbations.initial_error.0']}" in proc.stdout
               for p in sweep.points[:20])
    assert not out.exists() and not out.with_name(out.name + ".parts").exists()


def test_every_damaged_dataset_of_a_sweep_file_is_one_error_or_not_needed(tmp_path):
    """Each dataset of a sweep file deleted, or cut by a row, in turn: reading it (report) and resuming from it
    either do not need it or fail with one line naming the file; the point tables' datasets are named."""
    path = write_sweep(tmp_path, controllers=["el", "no"],
                       axes=[{"key": "perturbations.initial_error.1", "values": [0, 5]}])
    sweep = load_sweep(path)
    out = tmp_path / "sweep.h5"
    run_sweep(sweep, out, workers=1)
    named = set()
    for name, _, copy in damaged_copies(out, tmp_path):
        for read in (read_sweep, lambda p: _recorded(p, header(sweep))):
            try:
                read(copy)
            except ResultFileError as exc:
                message = str(exc)
                assert message.startswith(str(copy)) and "\n" not in message, message
                named |= {name} if f"/{name}" in message else set()
    assert named >= {"points/done", "points/status", "points/values", "points/el/final_error", "points/no/diverged"}


def test_a_robustness_sweep_steps_each_axis_alone_and_draws_success_and_error_per_axis(tmp_path):
    """combine: each: the points are each axis's values in turn, the other keys at the base's; the figure has
    a success and an error panel per axis, with each controller's stored outcomes over the axis's values."""
    axes = [{"key": "perturbations.delay.measurement", "values": [0.0, 0.03]},
            {"key": "perturbations.encoder.counts_per_rev", "values": [100000, 64, 8]}]
    sweep = load_sweep(write_sweep(tmp_path, controllers=["el", "no"], axes=axes, combine="each"))
    assert sweep.points == [{"perturbations.delay.measurement": 0.0}, {"perturbations.delay.measurement": 0.03},
                            {"perturbations.encoder.counts_per_rev": 100000},
                            {"perturbations.encoder.counts_per_rev": 64}, {"perturbations.encoder.counts_per_rev": 8}]
    assert sweep.configs[3].perturbations.encoder.counts_per_rev == 64
    assert sweep.configs[3].perturbations.delay.measurement == 0.0
    out = tmp_path / "robust.h5"
    run_sweep(sweep, out, workers=1)
    data = read_sweep(out)
    spec = next(s for s in sweep_figure_specs(data) if s.name == "robustness")
    assert len(spec.axes) == 4
    success, error = spec.axes[2], spec.axes[3]  # the encoder's, over its values in order
    for s in success.series:
        np.testing.assert_array_equal(s.x, [8, 64, 100000])
        np.testing.assert_array_equal(s.y, data.controllers[s.label]["success"][[4, 3, 2]].astype(float))
    assert {s.label for s in error.series} == {"el", "no"}
    assert not data.controllers["no"]["success"][4]  # 8 counts per revolution: NO cannot track
