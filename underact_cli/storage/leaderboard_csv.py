"""Trajectories in the double-pendulum benchmark's CSV layout, read and written.

The layout: a header line and one row per sample, the columns ``time, pos_meas1, pos_meas2, vel_meas1,
vel_meas2, tau_con1, tau_con2`` [s, rad, rad/s, N m] in the benchmark's angle convention (``q = 0`` hangs
down); other columns (a real system's filtered or desired values) may follow and are not read.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import ResultFileError
from .atomic import atomic_path, write_durably

Array = NDArray[np.float64]

#: The columns the criteria read, in the layout's order.
COLUMNS = ("time", "pos_meas1", "pos_meas2", "vel_meas1", "vel_meas2", "tau_con1", "tau_con2")


@dataclass(frozen=True)
class BenchmarkTrajectory:
    """A two-link arm's run in the benchmark's convention.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Times [s], increasing.
    x : ndarray, shape (N, 4)
        ``[q1, q2, q1', q2']`` [rad, rad/s], ``q = 0`` hanging down.
    tau : ndarray, shape (N, 2)
        Joint torques [N m].
    """

    t: Array
    x: Array
    tau: Array


def read_trajectory(path: str | Path) -> BenchmarkTrajectory:
    """A trajectory CSV of the benchmark's layout, checked.

    Raises
    ------
    ResultFileError
        Where the file cannot be read, lacks a column, has a row that is not numbers, holds non-finite
        numbers, has fewer than 3 rows or times that do not increase, or is of another joint count; the
        message names the file and the column or row.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ResultFileError(f"{path}: cannot be read as a trajectory CSV ({exc.__class__.__name__})") from None
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise ResultFileError(f"{path}: empty; a trajectory CSV has the header {','.join(COLUMNS)}")
    header = [h.strip() for h in rows[0]]
    _check_joint_count(path, header)
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise ResultFileError(f"{path}: no column {missing[0]} (a trajectory CSV has {','.join(COLUMNS)})")
    index = [header.index(c) for c in COLUMNS]
    data = np.empty((len(rows) - 1, len(COLUMNS)))
    for r, row in enumerate(rows[1:]):
        try:
            data[r] = [float(row[i]) for i in index]
        except (ValueError, IndexError):
            raise ResultFileError(f"{path}: row {r + 2} is not {len(header)} numbers") from None
    bad = np.argwhere(~np.isfinite(data))
    if bad.size:
        r, c = bad[0]
        raise ResultFileError(f"{path}: row {r + 2}, column {COLUMNS[c]}: {data[r, c]} (not a finite number)")
    if len(data) < 3:
        raise ResultFileError(f"{path}: {len(data)} rows; the criteria need at least 3 samples")
    steps = np.diff(data[:, 0])
    if np.any(steps <= 0):
        r = int(np.argmax(steps <= 0))
        raise ResultFileError(f"{path}: column time does not increase at row {r + 3} "
                              f"({data[r, 0]:.9g} s, then {data[r + 1, 0]:.9g} s)")
    return BenchmarkTrajectory(data[:, 0], data[:, 1:5], data[:, 5:7])


def _check_joint_count(path: Path, header: list[str]) -> None:
    """A file of another arm than a two-link one: a third joint's column."""
    extra = sorted(h for h in header if h[:-1] in ("pos_meas", "vel_meas", "tau_con") and h[-1].isdigit()
                   and int(h[-1]) > 2)
    if extra:
        raise ResultFileError(f"{path}: column {extra[0]}: the benchmark's criteria are for a two-link arm")


def write_trajectory(path: str | Path, trajectory: BenchmarkTrajectory) -> None:
    """Write a trajectory in the benchmark's layout (full precision), atomically.

    Parameters
    ----------
    path : str or Path
        The CSV to write.
    trajectory : BenchmarkTrajectory
        The run.
    """
    columns = np.column_stack([trajectory.t, trajectory.x, trajectory.tau])
    out = io.StringIO()
    out.write(",".join(COLUMNS) + "\n")
    np.savetxt(out, columns, delimiter=",", fmt="%.18e")
    with atomic_path(path) as tmp:
        write_durably(tmp, out.getvalue().encode())
