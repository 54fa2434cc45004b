"""``underact report``: the paper's tables from a result file, without recomputation.

:func:`summarize` turns what :func:`underact_cli.storage.read_result`
returns into one nested dict of plain values (the report's content), which
:func:`render` prints as a rich table, markdown, JSON or CSV; every format
carries the same content. :func:`sweep_summary` and :func:`render_sweep` do the
same for a sweep file (:func:`underact_cli.storage.read_sweep`).
:func:`plan_summary` and :func:`dry_run_points` are what ``underact plan`` and
``underact sweep --dry-run`` print. Nothing here reads or writes a file.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rich.console import Console, Group
from rich.markup import escape
from rich.table import Table
from rich.text import Text

from ..config.controllers import CONTROLLERS, paper_order
from ..config.experiment import ExperimentConfig
from ..config.sweep import Sweep, point_overrides
from ..core.motion_plan import FINER, MotionPlan
from ..core.simulation import RunResult, solver_statistics
from ..robots import InputQuantity
from ..storage import ResultData, SweepData

Array = NDArray[np.float64]

FORMATS = ("table", "markdown", "json", "csv")


# -- content -------------------------------------------------------------------
def _number(x: float) -> float | None:
    """A JSON-safe float (None for NaN)."""
    return None if not np.isfinite(x) else float(x)


def summarize(data: ResultData) -> dict[str, Any]:
    """The report's content as a nested dict of plain values (degrees where the paper uses them).

    Parameters
    ----------
    data : ResultData
        A plan or simulation file, as read by :func:`underact_cli.storage.read_result`.

    Returns
    -------
    dict
        Sections ``experiment``, ``settings``, ``perturbations`` and, for a
        simulation, those of :func:`run_content`.
    """
    cfg, p = data.config, data.plan_attrs
    el, no, pert = cfg.controllers.el, cfg.controllers.no, cfg.perturbations
    units = ", ".join(dict.fromkeys(joint_units(cfg)))
    out: dict[str, Any] = {
        "experiment": {"name": cfg.name, "file": str(data.path), "kind": data.kind,
                       "created_utc": data.attrs.get("created_utc"),
                       "underact_version": data.attrs.get("underact_version")},
        "settings": {"robot": f"{cfg.robot.kind.replace('_', ' ')}, {cfg.robot.n} joints, active "
                              f"{_fmt(_active(cfg))}, {cfg.robot.input} input",
                     "motion": f"{_fmt(cfg.motion.start)} -> {_fmt(cfg.motion.goal)} [{units}]",
                     "T": _decimal(p["T"]), "T_S": _decimal(p["T_S"]), "a": p["a"], "m": p["m"], "m_S": p["m_S"],
                     "duration": _decimal(p["duration"]), "mu_EL": el.mu, "G": el.G, "mu_NO": no.mu,
                     "iterations": no.iterations, "damping": no.damping,
                     "terminal_residual": p["residual"], "max_cond_S": float(np.max(data.condition)),
                     "success_bound": cfg.simulation.success_bound},
        "perturbations": {"initial_error": pert.initial_error,
                          "initial_velocity_error": pert.initial_velocity_error,
                          "plant_scale": pert.plant.scale.model_dump(exclude_none=True),
                          "plant_offset": pert.plant.offset.model_dump(exclude_none=True),
                          "plant_substeps": pert.plant.substeps,
                          "noise_position": pert.noise.position, "noise_velocity": pert.noise.velocity,
                          "input_limit": pert.input_limit, "seed": pert.seed, **lab_perturbations(cfg)},
        "units": {"T": "s", "T_S": "s", "duration": "s", "success_bound": units, "initial_error": units,
                  "initial_velocity_error": f"{units}/s", **LAB_UNITS},
    }
    if data.kind == "simulation":
        out.update(run_content(cfg, data.runs))
    return out


#: The units of the lab's settings in the report.
LAB_UNITS = {"velocity_cutoff": "Hz", "measurement_delay": "s", "input_delay": "s", "motor_time_constant": "s"}
#: How the tables name a setting whose key is not what it is.
LABELS = {"terminal_residual": "plan's terminal residual", "max_cond_S": "largest cond(S_j)"}


def _decimal(x: float) -> float:
    """A derived time (``T_S = T / (a m_S)``, ``a m T``) as its decimal: ``2.304``, not ``2.3040000000000003``."""
    return float(f"{x:.12g}")


def _label(key: str, units: dict[str, str]) -> str:
    """A setting's name in the tables: with its unit (``T [s]``)."""
    name = LABELS.get(key, key)
    return f"{name} [{units[key]}]" if key in units else name


def lab_perturbations(cfg: ExperimentConfig) -> dict[str, Any]:
    """The lab's sensing and actuation that the config sets (none by default), as the report names them."""
    p = cfg.perturbations
    lab = {"encoder_counts_per_rev": p.encoder.counts_per_rev,
           "velocity_estimate": None if p.velocity.estimate == "exact" else p.velocity.estimate,
           "velocity_cutoff": p.velocity.cutoff, "measurement_delay": p.delay.measurement or None,
           "input_delay": p.delay.input or None, "motor_time_constant": p.motor.time_constant or None,
           "motor_gain": None if p.motor.gain == 1.0 else p.motor.gain,
           "motor_responsiveness": None if p.motor.responsiveness == 1.0 else p.motor.responsiveness,
           "torque_noise": p.torque_noise or None,
           "pushes": p.pushes.model_dump(mode="json") if p.pushes.count or p.pushes.pulses else None}
    return {key: value for key, value in lab.items() if value is not None}


def run_content(cfg: ExperimentConfig, runs: dict[str, RunResult]) -> dict[str, Any]:
    """The part of the content that the runs give.

    Parameters
    ----------
    cfg : ExperimentConfig
        The experiment.
    runs : dict of str to RunResult
        Its runs.

    Returns
    -------
    dict
        ``final_errors`` (with the paper's), ``runs`` (status) and, per online
        controller (NO), its solver statistics under its name.
    """
    bound = cfg.simulation.success_bound
    out: dict[str, Any] = {
        "final_errors": _final_errors(cfg, runs), "hold_s": cfg.motion.hold,
        "runs": [{"controller": r.controller, "outcome": outcome(cfg, r), "success_bound": bound,
                  "rule": cfg.simulation.success,
                  "max_error": None if r.diverged else float(np.max(np.abs(cfg.from_si(r.final_error)))),
                  "diverged": r.diverged, "diverged_at_s": _number(r.t[r.diverged_at]) if r.diverged else None,
                  "reason": r.reason, "wall_time_s": r.wall_time, "clipped": r.clipped,
                  "estimator_lost_s": _estimator_lost(cfg, r)} for r in runs.values()]}
    for name, run in runs.items():
        if CONTROLLERS[name].online:
            out[name] = dataclasses.asdict(solver_statistics(run.statistics, cfg.build_timing().T_S))
    return out


def outcome(cfg: ExperimentConfig, run: RunResult) -> str:
    """``reached`` (by ``simulation.success``, :func:`~underact_cli.analysis.scoring.succeeded`: the final errors,
    the final state or the benchmark's swing-up rule), ``missed`` or ``diverged``."""
    from .scoring import succeeded

    if run.diverged:
        return "diverged"
    return "reached" if succeeded(cfg, run) else "missed"


def joint_units(cfg: ExperimentConfig) -> list[str]:
    """Each coordinate's unit in the config and the tables: deg, or m for a cart (from the robot's kind)."""
    return [c.unit for c in cfg.robot_kind.coordinates(cfg.build_robot())]


def _clipped(samples: int) -> str:
    return f" ({samples} samples clipped to robot.input_limit)" if samples else ""


def _estimator_lost(cfg: ExperimentConfig, run: RunResult) -> float | None:
    """When the run's estimator lost the plant (its normalised innovation beyond ``estimator.divergence``) [s],
    or None."""
    nis = run.statistics.get("estimator_nis")
    if nis is None:
        return None
    lost = np.flatnonzero(np.nan_to_num(nis) > cfg.estimator.divergence)
    return _number(run.t[lost[0]]) if lost.size else None


def _lost(at: float | None) -> str:
    return f"; the estimator lost the plant at t = {at:.3f} s (raw measurements from there)" if at is not None else ""


def online_sections(content: dict[str, Any]) -> list[str]:
    """The online controllers whose solver statistics the content holds, in its order."""
    return [name for name in paper_order(content) if name in CONTROLLERS and CONTROLLERS[name].online]


def _active(cfg: ExperimentConfig) -> list[int]:
    return [int(i) + 1 for i in cfg.build_robot().active]


def _final_errors(cfg: ExperimentConfig, runs: dict[str, RunResult]) -> list[dict[str, Any]]:
    unit = joint_units(cfg)
    ref = cfg.reference.final_errors if cfg.reference else {}
    rows = []
    for name, run in runs.items():
        ours = cfg.from_si(run.final_error)
        paper = ref.get(name)
        for i in range(cfg.robot.n):
            value = _number(ours[i])
            ref_value = float(paper[i]) if paper else None
            rows.append({"controller": name, "joint": i + 1, "unit": unit[i], "error": value,
                         "paper": ref_value,
                         "difference": (value - ref_value) if value is not None and ref_value is not None else None})
    return rows


# -- rendering -----------------------------------------------------------------
#: Decimals of the final errors in the table and markdown formats (``report --precision``).
PRECISION = 2


def render(content: dict[str, Any], fmt: str, precision: int = PRECISION) -> str | Group:
    """The content in one of :data:`FORMATS` (a rich renderable for ``table``); final errors to ``precision``
    decimals in the table and markdown (JSON and CSV carry every digit)."""
    if fmt in ("table", "markdown"):
        return {"table": _as_rich, "markdown": _as_markdown}[fmt](content, precision)
    return {"json": _as_json, "csv": _as_csv}[fmt](content)


def _fmt(v: Any) -> str:
    """A setting as text: numbers to 4 digits, lists as ``a, b``, mappings as ``key: value; ...``, ``-`` for none."""
    if v is None or v == {} or v == []:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return ", ".join(_fmt(x) for x in v)
    if isinstance(v, dict):
        return "; ".join(f"{k}: {_fmt(x)}" for k, x in v.items())
    return str(v)


def fixed(value: float | None, precision: int, sign: bool = False) -> str:
    """``value`` to ``precision`` decimals; one that this would show as zero, in two significant digits
    (``3.2e-09``, not ``-0.00``); ``-`` for none."""
    if value is None:
        return "-"
    text = f"{value:{'+' if sign else ''}.{precision}f}"
    if value != 0 and float(text) == 0:
        return f"{value:{'+' if sign else ''}.1e}"
    return text


def status_text(run: dict[str, Any]) -> str:
    """A run's outcome in words: ``reached``, ``missed (max |e| 105.3 >= 2)`` or ``diverged at t = ...``."""
    if run["diverged"]:
        text = f"diverged at t = {run['diverged_at_s']:.3f} s: {run['reason']}"
    elif run["outcome"] == "missed" and run.get("rule") == "swingup":
        text = "missed (the end effector not above 0.9 (l1 + l2) to the end)"
    elif run["outcome"] == "missed" and run.get("rule") == "final_state":
        text = "missed (the final state beyond simulation.success_bound or success_velocity_bound)"
    elif run["outcome"] == "missed":
        text = f"missed (max |e| {run['max_error']:.3g} >= {run['success_bound']:g})"
    else:
        text = run["outcome"]
    return text + _clipped(run.get("clipped", 0)) + _lost(run.get("estimator_lost_s"))


def _error_rows(content: dict[str, Any], precision: int) -> tuple[list[str], list[list[str]]]:
    """The final-error table: one row per controller, per joint ours | paper | difference."""
    rows_in = content["final_errors"]
    has_ref = any(r["paper"] is not None for r in rows_in)
    joints = sorted({(r["joint"], r["unit"]) for r in rows_in})
    header = ["controller"]
    for j, unit in joints:
        header += [f"e{j} [{unit}]"] + (["paper", "diff"] if has_ref else [])
    header.append("outcome")
    status = {r["controller"]: status_text(r) for r in content["runs"]}
    rows = []
    for name in dict.fromkeys(r["controller"] for r in rows_in):
        cells = [name]
        for r in (r for r in rows_in if r["controller"] == name):
            cells.append(fixed(r["error"], precision))
            if has_ref:
                cells += ["" if r["paper"] is None else f"{r['paper']:.1f}",
                          "" if r["difference"] is None else fixed(r["difference"], precision, sign=True)]
        rows.append(cells + [status[name]])
    return header, rows


def error_caption(content: dict[str, Any]) -> str:
    """What the final-error table's numbers are: the sign convention, the success bound, the paper's columns."""
    bound = content["runs"][0]["success_bound"] if content["runs"] else None
    end = "mT + hold" if content.get("hold_s") else "mT"
    rule = content["runs"][0].get("rule") if content["runs"] else None
    reach = ("; reached: the end effector above 0.9 (l1 + l2) from some time to the end" if rule == "swingup" else
             f"; reached: every |e| within a turn < {bound:g} and the final velocities within their bound"
             if rule == "final_state" else f"; reached: every |e| < {bound:g}" if bound is not None else "")
    text = f"e = q({end}) - q_hat({end}){reach}"
    if any(r["paper"] is not None for r in content["final_errors"]):
        text += "; paper: the paper's result, diff = e - paper"
    return text


def _sections(content: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    out = [(f"{name.upper()} per sample", content[name]) for name in online_sections(content)]
    return out + [("settings", content["settings"]), ("perturbations", content["perturbations"]),
                  ("experiment", content["experiment"])]


def error_table(content: dict[str, Any], name: str, precision: int = PRECISION) -> Table:
    """The final-error table of :func:`run_content` as a rich table."""
    header, rows = _error_rows(content, precision)
    t = Table(title=f"final errors: {name}", caption=escape(error_caption(content)), title_justify="left",
              caption_justify="left")
    for i, h in enumerate(header):
        t.add_column(escape(h), justify="left" if i in (0, len(header) - 1) else "right")
    for row in rows:
        t.add_row(*(escape(c) for c in row))
    return t


def _as_rich(content: dict[str, Any], precision: int) -> Group:
    parts: list[Any] = []
    if "final_errors" in content:
        parts.append(error_table(content, content["experiment"]["name"], precision))
    for title, values in _sections(content):
        t = Table(title=title, show_header=False, title_justify="left")
        t.add_column(style="bold")
        t.add_column()
        for k, v in values.items():
            t.add_row(escape(_label(k, content.get("units", {}))), escape(_fmt(v)))
        parts.append(t)
    return Group(*parts)


def md_table(header: list[str], rows: list[list[str]]) -> str:
    def cells(values: list[str]) -> str:
        return "| " + " | ".join(str(v).replace("|", "\\|") for v in values) + " |"

    return "\n".join([cells(header), "|" + "---|" * len(header)] + [cells(row) for row in rows])


def _as_markdown(content: dict[str, Any], precision: int) -> str:
    parts = [f"# {content['experiment']['name']}"]
    if "final_errors" in content:
        parts.append(f"## Final errors\n\n{error_caption(content)}\n\n" + md_table(*_error_rows(content, precision)))
    for title, values in _sections(content):
        parts.append(f"## {title}\n\n" + md_table(["key", "value"], [[_label(k, content.get("units", {})), _fmt(v)]
                                                                    for k, v in values.items()]))
    return "\n\n".join(parts) + "\n"


def _as_json(content: dict[str, Any]) -> str:
    return json.dumps(content, indent=2, default=_fmt) + "\n"


def _full(v: Any) -> str:
    """A value for CSV: numbers at full precision (the shortest decimal that reads back to the same double)."""
    if v is None:
        return ""
    if isinstance(v, (list, tuple)):
        return ";".join(_full(x) for x in v)
    return repr(float(v)) if isinstance(v, float) else str(v)


def _as_csv(content: dict[str, Any]) -> str:
    """Long form: ``section, key, value``; final errors as ``final_errors, <controller>.e<j>, ...``."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["section", "key", "value"])
    for r in content.get("final_errors", []):
        key = f"{r['controller']}.e{r['joint']}"
        w.writerow(["final_errors", key, _full(r["error"])])
        if r["paper"] is not None:
            w.writerow(["paper", key, _full(r["paper"])])
            w.writerow(["difference", key, _full(r["difference"])])
    for r in content.get("runs", []):
        w.writerow(["runs", f"{r['controller']}.outcome", r["outcome"]])
        w.writerow(["runs", f"{r['controller']}.diverged", r["diverged"]])
    for title, values in _sections(content):
        for k, v in values.items():
            w.writerow([title, k, _full(v)])
    for k, unit in content.get("units", {}).items():
        w.writerow(["units", k, unit])
    return buf.getvalue()


def emit(console: Console, out: str | Group) -> None:
    """Print a rendered report; plain text formats go out unstyled, for pipes and files."""
    if isinstance(out, str):
        console.file.write(out)
    else:
        console.print(out)


# -- sweeps ----------------------------------------------------------------------
def max_abs_error(final_error: Array) -> Array:
    """Per point, the largest |final error| over the joints (NaN where it did not run or diverged)."""
    with np.errstate(invalid="ignore"):
        return np.max(np.abs(final_error), axis=1)


def sweep_summary(data: SweepData) -> dict[str, Any]:
    """Success rate per controller, error quantiles and the failed points.

    Parameters
    ----------
    data : SweepData
        A sweep file, as read by :func:`underact_cli.storage.read_sweep`.

    Returns
    -------
    dict
        ``name``, ``file``, point counts, ``success_bound``, ``keys``,
        ``controllers`` (per controller: success rate, divergences, quantiles
        of max |e|, and an online controller's longest sample) and ``failures``.
    """
    ran = data.done & np.array([s == "ok" for s in data.status])
    out: dict[str, Any] = {"name": data.attrs.get("name"), "file": str(data.path), "points": len(data.done),
                           "done": int(data.done.sum()), "failed": int(sum(s == "failed" for s in data.status)),
                           "success_bound": data.success_bound, "keys": data.keys, "quantiles": QUANTILES_NOTE,
                           "controllers": {}}
    for c, d in data.controllers.items():
        e = max_abs_error(d["final_error"])[ran & ~d["diverged"]]
        q = (lambda p: float(np.percentile(e, p)) if e.size else None)  # noqa: E731
        out["controllers"][c] = {"success_rate": float(d["success"][ran].mean()) if ran.any() else 0.0,
                                 "diverged": int(d["diverged"][ran].sum()), "median": q(50), "p90": q(90),
                                 "max": q(100)}
        if CONTROLLERS[c].online and ran.any():
            out["controllers"][c]["compute_max_ms"] = float(np.nanmax(d["compute_max_ms"][ran]))
            out["controllers"][c]["points_missing_deadlines"] = int(np.sum(d["deadline_misses"][ran] > 0))
    out["failures"] = [{"index": i, "overrides": data.overrides[i], "error": data.error[i]}
                       for i, s in enumerate(data.status) if s == "failed"]
    return out


#: What the sweep summary's error quantiles are taken over.
QUANTILES_NOTE = ("max|e|: the largest |final error| of a point over the joints [deg; m for a cart]; its quantiles "
                  "leave out the points that diverged (counted under diverged)")


def render_points(rows: list[dict[str, Any]], fmt: str) -> str:
    """:meth:`~underact_cli.storage.SweepData.to_records` as CSV (a header row; numbers at full precision) or
    JSON (a list of objects)."""
    if fmt == "json":
        return json.dumps(rows, indent=1) + "\n"
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(rows[0]) if rows else [])
    for row in rows:
        w.writerow([_full(v) for v in row.values()])
    return buf.getvalue()


def _timing_line(controller: str, s: dict[str, Any]) -> str:
    misses = (f"; {s['points_missing_deadlines']} points with samples over T_S"
              if "points_missing_deadlines" in s else "")
    return f"{controller.upper()}: longest sample {s['compute_max_ms']:.2f} ms{misses}"


def render_sweep(content: dict[str, Any], fmt: str) -> str | Group:
    """The sweep summary in one of :data:`FORMATS`."""
    header = ["controller", "success rate", "diverged", "median max|e|", "90 % max|e|", "max max|e|"]
    rows = [[c, f"{s['success_rate']:.3f}", str(s["diverged"]), _fmt(s["median"]), _fmt(s["p90"]), _fmt(s["max"])]
            for c, s in content["controllers"].items()]
    info = {k: content[k] for k in ("name", "file", "points", "done", "failed", "success_bound", "keys")}
    if fmt == "json":
        return _as_json(content)
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["section", "key", "value"])
        for c, s in content["controllers"].items():
            for k, v in s.items():
                w.writerow(["controllers", f"{c}.{k}", _full(v)])
        for k, v in info.items():
            w.writerow(["sweep", k, _full(v) if not isinstance(v, list) else ";".join(v)])
        for fl in content["failures"]:
            w.writerow(["failures", fl["index"], fl["error"]])
        return buf.getvalue()
    failures = [[str(fl["index"]), fl["overrides"], fl["error"]] for fl in content["failures"]]
    timing = [_timing_line(c, s) for c, s in content["controllers"].items() if "compute_max_ms" in s]
    if fmt == "markdown":
        parts = [f"# sweep {content['name']}", md_table(header, rows), QUANTILES_NOTE, *timing,
                 md_table(["key", "value"], [[k, _fmt(v)] for k, v in info.items()])]
        if failures:
            parts.append("## failed points\n\n" + md_table(["point", "overrides", "error"], failures))
        return "\n\n".join(parts) + "\n"
    t = Table(title=f"sweep {content['name']}: {content['done']} of {content['points']} points done, "
                    f"success = every |e| < {content['success_bound']:g}", title_justify="left",
              caption=escape(QUANTILES_NOTE), caption_justify="left")
    for i, h in enumerate(header):
        t.add_column(escape(h), justify="left" if i == 0 else "right")
    for row in rows:
        t.add_row(*(escape(c) for c in row))
    parts_rich: list[Any] = [t, *(Text(line) for line in timing)]
    if failures:
        ft = Table(title=f"{len(failures)} failed points", title_justify="left")
        for h in ("point", "overrides", "error"):
            ft.add_column(h)
        for row in failures[:20]:
            ft.add_row(*(escape(c) for c in row))
        parts_rich.append(ft)
    return Group(*parts_rich)


# -- what the commands print ---------------------------------------------------------
#: Local solutions that ``underact plan`` lists.
SOLUTIONS_LISTED = 5


#: Points listed by ``underact sweep --dry-run``; the rest are counted.
DRY_RUN_ROWS = 20


def budget_note(cfg: ExperimentConfig) -> str:
    """What a plan that ``planning.time_budget`` cut short says of itself."""
    return (f"the search stopped at planning.time_budget ({cfg.planning.time_budget:g} s), not on its counts: "
            "another machine, or this one less loaded, may plan otherwise")


def plan_summary(cfg: ExperimentConfig, result: MotionPlan, out: Path) -> Group:
    """What ``underact plan`` prints of a plan written to ``out``: the motion, the feedforward and how it was
    found, the gains, the integration error; then the distinct local solutions."""

    t, ff = result.timing, result.feedforward
    cond = np.array([g.condition for g in result.gains])
    inputs = cfg.robot_kind.inputs
    u, torque = inputs[cfg.robot.input], inputs["torque"]
    unit = f"{u.unit} ({u.quantity})"
    table = Table(title=f"plan: {cfg.name}", show_header=False)
    table.add_column(style="bold")
    table.add_column()
    units = ", ".join(dict.fromkeys(joint_units(cfg)))
    positions = (", ".join(f"{v:g}" for v in values) for values in (cfg.motion.start, cfg.motion.goal))
    table.add_row("motion", escape(f"{next(positions)} -> {next(positions)} [{units}], rest to rest"))
    table.add_row("duration", f"m T = {t.m} x {t.T:g} s = {t.duration:g} s")
    table.add_row("sampling", f"a = {t.a}, m_S = {t.m_S}, T_S = {t.T_S:g} s, {t.n_sub_intervals} sub-intervals")
    table.add_row("terminal residual", f"{ff.residual:.3e}")
    table.add_row("found by", f"{ff.strategy} ({len(ff.attempts)} attempts, {ff.iterations} iterations)")
    if ff.budget_reached:
        table.add_row("time budget", budget_note(cfg))
    table.add_row("u_hat range", f"{_fmt_range(ff.u_hat)} {unit}")
    if np.isnan(ff.objective):
        table.add_row("|u_hat|", f"{np.linalg.norm(ff.u_hat):.4g} (min-norm stationarity {ff.stationarity:.1e})")
    else:
        table.add_row("objective", f"J = {ff.objective:.6g} (KKT stationarity {ff.stationarity:.1e})")
    if t.input_hold == "first":
        table.add_row("input hold", "first order: linear from value to value, the last to the goal's input")
    if cfg.robot.input == "acceleration":
        table.add_row(f"implied {torque.quantity}", f"{_fmt_range(result.torque_hat)} {torque.unit}")
    if ff.limits.input is not None:
        table.add_row("input limit", f"|u| <= {_fmt_limit(ff.limits.input)} {u.unit} (robot.input_limit)")
    if ff.limits.torque is not None:
        table.add_row("torque limit", f"|torque| <= {_fmt_limit(ff.limits.torque)} {torque.unit} at every sample "
                                      "(robot.torque_limit)")
    table.add_row("cond(S_j)", f"min {cond.min():.3g}, median {np.median(cond):.3g}, max {cond.max():.3g}")
    table.add_row("cond(S) one-shot", f"{result.initial_gain.condition:.3g}")
    table.add_row("mu_EL", f"{result.mu_EL:g}")
    n = cfg.robot.n
    error = cfg.from_si(np.abs(result.integration_error[:n]))
    table.add_row("RK4 error at m T", escape(f"{np.max(error):.2g} [{units}] against {FINER}x timing.substeps"))
    table.add_row("written", str(out))
    return Group(table, _solutions_table(ff, u, torque))


def _fmt_range(values: np.ndarray) -> str:
    return f"{np.min(values):.4g} .. {np.max(values):.4g}"


def _fmt_limit(values: np.ndarray) -> str:
    return f"{values[0]:g}" if np.all(values == values[0]) else ", ".join(f"{v:g}" for v in values)


def _solutions_table(ff: Any, u: InputQuantity, torque: InputQuantity) -> Table:
    """The best distinct local solutions that the attempts found."""
    limited = " without the limits" if ff.limits.any else ""
    t = Table(title=f"local solutions{limited}: {len(ff.solutions)} distinct among "
                    f"{sum(a.converged for a in ff.attempts)} converged attempts", title_justify="left")
    for column in ("", "|u|", f"peak |u| [{u.unit}]", f"peak |{torque.quantity}| [{torque.unit}]", "attempts"):
        t.add_column(escape(column), justify="right")
    for i, s in enumerate(ff.solutions[:SOLUTIONS_LISTED]):
        t.add_row("u_hat" if np.array_equal(s.u, ff.u_hat) else str(i + 1), f"{s.norm:.5g}", f"{s.peak_input:.4g}",
                  f"{s.peak_torque:.4g}", str(s.attempts))
    return t


def dry_run_points(sw: Sweep, out: Path) -> Group:
    """What ``--dry-run`` prints: the sweep in a line, its fixed overrides, and its first points."""
    lines = [f"sweep {sw.config.name}: {len(sw.points)} points, every one valid; controllers "
             f"{', '.join(sw.config.controllers)}; would write {out}"]
    lines += [f"every point: {assignment}" for assignment in sw.config.set]
    t = Table("point", "overrides")
    for i, point in enumerate(sw.points[:DRY_RUN_ROWS]):
        t.add_row(str(i), escape(" ".join(point_overrides(point))))
    if len(sw.points) > DRY_RUN_ROWS:
        t.add_row("...", f"and {len(sw.points) - DRY_RUN_ROWS} more")
    return Group(*(Text(line) for line in lines), t)
