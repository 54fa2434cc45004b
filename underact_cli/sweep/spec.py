"""Batch config sweeps: sweep files, their points, and running them (``underact sweep``).

A sweep file names a base experiment config, the controllers to run, fixed
overrides, grid axes over any dotted config key (explicit values, ``linspace``
or ``logspace``), seeded random samples (uniform, normal, log-uniform) for
Monte Carlo, and a success criterion. Its points are the product of the grid
and the random samples; every point is one set of overrides on the base config.

Running: every point is validated before any runs; then the points run on
local processes or a Dask cluster. Each completed point is journaled at once
(one small file per point in ``OUTPUT.parts/``, written atomically), and the
HDF5 file is rewritten atomically from the journal every few seconds and at
the end, so a crash or Ctrl-C loses no completed point; ``--resume`` runs only
the points the journal lacks. The journal is removed once every point is in
the HDF5 file.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import logging
import os
import pickle
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import Field, PositiveFloat, PositiveInt, ValidationError, model_validator

from .config import (ControllerName, ExperimentConfig, _format_validation_error, _Strict, apply_override,
                     read_yaml, validate_config)
from .errors import ConfigError, UnderactError
from .workers import ignoring_sigint, worker_pool


# -- sweep files -----------------------------------------------------------------
class Range(_Strict):
    """``num`` values from ``start`` to ``stop`` (both included)."""

    start: float
    stop: float
    num: PositiveInt


class Axis(_Strict):
    """One grid axis: a dotted config key and its values (exactly one way of giving them)."""

    key: str
    values: list[Any] | None = None
    linspace: Range | None = None
    logspace: Range | None = Field(None, description="start and stop are the values (> 0), spaced evenly in log")

    @model_validator(mode="after")
    def _one_way(self) -> Axis:
        given = [v is not None for v in (self.values, self.linspace, self.logspace)]
        if sum(given) != 1:
            raise ValueError("give exactly one of values, linspace, logspace")
        if self.logspace is not None and min(self.logspace.start, self.logspace.stop) <= 0:
            raise ValueError("logspace needs start and stop > 0")
        if self.values is not None and not self.values:
            raise ValueError("values must not be empty")
        return self

    def expand(self) -> list[Any]:
        if self.values is not None:
            return list(self.values)
        if self.linspace is not None:
            r = self.linspace
            return np.linspace(r.start, r.stop, r.num).tolist()
        r = self.logspace
        assert r is not None
        return np.geomspace(r.start, r.stop, r.num).tolist()


class Distribution(_Strict):
    """A dotted config key and the distribution of its random samples (exactly one)."""

    key: str
    uniform: tuple[float, float] | None = Field(None, description="low, high")
    normal: tuple[float, float] | None = Field(None, description="mean, standard deviation")
    log_uniform: tuple[float, float] | None = Field(None, description="low, high (> 0)")

    @model_validator(mode="after")
    def _one_way(self) -> Distribution:
        if sum(v is not None for v in (self.uniform, self.normal, self.log_uniform)) != 1:
            raise ValueError("give exactly one of uniform, normal, log_uniform")
        if self.log_uniform is not None and min(self.log_uniform) <= 0:
            raise ValueError("log_uniform needs low, high > 0")
        return self

    def sample(self, rng: np.random.Generator, n: int) -> list[float]:
        if self.uniform is not None:
            return rng.uniform(*self.uniform, n).tolist()
        if self.normal is not None:
            return rng.normal(*self.normal, n).tolist()
        assert self.log_uniform is not None
        low, high = np.log(self.log_uniform)
        return np.exp(rng.uniform(low, high, n)).tolist()


class RandomSamples(_Strict):
    """Monte Carlo: ``samples`` draws of every key, reproducible for ``seed``."""

    samples: PositiveInt
    seed: int = 0
    keys: list[Distribution] = Field(min_length=1)


class Success(_Strict):
    """When a run counts as a success."""

    max_final_error: PositiveFloat = Field(2.0, description="every |final error| below this [deg; m for a cart]")


class SweepConfig(_Strict):
    """A sweep file."""

    name: str
    base: str = Field(description="experiment config, relative to the sweep file")
    controllers: list[ControllerName] = Field(min_length=1)
    set: list[str] = Field(default_factory=list, description="overrides applied to every point")
    axes: list[Axis] = Field(default_factory=list, description="grid: the product of all axes")
    random: RandomSamples | None = None
    success: Success = Success()

    @model_validator(mode="after")
    def _has_points(self) -> SweepConfig:
        if not self.axes and self.random is None:
            raise ValueError("give axes, random samples or both")
        keys = [a.key for a in self.axes] + [d.key for d in (self.random.keys if self.random else [])]
        if len(set(keys)) != len(keys):
            raise ValueError("a key is swept twice")
        return self

    @property
    def keys(self) -> list[str]:
        return [a.key for a in self.axes] + [d.key for d in (self.random.keys if self.random else [])]

    def points(self) -> list[dict[str, Any]]:
        """Every point as ``{key: value}``: the grid product, times the random samples."""
        grid = [dict(zip([a.key for a in self.axes], combo))
                for combo in itertools.product(*(a.expand() for a in self.axes))] or [{}]
        samples: list[dict[str, Any]] = [{}]
        if self.random is not None:
            rng = np.random.default_rng(self.random.seed)
            drawn = {d.key: d.sample(rng, self.random.samples) for d in self.random.keys}
            samples = [{k: v[i] for k, v in drawn.items()} for i in range(self.random.samples)]
        return [{**g, **s} for g in grid for s in samples]


def point_overrides(point: dict[str, Any]) -> list[str]:
    """``key=value`` overrides of one point (values as JSON, which the YAML parser reads back)."""
    return [f"{k}={json.dumps(v)}" for k, v in point.items()]


@dataclass
class Sweep:
    """A loaded, validated sweep: its file, base config and every point's config."""

    path: Path
    config: SweepConfig
    base: ExperimentConfig
    points: list[dict[str, Any]]
    configs: list[ExperimentConfig]

    @property
    def fingerprint(self) -> str:
        """What must not change between a run and its ``--resume``."""
        return json.dumps({"sweep": self.config.model_dump(mode="json"), "base": self.base.model_dump(mode="json")},
                          sort_keys=True)

    @property
    def sha256(self) -> str:
        """SHA-256 of the fingerprint, stored in the sweep file (``sweep_sha256``) for ``--resume``."""
        return hashlib.sha256(self.fingerprint.encode()).hexdigest()


def load_sweep(path: str | Path) -> Sweep:
    """Load a sweep file, its base config, and validate every point before anything runs.

    Raises
    ------
    ConfigError
        One line naming the file, the point and the key.
    """
    path = Path(path)
    try:
        sweep = SweepConfig.model_validate(read_yaml(path))
    except ValidationError as err:
        raise ConfigError(_format_validation_error(str(path), err)) from None
    base_path = (path.parent / sweep.base).resolve()
    if not base_path.is_file():
        raise ConfigError(f"{path}: base: {base_path}: no such file")
    base_data = read_yaml(base_path)
    for assignment in sweep.set:
        apply_override(base_data, assignment, f"{path}: set")
    base = validate_config(base_data, f"{path}: base {sweep.base}")
    base = base.model_copy(update={"simulation": base.simulation.model_copy(update={"controllers": sweep.controllers})})
    resolved = base.model_dump(mode="json")
    for key in sweep.keys:
        if not _key_exists(resolved, key):
            raise ConfigError(f"{path}: {key}: no such key in the base config {sweep.base}")
    points, configs = sweep.points(), []
    for i, point in enumerate(points):
        data = copy.deepcopy(resolved)
        for assignment in point_overrides(point):
            apply_override(data, assignment, f"{path}: point {i}")
        configs.append(validate_config(data, f"{path}: point {i}"))
    return Sweep(path, sweep, base, points, configs)


def _key_exists(data: Any, key: str) -> bool:
    node = data
    for part in key.split("."):
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and part.lstrip("-").isdigit() and -len(node) <= int(part) < len(node):
            node = node[int(part)]
        else:
            return False
    return True


# -- one point ---------------------------------------------------------------------
@dataclass
class PointJob:
    """What a worker needs to run any point: picklable, sent with each task."""

    configs: list[ExperimentConfig]
    success_bound: float
    keep_signals: bool


#: Per process: feedforwards by plan key, and completed motion plans by (plan key, mu_EL, G); points of
#: one motion share them (a plan's trajectory and gains cost a third of a VI-B point).
_FEEDFORWARDS: dict[str, Any] = {}
_MOTION_PLANS: dict[str, Any] = {}
MOTION_PLAN_CACHE_SIZE = 64

#: The NO statistics (of :func:`report.no_statistics`) a sweep keeps per point, ``/points/no/...``.
SWEEP_NO_STATISTICS = ("iterations_median", "compute_median_ms", "compute_max_ms", "T_S_ms", "deadline_misses")


def _plan_key(config: ExperimentConfig) -> str:
    from .experiment import PLAN_SECTIONS

    data = config.model_dump(mode="json")
    return json.dumps({s: data[s] for s in PLAN_SECTIONS}, sort_keys=True)


def _motion_plan(config: ExperimentConfig, base: tuple[str, Any] | None) -> Any:
    """The point's plan: the base feedforward ``(key, plan)`` when its motion is the base's, else planned;
    both completed with the point's gains, cached in this process."""
    from .experiment import feedforward, plan_from_feedforward

    key = _plan_key(config)
    c = config.controllers
    full_key = json.dumps([key, c.mu_EL, c.G])
    if full_key in _MOTION_PLANS:
        return _MOTION_PLANS[full_key]
    if base is not None and key == base[0]:
        ff = base[1]
    elif key in _FEEDFORWARDS:
        ff = _FEEDFORWARDS[key]
    else:
        ff = _FEEDFORWARDS[key] = feedforward(config)
    if len(_MOTION_PLANS) >= MOTION_PLAN_CACHE_SIZE:
        _MOTION_PLANS.pop(next(iter(_MOTION_PLANS)))
    plan = _MOTION_PLANS[full_key] = plan_from_feedforward(config, ff)
    return plan


def run_point(job: PointJob, index: int, base: tuple[str, Any] | None = None) -> dict[str, Any]:
    """Run one point; never raises: a failure is recorded with its message.

    ``base`` is the base motion's ``(plan key, FeedforwardPlan)``, planned once for the sweep.
    """
    from .experiment import run_experiment
    from .report import no_statistics

    t0 = time.perf_counter()
    record: dict[str, Any] = {"index": index, "status": "ok", "error": "", "pid": os.getpid(), "controllers": {}}
    try:
        config = job.configs[index]
        result = run_experiment(config, _motion_plan(config, base))
        for name, run in result.runs.items():
            errors = config.from_si(run.final_error)
            rec: dict[str, Any] = {"final_error": errors, "diverged": run.diverged,
                                   "success": bool(not run.diverged and np.all(np.abs(errors) < job.success_bound))}
            if name == "no":
                no = no_statistics(run.statistics, config.build_timing().T_S)
                rec.update({k: no[k] for k in SWEEP_NO_STATISTICS})
            if job.keep_signals:
                rec.update(x=run.x, u=run.u)
            record["controllers"][name] = rec
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # noqa: BLE001 (a point that raises is recorded, the sweep goes on)
        record.update(status="failed", error=_one_line(exc))
    record["wall_time"] = time.perf_counter() - t0
    return record


def _one_line(exc: BaseException) -> str:
    from .core.discretization import RolloutError
    from .core.planning import PlanningError

    if isinstance(exc, (UnderactError, PlanningError, RolloutError)):
        return str(exc)
    where = traceback.extract_tb(exc.__traceback__)[-1]
    return f"{type(exc).__name__}: {exc} ({Path(where.filename).name}:{where.lineno})"


# -- the journal -------------------------------------------------------------------
class Journal:
    """Completed points of one sweep, one atomically written file each, in ``OUTPUT.parts/``."""

    def __init__(self, output: Path, fingerprint: str) -> None:
        self.dir = output.with_name(output.name + ".parts")
        self.fingerprint = fingerprint

    def open(self, resume: bool) -> dict[int, dict[str, Any]]:
        """Create the journal (or, with ``resume``, reopen it); returns the points it holds."""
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
        records = {}
        for p in sorted(self.dir.glob("point_*.pkl")):
            with p.open("rb") as f:
                rec = pickle.load(f)  # noqa: S301 (our own journal)
            records[rec["index"]] = rec
        return records

    def add(self, record: dict[str, Any]) -> None:
        path = self.dir / f"point_{record['index']:06d}.pkl"
        tmp = path.with_suffix(".tmp")
        with tmp.open("wb") as f:
            pickle.dump(record, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)

    def remove(self) -> None:
        for p in self.dir.iterdir():
            p.unlink()
        self.dir.rmdir()


# -- executors ---------------------------------------------------------------------
_JOB: PointJob | None = None


def _init_worker(job: PointJob) -> None:
    global _JOB
    _JOB = job


def _run_in_worker(index: int, base: tuple[str, Any] | None) -> dict[str, Any]:
    assert _JOB is not None
    return run_point(_JOB, index, base)


def _plan_base(sweep: Sweep, todo: list[int], parallel_map: Callable[..., Any]) -> tuple[str, Any] | None:
    """The base motion's feedforward, its attempts spread over the workers; None if no point needs it
    or it cannot be planned (then every point that needs it fails with the planner's message)."""
    from .core.planning import PlanningError
    from .experiment import feedforward

    key = _plan_key(sweep.base)
    if not any(_plan_key(sweep.configs[i]) == key for i in todo):
        return None
    try:
        return key, feedforward(sweep.base, parallel_map)
    except PlanningError:
        return None


def _local(sweep: Sweep, job: PointJob, todo: list[int], workers: int) -> Iterator[dict[str, Any]]:
    if workers == 1:
        base = _plan_base(sweep, todo, map)
        for i in todo:
            yield run_point(job, i, base)
        return
    from concurrent.futures import as_completed

    # the job (every point's config) goes to each worker once, not with every task
    with worker_pool(workers, initializer=_init_worker, initargs=(job,)) as pool:
        base = _plan_base(sweep, todo, pool.map)
        futures = [pool.submit(_run_in_worker, i, base) for i in todo]
        for fut in as_completed(futures):  # on an interrupt, worker_pool cancels the rest
            yield fut.result()


#: Seconds to wait for a Dask scheduler.
CONNECT_TIMEOUT = 10


def _dask(sweep: Sweep, job: PointJob, todo: list[int], workers: int,
          scheduler: str | None) -> Iterator[dict[str, Any]]:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise UnderactError("--executor dask: needs dask.distributed (pip install 'dask[distributed]')") from None
    cluster = None
    if scheduler is None:
        with ignoring_sigint():  # its worker processes inherit it: Ctrl-C is the main process's to handle
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=None, silence_logs=logging.ERROR)
    try:
        client = Client(cluster if cluster is not None else scheduler, timeout=CONNECT_TIMEOUT)
    except OSError as exc:
        raise UnderactError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    try:
        base = _plan_base(sweep, todo, lambda fn, items: client.gather(client.map(fn, list(items), pure=False)))
        shared = client.scatter(job, broadcast=True)
        futures = [client.submit(run_point, shared, i, base, pure=False) for i in todo]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        finally:
            client.cancel(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# -- running a sweep -------------------------------------------------------------
@dataclass
class SweepProgress:
    """What the caller learns after every completed point."""

    done: int
    total: int
    failures: int
    record: dict[str, Any] | None = None
    resumed: int = 0


def _points_done(sweep: Sweep, output: Path, journal: Journal, resume: bool,
                 overwrite: bool) -> dict[int, dict[str, Any]]:
    """Open the journal; the points already done (none unless ``resume``), all in the journal."""
    from .storage import read_sweep_records

    if output.exists() and not (resume or overwrite):
        raise UnderactError(f"{output}: exists; pass --resume to continue its sweep, or --overwrite to run it again")
    # --resume without a journal (the sweep finished, or its journal was removed): from the file itself
    from_file = read_sweep_records(output, sweep) if resume and not journal.dir.exists() and output.exists() else {}
    records = journal.open(resume)
    for record in from_file.values():
        journal.add(record)
    return records | from_file


def run_sweep(sweep: Sweep, output: Path, workers: int, executor: str = "local", scheduler: str | None = None,
              resume: bool = False, keep_signals: bool = False, checkpoint_seconds: float = 5.0,
              on_progress: Callable[[SweepProgress], None] | None = None,
              overwrite: bool = False) -> dict[int, dict[str, Any]]:
    """Run every missing point of ``sweep`` and write ``output``; returns every record by index.

    With ``resume``, the points already done are taken from the journal ``OUTPUT.parts/`` of an
    unfinished run or, when there is none, from ``output`` itself (it must hold this sweep). An
    existing ``output`` is replaced only with ``overwrite``: a sweep's results are not lost to a rerun.
    """
    from .storage import save_sweep

    journal = Journal(output, sweep.fingerprint)
    records = _points_done(sweep, output, journal, resume, overwrite)
    total = len(sweep.points)
    todo = [i for i in range(total) if i not in records]
    job = PointJob(sweep.configs, sweep.config.success.max_final_error, keep_signals)
    failures = sum(r["status"] != "ok" for r in records.values())
    resumed = len(records)
    if on_progress:
        on_progress(SweepProgress(len(records), total, failures, resumed=resumed))
    stream = (_dask(sweep, job, todo, workers, scheduler) if executor == "dask"
              else _local(sweep, job, todo, workers))
    last = time.monotonic()
    try:
        for record in stream:
            journal.add(record)
            records[record["index"]] = record
            failures += record["status"] != "ok"
            if on_progress:
                on_progress(SweepProgress(len(records), total, failures, record, resumed))
            if time.monotonic() - last > checkpoint_seconds:
                save_sweep(output, sweep, records)
                last = time.monotonic()
    finally:  # also after Ctrl-C, a crash of the executor or a scheduler that cannot be reached
        if records:
            save_sweep(output, sweep, records)
        else:
            journal.remove()  # nothing ran: leave nothing behind
    journal.remove()
    return records


def sweep_to_yaml(sweep: Sweep) -> str:
    return yaml.safe_dump(sweep.config.model_dump(mode="json"), sort_keys=False)
