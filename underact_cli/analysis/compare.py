"""Several result files side by side (``underact compare``): each controller's outcome, final errors and solver
statistics per file, the keys in which their configs differ, and their trajectories overlaid."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from rich.console import Group
from rich.markup import escape
from rich.table import Table

from ..config.controllers import CONTROLLERS, paper_order
from ..errors import UnderactError
from ..storage import ResultData
from .figures import DPI, AxesSpec, FigureSpec, Series, coordinate_names, draw, legend_label
from .report import fixed, joint_units, md_table, outcome

#: How ``underact compare`` prints.
COMPARE_FORMATS = ("table", "markdown", "json")


def labels(paths: list[Path]) -> list[str]:
    """A short name per file: its stem, or (where stems repeat) its path."""
    stems = [p.stem for p in paths]
    return [stem if stems.count(stem) == 1 else str(p) for stem, p in zip(stems, paths)]


def compare_content(files: list[ResultData]) -> dict[str, Any]:
    """What ``underact compare`` shows, as plain values.

    Parameters
    ----------
    files : list of ResultData
        Plan or simulation files (:func:`~underact_cli.storage.read_result`), at least two.

    Returns
    -------
    dict
        ``files`` (label, path, experiment), ``runs`` (per controller and file: outcome, final errors in the
        config's units, the largest, solver statistics of an online controller) and ``config_differences``
        (per dotted key whose value differs, its value in each file).
    """
    from ..core.simulation import solver_statistics

    names = labels([f.path for f in files])
    runs = []
    for controller in paper_order({c for f in files for c in f.runs}):
        for name, f in zip(names, files):
            run = f.runs.get(controller)
            if run is None:
                continue
            cfg = f.config
            errors = [None if e != e else float(e) for e in cfg.from_si(run.final_error)]
            row: dict[str, Any] = {"controller": controller, "file": name, "outcome": outcome(cfg, run),
                                   "units": joint_units(cfg), "final_error": errors,
                                   "max_error": None if run.diverged else max(abs(e) for e in errors if e is not None)}
            if CONTROLLERS[controller].online:
                s = solver_statistics(run.statistics, cfg.build_timing().T_S)
                row |= {"iterations_median": s.iterations_median, "compute_median_ms": s.compute_median_ms,
                        "compute_max_ms": s.compute_max_ms, "deadline_misses": s.deadline_misses}
            runs.append(row)
    return {"files": [{"label": n, "path": str(f.path), "experiment": f.config.name} for n, f in zip(names, files)],
            "runs": runs, "config_differences": config_differences(files, names)}


def config_differences(files: list[ResultData], names: list[str]) -> list[dict[str, Any]]:
    """The dotted keys (``robot.links.1.mass``) whose values differ between the files' configs, each with its
    value per file (None where a file lacks the key)."""
    flat = [_flatten(f.config.model_dump(mode="json")) for f in files]
    keys = list(dict.fromkeys(k for d in flat for k in d))
    return [{"key": k, **{n: d.get(k) for n, d in zip(names, flat)}} for k in keys
            if len({json.dumps(d.get(k)) for d in flat}) > 1]


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    """A nested mapping as ``{"a.b.0": leaf}``; lists of numbers stay whole (a start, a goal, an error)."""
    if isinstance(value, dict):
        return {k: v for key, item in value.items() for k, v in _flatten(item, f"{prefix}{key}.").items()}
    if isinstance(value, list) and any(isinstance(v, (dict, list)) for v in value):
        return {k: v for i, item in enumerate(value) for k, v in _flatten(item, f"{prefix}{i}.").items()}
    return {prefix.rstrip("."): value}


def render_compare(content: dict[str, Any], fmt: str, precision: int = 2) -> str | Group:
    """``table`` (rich), ``markdown`` or ``json`` of :func:`compare_content`."""
    if fmt not in COMPARE_FORMATS:
        raise UnderactError(f"--format: expected one of {', '.join(COMPARE_FORMATS)} (got {fmt!r})")
    if fmt == "json":
        return json.dumps(content, indent=1) + "\n"
    runs_header = ["controller", "file", "outcome", "final errors", "max |e|", "LM steps", "compute ms (median, max)",
                   "samples over T_S"]
    run_rows = [[c["controller"].upper(), c["file"], c["outcome"], _errors(c, precision),
                 fixed(c["max_error"], precision), *_solver_cells(c)] for c in content["runs"]]
    names = [f["label"] for f in content["files"]]
    diff_header = ["key", *names]
    diff_rows = [[d["key"], *(_value(d[n]) for n in names)] for d in content["config_differences"]]
    if fmt == "markdown":
        out = "## final errors\n\n" + md_table(runs_header, run_rows)
        out += "\n## config differences\n\n"
        out += md_table(diff_header, diff_rows) if diff_rows else "(the configs are the same)\n"
        return out
    runs = Table(*runs_header, title="final errors and solver statistics", title_justify="left")
    for row in run_rows:
        runs.add_row(*(escape(cell) for cell in row))
    if not diff_rows:
        return Group(runs, "config differences: none (the configs are the same)")
    diffs = Table(*diff_header, title="config differences", title_justify="left")
    for row in diff_rows:
        diffs.add_row(*(escape(cell) for cell in row))
    return Group(runs, diffs)


def _errors(row: dict[str, Any], precision: int) -> str:
    return ", ".join(f"{fixed(e, precision, sign=True)} {u}" for e, u in zip(row["final_error"], row["units"]))


def _solver_cells(row: dict[str, Any]) -> list[str]:
    if "compute_median_ms" not in row:
        return ["", "", ""]
    return [f"{row['iterations_median']:.0f}", f"{row['compute_median_ms']:.2f}, {row['compute_max_ms']:.2f}",
            str(row["deadline_misses"])]


def _value(v: Any) -> str:
    return "-" if v is None else json.dumps(v) if isinstance(v, (list, dict)) else str(v)


def compare_figures(files: list[ResultData], folder: Path, fmt: str = "png", dpi: int = DPI) -> list[Path]:
    """Per controller, each coordinate over time in every file that ran it, overlaid (one line per file,
    the desired trajectories dashed): ``FOLDER/compare_<controller>.<fmt>``."""
    names = labels([f.path for f in files])
    written = []
    for controller in paper_order({c for f in files for c in f.runs}):
        having = [(n, f) for n, f in zip(names, files) if controller in f.runs]
        first = having[0][1]
        units = joint_units(first.config)
        axes = []
        for i, (coordinate, symbol) in enumerate(coordinate_names(first)):
            ax = AxesSpec(coordinate, "t [s]", f"{symbol} [{units[i]}]")
            for k, (name, f) in enumerate(having):
                n = f.config.robot.n
                q, q_hat = f.config.from_si(f.runs[controller].x[:, :n]), f.config.from_si(f.x_hat[:, :n])
                ax.series.append(Series(f.t, q[:, i], name, controller, alpha=1.0 - 0.6 * k / len(having),
                                        width=1.5 + 0.8 * (len(having) - 1 - k)))
                ax.series.append(Series(f.t, q_hat[:, i], f"{name}: desired", dashed=True, width=0.8))
            axes.append(ax)
        spec = FigureSpec(f"compare_{controller}", f"{legend_label(controller)}: {' vs '.join(n for n, _ in having)}",
                          axes, ncols=min(len(axes), 2))
        written.append(draw(spec, folder / f"{spec.name}.{fmt}", fmt, dpi))
    return written
