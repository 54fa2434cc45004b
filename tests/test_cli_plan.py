"""`underact plan` on the shipped configs writes the documented layout, atomically."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
import yaml

import underact_cli as ua
from underact_cli.storage import LAYOUT_VERSION

from .conftest import CONFIGS, assert_one_line_error, documented_datasets, invoke, run_cli, shape_of, without_plan_cache

pytestmark = pytest.mark.slow  # the command line on whole experiments


@pytest.mark.parametrize("name", ["paper_vi_b_2link", "paper_vi_a_3link"])
def test_plan_file_matches_documented_layout(name, tmp_path):
    out = tmp_path / f"{name}.h5"
    proc = invoke("plan", str(CONFIGS / f"{name}.yaml"), "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "terminal residual" in proc.stdout
    config = ua.load_config(CONFIGS / f"{name}.yaml")
    t = config.build_timing()
    with h5py.File(out, "r") as f:
        assert f.attrs["format"] == "underact" and f.attrs["layout_version"] == LAYOUT_VERSION == 2
        for attr in ("kind", "underact_version", "created_utc", "command", "config_path"):
            assert attr in f.attrs
        P = f["plan/attempts/residual"].shape[0]
        sizes = dict(n=config.robot.n, nx=2 * config.robot.n, n_u=1, m=t.m, J=t.n_sub_intervals,
                     N=t.n_samples, m_S=t.m_S, P=P, L=f["plan/solutions/norm"].shape[0])
        docs = documented_datasets()
        assert len(docs) > 15
        for dataset, expr in docs.items():
            assert dataset in f, dataset
            assert f[dataset].shape == shape_of(expr, sizes), dataset
        # every dataset in the file is documented
        found = []
        f.visititems(lambda k, obj: found.append("/" + k) if isinstance(obj, h5py.Dataset) else None)
        assert sorted(found) == sorted(docs)
        # the stored config is the resolved one and round-trips
        stored = yaml.safe_load(f["config"][()].decode())
        assert stored["timing"]["m"] == t.m
        assert f["plan"].attrs["residual"] < 1e-8
        np.testing.assert_allclose(f["plan/t"][-1], t.duration)


def test_failed_planning_leaves_no_file(tmp_path):
    out = tmp_path / "never.h5"
    proc = invoke("plan", str(CONFIGS / "paper_vi_b_2link.yaml"), "-o", str(out), "--set", "timing.m=4",
                   "--set", "planning.random_starts=0", "--set", "planning.max_iterations=2",
                   "--set", "planning.continuation_stages=1", "--set", "planning.wide_rounds=1",
                   "--set", "planning.wide_iterations=2")
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "did not reach the goal" in lines[0] and "paper_vi_b_2link.yaml" in lines[0]
    assert "motion.goal [90.0, 45.0] not reached in m T = 1.536 s" in lines[0] and "timing.m" in lines[0]
    assert not out.exists()
    assert not list(tmp_path.iterdir())  # no temporary left behind either


def test_atomic_write_keeps_old_file_on_failure(tmp_path):
    from underact_cli.storage import atomic_h5
    target = tmp_path / "r.h5"
    with atomic_h5(target) as f:
        f["x"] = 1
    with pytest.raises(RuntimeError):
        with atomic_h5(target) as f:
            f["x"] = 2
            raise RuntimeError("boom")
    with h5py.File(target, "r") as f:
        assert f["x"][()] == 1
    assert [p.name for p in tmp_path.iterdir()] == ["r.h5"]


def test_open_result_rejects_foreign_files(tmp_path):
    from underact_cli.errors import UnderactError
    from underact_cli.storage import open_result
    text = tmp_path / "a.h5"
    text.write_text("not hdf5")
    with pytest.raises(UnderactError, match="not an HDF5 file"):
        open_result(text)
    foreign = tmp_path / "b.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = 1
    with pytest.raises(UnderactError, match="not an underact result file"):
        open_result(foreign)
    with pytest.raises(UnderactError, match="no such file"):
        open_result(tmp_path / "c.h5")


def test_planning_does_not_depend_on_the_number_of_workers(tmp_path):
    files = {}
    for workers in ("1", "2"):
        files[workers] = tmp_path / f"plan_{workers}.h5"
        proc = run_cli("plan", str(CONFIGS / "cart_pole_transfer.yaml"), "-o", str(files[workers]), "-j", workers,
                       env=without_plan_cache())  # planned by each
        assert proc.returncode == 0, proc.stderr
    with h5py.File(files["1"], "r") as a, h5py.File(files["2"], "r") as b:
        np.testing.assert_array_equal(a["plan/u_hat"][()], b["plan/u_hat"][()])
        np.testing.assert_array_equal(a["plan/attempts/u"][()], b["plan/attempts/u"][()])


@pytest.mark.parametrize("command", ["plan", "simulate", "sweep"])
def test_zero_workers_is_one_line(command, tmp_path):
    target = CONFIGS / ("paper_vi_b_2link.yaml" if command != "sweep" else "sweeps/mu_vi_b.yaml")
    proc = invoke(command, str(target), "-j", "0", "-o", str(tmp_path / "o.h5"))
    assert_one_line_error(proc, "-j/--workers: at least 1 worker process, got 0")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", ["plan", "simulate"])
def test_an_existing_output_is_replaced_only_with_overwrite(command, tmp_path):
    """The one policy of every command that writes results (sweep's --overwrite and --resume included):
    an existing file is refused before any work, and replaced with --overwrite."""
    out = tmp_path / "result.h5"
    out.write_bytes(b"an earlier result")
    config = str(CONFIGS / "cart_pole_transfer.yaml")
    assert_one_line_error(invoke(command, config, "-o", str(out)), str(out), "exists; pass --overwrite to replace it")
    assert out.read_bytes() == b"an earlier result"
    proc = invoke(command, config, "-o", str(out), "--overwrite")
    assert proc.returncode == 0, proc.stderr
    with h5py.File(out, "r") as f:
        assert f.attrs["kind"] == ("plan" if command == "plan" else "simulation")


@pytest.mark.parametrize("command", ["plan", "simulate"])
def test_an_output_that_cannot_be_written_is_refused_before_planning(command, tmp_path):
    folder = tmp_path / "a_folder"
    folder.mkdir()
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    config = str(CONFIGS / "paper_vi_a_3link.yaml")  # plans for seconds: refused before that
    for output, message in ((folder, "is a directory; the output must be a file"),
                            (a_file / "x.h5", "is a file, not a folder")):
        proc = invoke(command, config, "-o", str(output))
        assert_one_line_error(proc, str(output), message)
        assert "planning" not in proc.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "a_folder"]


def test_report_plots_onto_a_file_is_refused_before_the_report(tmp_path):
    a_file = tmp_path / "figures"
    a_file.write_text("")
    proc = invoke("report", str(tmp_path / "missing.h5"), "--plots", str(a_file))
    assert_one_line_error(proc, "is a file; the output must be a folder")
