"""The fault suite: what happens between processes and around them. Two commands onto one output, a worker or
the main process killed at random moments (mid-checkpoint included), SIGTERM and SIGINT before the first point
and during, a disk with 0, 4 and 40 kB free, pipes closed early. Each asserts: nothing lost (point counts, the
final file equal to an uninterrupted run's after ``--resume``), at most one error line, no traceback, no
temporary or lock file left, no orphan process.

Every case runs ``UNDERACT_FAULT_TRIES`` times (default 5) at moments drawn at random (seeded). CI runs this
suite on its own: ``pytest -q -m fault``.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from .conftest import CONFIGS, assert_kept_as_said, run_cli
from .processes import Handle, all_ended, child_handles, signal_group
from .test_faults import small_disk  # noqa: F401 (a fixture)

pytestmark = pytest.mark.fault

TRIES = int(os.environ.get("UNDERACT_FAULT_TRIES", "5"))
SWEEP = str(CONFIGS / "sweeps" / "roc_vi_b.yaml")  # 121 points, about 2 s of work on 2 workers
SMALL = str(CONFIGS / "sweeps" / "mu_vi_b.yaml")  # 11 points
VI_B = str(CONFIGS / "paper_vi_b_2link.yaml")


def _start(*args: str, **popen) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "underact_cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **popen)


def _errors(stderr: str) -> list[str]:
    assert "Traceback" not in stderr and "Exception ignored" not in stderr, stderr
    return [line for line in stderr.splitlines() if line.startswith("error:")]


def _one_error(proc: subprocess.Popen, stderr: str) -> str:
    errors = _errors(stderr)
    assert proc.returncode != 0 and len(errors) == 1, (proc.returncode, stderr)
    return errors[0]


def _final(path: Path) -> dict[str, np.ndarray]:
    with h5py.File(path, "r") as f:
        points = f["points"]
        return {c: points[f"{c}/final_error"][()] for c in points if isinstance(points[c], h5py.Group)} \
            | {"done": points["done"][()]}


def _assert_equal(path: Path, reference: Path) -> None:
    a, b = _final(reference), _final(path)
    assert b["done"].all() and a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(b[key], a[key], err_msg=key)


def _assert_clean(folder: Path) -> None:
    """No temporary file, lock file or journal left in ``folder``."""
    left = [p.name for p in folder.iterdir() if ".tmp" in p.name or p.name.endswith((".lock", ".parts"))]
    assert not left, left


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The sweep run once, uninterrupted."""
    out = tmp_path_factory.mktemp("reference") / "roc.h5"
    proc = run_cli("sweep", SWEEP, "-o", str(out), "-j", "2")
    assert proc.returncode == 0, proc.stderr
    return out


def _moments(seed: int, low: float, high: float) -> list[float]:
    rng = random.Random(seed)
    return [rng.uniform(low, high) for _ in range(TRIES)]


# -- two commands onto one output ------------------------------------------------------------------
REFUSED = ("being written by pid", "exists; pass --")


@pytest.mark.parametrize("try_", range(TRIES))
def test_two_sweeps_onto_one_output_one_runs_the_other_is_refused(reference, tmp_path, try_):
    out = tmp_path / "same.h5"
    procs = [_start("sweep", SWEEP, "-o", str(out), "-j", "2") for _ in range(2)]
    results = [(p, *p.communicate(timeout=300)) for p in procs]
    ok = [p for p, _, _ in results if p.returncode == 0]
    assert len(ok) == 1, [(p.returncode, e) for p, _, e in results]
    for p, _, stderr in results:
        if p.returncode != 0:
            assert any(r in _one_error(p, stderr) for r in REFUSED), stderr
    _assert_equal(out, reference)
    _assert_clean(tmp_path)


@pytest.mark.parametrize("try_", range(TRIES))
def test_two_simulations_onto_one_new_path_one_writes_the_other_is_refused(tmp_path, try_):
    out = tmp_path / "same.h5"
    procs = [_start("simulate", VI_B, "--controllers", "ff,el", "-o", str(out)) for _ in range(2)]
    results = [(p, *p.communicate(timeout=300)) for p in procs]
    assert sorted(p.returncode for p, _, _ in results) == [0, 2], [e for _, _, e in results]
    for p, _, stderr in results:
        if p.returncode:
            assert any(r in _one_error(p, stderr) for r in REFUSED), stderr
    with h5py.File(out, "r") as f:
        assert f.attrs["kind"] == "simulation" and set(f["runs"]) == {"ff", "el"}
    _assert_clean(tmp_path)


@pytest.mark.parametrize("moment", _moments(1, 0.5, 4.0))
def test_a_report_while_a_sweep_writes_its_file_reads_a_whole_checkpoint(reference, tmp_path, moment):
    out = tmp_path / "sweep.h5"
    sweep = _start("sweep", SWEEP, "-o", str(out), "-j", "2", "--checkpoint", "0.2")
    time.sleep(moment)
    report = subprocess.run([sys.executable, "-m", "underact_cli", "report", str(out)], capture_output=True,
                            text=True, timeout=120)
    _, stderr = sweep.communicate(timeout=300)
    assert sweep.returncode == 0, stderr
    if report.returncode == 0:
        assert "sweep roc_vi_b:" in report.stdout and not _errors(report.stderr)
    else:  # before the first checkpoint
        assert "no such file" in _one_error(report, report.stderr)  # type: ignore[arg-type]
    _assert_equal(out, reference)
    _assert_clean(tmp_path)


# -- kills -------------------------------------------------------------------------------------------
def _resume_to_the_end(out: Path, reference: Path) -> None:
    resumed = run_cli("sweep", SWEEP, "-o", str(out), "-j", "2", "--resume")
    assert resumed.returncode == 0, resumed.stderr
    _errors(resumed.stderr)
    _assert_equal(out, reference)
    _assert_clean(out.parent)


@pytest.mark.parametrize("moment", _moments(2, 0.0, 2.0))  # to past the end of the sweep
def test_a_worker_killed_mid_sweep_loses_no_point(reference, tmp_path, moment):
    """The OOM killer's way: SIGKILL to one worker. Its points run again on new workers; the sweep completes
    with one note naming the point and the signal."""
    out = tmp_path / "sweep.h5"
    proc = _start("sweep", SWEEP, "-o", str(out), "-j", "2", "--checkpoint", "0.2")
    workers = _wait_for_points(proc, out)
    time.sleep(moment)
    victim = random.Random(moment).choice(workers)
    victim.send(signal.SIGKILL)  # nothing where the sweep had ended
    _, stderr = proc.communicate(timeout=300)
    notes = [line for line in stderr.splitlines() if line.startswith("note: a worker process")]
    if proc.returncode == 0:
        assert not _errors(stderr) and len(notes) <= 1, stderr
        if notes:
            assert "was killed by SIGKILL while running" in notes[0] and "run on new workers" in notes[0]
        _assert_equal(out, reference)
        _assert_clean(tmp_path)
    else:
        assert_kept_as_said(_one_error(proc, stderr), out)
        _resume_to_the_end(out, reference)
    assert all_ended(workers, seconds=10), workers


@pytest.mark.parametrize("moment", _moments(3, 0.0, 4.0))
def test_the_main_process_killed_at_any_moment_loses_no_point(reference, tmp_path, moment):
    """SIGKILL to the main process, from its start to its last checkpoints (one every point): its workers die
    with it, and --resume removes what the kill left half-written and completes the sweep."""
    out = tmp_path / "sweep.h5"
    proc = _start("sweep", SWEEP, "-o", str(out), "-j", "2", "--checkpoint", "0")
    time.sleep(moment)
    workers = child_handles(proc)
    proc.kill()
    proc.communicate(timeout=60)
    assert all_ended(workers, seconds=10), workers
    _resume_to_the_end(out, reference)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["sigterm", "sigint"])
@pytest.mark.parametrize("moment", _moments(4, 0.0, 2.5))
def test_a_stop_before_the_first_point_or_during_says_only_what_was_kept(reference, tmp_path, moment, sig):
    """From the moment the sweep holds its output (start-up done: Python's own imports are not the command's
    to guard) to its end."""
    out = tmp_path / "sweep.h5"
    proc = _start("sweep", SWEEP, "-o", str(out), "-j", "2", start_new_session=True)
    deadline = time.monotonic() + 60
    while not out.with_name(out.name + ".lock").exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    time.sleep(moment)
    workers = child_handles(proc)
    if sig == signal.SIGINT:
        signal_group(proc, sig)  # Ctrl-C: the whole process group
    else:
        proc.send_signal(sig)  # a scheduler's stop: the main process only
    _, stderr = proc.communicate(timeout=120)
    assert all_ended(workers, seconds=10), workers
    if proc.returncode == 0:  # it had finished
        _assert_equal(out, reference)
        return
    assert proc.returncode == 130, stderr
    assert_kept_as_said(_one_error(proc, stderr), out)
    _resume_to_the_end(out, reference)


def _wait_for_points(proc: subprocess.Popen, out: Path, seconds: float = 120) -> list[Handle]:
    """The worker processes of ``proc`` once its first points are journaled."""
    parts = out.with_name(out.name + ".parts")
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and proc.poll() is None:
        if any(parts.glob("point_*.pkl")):
            workers = child_handles(proc)
            if len(workers) >= 2:
                return workers
        time.sleep(0.02)
    pytest.fail(f"no point was journaled (exit {proc.poll()})")


# -- a full disk -------------------------------------------------------------------------------------
@pytest.mark.parametrize("free_kb", [0, 4, 40])
def test_a_sweep_on_a_full_disk_says_only_what_it_kept(small_disk, free_kb):  # noqa: F811
    disk, fill = small_disk
    out = disk / "sweep.h5"
    filler = fill(free_kb=free_kb)
    proc = run_cli("sweep", SMALL, "-o", str(out), "-j", "2")
    if proc.returncode != 0:
        line = _errors(proc.stderr)
        assert len(line) == 1 and "No space left on device" in line[0], proc.stderr
        assert_kept_as_said(line[0], out)
    filler.unlink()
    assert not [p for p in disk.iterdir() if ".tmp" in p.name or p.name.endswith(".lock")]
    resumed = run_cli("sweep", SMALL, "-o", str(out), "-j", "2", "--resume")
    assert resumed.returncode == 0, resumed.stderr
    with h5py.File(out, "r") as f:
        assert f["points/done"][()].all()


def test_report_plots_on_a_disk_that_fills_names_the_figures_written(small_disk, tmp_path):  # noqa: F811
    disk, fill = small_disk
    result = tmp_path / "sim.h5"
    assert run_cli("simulate", VI_B, "-o", str(result)).returncode == 0
    fill(free_kb=120)  # room for a few figures, not all
    figures = disk / "figures"
    proc = run_cli("report", str(result), "--plots", str(figures))
    line = _errors(proc.stderr)
    assert proc.returncode == 2 and len(line) == 1, proc.stderr
    written = sorted(p.name for p in figures.glob("*.png")) if figures.exists() else []
    if written:
        assert f"{len(written)} of " in line[0] and all(name in line[0] for name in written), line[0]
    else:
        assert "no figure was written" in line[0]
    assert not [p for p in figures.iterdir() if ".tmp" in p.name] if figures.exists() else True


# -- pipes ---------------------------------------------------------------------------------------------
def test_a_pipe_closed_early_ends_the_sweep_quietly_with_its_file_whole(reference, tmp_path):
    out = tmp_path / "sweep.h5"
    proc = subprocess.Popen([sys.executable, "-m", "underact_cli", "sweep", SWEEP, "-o", str(out), "-j", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    first = proc.stdout.readline()
    proc.stdout.close()  # as `| head -1` does
    stderr = proc.stderr.read().decode()
    proc.wait(timeout=120)
    assert first.startswith(b"121 points, 0 failed") and proc.returncode in (0, 141), (proc.returncode, stderr)
    assert not _errors(stderr), stderr
    _assert_equal(out, reference)
    _assert_clean(tmp_path)


def test_a_full_stdout_is_one_line_and_the_sweep_file_whole(reference, tmp_path):
    out = tmp_path / "sweep.h5"
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "underact_cli", "sweep", SWEEP, "-o", str(out), "-j", "2"],
                              stdout=full, stderr=subprocess.PIPE, text=True, timeout=300)
    errors = _errors(proc.stderr)
    assert proc.returncode == 2 and errors == ["error: the standard output could not be written (No space left on "
                                               "device)"], proc.stderr
    _assert_equal(out, reference)
    _assert_clean(tmp_path)
