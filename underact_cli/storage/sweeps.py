"""Sweep files: written by :func:`save_sweep` (every checkpoint and the end) from the points'
:class:`PointRecord`, read back and validated by :func:`read_sweep` (:class:`SweepData`: the columns for the
report, the records for ``--resume``)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from numpy.typing import NDArray

from ..config.controllers import CONTROLLERS, paper_order
from ..config.experiment import ExperimentConfig
from .atomic import atomic_h5
from .files import _attrs, _check_shapes, _count, _reading, _stored_config, _strings, stored_yaml, write_provenance
from .units import label_units

Array = NDArray[np.float64]


#: The solver statistics (of :func:`~underact_cli.core.simulation.solver_statistics`) that a sweep file
#: keeps per point for an online controller, as ``/points/<controller>/<statistic>``.
SWEEP_SOLVER_STATISTICS = ("iterations_median", "compute_median_ms", "compute_max_ms", "T_S_ms", "deadline_misses")


# -- the records of a sweep's points ------------------------------------------------------
@dataclass
class ControllerOutcome:
    """What a sweep keeps of one controller's run at one point.

    Attributes
    ----------
    final_error : ndarray, shape (n,)
        ``q(m T) - q_goal`` [deg; m for a cart].
    diverged : bool
        The run left the divergence bound.
    success : bool
        Not diverged and every |final error| below the sweep's success bound.
    statistics : dict of str to float
        An online controller's :data:`SWEEP_SOLVER_STATISTICS`; empty for FF and EL.
    x, u : ndarray or None
        The run's states (N + 1, 2n) and inputs (N, n_u), where the sweep keeps signals.
    """

    final_error: Array
    diverged: bool
    success: bool
    statistics: dict[str, float] = field(default_factory=dict)
    x: Array | None = None
    u: Array | None = None


@dataclass
class PointRecord:
    """One completed point of a sweep: what the journal and the sweep file keep of it.

    Attributes
    ----------
    index : int
        The point's index in the sweep.
    status : {"ok", "failed"}
        A failed point keeps its message, not partial runs.
    error : str
        A failed point's one-line message; empty when ok.
    pid : int
        The process that ran it.
    wall_time : float
        Its time [s].
    controllers : dict of str to ControllerOutcome
        Each controller's outcome, in the sweep's order (empty when failed).
    """

    index: int
    status: str
    error: str
    pid: int
    wall_time: float
    controllers: dict[str, ControllerOutcome] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


# -- sweep files --------------------------------------------------------------------------
@dataclass(frozen=True)
class SweepHeader:
    """What a sweep file records of its sweep besides the points' results.

    Attributes
    ----------
    name : str
        The sweep's name.
    text : str
        The sweep file, resolved, as YAML (``/sweep``).
    base : ExperimentConfig
        The base config with the sweep's fixed overrides (``/config``).
    base_path : str
        The sweep file's path (``config_path``).
    success_bound : float
        Every |final error| below it is a success [deg; m for a cart].
    sha256 : str
        The sweep's hash, checked by ``--resume``.
    keys : list of str
        The swept keys.
    points : list of dict
        Every point's ``{key: value}``.
    controllers : list of str
        The controllers every point runs.
    """

    name: str
    text: str
    base: ExperimentConfig
    base_path: str
    success_bound: float
    sha256: str
    keys: list[str]
    points: list[dict[str, Any]]
    controllers: list[str]


def save_sweep(path: str | Path, header: SweepHeader, records: dict[int, PointRecord]) -> None:
    """Write a sweep file atomically from the records completed so far (layout in docs/hdf5_layout.md).

    Parameters
    ----------
    path : str or Path
        The sweep file.
    header : SweepHeader
        The sweep.
    records : dict of int to PointRecord
        The completed points' records (of :func:`underact_cli.sweep.point.run_point`), by index.
    """
    P, n = len(header.points), header.base.robot.n
    keys = header.keys
    str_dt = h5py.string_dtype()
    with atomic_h5(path) as f:
        write_provenance(f, "sweep", header.base, header.base_path)  # /config: the base config
        f.attrs.update(name=header.name, success_bound=header.success_bound, sweep_sha256=header.sha256)
        f["sweep"] = header.text
        g = f.create_group("points")
        g["keys"] = np.array(keys, dtype=str_dt)
        g["values"] = np.array([[_as_float(p.get(k)) for k in keys] for p in header.points]).reshape(P, len(keys))
        g["overrides"] = np.array([json.dumps(p) for p in header.points], dtype=str_dt)
        rec = [records.get(i) for i in range(P)]
        g["done"] = np.array([r is not None for r in rec])
        g["status"] = np.array(["missing" if r is None else r.status for r in rec], dtype=str_dt)
        g["error"] = np.array(["" if r is None else r.error for r in rec], dtype=str_dt)
        g["wall_time"] = np.array([np.nan if r is None else r.wall_time for r in rec])
        g["pid"] = np.array([-1 if r is None else r.pid for r in rec], dtype=np.int64)
        for c in header.controllers:
            runs = [None if r is None else r.controllers.get(c) for r in rec]
            cg = g.create_group(c)
            cg["final_error"] = np.array([np.full(n, np.nan) if x is None else x.final_error for x in runs])
            cg["diverged"] = np.array([x is not None and x.diverged for x in runs])
            cg["success"] = np.array([x is not None and x.success for x in runs])
            if CONTROLLERS[c].online:
                for stat in SWEEP_SOLVER_STATISTICS:
                    cg[stat] = np.array([np.nan if x is None else x.statistics.get(stat, np.nan) for x in runs])
        for r in rec:
            if r is None or not r.ok:
                continue
            for c, x in r.controllers.items():
                if x.x is not None:
                    sg = f.create_group(f"signals/{r.index}/{c}")
                    sg["x"], sg["u"] = x.x, x.u
        label_units(f, header.base)


def _records(f: h5py.File, status: list[str], error: list[str],
             columns: dict[str, dict[str, Array]]) -> dict[int, PointRecord]:
    """The completed points as the records they were written from (a failed point keeps its message only)."""
    g = f["points"]
    pid, wall_time = g["pid"][()], g["wall_time"][()]  # each dataset read once, not once per point
    with_signals = set(f["signals"]) if "signals" in f else set()
    records = {}
    for i in (int(i) for i in np.flatnonzero(g["done"][()])):
        rec = PointRecord(i, status[i], error[i], int(pid[i]), float(wall_time[i]))
        if rec.ok:
            for c, col in columns.items():
                signals = f.get(f"signals/{i}/{c}") if str(i) in with_signals else None
                rec.controllers[c] = ControllerOutcome(
                    col["final_error"][i], bool(col["diverged"][i]), bool(col["success"][i]),
                    {k: float(col[k][i]) for k in SWEEP_SOLVER_STATISTICS if k in col},
                    None if signals is None else signals["x"][()], None if signals is None else signals["u"][()])
        records[i] = rec
    return records


@dataclass
class SweepData:
    """What a sweep file holds (final errors in degrees, m for a cart).

    Attributes
    ----------
    path : Path
        The file.
    attrs : dict
        Root attributes (provenance, name, success bound).
    keys : list of str
        The swept keys (K).
    values : ndarray, shape (P, K)
        Each point's numeric values of the keys (NaN for a non-numeric one).
    overrides : list of str
        Each point's overrides as JSON.
    done : ndarray of bool, shape (P,)
        Whether the point has run.
    status : list of str
        ``ok``, ``failed`` or ``missing`` per point.
    error : list of str
        A failed point's message.
    controllers : dict of str to dict of str to ndarray
        Per controller, ``final_error`` (P, n), ``diverged``, ``success`` and, for
        an online controller, its solver statistics, each (P,).
    sweep : dict
        The sweep file, resolved.
    base : ExperimentConfig
        The base config of every point (``/config``).
    records : dict of int to PointRecord
        The completed points as they were recorded (with their signals where the sweep kept them), for
        ``--resume``.
    """

    path: Path
    attrs: dict[str, Any]
    keys: list[str]
    values: Array
    overrides: list[str]
    done: NDArray[np.bool_]
    status: list[str]
    error: list[str]
    controllers: dict[str, dict[str, Array]]
    sweep: dict[str, Any]
    base: ExperimentConfig
    records: dict[int, PointRecord]

    def to_records(self) -> list[dict[str, Any]]:
        """One row per point: its overrides and values, status, and per controller its outcome (``reached``,
        ``missed``, ``diverged``), final errors [deg; m for a cart] and (an online controller) its solver
        statistics; ``None`` where a point has none.

        Returns
        -------
        list of dict
            Flat rows of plain values (the same keys in every row), for a spreadsheet, ``csv`` or
            ``pandas.DataFrame(rows)``.
        """
        rows = []
        for i in range(len(self.done)):
            ran = bool(self.done[i]) and self.status[i] == "ok"
            row: dict[str, Any] = {"point": i, "overrides": self.overrides[i]}
            row |= {key: _plain(v) for key, v in zip(self.keys, self.values[i])}
            row |= {"status": self.status[i], "error": self.error[i] or None}
            for c, d in self.controllers.items():
                diverged = bool(d["diverged"][i]) if ran else None
                row[f"{c}.outcome"] = (None if not ran else "diverged" if diverged
                                       else "reached" if d["success"][i] else "missed")
                row |= {f"{c}.e{j + 1}": _plain(e) if ran else None for j, e in enumerate(d["final_error"][i])}
                row |= {f"{c}.{k}": _plain(float(d[k][i])) if ran else None
                        for k in CONTROLLERS[c].columns if k in d}
            rows.append(row)
        return rows

    @property
    def sha256(self) -> str:
        """The hash of the sweep and its base config (:attr:`SweepHeader.sha256`)."""
        return str(self.attrs.get("sweep_sha256", ""))

    @property
    def success_bound(self) -> float:
        """Every |final error| below it is a success [deg; m for a cart]."""
        return float(self.attrs["success_bound"])


def _plain(x: float) -> float | None:
    """A JSON-safe float (None for NaN)."""
    return None if not np.isfinite(x) else float(x)


def read_sweep(path: str | Path) -> SweepData:
    """Read a sweep file.

    Parameters
    ----------
    path : str or Path
        A file of ``underact sweep``.

    Returns
    -------
    SweepData

    Raises
    ------
    ResultFileError
        One line naming the file and what is missing.
    """
    path = Path(path)
    with _reading(path, ("sweep",)) as f:
        _check_shapes(path, f, _sweep_shapes(path, f))
        g = f["points"]
        controllers = {c: {k: v[()] for k, v in g[c].items()}
                       for c in paper_order(k for k in g if isinstance(g[k], h5py.Group))}
        status, error = _strings(g["status"]), _strings(g["error"])
        return SweepData(path, _attrs(f), _strings(g["keys"]), g["values"][()], _strings(g["overrides"]),
                         g["done"][()], status, error, controllers, stored_yaml(path, f, "sweep"),
                         _stored_config(path, f), _records(f, status, error, controllers))


def _as_float(value: Any) -> float:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else np.nan


def _sweep_shapes(path: Path, f: h5py.File) -> dict[str, tuple[int, ...]]:
    """The shapes that a sweep file's point count, keys and base config imply for its datasets."""
    n = _stored_config(path, f).robot.n
    P, K = _count(path, f, "points/overrides"), _count(path, f, "points/keys")
    shapes = {f"points/{name}": (P,) for name in ("done", "status", "error", "pid", "wall_time")}
    shapes["points/values"] = (P, K)
    g = f["points"]
    for c in (k for k in g if isinstance(g[k], h5py.Group)):
        shapes[f"points/{c}/final_error"] = (P, n)
        fields = ("diverged", "success", *(SWEEP_SOLVER_STATISTICS if c in CONTROLLERS and CONTROLLERS[c].online
                                           else ()))
        shapes |= {f"points/{c}/{k}": (P,) for k in dict.fromkeys([*fields, *g[c]]) if k != "final_error"}
    return shapes
