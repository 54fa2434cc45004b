"""One writer per output: an advisory lock beside each result a command writes.

A command that writes ``NAME.h5`` (or a folder ``NAME``) holds ``NAME.h5.lock`` for as long as it writes:
a second command onto the same output is refused at once, in one line naming the holder. The lock is the
operating system's (``flock``): it is released when its holder ends, however it ends, so the lock file of a
process that was killed is simply taken over. Holding the lock, a command removes the temporary files that a
killed writer of the same output left behind (:func:`remove_leftovers`).
"""

from __future__ import annotations

import fcntl
import os
import socket
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..errors import OutputError


def lock_path(path: str | Path) -> Path:
    """The lock file of the output ``path``: ``NAME.lock`` beside it."""
    path = Path(path)
    return path.with_name(path.name + ".lock")


@contextmanager
def output_lock(path: str | Path) -> Iterator[None]:
    """Hold the output ``path`` for the block, or refuse at once when another process holds it.

    Parameters
    ----------
    path : str or Path
        The output file or folder.

    Raises
    ------
    OutputError
        When another process writes ``path`` (naming it), or the lock cannot be made (no permission).
    """
    path = Path(path)
    lock = lock_path(path)
    made = [p for p in (lock.parent, *lock.parent.parents) if not p.exists()]  # innermost first
    fd = _acquire(path, lock)
    try:
        try:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()} {socket.gethostname()} {time.time():.0f}\n".encode())
        except OSError:
            pass  # a full disk: the lock holds all the same, its holder unnamed
        remove_leftovers(path)
        yield
    finally:
        try:
            lock.unlink()  # while still holding it: a process that opened it meanwhile finds it gone, and retries
        except OSError:
            pass
        os.close(fd)
        for folder in made:
            try:
                folder.rmdir()
            except OSError:
                break  # not empty: the output was written into it


def _acquire(path: Path, lock: Path) -> int:
    """A descriptor of ``lock``, locked; the lock file it locks is the one at ``lock`` now."""
    for _ in range(100):
        try:
            lock.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise OutputError(f"{path}: cannot lock it for writing ({exc.strerror or exc})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise OutputError(f"{path}: being written by {holder}; wait for it or choose another -o") from None
        try:
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)  # its holder removed it as we opened it: lock the one there now
    raise OutputError(f"{path}: cannot lock it for writing (its lock file keeps changing)")


def _holder(fd: int) -> str:
    """Who holds the lock of ``fd``: ``pid 1234 since 12:03:05`` (with the host where it is another)."""
    try:
        pid, host, since = os.pread(fd, 200, 0).decode().split()
        clock = time.strftime("%H:%M:%S", time.localtime(float(since)))
    except (OSError, ValueError):
        return "another process"  # it has locked the file and not yet written its name
    where = "" if host == socket.gethostname() else f" on {host}"
    return f"pid {pid}{where} since {clock}"


def holder(path: str | Path) -> str | None:
    """Who is writing the output ``path`` now (as the refusal names it), or None."""
    lock = lock_path(path)
    try:
        fd = os.open(lock, os.O_RDONLY)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        return None
    except BlockingIOError:
        return _holder(fd)
    finally:
        os.close(fd)


def remove_leftovers(path: str | Path) -> list[Path]:
    """Remove the temporary files beside ``path`` of writers that are gone (``.NAME.PID.tmp.SUFFIX``, see
    :func:`~.atomic.atomic_path`) and those in its sweep journal (``NAME.parts/*.tmp``).

    Returns
    -------
    list of Path
        What was removed.
    """
    path = Path(path)
    removed = []
    for tmp in path.parent.glob(f".{path.name}.*.tmp{path.suffix}"):
        pid = tmp.name[len(path.name) + 2:].split(".")[0]
        if pid.isdigit() and not _alive(int(pid)):
            tmp.unlink(missing_ok=True)
            removed.append(tmp)
    parts = path.with_name(path.name + ".parts")
    for tmp in parts.glob("*.tmp") if parts.is_dir() else ():
        tmp.unlink(missing_ok=True)
        removed.append(tmp)
    return removed


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's
    return True
