"""The journal of a running sweep: one atomically written file per completed point.

It lives in ``OUTPUT.parts/`` beside the sweep's HDF5 file, so that a crash or
Ctrl-C loses no completed point and ``--resume`` runs only the points it lacks.
Its stamp ``sweep.json`` holds the sweep's fingerprint: a journal is continued
only by the very sweep that wrote it.

A point's file is written under a temporary name and renamed into place: a process that dies, however it
dies, leaves each point whole or absent. It is not synced to the disk on its own (a sync per point cost more
than a VI-B point's closed loops); the operating system writes it within seconds, and the sweep's HDF5
checkpoints, which are synced, hold every point completed before them. Only a power cut can lose a
journaled point (then its file is missing or unreadable, and ``--resume`` runs it again).
"""

from __future__ import annotations

import os
import pickle
from pathlib import Path

from ..errors import OutputError, UnderactError
from ..storage import PointRecord, write_durably


class Journal:
    """Completed points of one sweep, one atomically written file each, in ``OUTPUT.parts/``.

    Parameters
    ----------
    output : Path
        The sweep's HDF5 file.
    fingerprint : str
        What must not change between a run and its resume (:attr:`Sweep.fingerprint`).
    """

    def __init__(self, output: Path, fingerprint: str) -> None:
        self.dir = output.with_name(output.name + ".parts")
        self.fingerprint = fingerprint

    def open(self, resume: bool) -> dict[int, PointRecord]:
        """Create the journal (or, with ``resume``, reopen it).

        A journal that holds no point (its sweep stopped before the first completed, or a full disk
        stopped its creation) is started afresh: there is nothing in it to lose.

        Parameters
        ----------
        resume : bool
            Continue an existing journal of this sweep.

        Returns
        -------
        dict of int to PointRecord
            The points it holds, by index.

        Raises
        ------
        UnderactError
            When a journal with points exists and ``resume`` is not given, or it belongs to another sweep.
        OutputError
            When it cannot be created (no space, no permission).
        """
        stamp = self.dir / "sweep.json"
        if self.dir.is_dir() and any(self.dir.glob("point_*.pkl")):
            if not resume:
                raise UnderactError(f"{self.dir}: a journal of an unfinished sweep exists; "
                                    "pass --resume to continue it, or remove it")
            if not stamp.exists() or stamp.read_text() != self.fingerprint:
                raise UnderactError(f"{self.dir}: the journal belongs to a different sweep or base config")
            return self.read()
        try:
            if self.dir.is_dir():
                self.remove()
            self.dir.mkdir(parents=True)
            self._write(stamp, self.fingerprint.encode())
        except OSError as exc:
            self._remove_quietly()
            raise OutputError(f"{self.dir}: the sweep's journal could not be created "
                              f"({exc.strerror or exc}); nothing was written") from None
        return {}

    def read(self) -> dict[int, PointRecord]:
        """Every journaled point's record, by index; a file that a power cut left unreadable is removed (its
        point runs again)."""
        records = {}
        for p in sorted(self.dir.glob("point_*.pkl")):
            try:
                with p.open("rb") as f:
                    rec = pickle.load(f)  # noqa: S301 (our own journal)
            except (pickle.UnpicklingError, EOFError, AttributeError, ValueError):
                p.unlink()
                continue
            records[rec.index] = rec
        return records

    def add(self, record: PointRecord) -> None:
        """Journal one completed point, atomically (a temporary file renamed; see the module docstring).

        Raises
        ------
        OutputError
            When it cannot be written (a full disk); the points journaled before are kept (the caller says so).
        """
        path = self.dir / f"point_{record.index:06d}.pkl"
        try:
            self._write(path, pickle.dumps(record), durable=False)
        except OSError as exc:
            raise OutputError(f"{path}: point {record.index} could not be journaled ({exc.strerror or exc})") from None

    def remove(self) -> None:
        """Delete the journal (once every point is in the HDF5 file)."""
        for p in self.dir.iterdir():
            p.unlink()
        self.dir.rmdir()

    def _remove_quietly(self) -> None:
        try:
            self.remove()
        except OSError:
            pass

    @staticmethod
    def _write(path: Path, data: bytes, durable: bool = True) -> None:
        """``data`` to ``path`` by a temporary file (synced where ``durable``) and a rename; no temporary file
        left on an error."""
        tmp = path.with_suffix(".tmp")
        try:
            if durable:
                write_durably(tmp, data)
            else:
                tmp.write_bytes(data)
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
