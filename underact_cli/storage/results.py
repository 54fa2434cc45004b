"""Plan and simulation files: written by :func:`save_plan` and :func:`save_simulation`, read back by
:func:`read_result`, the one reader of both (:class:`ResultData`: for the report and figures, a reused
feedforward and the export), which checks every shape the stored config implies."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from numpy.typing import NDArray

from ..config.controllers import paper_order
from ..config.experiment import ExperimentConfig
from ..core.gains import Gain
from ..core.lab import grid_cells
from ..core.limits import InputLimits
from ..core.motion_plan import MotionPlan
from ..core.planning import Attempt, FeedforwardPlan, LocalSolution
from ..core.plant import Plant
from ..core.simulation import RunResult
from .atomic import atomic_h5
from .files import _attrs, _check_shapes, _reading, _stored_config, _strings, _table_shapes, write_provenance
from .units import label_units

Array = NDArray[np.float64]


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
                   stationarity=ff.stationarity, budget_reached=ff.budget_reached, objective=ff.objective,
                   input_hold=plan.timing.input_hold, input_limit=_limit_attr(ff.limits.input),
                   torque_limit=_limit_attr(ff.limits.torque),
                   T=plan.timing.T, T_S=plan.timing.T_S, m=plan.timing.m - plan.hold_periods, a=plan.timing.a,
                   m_S=plan.timing.m_S, substeps=plan.timing.substeps,
                   duration=(plan.timing.m - plan.hold_periods) * plan.timing.T, hold_periods=plan.hold_periods)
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
                           str(g.attrs["strategy"]), float(g.attrs["stationarity"]), attempts, solutions, limits,
                           bool(g.attrs.get("budget_reached", False)), float(g.attrs.get("objective", np.nan)))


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
    s, a, h = plant.sensing, plant.actuation, plant.model.h
    g.attrs["encoder_step"] = _limit_attr(s.position_step)
    g.attrs["velocity_estimate"] = s.velocity
    g.attrs["velocity_cutoff"] = s.cutoff
    g.attrs["measurement_delay"] = grid_cells(s.delay, h) * h  # as realised on the plant's grid
    g.attrs["input_delay"] = grid_cells(a.delay, h) * h
    g.attrs["motor_time_constant"] = a.time_constant
    g.attrs["motor_gain"] = a.gain
    g.attrs["motor_responsiveness"] = a.responsiveness
    if a.noise is not None:
        g["torque_noise"] = a.noise
    if a.pushes is not None:
        g["pushes"] = a.pushes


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
                    plant: Plant, x0: Array, runs: list[RunResult], replace: bool = True) -> None:
    """Write a simulation file (plan, plant and every run) atomically; without ``replace``, never onto a file
    that exists (:func:`~.atomic.atomic_path`)."""
    with atomic_h5(path, replace) as f:
        write_provenance(f, "simulation", config, config_path)
        write_plan(f, plan)
        write_plant(f, plant, x0)
        for run in runs:
            write_run(f, run)
        label_units(f, config)


def save_plan(path: str | Path, config: ExperimentConfig, config_path: str, plan: MotionPlan,
              replace: bool = True) -> None:
    """Write a plan file atomically; without ``replace``, never onto a file that exists
    (:func:`~.atomic.atomic_path`)."""
    with atomic_h5(path, replace) as f:
        write_provenance(f, "plan", config, config_path)
        write_plan(f, plan)
        label_units(f, config)


def _result_shapes(path: Path, f: h5py.File, config: ExperimentConfig) -> dict[str, tuple[int, ...]]:
    """The shapes that a plan or simulation file's config implies for the datasets the readers use."""
    t = config.run_timing()
    n, n_u, N, m = config.robot.n, config.robot.n_active, t.n_samples, config.timing.m
    shapes = {"plan/t": (N + 1,), "plan/x_hat": (N + 1, 2 * n), "plan/u_hat": (m, n_u), "plan/u_samples": (N, n_u),
              "plan/x_start": (2 * n,), "plan/x_goal": (2 * n,), "gains/condition": (t.n_sub_intervals,),
              "gains/R": (t.n_sub_intervals, t.m_S * n_u, 2 * n)}
    shapes |= _table_shapes(path, f, "plan/attempts", {"residual": (), "kind": (), "strategy": (), "iterations": (),
                                                       "converged": (), "stationarity": (), "u": (m, n_u)})
    shapes |= _table_shapes(path, f, "plan/solutions", {"norm": (), "peak_input": (), "peak_torque": (),
                                                        "attempts": (), "u": (m, n_u)})
    for c in f.get("runs", []):
        shapes |= {f"runs/{c}/x": (N + 1, 2 * n), f"runs/{c}/y": (N + 1, 2 * n), f"runs/{c}/u": (N, n_u),
                   f"runs/{c}/final_error": (n,)}
        shapes |= {f"runs/{c}/statistics/{k}": (N,) for k in f.get(f"runs/{c}/statistics", [])}
    return shapes


# -- plan and simulation files, read back --------------------------------------------
@dataclass
class StoredPlant:
    """What every run of a simulation file shared: the plant's start, its noise and its lab as realised.

    Attributes
    ----------
    x0 : ndarray, shape (2n,)
        The plant's initial state [rad, rad/s; m, m/s for a cart].
    noise : ndarray, shape (N + 1, 2n)
        The measurement noise of every sample.
    torque_noise : ndarray, shape (N, n_u), or None
        The noise on the applied inputs (input units).
    pushes : ndarray, shape (N substeps, n), or None
        The pushes' mean force per cell of the plant's grid and joint [N m; N].
    attrs : dict
        The plant's settings: ``substeps``, ``input_limit``, ``robot`` (the perturbed robot), ``encoder_step``
        [rad; m], ``velocity_estimate``, ``velocity_cutoff`` [Hz], ``measurement_delay`` and ``input_delay``
        [s] as the grid realised them, ``motor_time_constant`` [s], ``motor_gain``.
    """

    x0: Array
    noise: Array
    torque_noise: Array | None
    pushes: Array | None
    attrs: dict[str, Any]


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
    R : ndarray, shape (a m, m_S n_u, 2n)
        The tracking gains ``R_j`` (eq. 10), one per sub-interval.
    feedforward : FeedforwardPlan
        ``/plan`` as planned: the feedforward, its attempts and local solutions, the limits it respects
        (to reuse with ``underact simulate --plan``).
    runs : dict of str to RunResult
        The runs of a simulation file, in the registry's order (final errors in rad; m for a cart).
    plant : StoredPlant or None
        What the runs shared (None for a plan file).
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
    R: Array
    feedforward: FeedforwardPlan
    runs: dict[str, RunResult] = field(default_factory=dict)
    plant: StoredPlant | None = None


def read_result(path: str | Path) -> ResultData:
    """Read a plan or simulation file, every dataset checked against the shape its stored config implies.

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
                          plan["x_hat"][()], plan["u_hat"][()], plan["u_samples"][()], f["gains/condition"][()],
                          f["gains/R"][()], _read_feedforward(f), runs, _read_plant(f))


def _read_plant(f: h5py.File) -> StoredPlant | None:
    if "plant" not in f:
        return None
    g = f["plant"]
    optional = {name: g[name][()] if name in g else None for name in ("torque_noise", "pushes")}
    return StoredPlant(g["x0"][()], g["noise"][()], optional["torque_noise"], optional["pushes"], _attrs(g))
