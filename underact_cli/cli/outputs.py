"""The outputs a command writes: checked and held before any work, and told after an interrupt.

An interrupt (Ctrl-C, SIGTERM) can land at any moment, also after a result was put in place, while the
command prints its summary: the one line then says which outputs were written, comparing each with what
was at its path when the command began (a new result is a new file: :func:`.storage.atomic_path`).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

#: The outputs of this process's command, each with what was at its path before.
_HELD: list[tuple[Path, object]] = []


def _identity(path: Path) -> object:
    """What is at ``path``: None, a file's inode and time of change, or a folder's entries with theirs."""
    try:
        if path.is_dir():
            return frozenset((e.name, e.inode(), e.stat().st_mtime_ns) for e in os.scandir(path))
        st = path.stat()
    except OSError:
        return None
    return st.st_ino, st.st_mtime_ns


def begin() -> None:
    """A command begins: the outputs held before are another command's (one process may run several: the API,
    the tests)."""
    _HELD.clear()


@contextmanager
def writing(path: Path, directory: bool = False, replace: bool = True) -> Iterator[None]:
    """Check the output ``path`` can be written and hold it (refused at once where another command writes
    it; :mod:`.storage.lock`), before any work; checked again once held (it may have appeared meanwhile)."""
    from ..storage import check_output, output_lock

    check_output(path, directory=directory, replace=replace)
    with output_lock(path):
        check_output(path, directory=directory, replace=replace)
        _HELD.append((path, _identity(path)))
        yield


def interrupted() -> str:
    """The line for an interrupt of the command: which of its outputs were written before it landed."""
    written = [str(path) for path, before in _HELD if _identity(path) not in (None, before)]
    if not written:
        return "interrupted; no result file was written"
    return f"interrupted after {' and '.join(written)} {'was' if len(written) == 1 else 'were'} written"
