"""Output written atomically: into a temporary file beside the target, which replaces the target only when
complete. An interrupted or failed write leaves no file (and an older file of the same name untouched); a
disk that fills up is one :class:`~underact_cli.errors.OutputError` naming the file."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import h5py
import numpy as np
from numpy.typing import NDArray

from ..errors import OutputError

Array = NDArray[np.float64]


def check_output(path: str | Path, directory: bool = False, replace: bool = True) -> None:
    """Refuse, before any work, an output that cannot be written: a file path that is a directory (or a
    directory path that is a file), an existing read-only file, an existing file not to be replaced, or a
    place without write permission.

    Parameters
    ----------
    path : str or Path
        The output file (or, with ``directory``, the output folder).
    directory : bool
        Whether the output is a folder.
    replace : bool
        Whether an existing output file may be replaced (``--overwrite``).

    Raises
    ------
    OutputError
    """
    path = Path(path)
    if path.exists() and path.is_dir() != directory:
        raise OutputError(f"{path}: is {'a file' if directory else 'a directory'}; the output must be "
                          f"{'a folder' if directory else 'a file'}")
    if path.exists() and not directory and not os.access(path, os.W_OK):
        raise OutputError(f"{path}: exists and is read-only")
    if path.exists() and not directory and not replace:
        raise OutputError(f"{path}: exists; pass --overwrite to replace it")
    parent = path if directory else path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{path}: {parent} is a file, not a folder")
    try:  # a probe, not os.access: that says yes to root in a read-only or immutable folder
        with tempfile.NamedTemporaryFile(dir=parent, prefix=".underact-probe-"):
            pass
    except OSError as exc:
        raise OutputError(f"{path}: cannot write into {parent} ({exc.strerror or exc})") from None


@contextmanager
def atomic_path(path: str | Path, replace: bool = True) -> Iterator[Path]:
    """A temporary path beside ``path`` to write, renamed to ``path`` once the block completes; an OS
    error (a full disk) leaves no file behind, nor a folder made for it, and becomes an :class:`OutputError`.
    Without ``replace``, a file that appeared at ``path`` meanwhile is kept and the new one is not written (the
    rename is a link, which fails where a file exists)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp{path.suffix}")
    made = [p for p in (path.parent, *path.parent.parents) if not p.exists()]  # innermost first
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        yield tmp
        if replace:
            os.replace(tmp, path)
        else:
            try:
                os.link(tmp, path)
            except FileExistsError:
                raise OutputError(f"{path}: appeared while this result was computed and was kept; pass "
                                  f"--overwrite to replace it") from None
            tmp.unlink()
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        for folder in made:
            try:
                folder.rmdir()
            except OSError:
                break  # not empty (another file was written into it), or gone
        if isinstance(exc, OSError):
            raise OutputError(f"{path}: could not be written ({exc.strerror or exc}); "
                              f"nothing was left behind") from None
        raise


@contextmanager
def atomic_h5(path: str | Path, replace: bool = True) -> Iterator[h5py.File]:
    """An HDF5 file to write that appears at ``path`` only once complete (:func:`atomic_path`, which
    ``replace`` is passed on to).

    The file is built in memory (HDF5's core driver) and written out by one plain, synced write: a
    full disk is then an ``OSError`` of that write, never a failed write inside the HDF5 library,
    which cannot close such a file cleanly (it crashes)."""
    with h5py.File(f"{path}.in-memory", "w", driver="core", backing_store=False) as f:
        yield f
        f.flush()
        image = f.id.get_file_image()
    with atomic_path(path, replace) as tmp:
        write_durably(tmp, image)


def write_durably(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` and sync it to the disk."""
    with path.open("wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
