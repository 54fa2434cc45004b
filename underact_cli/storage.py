"""HDF5 result files: the one place that writes and reads every layout (``docs/hdf5_layout.md``).

Plan and simulation files (``save_plan``, ``save_simulation``, read back by
:func:`read_result` as :class:`ResultData` and by :func:`read_plan_file` for a
reused feedforward) and sweep files (:func:`save_sweep`, read back by
:func:`read_sweep` as :class:`SweepData` and by :func:`read_sweep_records`
for ``--resume``).

Files are written atomically: into a temporary file beside the target, which
replaces the target only when complete. An interrupted or failed write leaves
no file (and an older file of the same name untouched). Every reader checks
the layout it needs and names the file and what is missing.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import yaml
from numpy.typing import NDArray

from . import __version__
from .config import ExperimentConfig, config_to_yaml, validate_config
from .core.gains import Gain
from .core.limits import InputLimits
from .core.motion_plan import MotionPlan
from .core.planning import Attempt, FeedforwardPlan, LocalSolution
from .core.plant import Plant
from .core.simulation import RunResult
from .errors import OutputError, ResultFileError
from .registry import CONTROLLERS, paper_order
from .yaml_input import parse_yaml

FORMAT = "underact"
LAYOUT_VERSION = 2

Array = NDArray[np.float64]

#: Groups a file of each kind must hold.
KINDS = {"plan": ("config", "plan", "gains"), "simulation": ("config", "plan", "gains", "plant", "runs"),
         "sweep": ("config", "sweep", "points")}

#: The solver statistics (of :func:`~underact_cli.core.simulation.solver_statistics`) that a sweep file
#: keeps per point for an online controller, as ``/points/<controller>/<statistic>``.
SWEEP_SOLVER_STATISTICS = ("iterations_median", "compute_median_ms", "compute_max_ms", "T_S_ms", "deadline_misses")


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
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write, renamed to ``path`` once the block completes; an OS
    error (a full disk) leaves no file behind, nor a folder made for it, and becomes an :class:`OutputError`."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp{path.suffix}")
    made = [p for p in (path.parent, *path.parent.parents) if not p.exists()]  # innermost first
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        yield tmp
        os.replace(tmp, path)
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
def atomic_h5(path: str | Path) -> Iterator[h5py.File]:
    """An HDF5 file to write that appears at ``path`` only once complete (:func:`atomic_path`).

    The file is built in memory (HDF5's core driver) and written out by one plain, synced write: a
    full disk is then an ``OSError`` of that write, never a failed write inside the HDF5 library,
    which cannot close such a file cleanly (it crashes)."""
    with h5py.File(f"{path}.in-memory", "w", driver="core", backing_store=False) as f:
        yield f
        f.flush()
        image = f.id.get_file_image()
    with atomic_path(path) as tmp:
        write_durably(tmp, image)


def write_durably(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` and sync it to the disk."""
    with path.open("wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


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
    g["integration_error"] = plan.integration_error
    g.attrs.update(residual=ff.residual, strategy=ff.strategy, iterations=ff.iterations,
                   stationarity=ff.stationarity, input_limit=_limit_attr(ff.limits.input),
                   torque_limit=_limit_attr(ff.limits.torque),
                   T=plan.timing.T, T_S=plan.timing.T_S, m=plan.timing.m, a=plan.timing.a,
                   m_S=plan.timing.m_S, substeps=plan.timing.substeps, duration=plan.timing.duration)
    att = g.create_group("attempts")
    att["kind"] = np.array([a.kind for a in ff.attempts], dtype=h5py.string_dtype())
    att["strategy"] = np.array([a.strategy for a in ff.attempts], dtype=h5py.string_dtype())
    att["residual"] = np.array([a.residual for a in ff.attempts])
    att["norm"] = np.array([a.norm for a in ff.attempts])
    att["u"] = np.array([a.u for a in ff.attempts]).reshape(len(ff.attempts), *ff.u_hat.shape)
    att["iterations"] = np.array([a.iterations for a in ff.attempts])
    att["converged"] = np.array([a.converged for a in ff.attempts])
    att["stationarity"] = np.array([a.stationarity for a in ff.attempts])
    sol = g.create_group("solutions")
    sol["u"] = np.array([s.u for s in ff.solutions]).reshape(len(ff.solutions), *ff.u_hat.shape)
    for name in ("norm", "peak_input", "peak_torque", "attempts"):
        sol[name] = np.array([getattr(s, name) for s in ff.solutions])

    gains = f.create_group("gains")
    gains.attrs["mu_EL"] = plan.mu_EL
    gains.attrs["G"] = np.atleast_1d(np.asarray(plan.G, dtype=float))
    gains["k"] = plan.timing.sub_interval_starts()
    for name in ("A", "S", "R", "singular_values"):
        gains[name] = np.stack([getattr(gn, name) for gn in plan.gains])
    gains["condition"] = np.array([gn.condition for gn in plan.gains])
    _write_gain(gains.create_group("initial"), plan.initial_gain)


@dataclass(frozen=True)
class StoredPlan:
    """The feedforward of a plan or simulation file and the resolved config it was planned for.

    Attributes
    ----------
    config : dict
        The stored resolved config (``/config``).
    feedforward : FeedforwardPlan
        ``/plan``, as planned.
    """

    config: dict[str, Any]
    feedforward: FeedforwardPlan


def read_plan_file(path: str | Path) -> StoredPlan:
    """The feedforward of a plan or simulation file, to reuse (``underact simulate --plan``).

    Parameters
    ----------
    path : str or Path
        A file of ``underact plan`` or ``underact simulate``.

    Returns
    -------
    StoredPlan

    Raises
    ------
    ResultFileError
        Naming the file and what is missing.
    """
    path = Path(path)
    with open_result(path, required=("config", "plan", "plan/attempts"), kinds=("plan", "simulation")) as f:
        _check_shapes(path, f, {k: v for k, v in _result_shapes(path, f, _stored_config(path, f)).items()
                                if k.startswith("plan/")})
        try:
            return StoredPlan(stored_yaml(path, f, "config"), _read_feedforward(f))
        except KeyError as exc:
            raise ResultFileError(f"{path}: incomplete plan ({exc.args[0]})") from None


def _read_feedforward(f: h5py.File) -> FeedforwardPlan:
    g, att, sol = f["plan"], f["plan/attempts"], f["plan/solutions"]
    attempts = [Attempt(kind, strategy, u, float(res), int(it), bool(conv), float(stat))
                for kind, strategy, u, res, it, conv, stat in zip(_strings(att["kind"]), _strings(att["strategy"]),
                                                                  att["u"][()], att["residual"][()],
                                                                  att["iterations"][()], att["converged"][()],
                                                                  att["stationarity"][()])]
    solutions = [LocalSolution(u, float(norm), float(peak_u), float(peak_t), int(count))
                 for u, norm, peak_u, peak_t, count in zip(sol["u"][()], sol["norm"][()], sol["peak_input"][()],
                                                           sol["peak_torque"][()], sol["attempts"][()])]
    limits = InputLimits(*(_limit_from_attr(g.attrs.get(key, np.nan)) for key in ("input_limit", "torque_limit")))
    return FeedforwardPlan(g["u_hat"][()], g["x_start"][()], g["x_goal"][()], float(g.attrs["residual"]),
                           str(g.attrs["strategy"]), float(g.attrs["stationarity"]), attempts, solutions, limits)


def _limit_attr(limit: Array | None) -> Array | float:
    """A limit as an attribute: NaN for none."""
    return np.nan if limit is None else limit


def _limit_from_attr(value: Any) -> Array | None:
    limit = np.atleast_1d(value).astype(float)
    return None if np.all(np.isnan(limit)) else limit


def write_plant(f: h5py.File, plant: Plant, x0: Array) -> None:
    """The ``/plant`` group: what every run shared."""
    g = f.create_group("plant")
    g["x0"] = x0
    g["noise"] = plant.noise
    g.attrs["substeps"] = plant.model.substeps
    g.attrs["input_limit"] = _limit_attr(plant.limits.input)
    g.attrs["robot"] = repr(plant.model.robot)


def write_run(f: h5py.File, run: RunResult) -> None:
    """One closed-loop run under ``/runs/<controller>``."""
    g = f.require_group("runs").create_group(run.controller)
    g["t"] = h5py.SoftLink("/plan/t")
    g["x_hat"] = h5py.SoftLink("/plan/x_hat")
    for name in ("x", "y", "u", "final_error"):
        g[name] = getattr(run, name)
    g.attrs.update(diverged=run.diverged, diverged_at=run.diverged_at, reason=run.reason,
                   wall_time=run.wall_time, clipped=run.clipped)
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


def open_result(path: str | Path, required: tuple[str, ...] = ("config",),
                kinds: tuple[str, ...] | None = None) -> h5py.File:
    """Open an underact HDF5 file for reading, checking its format, layout version, kind and groups.

    Parameters
    ----------
    path : str or Path
        The file.
    required : tuple of str
        Groups or datasets that must exist.
    kinds : tuple of str, optional
        The kinds of file (``plan``, ``simulation``, ``sweep``) the caller reads; any when not given.

    Returns
    -------
    h5py.File
        Open for reading; the caller closes it.

    Raises
    ------
    ResultFileError
        Naming the file and what is wrong with it.
    """
    path = Path(path)
    if not path.exists():
        raise ResultFileError(f"{path}: no such file")
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise ResultFileError(f"{path}: not an HDF5 file") from None
    problem = None
    version = int(f.attrs.get("layout_version", 0))
    missing = [name for name in required if name not in f]
    if f.attrs.get("format") != FORMAT:
        problem = "not an underact result file (no format attribute)"
    elif version != LAYOUT_VERSION:
        problem = f"layout version {version}, this underact reads version {LAYOUT_VERSION}"
    elif kinds is not None and f.attrs.get("kind") not in kinds:
        problem = f"a {f.attrs.get('kind')} file; expected a {' or '.join(kinds)} file"
    elif missing:
        problem = f"missing group or dataset /{missing[0]}"
    if problem:
        f.close()
        raise ResultFileError(f"{path}: {problem}")
    return f


def result_kind(path: str | Path) -> str:
    """The ``kind`` attribute of a result file (``plan``, ``simulation`` or ``sweep``).

    Parameters
    ----------
    path : str or Path
        The file, checked as by :func:`open_result`.

    Returns
    -------
    str
    """
    with open_result(path) as f:
        return str(f.attrs.get("kind", ""))


def _attrs(obj: h5py.HLObject) -> dict[str, Any]:
    return {k: (v.item() if isinstance(v, np.generic) else v) for k, v in obj.attrs.items()}


def _strings(ds: h5py.Dataset) -> list[str]:
    return [v.decode() if isinstance(v, bytes) else str(v) for v in ds[()]]


def _stored_config(path: Path, f: h5py.File) -> ExperimentConfig:
    """The file's ``/config``, validated (a ConfigError names ``FILE:/config`` and the key)."""
    return validate_config(stored_yaml(path, f, "config"), f"{path}:/config")


def stored_yaml(path: Path, f: h5py.File, name: str) -> dict[str, Any]:
    """The YAML mapping stored as the text dataset ``/name``; a ResultFileError names ``FILE:/name`` where it
    is not one."""
    value = f[name][()] if isinstance(f.get(name), h5py.Dataset) else None
    if not isinstance(value, bytes):
        raise ResultFileError(f"{path}:/{name}: not a text dataset")
    try:
        data = parse_yaml(value.decode())
    except (UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ResultFileError(f"{path}:/{name}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise ResultFileError(f"{path}:/{name}: not a YAML mapping")
    return data


def _check_shapes(path: Path, f: h5py.File, expected: dict[str, tuple[int, ...]]) -> None:
    """Each dataset of ``expected`` exists with its shape; else one line naming the first that does not."""
    for name, shape in expected.items():
        if not isinstance(f.get(name), h5py.Dataset):
            raise ResultFileError(f"{path}: missing dataset /{name}")
        if f[name].shape != shape:
            raise ResultFileError(f"{path}: dataset /{name} has shape {f[name].shape}, where its config "
                                  f"implies {shape}")


def _count(path: Path, f: h5py.File, name: str) -> int:
    """The length of the one-dimensional dataset ``name``, which gives a table's row count."""
    ds = f.get(name)
    if not isinstance(ds, h5py.Dataset) or ds.ndim != 1:
        raise ResultFileError(f"{path}: missing or malformed dataset /{name}")
    return int(ds.shape[0])


def _table_shapes(path: Path, f: h5py.File, group: str, columns: dict[str, tuple[int, ...]]) -> dict[str, tuple]:
    """Shapes of a table of rows, ``/group/column`` of shape ``(rows, *trailing)``, its rows counted by its first
    column."""
    rows = _count(path, f, f"{group}/{next(iter(columns))}")
    return {f"{group}/{name}": (rows, *trailing) for name, trailing in columns.items()}


def _result_shapes(path: Path, f: h5py.File, config: ExperimentConfig) -> dict[str, tuple[int, ...]]:
    """The shapes that a plan or simulation file's config implies for the datasets the readers use."""
    t = config.build_timing()
    n, n_u, N, m = config.robot.n, config.robot.n_active, t.n_samples, t.m
    shapes = {"plan/t": (N + 1,), "plan/x_hat": (N + 1, 2 * n), "plan/u_hat": (m, n_u), "plan/u_samples": (N, n_u),
              "plan/x_start": (2 * n,), "plan/x_goal": (2 * n,), "gains/condition": (t.n_sub_intervals,)}
    shapes |= _table_shapes(path, f, "plan/attempts", {"residual": (), "kind": (), "strategy": (), "iterations": (),
                                                       "converged": (), "stationarity": (), "u": (m, n_u)})
    shapes |= _table_shapes(path, f, "plan/solutions", {"norm": (), "peak_input": (), "peak_torque": (),
                                                        "attempts": (), "u": (m, n_u)})
    for c in f.get("runs", []):
        shapes |= {f"runs/{c}/x": (N + 1, 2 * n), f"runs/{c}/y": (N + 1, 2 * n), f"runs/{c}/u": (N, n_u),
                   f"runs/{c}/final_error": (n,)}
    return shapes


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


@contextmanager
def _reading(path: Path, kinds: tuple[str, ...]) -> Iterator[h5py.File]:
    """Open a file of one of ``kinds`` with its groups; a dataset missing deeper down is named in one line."""
    with open_result(path) as f:
        found = str(f.attrs.get("kind", ""))
        if found not in kinds:
            raise ResultFileError(f"{path}: a file of kind {found!r}; expected {' or '.join(kinds)}")
        missing = [name for name in KINDS[found] if name not in f]
        if missing:
            raise ResultFileError(f"{path}: missing group or dataset /{missing[0]}")
        try:
            yield f
        except KeyError as exc:
            raise ResultFileError(f"{path}: incomplete {found} file ({exc.args[0]})") from None


# -- plan and simulation files, read back --------------------------------------------
@dataclass
class ResultData:
    """What a plan or simulation file holds, as arrays.

    Attributes
    ----------
    path : Path
        The file.
    kind : str
        ``plan`` or ``simulation``.
    attrs : dict
        Root attributes (provenance).
    config : ExperimentConfig
        The stored resolved config.
    plan_attrs : dict
        Attributes of ``/plan`` (timing, residual, ...).
    t : ndarray, shape (N + 1,)
        Controller sample times [s].
    x_hat : ndarray, shape (N + 1, 2n)
        Ideal states.
    u_hat : ndarray, shape (m, n_u)
        Feedforward.
    u_samples : ndarray, shape (N, n_u)
        Feedforward held at every controller sample.
    condition : ndarray, shape (a m,)
        Condition numbers of ``S_j``.
    runs : dict of str to RunResult
        The runs of a simulation file, in the registry's order.
    """

    path: Path
    kind: str
    attrs: dict[str, Any]
    config: ExperimentConfig
    plan_attrs: dict[str, Any]
    t: Array
    x_hat: Array
    u_hat: Array
    u_samples: Array
    condition: Array
    runs: dict[str, RunResult] = field(default_factory=dict)


def read_result(path: str | Path) -> ResultData:
    """Read a plan or simulation file.

    Parameters
    ----------
    path : str or Path
        A file of ``underact plan`` or ``underact simulate``.

    Returns
    -------
    ResultData

    Raises
    ------
    ResultFileError
        One line naming the file and what is wrong with it.
    """
    path = Path(path)
    with _reading(path, ("plan", "simulation")) as f:
        config = _stored_config(path, f)
        _check_shapes(path, f, _result_shapes(path, f, config))
        plan = f["plan"]
        runs = {}
        for name in paper_order(f["runs"] if "runs" in f else []):
            g = f["runs"][name]
            stats = {k: v[()] for k, v in g["statistics"].items()}
            runs[name] = RunResult(name, plan["t"][()], g["x"][()], g["y"][()], g["u"][()], g["final_error"][()],
                                   bool(g.attrs["diverged"]), int(g.attrs["diverged_at"]), str(g.attrs["reason"]),
                                   stats, float(g.attrs["wall_time"]), int(g.attrs.get("clipped", 0)))
        return ResultData(path, str(f.attrs["kind"]), _attrs(f), config, _attrs(plan), plan["t"][()],
                          plan["x_hat"][()], plan["u_hat"][()], plan["u_samples"][()], f["gains/condition"][()], runs)


@dataclass(frozen=True)
class StoredMotion:
    """What the controllers of a plan or simulation file need of it (for :mod:`underact_cli.export`).

    Attributes
    ----------
    config : ExperimentConfig
        The stored resolved config.
    u_samples : ndarray, shape (N, n_u)
        Feedforward held at every controller sample.
    x_hat : ndarray, shape (N + 1, 2n)
        Ideal states.
    R : ndarray, shape (a m, m_S n_u, 2n)
        The tracking gains ``R_j``, one per sub-interval.
    limits : InputLimits
        The actuator limits the motion was planned within.
    runs : dict of str to (ndarray (N + 1, 2n), ndarray (N, n_u))
        A simulation file's measurements ``y`` and inputs ``u`` by controller, in the registry's order
        (empty for a plan file).
    """

    config: ExperimentConfig
    u_samples: Array
    x_hat: Array
    R: Array
    limits: InputLimits
    runs: dict[str, tuple[Array, Array]]


def read_motion(path: str | Path) -> StoredMotion:
    """The feedforward, ideal states, gains and limits of a plan or simulation file, and its runs' measurements
    and inputs.

    Parameters
    ----------
    path : str or Path
        A file of ``underact plan`` or ``underact simulate``.

    Returns
    -------
    StoredMotion

    Raises
    ------
    ResultFileError
        One line naming the file and what is wrong with it.
    """
    path = Path(path)
    with _reading(path, ("plan", "simulation")) as f:
        config = _stored_config(path, f)
        t, n_u, nx = config.build_timing(), config.robot.n_active, 2 * config.robot.n
        shapes = {k: v for k, v in _result_shapes(path, f, config).items()
                  if k in ("plan/u_samples", "plan/x_hat") or k.endswith(("/y", "/u"))}
        _check_shapes(path, f, shapes | {"gains/R": (t.n_sub_intervals, t.m_S * n_u, nx)})
        plan = f["plan"]
        limits = InputLimits(_limit_from_attr(plan.attrs.get("input_limit", np.nan)))
        runs = {c: (f["runs"][c]["y"][()], f["runs"][c]["u"][()])
                for c in paper_order(f["runs"] if "runs" in f else [])}
        return StoredMotion(config, plan["u_samples"][()], plan["x_hat"][()], f["gains/R"][()], limits, runs)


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


def save_sweep(path: str | Path, header: SweepHeader, records: dict[int, dict[str, Any]]) -> None:
    """Write a sweep file atomically from the records completed so far (layout in docs/hdf5_layout.md).

    Parameters
    ----------
    path : str or Path
        The sweep file.
    header : SweepHeader
        The sweep.
    records : dict of int to dict
        The completed points' records (of :func:`underact_cli.sweep.runner.run_point`), by index.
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
        g["status"] = np.array(["missing" if r is None else r["status"] for r in rec], dtype=str_dt)
        g["error"] = np.array(["" if r is None else r["error"] for r in rec], dtype=str_dt)
        g["wall_time"] = np.array([np.nan if r is None else r["wall_time"] for r in rec])
        g["pid"] = np.array([-1 if r is None else r["pid"] for r in rec], dtype=np.int64)
        for c in header.controllers:
            runs = [None if r is None else r["controllers"].get(c) for r in rec]
            cg = g.create_group(c)
            cg["final_error"] = np.array([np.full(n, np.nan) if x is None else x["final_error"] for x in runs])
            cg["diverged"] = np.array([x is not None and x["diverged"] for x in runs])
            cg["success"] = np.array([x is not None and x["success"] for x in runs])
            if CONTROLLERS[c].online:
                for stat in SWEEP_SOLVER_STATISTICS:
                    cg[stat] = np.array([np.nan if x is None else x.get(stat, np.nan) for x in runs])
        signals = [(i, r) for i, r in enumerate(rec) if r is not None and r["status"] == "ok"
                   and any("x" in x for x in r["controllers"].values())]
        for i, r in signals:
            for c, x in r["controllers"].items():
                sg = f.create_group(f"signals/{i}/{c}")
                sg["x"], sg["u"] = x["x"], x["u"]


def read_sweep_records(path: str | Path, header: SweepHeader) -> dict[int, dict[str, Any]]:
    """The completed points of a sweep file written by :func:`save_sweep` for this sweep, as the records
    it was written from (a failed point keeps its message, not partial runs).

    Parameters
    ----------
    path : str or Path
        The sweep file.
    header : SweepHeader
        The sweep that is to continue; the file must hold this very sweep.

    Returns
    -------
    dict of int to dict
        Records by point index.

    Raises
    ------
    ResultFileError
        When the file is not a sweep file of this sweep, or is incomplete.
    """
    path = Path(path)
    with open_result(path, required=("points",)) as f:
        if f.attrs.get("kind") != "sweep":
            raise ResultFileError(f"{path}: not a sweep file; cannot resume from it")
        if "sweep_sha256" not in f.attrs:
            raise ResultFileError(f"{path}: written by an underact that did not record the sweep's hash; "
                                  "cannot resume from it (run it again with --overwrite)")
        if f.attrs["sweep_sha256"] != header.sha256:
            raise ResultFileError(f"{path}: holds a different sweep or base config; cannot resume from it")
        try:
            _check_shapes(path, f, _sweep_shapes(path, f))
            return _records(f, header.controllers)
        except KeyError as exc:
            raise ResultFileError(f"{path}: incomplete sweep file ({exc.args[0]}); cannot resume from it") from None


def _records(f: h5py.File, controllers: list[str]) -> dict[int, dict[str, Any]]:
    g = f["points"]
    status, error = g["status"].asstr()[()], g["error"].asstr()[()]
    columns = {c: {k: v[()] for k, v in g[c].items()} for c in controllers}
    records = {}
    for i in np.flatnonzero(g["done"][()]):
        i = int(i)
        rec: dict[str, Any] = {"index": i, "status": str(status[i]), "error": str(error[i]),
                               "pid": int(g["pid"][i]), "wall_time": float(g["wall_time"][i]), "controllers": {}}
        if rec["status"] == "ok":
            for c, col in columns.items():
                run = {"final_error": col["final_error"][i], "diverged": bool(col["diverged"][i]),
                       "success": bool(col["success"][i])}
                run.update({k: float(col[k][i]) for k in SWEEP_SOLVER_STATISTICS if k in col})
                if f"signals/{i}/{c}" in f:
                    run.update(x=f[f"signals/{i}/{c}/x"][()], u=f[f"signals/{i}/{c}/u"][()])
                rec["controllers"][c] = run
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

    @property
    def success_bound(self) -> float:
        """Every |final error| below it is a success [deg; m for a cart]."""
        return float(self.attrs["success_bound"])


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
        return SweepData(path, _attrs(f), _strings(g["keys"]), g["values"][()], _strings(g["overrides"]),
                         g["done"][()], _strings(g["status"]), _strings(g["error"]), controllers,
                         stored_yaml(path, f, "sweep"), _stored_config(path, f))


def _as_float(value: Any) -> float:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else np.nan
