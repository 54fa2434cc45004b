"""Faults survived: a full disk, Ctrl-C, SIGTERM and a main process killed outright. Each ends with one line
and a non-zero exit, leaves no file or temporary file behind and the earlier result intact; no worker
process outlives its command."""

from __future__ import annotations

import errno
import os
import random
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np
import pytest

import underact_cli as ua
from underact_cli.core.planning import plan_feedforward
from underact_cli.errors import OutputError
from underact_cli.runtime.workers import pool_map, reraise_lost_interrupts, worker_pool
from underact_cli.storage import atomic_h5

from .conftest import (
    CONFIGS,
    assert_kept_as_said,
    error_line,
    invoke,
    leaves_nothing,
    one_line,
    run_cli,
    without_plan_cache,
)
from .processes import Handle, all_ended, child_handles, signal_group

VI_A = str(CONFIGS / "paper_vi_a_3link.yaml")  # plans for seconds: long enough to be interrupted
VI_B = str(CONFIGS / "paper_vi_b_2link.yaml")
SWEEP = str(CONFIGS / "sweeps" / "mu_vi_b.yaml")
INTERRUPTED = ["error: interrupted; no result file was written"]


def _cli(*args: str, **popen) -> subprocess.Popen:
    """``underact ARGS`` started, planning for real (not from the run's plan cache: these tests interrupt it)."""
    return subprocess.Popen([sys.executable, "-m", "underact_cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=without_plan_cache(), **popen)


def _lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip()]


# -- a full disk -------------------------------------------------------------------------
@pytest.fixture
def small_disk(tmp_path):
    """A 300 KB file system (tmpfs) and ``fill(free_kb)``, which leaves that much of it free; skipped
    where it cannot be mounted (it needs root)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=300k", "tmpfs", str(disk)],
                      capture_output=True).returncode != 0:
        pytest.skip("needs to mount a small tmpfs (root)")

    def fill(free_kb: int) -> Path:
        stat = os.statvfs(disk)
        filler = disk / "filler"
        filler.write_bytes(b"\0" * max(stat.f_bavail * stat.f_frsize - free_kb * 1024, 0))
        return filler

    try:
        yield disk, fill
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=True)


@pytest.mark.parametrize("command", ["plan", "simulate"])
def test_a_full_disk_keeps_the_earlier_result_and_leaves_no_temporary_file(command, small_disk):
    disk, fill = small_disk
    out = disk / "result.h5"
    fast = ("--controllers", "ff") if command == "simulate" else ()
    assert run_cli(command, VI_B, "-o", str(out), *fast).returncode == 0
    fill(free_kb=8)
    with leaves_nothing(disk):
        proc = run_cli(command, VI_B, "-o", str(out), "--overwrite", *fast)
    assert proc.returncode == 2, proc.stderr  # not a crash in the HDF5 library (a segfault is -11)
    assert f"{out}: could not be written (No space left on device); nothing was left behind" in one_line(proc)
    with h5py.File(out, "r") as f:  # the earlier result, whole
        assert f.attrs["kind"] == command.replace("simulate", "simulation")


def test_a_sweep_on_a_full_disk_keeps_its_completed_points_for_resume(small_disk):
    disk, fill = small_disk
    out = disk / "sweep.h5"
    parts = out.with_name(out.name + ".parts")
    filler = fill(free_kb=0)
    with leaves_nothing(disk):  # not even the journal can be made
        proc = run_cli("sweep", SWEEP, "-o", str(out), "-j", "2")
    assert f"{parts}: the sweep's journal could not be created (No space left on device)" in one_line(proc)
    filler.unlink()
    fill(free_kb=20)  # tmpfs keeps a page (4 KB) per file: the stamp and four points, not the sweep file
    proc = run_cli("sweep", SWEEP, "-o", str(out), "-j", "2")
    line = error_line(proc)
    assert "No space left on device" in line and f"completed points are kept in {parts}" in line
    assert "continue with --resume" in line
    kept = sorted(parts.glob("point_*.pkl"))
    assert kept and not list(parts.glob("*.tmp")) and not out.exists()
    (disk / "filler").unlink()
    resumed = run_cli("sweep", SWEEP, "-o", str(out), "-j", "2", "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming: {len(kept)} of 11 points were done" in resumed.stderr
    with h5py.File(out, "r") as f:
        assert f["points/done"][()].all()
    assert not parts.exists()


def test_report_plots_on_a_full_disk_leave_no_figure_folder(small_disk, tmp_path):
    disk, fill = small_disk
    result = tmp_path / "plan.h5"
    assert run_cli("plan", VI_B, "-o", str(result)).returncode == 0
    fill(free_kb=0)
    with leaves_nothing(disk):
        proc = invoke("report", str(result), "--plots", str(disk / "figures" / "vi_b"))
    assert "could not be written (No space left on device)" in one_line(proc)


def test_a_write_that_fails_midway_leaves_nothing_and_is_one_error(tmp_path, monkeypatch):
    """Without a small file system: the disk fills as the finished file is written out."""
    from underact_cli.storage import atomic

    target = tmp_path / "out.h5"
    target.write_bytes(b"the earlier result")

    def full(path: Path, data: bytes) -> None:
        path.write_bytes(data[:100])
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(atomic, "write_durably", full)
    with leaves_nothing(tmp_path):
        with pytest.raises(OutputError, match="No space left on device"):
            with atomic_h5(target) as f:
                f["x"] = np.zeros(10)
        proc = invoke("simulate", VI_B, "--controllers", "ff", "-o", str(target), "--overwrite")
    assert f"{target}: could not be written (No space left on device)" in one_line(proc)


# -- signals -----------------------------------------------------------------------------
def test_ctrl_c_while_planning_leaves_no_file_and_one_line(tmp_path):
    proc = _cli("plan", VI_A, "-o", str(tmp_path / "plan.h5"), start_new_session=True)
    _wait_for_workers(proc)  # the pool of planning attempts is running (VI-A plans for 8 s or more)
    assert proc.poll() is None, "planning ended before the interrupt"
    signal_group(proc, signal.SIGINT)  # as Ctrl-C: to the process group, the pool's workers too
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in stderr, stderr
    assert _lines(stderr) == INTERRUPTED
    assert list(tmp_path.iterdir()) == []  # neither the file nor a temporary one


def test_an_interrupt_lost_in_a_finalizer_is_raised_again(monkeypatch, capfd):
    """Python cannot raise an exception from a finalizer: a Ctrl-C that lands in one (a closed pipe's, a
    future's) is printed as "Exception ignored" and lost. The command line's hook signals it again."""
    monkeypatch.setattr(sys, "unraisablehook", reraise_lost_interrupts)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)

    class Finalized:
        def __del__(self) -> None:
            raise KeyboardInterrupt  # as if the Ctrl-C came while it ran

    try:
        with pytest.raises(KeyboardInterrupt):
            Finalized()  # finalized at once
            time.sleep(5.0)  # the code that runs next
    finally:
        signal.signal(signal.SIGINT, previous)
    assert capfd.readouterr().err == ""


@pytest.mark.slow
def test_fifty_interrupts_at_random_moments_of_parallel_planning_print_nothing(capfd, monkeypatch):
    """The race of an interrupt with the pool's manager thread (a cancelled task failed again, a closed
    pipe): SIGINT at 50 random moments of a parallel plan, with the command line's hook for interrupts that
    land in a finalizer. Each ends in KeyboardInterrupt in the main thread; nothing is printed, by no thread
    and no worker."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    thread_errors: list[BaseException] = []
    monkeypatch.setattr(threading, "excepthook", lambda args: thread_errors.append(args.exc_value))
    monkeypatch.setattr(sys, "unraisablehook", reraise_lost_interrupts)
    config = ua.load_config(VI_B)
    robot, timing = config.build_robot(), config.build_timing()
    rng = random.Random(7)

    def plan_until_interrupted() -> None:
        timer = threading.Timer(rng.uniform(0.0, 0.4), os.kill, (os.getpid(), signal.SIGINT))
        try:
            with worker_pool(2) as pool:
                timer.start()
                plan_feedforward(robot, timing, config.q_start, config.q_goal, parallel_map=pool_map(pool))
                time.sleep(5.0)  # planning won the race: the interrupt lands here
        finally:
            timer.cancel()

    interrupted = 0
    try:
        for _ in range(50):
            try:
                plan_until_interrupted()
            except KeyboardInterrupt:
                interrupted += 1
    finally:
        signal.signal(signal.SIGINT, previous)
    time.sleep(0.5)  # what a dying worker or thread would still print
    captured = capfd.readouterr()
    assert interrupted == 50
    assert not thread_errors, thread_errors
    assert captured.err == "" and captured.out == "", captured.err[-2000:]


@pytest.mark.parametrize("command", ["plan", "sweep"])
def test_sigterm_is_an_interrupt_and_stops_the_workers(command, tmp_path):
    out = tmp_path / "out.h5"
    proc = _cli(command, VI_A if command == "plan" else SWEEP, "-o", str(out), "-j", "2")
    workers = _wait_for_workers(proc)
    proc.send_signal(signal.SIGTERM)  # the main process only, as a scheduler or kill does
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in stderr, stderr
    if command == "plan":
        assert _lines(stderr) == INTERRUPTED and list(tmp_path.iterdir()) == []
    else:
        assert_kept_as_said(error_line(subprocess.CompletedProcess([], 130, "", stderr), 130), out)
    assert all_ended(workers, seconds=10), workers


@pytest.mark.parametrize("command", ["plan", "sweep"])
def test_workers_die_with_a_main_process_killed_outright(command, tmp_path):
    proc = _cli(command, VI_A if command == "plan" else SWEEP, "-o", str(tmp_path / "out.h5"), "-j", "2")
    workers = _wait_for_workers(proc)
    proc.kill()
    proc.communicate(timeout=10)
    assert all_ended(workers, seconds=10), workers


def _wait_for_workers(proc: subprocess.Popen, seconds: float = 60) -> list[Handle]:
    """The worker processes of ``proc`` once its pool runs (two of them)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and proc.poll() is None:
        workers = child_handles(proc)
        if len(workers) >= 2:
            time.sleep(0.5)  # the pool's tasks are under way
            return workers
        time.sleep(0.05)
    pytest.fail(f"no worker processes appeared (exit {proc.poll()})")


def test_the_pools_exit_handler_on_a_closed_pipe_prints_nothing(monkeypatch):
    """After an interrupt, Python 3.11's exit handler of the process pools can wake a pool thread whose pipe is
    already closed (EBADF, printed as "Exception ignored in: <module 'threading'>" with a traceback): dropped.
    The same error anywhere else is still reported."""
    import types

    def unraisable_from(module: str) -> types.SimpleNamespace:
        namespace = {"__name__": module}
        exec("def _python_exit():\n    raise OSError(9, 'Bad file descriptor')", namespace)  # noqa: S102
        try:
            namespace["_python_exit"]()
        except OSError as exc:
            return types.SimpleNamespace(exc_type=OSError, exc_value=exc, exc_traceback=exc.__traceback__,
                                         err_msg=None, object=threading)
        raise AssertionError("did not raise")

    reported: list[types.SimpleNamespace] = []
    monkeypatch.setattr(sys, "__unraisablehook__", reported.append)  # what Python would print
    reraise_lost_interrupts(unraisable_from("concurrent.futures.process"))
    assert reported == []
    elsewhere = unraisable_from("somewhere.else")
    reraise_lost_interrupts(elsewhere)
    assert reported == [elsewhere]


def test_an_llvm_object_cut_by_an_interrupt_prints_nothing_when_collected(monkeypatch):
    """An interrupt during numba's compile can leave an llvmlite object whose pointer was never set: its
    finalizer then fails (``AttributeError: _as_parameter_``, printed as "Exception ignored in ...
    ObjectRef.__del__") after the interrupt was reported. Dropped; another AttributeError is still reported."""
    import types

    from llvmlite.binding import ffi

    def unraisable(call: Callable[[], object]) -> types.SimpleNamespace:
        try:
            call()
        except AttributeError as exc:
            return types.SimpleNamespace(exc_type=AttributeError, exc_value=exc, exc_traceback=exc.__traceback__,
                                         err_msg=None, object=None)
        raise AssertionError("did not raise")

    half_built = ffi.ObjectRef.__new__(ffi.ObjectRef)  # as if interrupted before __init__ set its pointer
    reported: list[types.SimpleNamespace] = []
    monkeypatch.setattr(sys, "__unraisablehook__", reported.append)
    reraise_lost_interrupts(unraisable(half_built.detach))
    half_built._closed = True  # its own finalizer, in this test's process, has nothing to release
    assert reported == []
    other = unraisable(lambda: types.SimpleNamespace().missing)
    reraise_lost_interrupts(other)
    assert reported == [other]
