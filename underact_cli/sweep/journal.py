"""The journal of a running sweep: one atomically written file per completed point.

It lives in ``OUTPUT.parts/`` beside the sweep's HDF5 file, so that a crash or
Ctrl-C loses no completed point and ``--resume`` runs only the points it lacks.
Its stamp ``sweep.json`` holds the sweep's fingerprint: a journal is continued
only by the very sweep that wrote it.
"""

from __future__ import annotations

import os
import pickle
from pathlib import Path
from typing import Any

from ..errors import UnderactError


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

    def open(self, resume: bool) -> dict[int, dict[str, Any]]:
        """Create the journal (or, with ``resume``, reopen it).

        Parameters
        ----------
        resume : bool
            Continue an existing journal of this sweep.

        Returns
        -------
        dict of int to dict
            The points it holds, by index.

        Raises
        ------
        UnderactError
            When a journal exists and ``resume`` is not given, or it belongs to another sweep.
        """
        stamp = self.dir / "sweep.json"
        if self.dir.exists() and not resume:
            raise UnderactError(f"{self.dir}: a journal of an unfinished sweep exists; "
                                "pass --resume to continue it, or remove it")
        if resume and self.dir.exists():
            if not stamp.exists() or stamp.read_text() != self.fingerprint:
                raise UnderactError(f"{self.dir}: the journal belongs to a different sweep or base config")
            return self.read()
        self.dir.mkdir(parents=True, exist_ok=True)
        stamp.write_text(self.fingerprint)
        return {}

    def read(self) -> dict[int, dict[str, Any]]:
        """Every journaled point's record, by index."""
        records = {}
        for p in sorted(self.dir.glob("point_*.pkl")):
            with p.open("rb") as f:
                rec = pickle.load(f)  # noqa: S301 (our own journal)
            records[rec["index"]] = rec
        return records

    def add(self, record: dict[str, Any]) -> None:
        """Journal one completed point, atomically and durably (fsync before the rename)."""
        path = self.dir / f"point_{record['index']:06d}.pkl"
        tmp = path.with_suffix(".tmp")
        with tmp.open("wb") as f:
            pickle.dump(record, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)

    def remove(self) -> None:
        """Delete the journal (once every point is in the HDF5 file)."""
        for p in self.dir.iterdir():
            p.unlink()
        self.dir.rmdir()
