"""HDF5 result files (layout documented in ``docs/hdf5_layout.md``).

Files are written atomically: into a temporary file beside the target, which
replaces the target only when complete. An interrupted or failed write leaves
no file (and an older file of the same name untouched).
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from . import __version__
from .config import ExperimentConfig, config_to_yaml
from .core.extended_linearization import Gain
from .core.offline import MotionPlan
from .core.planning import Attempt, FeedforwardPlan
from .core.plant import Plant
from .core.simulation import RunResult
from .errors import UnderactError

FORMAT = "underact"
LAYOUT_VERSION = 1

Array = np.ndarray


@contextmanager
def atomic_h5(path: str | Path) -> Iterator[h5py.File]:
    """Open ``path`` for writing such that it appears only once complete."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with h5py.File(tmp, "w") as f:
            yield f
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_provenance(f: h5py.File, kind: str, config: ExperimentConfig, config_path: str) -> None:
    """Root attributes and the resolved config."""
    f.attrs["format"] = FORMAT
    f.attrs["layout_version"] = LAYOUT_VERSION
    f.attrs["kind"] = kind
    f.attrs["underact_version"] = __version__
    f.attrs["created_utc"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
    f.attrs["command"] = " ".join(sys.argv)
    f.attrs["config_path"] = str(config_path)
    f["config"] = config_to_yaml(config)


def _write_gain(group: h5py.Group, gain: Gain) -> None:
    for name in ("A", "S", "R", "singular_values"):
        group[name] = getattr(gain, name)
    group.attrs["condition"] = gain.condition


def write_plan(f: h5py.File, plan: MotionPlan) -> None:
    """The ``/plan`` and ``/gains`` groups."""
    ff = plan.feedforward
    g = f.create_group("plan")
    g["u_hat"] = ff.u_hat
    g["t"] = plan.t
    g["x_hat"] = plan.x_hat
    g["u_samples"] = plan.u_samples
    g["torque_hat"] = plan.torque_hat
    g["x_start"] = ff.x_start
    g["x_goal"] = ff.x_goal
    g.attrs.update(residual=ff.residual, strategy=ff.strategy, iterations=ff.iterations,
                   stationarity=ff.stationarity,
                   T=plan.timing.T, T_S=plan.timing.T_S, m=plan.timing.m, a=plan.timing.a,
                   m_S=plan.timing.m_S, substeps=plan.timing.substeps, duration=plan.timing.duration)
    att = g.create_group("attempts")
    att["strategy"] = np.array([a.strategy for a in ff.attempts], dtype=h5py.string_dtype())
    att["residual"] = np.array([a.residual for a in ff.attempts])
    att["norm"] = np.array([a.norm for a in ff.attempts])
    att["u"] = np.array([a.u for a in ff.attempts])
    att["iterations"] = np.array([a.iterations for a in ff.attempts])
    att["converged"] = np.array([a.converged for a in ff.attempts])

    gains = f.create_group("gains")
    gains.attrs["mu_EL"] = plan.mu_EL
    gains.attrs["G"] = np.atleast_1d(np.asarray(plan.G, dtype=float))
    gains["k"] = plan.timing.sub_interval_starts()
    for name in ("A", "S", "R", "singular_values"):
        gains[name] = np.stack([getattr(gn, name) for gn in plan.gains])
    gains["condition"] = np.array([gn.condition for gn in plan.gains])
    _write_gain(gains.create_group("initial"), plan.initial_gain)


def read_feedforward(f: h5py.File) -> FeedforwardPlan:
    """The feedforward stored in ``/plan``, as planned."""
    g, att = f["plan"], f["plan/attempts"]
    attempts = [Attempt(strategy.decode() if isinstance(strategy, bytes) else str(strategy), u, float(res),
                        int(it), bool(conv))
                for strategy, u, res, it, conv in zip(att["strategy"][()], att["u"][()], att["residual"][()],
                                                      att["iterations"][()], att["converged"][()])]
    return FeedforwardPlan(g["u_hat"][()], g["x_start"][()], g["x_goal"][()], float(g.attrs["residual"]),
                           str(g.attrs["strategy"]), float(g.attrs["stationarity"]), attempts)


def write_plant(f: h5py.File, plant: Plant, x0: Array) -> None:
    """The ``/plant`` group: what every run shared."""
    g = f.create_group("plant")
    g["x0"] = x0
    g["noise"] = plant.noise
    g.attrs["substeps"] = plant.model.substeps
    g.attrs["input_limit"] = np.nan if plant.input_limit is None else plant.input_limit
    g.attrs["robot"] = repr(plant.model.robot)


def write_run(f: h5py.File, run: RunResult) -> None:
    """One closed-loop run under ``/runs/<controller>``."""
    g = f.require_group("runs").create_group(run.controller)
    g["t"] = h5py.SoftLink("/plan/t")
    g["x_hat"] = h5py.SoftLink("/plan/x_hat")
    for name in ("x", "y", "u", "final_error"):
        g[name] = getattr(run, name)
    g.attrs.update(diverged=run.diverged, diverged_at=run.diverged_at, reason=run.reason,
                   wall_time=run.wall_time)
    stats = g.create_group("statistics")
    for name, values in run.statistics.items():
        stats[name] = values


def save_simulation(path: str | Path, config: ExperimentConfig, config_path: str, plan: MotionPlan,
                    plant: Plant, x0: Array, runs: list[RunResult]) -> None:
    """Write a simulation file (plan, plant and every run) atomically."""
    with atomic_h5(path) as f:
        write_provenance(f, "simulation", config, config_path)
        write_plan(f, plan)
        write_plant(f, plant, x0)
        for run in runs:
            write_run(f, run)


def save_plan(path: str | Path, config: ExperimentConfig, config_path: str, plan: MotionPlan) -> None:
    """Write a plan file atomically."""
    with atomic_h5(path) as f:
        write_provenance(f, "plan", config, config_path)
        write_plan(f, plan)


def open_result(path: str | Path, required: tuple[str, ...] = ("config",)) -> h5py.File:
    """Open an underact HDF5 file for reading, checking format and groups."""
    path = Path(path)
    if not path.exists():
        raise UnderactError(f"{path}: no such file")
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise UnderactError(f"{path}: not an HDF5 file") from None
    problem = None
    version = int(f.attrs.get("layout_version", 0))
    missing = [name for name in required if name not in f]
    if f.attrs.get("format") != FORMAT:
        problem = "not an underact result file (no format attribute)"
    elif version != LAYOUT_VERSION:
        problem = f"layout version {version}, this underact reads version {LAYOUT_VERSION}"
    elif missing:
        problem = f"missing group or dataset /{missing[0]}"
    if problem:
        f.close()
        raise UnderactError(f"{path}: {problem}")
    return f


def save_sweep(path: str | Path, sweep: Any, records: dict[int, dict[str, Any]]) -> None:
    """Write a sweep file atomically from the records completed so far (layout in docs/hdf5_layout.md)."""
    from .sweep import SWEEP_NO_STATISTICS, sweep_to_yaml

    P, n = len(sweep.points), sweep.base.robot.n
    keys = sweep.config.keys
    str_dt = h5py.string_dtype()
    with atomic_h5(path) as f:
        write_provenance(f, "sweep", sweep.base, str(sweep.path))  # /config: the base config
        f.attrs.update(name=sweep.config.name, success_bound=sweep.config.success.max_final_error,
                       sweep_sha256=sweep.sha256)
        f["sweep"] = sweep_to_yaml(sweep)
        g = f.create_group("points")
        g["keys"] = np.array(keys, dtype=str_dt)
        g["values"] = np.array([[_as_float(p.get(k)) for k in keys] for p in sweep.points]).reshape(P, len(keys))
        g["overrides"] = np.array([json.dumps(p) for p in sweep.points], dtype=str_dt)
        rec = [records.get(i) for i in range(P)]
        g["done"] = np.array([r is not None for r in rec])
        g["status"] = np.array(["missing" if r is None else r["status"] for r in rec], dtype=str_dt)
        g["error"] = np.array(["" if r is None else r["error"] for r in rec], dtype=str_dt)
        g["wall_time"] = np.array([np.nan if r is None else r["wall_time"] for r in rec])
        g["pid"] = np.array([-1 if r is None else r["pid"] for r in rec], dtype=np.int64)
        for c in sweep.config.controllers:
            runs = [None if r is None else r["controllers"].get(c) for r in rec]
            cg = g.create_group(c)
            cg["final_error"] = np.array([np.full(n, np.nan) if x is None else x["final_error"] for x in runs])
            cg["diverged"] = np.array([x is not None and x["diverged"] for x in runs])
            cg["success"] = np.array([x is not None and x["success"] for x in runs])
            if c == "no":
                for stat in SWEEP_NO_STATISTICS:
                    cg[stat] = np.array([np.nan if x is None else x.get(stat, np.nan) for x in runs])
        signals = [(i, r) for i, r in enumerate(rec) if r is not None and r["status"] == "ok"
                   and any("x" in x for x in r["controllers"].values())]
        for i, r in signals:
            for c, x in r["controllers"].items():
                sg = f.create_group(f"signals/{i}/{c}")
                sg["x"], sg["u"] = x["x"], x["u"]


def read_sweep_records(path: str | Path, sweep: Any) -> dict[int, dict[str, Any]]:
    """The completed points of a sweep file written by :func:`save_sweep` for ``sweep``, as the
    records it was written from (a failed point keeps its message, not partial runs).

    Raises
    ------
    UnderactError
        When the file is not a sweep file of this very sweep.
    """
    from .sweep import SWEEP_NO_STATISTICS

    path = Path(path)
    with open_result(path, required=("points",)) as f:
        if f.attrs.get("kind") != "sweep":
            raise UnderactError(f"{path}: not a sweep file; cannot resume from it")
        if "sweep_sha256" not in f.attrs:
            raise UnderactError(f"{path}: written by an underact that did not record the sweep's hash; "
                                "cannot resume from it (run it again with --overwrite)")
        if f.attrs["sweep_sha256"] != sweep.sha256:
            raise UnderactError(f"{path}: holds a different sweep or base config; cannot resume from it")
        g = f["points"]
        status, error = g["status"].asstr()[()], g["error"].asstr()[()]
        columns = {c: {k: v[()] for k, v in g[c].items()} for c in sweep.config.controllers}
        records = {}
        for i in np.flatnonzero(g["done"][()]):
            i = int(i)
            rec: dict[str, Any] = {"index": i, "status": str(status[i]), "error": str(error[i]),
                                   "pid": int(g["pid"][i]), "wall_time": float(g["wall_time"][i]), "controllers": {}}
            if rec["status"] == "ok":
                for c, col in columns.items():
                    run = {"final_error": col["final_error"][i], "diverged": bool(col["diverged"][i]),
                           "success": bool(col["success"][i])}
                    run.update({k: float(col[k][i]) for k in SWEEP_NO_STATISTICS if k in col})
                    if f"signals/{i}/{c}" in f:
                        run.update(x=f[f"signals/{i}/{c}/x"][()], u=f[f"signals/{i}/{c}/u"][()])
                    rec["controllers"][c] = run
            records[i] = rec
    return records


def _as_float(value: Any) -> float:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else np.nan
