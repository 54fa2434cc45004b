"""Recordings of a robot's joints, read for identification (``underact identify``).

Two CSV layouts, told apart by their header:

- the double-pendulum benchmark's (``time, pos_meas1, pos_meas2, vel_meas1, ..., tau_meas1, tau_meas2``):
  its angles from hanging down, so the first joint's angle is taken a quarter turn back onto ours (measured
  from the horizontal: hanging is ``q_1 = -90 deg``), its measured torques as the joints' torques;
- the generic one: ``time`` [s], then per joint ``q<i>`` [rad, our convention] and ``tau<i>`` [N m]
  (``qd<i>`` may be there too; it is not read, velocities come from the filtered positions), ``i`` from 1.

A result file of ``underact simulate`` (``.h5``) is read as one recording per run (``FILE.h5:RUN`` for one of
them): the measured angles at the controller's samples and every joint's torque, the applied input on the
active joints and zero on the passive ones.

Each reader names the file and what is wrong with it, in one line.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import RecordingError, UnderactError

Array = NDArray[np.float64]

#: The benchmark's columns of positions and torques, per joint.
BENCHMARK = ("pos_meas{}", "tau_meas{}")
#: The generic layout's columns, per joint.
GENERIC = ("q{}", "tau{}")
#: The fewest samples a recording must have.
MIN_SAMPLES = 100


@dataclass(frozen=True)
class Recording:
    """One recording: times, joint angles in the project's convention and joint torques.

    Attributes
    ----------
    source : str
        The file it was read from.
    layout : str
        ``benchmark``, ``generic`` or ``result``.
    t : ndarray, shape (N,)
        [s].
    q, tau : ndarray, shape (N, n)
        [rad] and [N m].
    """

    source: str
    layout: str
    t: Array
    q: Array
    tau: Array


def read_recordings(source: str | Path, n: int) -> list[Recording]:
    """The recordings of ``source``: a CSV file (:func:`read_recording`), or a simulation result's runs
    (``FILE.h5``, every run; ``FILE.h5:RUN``, one).

    Raises
    ------
    RecordingError
        As :func:`read_recording`; for a result file: not a simulation, no such run, a diverged run, inputs that
        are not torques, another number of joints.
    """
    text = str(source)
    stem, _, run = text.partition(".h5:")
    if run or text.endswith((".h5", ".hdf5")):
        return _runs(Path(stem + ".h5") if run else Path(text), run or None, n)
    return [read_recording(source, n)]


def _runs(path: Path, run: str | None, n: int) -> list[Recording]:
    """The runs of a simulation file as recordings (see the module docstring)."""
    from .results import read_result  # noqa: PLC0415  (h5py only where a result file is read)

    try:
        data = read_result(path)
    except UnderactError as exc:
        raise RecordingError(str(exc)) from None
    if data.kind != "simulation" or not data.runs:
        raise RecordingError(f"{path}: a {data.kind} file holds no runs; identification reads a simulation's")
    robot = data.config.build_robot()
    links = getattr(robot, "links", None)
    if links is None or robot.input_mode != "torque":
        raise RecordingError(f"{path}: its runs' inputs are not an arm's joint torques (robot.kind "
                             f"{data.config.robot.kind}, input {robot.input_mode})")
    if robot.n != n:
        raise RecordingError(f"{path}: its robot has {robot.n} joints, the --robot config {n}")
    if run is not None and run not in data.runs:
        raise RecordingError(f"{path}: no run {run!r} (it holds {', '.join(data.runs)})")
    active = np.flatnonzero([link.active for link in links])
    out = []
    for name in [run] if run is not None else list(data.runs):
        r = data.runs[name]
        if r.diverged:
            raise RecordingError(f"{path}:{name}: the run diverged at sample {r.diverged_at}")
        tau = np.zeros((len(r.u), n))
        tau[:, active] = r.u
        if len(tau) < MIN_SAMPLES:
            raise RecordingError(f"{path}:{name}: {len(tau)} samples; identification needs at least {MIN_SAMPLES}")
        out.append(Recording(f"{path}:{name}", "result", r.t[:-1], r.y[:-1, :n], tau))
    return out


def read_recording(path: str | Path, n: int) -> Recording:
    """A CSV recording of ``n`` joints in either layout (see the module docstring).

    Raises
    ------
    RecordingError
        Naming the file: missing or unreadable, a column missing, a value that is not a finite number (with
        its row), time not running forwards, fewer than :data:`MIN_SAMPLES` samples.
    """
    path = Path(path)
    try:
        with open(path, newline="") as handle:
            rows = list(csv.reader(handle))
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordingError(f"{path}: cannot be read ({exc.strerror if isinstance(exc, OSError) else exc})") \
            from None
    if not rows:
        raise RecordingError(f"{path}: empty")
    header = [name.strip() for name in rows[0]]
    layout, patterns = ("benchmark", BENCHMARK) if "pos_meas1" in header else ("generic", GENERIC)
    wanted = ["time"] + [pattern.format(i) for pattern in patterns for i in range(1, n + 1)]
    missing = [name for name in wanted if name not in header]
    if missing:
        raise RecordingError(f"{path}: no column {missing[0]!r} (a {layout} recording of {n} joints needs "
                             f"{', '.join(wanted)})")
    columns = [header.index(name) for name in wanted]
    values = np.full((len(rows) - 1, len(wanted)), np.nan)
    for r, row in enumerate(rows[1:]):
        try:
            values[r] = [float(row[c]) for c in columns]
        except (ValueError, IndexError):
            raise RecordingError(f"{path}: row {r + 2} is not a row of numbers") from None
    bad = np.flatnonzero(~np.isfinite(values).all(axis=1))
    if bad.size:
        raise RecordingError(f"{path}: row {bad[0] + 2} holds a value that is not a finite number "
                             f"({bad.size} such rows)")
    if len(values) < MIN_SAMPLES:
        raise RecordingError(f"{path}: {len(values)} samples; identification needs at least {MIN_SAMPLES}")
    t = values[:, 0]
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        raise RecordingError(f"{path}: time runs back or stands still at row {back[0] + 3}")
    q, tau = values[:, 1:n + 1], values[:, n + 1:]
    if layout == "benchmark":
        q = q.copy()
        q[:, 0] -= np.pi / 2  # their hanging q_1 = 0 is our -90 deg
    return Recording(str(path), layout, t, q, tau)
