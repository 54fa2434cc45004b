"""One writer per output (storage/lock.py) and what a sweep does when a worker dies (sweep/executors.py), at the
level of the functions; the fault suite (test_concurrent_faults.py) runs the command line."""

from __future__ import annotations

import multiprocessing
import os
import re
import signal
import subprocess
import sys

import pytest

from underact_cli.errors import OutputError, WorkerDied
from underact_cli.storage import holder, output_lock, remove_leftovers
from underact_cli.storage.lock import lock_path
from underact_cli.sweep.executors import _Deaths

HOLD = "import sys, time; from underact_cli.storage import output_lock\n" \
       "with output_lock(sys.argv[1]):\n    print('held', flush=True); time.sleep(60)\n"


def _holding(path) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(path)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline() == "held\n"
    return proc


def test_a_second_writer_is_refused_naming_the_holder_and_a_dead_holders_lock_is_taken_over(tmp_path):
    out = tmp_path / "result.h5"
    proc = _holding(out)
    try:
        with pytest.raises(OutputError, match=rf"{out}: being written by pid {proc.pid} since \d\d:\d\d:\d\d; "
                                              r"wait for it or choose another -o"):
            with output_lock(out):
                pass
        assert re.fullmatch(rf"pid {proc.pid} since \d\d:\d\d:\d\d", holder(out) or "")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert lock_path(out).exists()  # left by the killed holder: the OS released its lock
    with output_lock(out):
        assert (holder(out) or "").startswith(f"pid {os.getpid()} since ")  # taken over: this process holds it
    assert not lock_path(out).exists()


def test_the_lock_removes_what_a_killed_writer_left_and_keeps_a_live_writers_files(tmp_path):
    out = tmp_path / "sweep.h5"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    gone = tmp_path / f".sweep.h5.{int(dead.stdout)}.tmp.h5"
    live = tmp_path / f".sweep.h5.{os.getpid()}.tmp.h5"
    parts = tmp_path / "sweep.h5.parts"
    parts.mkdir()
    half = parts / "point_000003.tmp"
    for p in (gone, live, half):
        p.write_bytes(b"half")
    (parts / "point_000002.pkl").write_bytes(b"whole")
    assert sorted(remove_leftovers(out)) == sorted([gone, half])
    assert live.exists() and (parts / "point_000002.pkl").exists()


def test_a_new_output_folder_made_for_the_lock_is_removed_with_it(tmp_path):
    out = tmp_path / "new" / "deeper" / "result.h5"
    with output_lock(out):
        assert lock_path(out).exists()
    assert not (tmp_path / "new").exists()


def _slots(*pairs: tuple[int, int]) -> object:
    slots = multiprocessing.Array("q", 2 * len(pairs))
    for k, (pid, point) in enumerate(pairs):
        slots[2 * k], slots[2 * k + 1] = pid, point
    return slots


def test_a_dead_worker_is_told_by_its_signal_and_its_point_a_second_time_ends_the_sweep():
    """The pool stops its other workers with SIGTERM: the one killed otherwise ran the point to blame."""
    deaths = _Deaths()
    note = deaths.record(_slots((101, 7), (102, 12)), {101: -signal.SIGTERM, 102: -signal.SIGKILL}, planned=True)
    assert note == "a worker process was killed by SIGKILL while running point 12"
    note = deaths.record(_slots((201, 12), (202, 30)), {201: -signal.SIGTERM, 202: -signal.SIGKILL}, planned=True)
    assert note == "a worker process was killed by SIGKILL while running point 30"
    with pytest.raises(WorkerDied, match="point 12: its worker process was killed by SIGKILL, a second time"):
        deaths.record(_slots((301, 12), (302, 31)), {301: -signal.SIGKILL, 302: -signal.SIGTERM}, planned=True)


def test_a_worker_stopped_by_sigterm_names_every_point_that_may_have_stopped_it():
    deaths = _Deaths()
    note = deaths.record(_slots((1, 3), (2, 4)), {1: -signal.SIGTERM, 2: -signal.SIGTERM}, planned=True)
    assert note == "a worker process was killed by SIGTERM while running point 3 or 4"
    note = _Deaths().record(_slots((1, -1), (2, -1)), {1: -signal.SIGKILL, 2: -signal.SIGTERM}, planned=False)
    assert note == "a worker process was killed by SIGKILL while running the planning of the base motion"


def test_an_interrupt_names_only_the_outputs_its_own_command_wrote(tmp_path):
    """``interrupted()`` compares each output the command holds with what was at its path when it began: a file
    it wrote is named; one an earlier command of the same process wrote is not."""
    from underact_cli.cli import outputs

    first, second = tmp_path / "first.h5", tmp_path / "second.h5"
    outputs.begin()
    with outputs.writing(first):
        first.write_bytes(b"a result")
    assert outputs.interrupted() == f"interrupted after {first} was written"
    outputs.begin()  # the next command
    with outputs.writing(second):
        pass
    assert outputs.interrupted() == "interrupted; no result file was written"
