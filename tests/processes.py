"""Signalling the processes a test started, and only those.

The kernel gives a pid to a new process once the old one's is reaped (``/proc/sys/kernel/pid_max`` may be as
low as 32768), and the suite runs on several workers at once: a signal sent by pid to a process that has
ended may strike another test's process (a worker of its sweep, stopped with SIGTERM, breaks its pool). So
a command's workers are held by pidfd (a handle on the process itself, which no later process can take
over), and a command is signalled through its ``Popen`` (which never signals a child it has reaped). Linux.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import time

import pytest


def children(pid: int) -> list[int]:
    """The pids of the child processes of ``pid``, from /proc (the moment's list: a handle is safer)."""
    if not os.path.exists(f"/proc/{pid}/task"):
        pytest.skip("needs /proc")
    found = []
    for task in os.listdir(f"/proc/{pid}/task"):
        path = f"/proc/{pid}/task/{task}/children"
        if os.path.exists(path):
            found += [int(c) for c in open(path).read().split()]
    return found


class Handle:
    """A process held by pidfd: signalled, and seen to end, as that process whatever its pid becomes."""

    def __init__(self, pid: int) -> None:
        self.pid, self.fd = pid, os.pidfd_open(pid)

    def send(self, sig: int) -> bool:
        """Send ``sig``; False where the process had ended."""
        try:
            signal.pidfd_send_signal(self.fd, sig)
            return True
        except ProcessLookupError:
            return False

    def ended(self, seconds: float = 0.0) -> bool:
        """Whether the process has ended (a zombie included), waiting up to ``seconds``."""
        return bool(select.select([self.fd], [], [], seconds)[0])

    def __del__(self) -> None:
        os.close(self.fd)

    def __repr__(self) -> str:
        return f"pid {self.pid} ({'ended' if self.ended() else 'running'})"


def child_handles(proc: subprocess.Popen) -> list[Handle]:
    """Handles on the child processes of ``proc`` (alive): those still its children once held."""
    held = []
    for pid in children(proc.pid):
        try:
            held.append(Handle(pid))
        except ProcessLookupError:
            continue  # ended (and reaped) between the listing and the handle
    still = set(children(proc.pid)) if proc.poll() is None else set()
    return [h for h in held if h.pid in still and not h.ended()]


def all_ended(handles: list[Handle], seconds: float) -> bool:
    """Whether every process of ``handles`` ends within ``seconds``."""
    deadline = time.monotonic() + seconds
    return all(h.ended(max(0.0, deadline - time.monotonic())) for h in handles)


def signal_group(proc: subprocess.Popen, sig: int) -> None:
    """``sig`` to the process group ``proc`` leads (started with ``start_new_session``), unless ``proc`` has
    ended and been reaped (an unreaped leader keeps its pid, and so its group's id, from reuse)."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            pass  # the whole group had ended
