"""Runs scored by the double-pendulum benchmark's leaderboard rules (``underact score``).

A simulation's run is taken onto the plant's grid (between two controller samples the plant's own RK4 steps
from the stored state under the stored input: what the plant did, with ideal actuators) and into the
benchmark's convention (``q1`` from hanging down, the passive joint's torque 0): the layout of its trajectory
CSV (:mod:`.storage.leaderboard_csv`). Its criteria and scores are :mod:`.core.leaderboard`'s.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rich.table import Table

from ..config.experiment import ExperimentConfig
from ..core import leaderboard as lb
from ..core.discretization import DiscreteModel
from ..core.models import PlanarArm
from ..core.simulation import RunResult, reached
from ..errors import UnderactError
from ..runtime.experiment import build_plant
from ..storage.leaderboard_csv import BenchmarkTrajectory

Array = NDArray[np.float64]

#: The columns of a score table, after the run's name.
SCORE_COLUMNS = ("success", *lb.CRITERIA, "score_v1", "score_v2")


def two_link_lengths(cfg: ExperimentConfig, source: str) -> Array:
    """``l1, l2`` [m] of a config's two-link arm under gravity, the benchmark's robot.

    Raises
    ------
    UnderactError
        Naming ``source`` and the key, for any other robot.
    """
    robot = cfg.build_robot()
    if not isinstance(robot, PlanarArm) or robot.n != 2 or robot.gravity <= 0:
        what = (f"a {robot.n}-link arm" if isinstance(robot, PlanarArm) and robot.n != 2 else
                "an arm in the horizontal plane" if isinstance(robot, PlanarArm) else f"a {cfg.robot.kind}")
        raise UnderactError(f"{source}: robot: {what}; the leaderboard's criteria are for a two-link arm under "
                            "gravity (a pendubot or an acrobot)")
    return np.array([link.length for link in robot.links])


def benchmark_trajectory(cfg: ExperimentConfig, run: RunResult, source: str) -> BenchmarkTrajectory:
    """A simulated run in the benchmark's convention, on the plant's grid where its actuators are ideal.

    Parameters
    ----------
    cfg : ExperimentConfig
        The run's config (a two-link arm under gravity, torque input).
    run : RunResult
        The run, not diverged.
    source : str
        The file, named in errors.

    Returns
    -------
    BenchmarkTrajectory
        ``N substeps + 1`` rows at the plant's step; with actuators that lag, are delayed, noisy or pushed (the
        torque applied within a sample is not stored) the ``N + 1`` controller samples and their commands.

    Raises
    ------
    UnderactError
        For another robot, acceleration input or a diverged run.
    """
    two_link_lengths(cfg, source)
    if cfg.robot.input != "torque":
        raise UnderactError(f"{source}: robot.input: acceleration; the leaderboard scores torques (robot.input: "
                            "torque)")
    if run.diverged:
        raise UnderactError(f"{source}: {run.controller} diverged at t = {run.t[run.diverged_at]:.3f} s; the "
                            "leaderboard scores whole runs")
    plant = build_plant(cfg)
    model, cells = plant.model, plant.model.substeps
    if not plant.actuation.ideal or plant.actuation.pushes is not None:
        cells = 1
        x, t = run.x.copy(), run.t
    else:
        fine = DiscreteModel(model.robot, model.h, 1)
        x = np.empty((len(run.u) * cells + 1, model.nx))
        x[0] = run.x[0]
        for k, u in enumerate(run.u):
            x[k * cells + 1:(k + 1) * cells + 1] = fine.trajectory(run.x[k], np.tile(u, (cells, 1)))[1:]
        t = np.arange(len(x)) * model.h
    tau = np.zeros((len(x), 2))
    tau[:-1, model.robot.active] = np.repeat(run.u, cells, axis=0)
    tau[-1] = tau[-2]  # the last row's torque, as the benchmark's recorder holds it
    x[:, 0] += np.pi / 2  # q1 from the horizontal to the benchmark's from hanging down
    return BenchmarkTrajectory(t, x, tau)


def succeeded(cfg: ExperimentConfig, run: RunResult, bound: float | None = None) -> bool:
    """Whether a run succeeded by the config's rule (``simulation.success``): every |final error| below ``bound``
    (default ``simulation.success_bound``); with ``final_state`` the angles' errors taken within a turn and the
    final velocities below ``simulation.success_velocity_bound`` too; or the benchmark's swing-up rule
    (:func:`~.core.leaderboard.swingup_time`)."""
    if run.diverged:
        return False
    sim = cfg.simulation
    bound = sim.success_bound if bound is None else bound
    if sim.success == "final_error":
        return reached(cfg.from_si(run.final_error), bound)
    if sim.success == "final_state":
        n = len(run.final_error)
        turn = np.where(cfg.build_robot().coordinate_is_angle, 2.0 * np.pi, np.inf)
        error = np.where(np.isfinite(turn), (run.final_error + np.pi) % turn - np.pi, run.final_error)
        fast = sim.success_velocity_bound is not None and not reached(cfg.from_si(run.x[-1, n:]),
                                                                      sim.success_velocity_bound)
        return reached(cfg.from_si(error), bound) and not fast
    tr = benchmark_trajectory(cfg, run, cfg.name)
    time = lb.swingup_time(tr.t, tr.x[:, :2], two_link_lengths(cfg, cfg.name), duration=tr.t[-1])
    return bool(time < tr.t[-1])


def parse_weights(text: str | None, option: str, defaults: dict[str, float]) -> dict[str, float]:
    """``KEY=VALUE,...`` over ``defaults`` (keys of :data:`~.core.leaderboard.CRITERIA`).

    Raises
    ------
    UnderactError
        Naming the option and the key where one is unknown or not a number.
    """
    out = dict(defaults)
    for item in filter(None, (p.strip() for p in (text or "").split(","))):
        key, _, value = item.partition("=")
        key = key.strip()
        if key not in lb.CRITERIA:
            raise UnderactError(f"{option}: unknown criterion {key!r}; expected KEY=VALUE with KEY one of "
                                f"{', '.join(lb.CRITERIA)}")
        try:
            out[key] = float(value)
        except ValueError:
            raise UnderactError(f"{option}: {key}={value!r} is not a number") from None
        if option == "--normalize" and not out[key] > 0:
            raise UnderactError(f"{option}: {key}={value} must be above 0")
    return out


def score_row(name: str, trajectory: BenchmarkTrajectory, lengths: Array, weights: dict[str, float],
              normalize: dict[str, float]) -> dict[str, Any]:
    """One run's criteria and scores v1 and v2, by name."""
    c = lb.criteria(trajectory.t, trajectory.x, trajectory.tau, lengths)
    return {"run": name, **c.as_dict(), "score_v1": lb.score_v1(c, weights, normalize),
            "score_v2": lb.score_v2(c, weights, normalize)}


def render_scores(rows: list[dict[str, Any]], fmt: str, weights: dict[str, float],
                  normalize: dict[str, float]) -> str | Table:
    """Score rows as a rich table, JSON (with the weights and normalisations) or CSV."""
    if fmt == "json":
        return json.dumps({"weights": weights, "normalize": normalize, "runs": [_json_row(r) for r in rows]},
                          indent=2) + "\n"
    if fmt == "csv":
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(["run", *SCORE_COLUMNS])
        writer.writerows([r["run"], *(repr(float(r[c])) if c != "success" else int(r[c]) for c in SCORE_COLUMNS)]
                         for r in rows)
        return out.getvalue()
    table = Table(title="double-pendulum leaderboard criteria", caption=_caption(weights, normalize),
                  title_justify="left", caption_justify="left")
    for head in ("run", "success", *(lb.HEADINGS[c] for c in lb.CRITERIA), "RealAI v1", "RealAI v2"):
        table.add_column(head, justify="left" if head == "run" else "right")
    for r in rows:
        table.add_row(r["run"], "yes" if r["success"] else "no", *("-" if np.isnan(r[c]) else f"{r[c]:.4g}"
                                                                  for c in lb.CRITERIA),
                      f"{r['score_v1']:.3f}", f"{r['score_v2']:.3f}")
    return table


def _caption(weights: dict[str, float], normalize: dict[str, float]) -> str:
    used = [c for c in lb.CRITERIA if weights.get(c, 0.0)]
    return "scores of " + ", ".join(f"{c} (w {weights[c]:g}, n {normalize[c]:g})" for c in used)


def _json_row(row: dict[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in row.items()}


def selected_runs(runs: dict[str, RunResult], controller: str | None, source: Path) -> Iterable[str]:
    """The runs to score: ``--controller``'s, or every run of the file.

    Raises
    ------
    UnderactError
        Where the file holds no runs or not that one.
    """
    if not runs:
        raise UnderactError(f"{source}: a plan file holds no runs; score a simulation file or a trajectory CSV")
    if controller is None:
        return list(runs)
    if controller not in runs:
        raise UnderactError(f"--controller: {source} holds no run of {controller!r}; it holds "
                            f"{', '.join(runs)}")
    return [controller]


#: The output formats of ``underact score``.
SCORE_FORMATS = ("table", "json", "csv")


def score_file(path: Path, controller: str | None, robot: Path | None, weights: str | None,
               normalize: str | None, fmt: str, csv_out: Path | None, against: Iterable[str] = (),
               draw: Callable[[dict[str, BenchmarkTrajectory], dict[str, BenchmarkTrajectory]], None] | None = None,
               published: str | None = None) -> str | Table:
    """``underact score``: the rendered scores of a simulation file's runs or of a trajectory CSV, with the runs
    of the trajectory CSVs ``against`` (``NAME=CSV`` or ``CSV``, named by its stem) scored beside them; with
    ``csv_out`` the scored run written as a trajectory CSV, and ``draw`` (``--plots``) called with the scored runs
    and those (:func:`~.figures.benchmark.write_against_published`); of a sweep file its
    robustness scores (:mod:`.robustness`), with ``published`` (pendubot or acrobot) the published entries'.

    Raises
    ------
    UnderactError
        One line for a bad option, file or robot (naming it).
    """
    from ..storage.files import result_kind
    from ..storage.leaderboard_csv import write_trajectory
    from .robustness import score_sweep

    if fmt not in SCORE_FORMATS:
        raise UnderactError(f"--format: expected one of {', '.join(SCORE_FORMATS)} (got {fmt!r})")
    against = list(against)
    if path.suffix.lower() != ".csv" and result_kind(path) == "sweep":
        return score_sweep(path, controller, fmt, {"--robot": robot, "--weights": weights, "--normalize": normalize,
                                                   "--csv": csv_out, "--against": against or None,
                                                   "--plots": draw}, published)
    if published is not None:
        raise UnderactError(f"--published: the published robustness scores go beside a sweep's; {path} is a run's "
                            "file")
    w = parse_weights(weights, "--weights", lb.SIMULATION_V2_WEIGHTS)
    n = parse_weights(normalize, "--normalize", lb.SIMULATION_V2_NORMALIZE)
    if path.suffix.lower() == ".csv":
        trajectories, lengths, names = _csv_run(path, controller, robot)
    else:
        trajectories, lengths, names = _simulated_runs(path, controller, robot)
    published = _published(against)
    if csv_out is not None:
        if len(names) != 1:
            raise UnderactError(f"--csv: {path} holds {len(names)} runs; choose one with --controller")
        write_trajectory(csv_out, trajectories[names[0]])
    if draw is not None:
        draw(trajectories, published)
    rows = [score_row(name, trajectories[name], lengths, w, n) if name in trajectories else diverged_row(name)
            for name in names]
    rows += [score_row(name, tr, lengths, w, n) for name, tr in published.items()]
    return render_scores(rows, fmt, w, n)


def _published(against: list[str]) -> dict[str, BenchmarkTrajectory]:
    """The trajectory CSVs of ``--against`` (``NAME=CSV``, or ``CSV`` named by its stem), read and checked.

    Raises
    ------
    UnderactError
        For two runs of one name.
    """
    from ..storage.leaderboard_csv import read_trajectory

    runs: dict[str, BenchmarkTrajectory] = {}
    for item in against:
        name, _, file = item.rpartition("=") if "=" in item else (Path(item).stem, "", item)
        if name in runs:
            raise UnderactError(f"--against: two runs named {name!r}; name them, NAME=CSV")
        runs[name] = read_trajectory(file)
    return runs


def _csv_run(path: Path, controller: str | None,
             robot: Path | None) -> tuple[dict[str, BenchmarkTrajectory], Array, list[str]]:
    """A trajectory CSV's run, its arm's lengths (from ``--robot``) and its name."""
    from ..config.experiment import load_config
    from ..storage.leaderboard_csv import read_trajectory

    if robot is None:
        raise UnderactError(f"--robot: {path} is a trajectory CSV; give the config of its arm (--robot CONFIG)")
    if controller is not None:
        raise UnderactError("--controller: a trajectory CSV holds one run")
    trajectory = read_trajectory(path)
    return {path.stem: trajectory}, two_link_lengths(load_config(robot), str(robot)), [path.stem]


def _simulated_runs(path: Path, controller: str | None,
                    robot: Path | None) -> tuple[dict[str, BenchmarkTrajectory], Array, list[str]]:
    """A simulation file's runs on the benchmark's grid (:func:`benchmark_trajectory`), its arm's lengths and the
    runs' names; among several runs a diverged one has no trajectory (it scores as failed, as the leaderboard
    counts a failed swing-up), asked for alone it is an error."""
    from ..storage import read_result

    if robot is not None:
        raise UnderactError(f"--robot: {path} is a simulation file; it holds its config")
    data = read_result(path)
    names = list(selected_runs(data.runs, controller, path))
    lengths = two_link_lengths(data.config, str(path))
    scored = [name for name in names if len(names) == 1 or not data.runs[name].diverged]
    return {name: benchmark_trajectory(data.config, data.runs[name], str(path)) for name in scored}, lengths, names


def diverged_row(name: str) -> dict[str, Any]:
    """A diverged run's row: no criteria, success 0 and scores 0."""
    return {"run": name, "success": False, **dict.fromkeys(lb.CRITERIA, np.nan), "score_v1": 0.0, "score_v2": 0.0}
