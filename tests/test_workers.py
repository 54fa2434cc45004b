"""Worker pools: Ctrl-C is the main process's; an interrupt stops the workers at once."""

from __future__ import annotations

import signal
import time

import pytest

from underact_cli.runtime.workers import ignoring_sigint, worker_pool


def _sigint_disposition(_: int) -> object:
    return signal.getsignal(signal.SIGINT)


def _spin(seconds: float) -> float:
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        pass
    return seconds


def test_workers_ignore_sigint():
    with worker_pool(2) as pool:
        assert list(pool.map(_sigint_disposition, range(4))) == [signal.SIG_IGN] * 4
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the main process keeps its handler


def test_an_exception_in_the_block_terminates_running_workers():
    with pytest.raises(KeyboardInterrupt):
        with worker_pool(2) as pool:
            futures = [pool.submit(_spin, 60.0) for _ in range(4)]
            _spin(0.5)  # the first two are running
            processes = list(pool._processes.values())
            raise KeyboardInterrupt
    deadline = time.monotonic() + 20  # far less than the 60 s the tasks would take
    while not all(_gone(p.pid) for p in processes) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert all(_gone(p.pid) for p in processes)
    assert not any(f.done() and not f.cancelled() and f.exception() is None for f in futures)


def _gone(pid: int) -> bool:
    """The process has ended: no longer listed, or a zombie. (Not ``Process.is_alive``: in the test suite's
    process something else may reap the child first, and ``is_alive`` then stays True.)"""
    try:
        with open(f"/proc/{pid}/status") as f:
            return any(line.startswith("State:") and "Z" in line for line in f)
    except FileNotFoundError:
        return True


def test_ignoring_sigint_restores_the_handler():
    before = signal.getsignal(signal.SIGINT)
    with ignoring_sigint():
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    assert signal.getsignal(signal.SIGINT) is before


_IDLE_WORKER_KILLED = """
import os, signal, sys, time
from underact_cli.runtime.workers import worker_pool
signal.signal(signal.SIGTERM, lambda *_: sys.exit(3))  # as the CLI's: the workers must not inherit it
with worker_pool(2) as pool:
    list(pool.map(abs, range(8)))
    time.sleep(0.3)  # both idle: one waits in the task queue's read, holding its lock
    victim = sorted(pool._processes)[int(sys.argv[1])]
    os.kill(victim, signal.SIGKILL)  # and the block ends at once: the pool is shutting down when it dies
print("shut down")
"""


@pytest.mark.parametrize("victim", [0, 1])
def test_a_pool_whose_idle_worker_was_killed_still_shuts_down(victim):
    """A worker killed while it waits for a task dies holding the task queue's lock; the shutdown at the
    block's end must not wait for ever for the other worker, which waits for that lock."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", _IDLE_WORKER_KILLED, str(victim)], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == "shut down", proc.stderr
    assert "Traceback" not in proc.stderr
