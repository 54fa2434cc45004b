"""The figures of a sweep file (:func:`sweep_figure_specs`)."""

from __future__ import annotations

import numpy as np

from ...config.controllers import CONTROLLERS
from ...storage import SweepData
from ..report import joint_units, max_abs_error
from .spec import AxesSpec, FigureSpec, Series, legend_label


def sweep_figure_specs(data: SweepData) -> list[FigureSpec]:
    """Region-of-convergence maps for a 2-axis grid, error against the value for one axis,
    box plots of the errors for Monte Carlo."""
    axes = data.sweep.get("axes") or []
    specs = []
    if data.sweep.get("combine") == "each":
        specs.append(_robustness(data))
    elif len(axes) == 2 and not data.sweep.get("random"):
        specs.append(_roc_maps(data))
    elif len(axes) == 1 and not data.sweep.get("random"):
        specs.append(_error_over_value(data))
        specs += [_solver_timing_over_value(data, c) for c, d in data.controllers.items()
                  if CONTROLLERS[c].online]
    specs.append(_error_boxes(data))
    return specs


#: Sweep keys by the paper's symbol (and unit, where fixed).
SYMBOLS = {"controllers.el.mu": "mu_EL", "controllers.no.mu": "mu_NO", "controllers.el.G": "G",
           "controllers.no.iterations": "p (LM steps per sample)", "controllers.no.time_budget": "NO time budget [s]",
           "timing.T": "T [s]", "timing.m": "m", "timing.a": "a", "timing.m_S": "m_S",
           "timing.substeps": "RK4 substeps",
           "perturbations.seed": "noise seed", "perturbations.input_limit": "input limit",
           "perturbations.encoder.counts_per_rev": "encoder counts per revolution",
           "perturbations.velocity.cutoff": "velocity filter cutoff [Hz]",
           "perturbations.delay.measurement": "measurement delay [s]", "perturbations.delay.input": "input delay [s]",
           "perturbations.motor.time_constant": "motor time constant [s]", "perturbations.motor.gain": "motor gain",
           "perturbations.motor.responsiveness": "motor responsiveness",
           "perturbations.torque_noise": "torque noise (sigma, input units)",
           "perturbations.pushes.amplitude": "push magnitude [N m; N]"}


def axis_label(key: str, data: SweepData) -> str:
    """A swept key as an axis is named: ``e1(0) [deg]`` for ``perturbations.initial_error.0``, ``mu_EL`` for
    ``controllers.el.mu``, a plant parameter's scale by joint; the key itself where it has no symbol."""
    if key in SYMBOLS:
        return SYMBOLS[key]
    parts = key.split(".")
    units = joint_units(data.base)
    joint = int(parts[-1]) if parts[-1].isdigit() else None
    if joint is not None and joint < len(units):
        if key.startswith("perturbations.initial_error."):
            return f"e{joint + 1}(0) [{units[joint]}]"
        if key.startswith("perturbations.initial_velocity_error."):
            return f"e{joint + 1}'(0) [{units[joint]}/s]"
        if key.startswith(("perturbations.plant.scale.", "perturbations.plant.offset.")) and len(parts) == 5:
            kind = "factor" if parts[2] == "scale" else "offset"
            return f"plant {parts[3]} {kind}, joint {joint + 1}"
    return key


def _roc_maps(data: SweepData) -> FigureSpec:
    kx, ky = data.keys[:2]
    xs, ys = np.unique(data.values[:, 0]), np.unique(data.values[:, 1])
    ix, iy = np.searchsorted(xs, data.values[:, 0]), np.searchsorted(ys, data.values[:, 1])
    ran = data.done
    errors = {c: max_abs_error(d["final_error"]) for c, d in data.controllers.items()}
    shown = np.concatenate([e[ran & np.isfinite(e) & (e > 0)] for e in errors.values()])
    clim = (float(shown.min()), float(shown.max())) if shown.size else None  # one scale for every error map
    axes = []
    for c, d in data.controllers.items():
        outcome = np.full((len(ys), len(xs)), np.nan)
        error = np.full((len(ys), len(xs)), np.nan)
        outcome[iy[ran], ix[ran]] = np.where(d["diverged"][ran], 0.0, np.where(d["success"][ran], 2.0, 1.0))
        error[iy[ran], ix[ran]] = errors[c][ran]
        axes.append(AxesSpec(f"{legend_label(c)}: outcome (reached: every |e| < {data.success_bound:g})",
                             axis_label(kx, data), axis_label(ky, data), image=outcome, image_x=xs, image_y=ys,
                             clabel="outcome", categories=OUTCOMES))
        axes.append(AxesSpec(f"{legend_label(c)}: max |final error| (blank: diverged; white: {data.success_bound:g})",
                             axis_label(kx, data), axis_label(ky, data), image=error, image_x=xs, image_y=ys,
                             clabel="max |e| [deg]", log_color=True, clim=clim, contour=data.success_bound))
    return FigureSpec("roc_map", f"{_title(data)}: region of convergence", axes, ncols=2)


#: The classes of an outcome map, by their values 0, 1, 2.
OUTCOMES = ("diverged", "missed", "reached")


def _title(data: SweepData) -> str:
    """A sweep figure's title: the sweep's opening comment's first sentence is not stored; its name and base."""
    return f"{data.attrs.get('name')} (on {data.base.name})"


def _log_x(data: SweepData, column: int = 0) -> bool:
    """A logarithmic value axis for a ``logspace`` axis or positive values spanning two decades or more (the
    values of the sweep's key ``column``)."""
    x = data.values[:, column]
    x = x[np.isfinite(x)]
    spans_decades = bool(x.size and np.all(x > 0) and x.max() >= 100 * x.min())
    axis = next((a for a in data.sweep.get("axes") or [] if a.get("key") == data.keys[column]), {})
    return axis.get("logspace") is not None or spans_decades


def _error_over_value(data: SweepData) -> FigureSpec:
    x = data.values[:, 0]
    order = np.argsort(x)
    ax = AxesSpec("max |final error| against the swept value (diverged runs not drawn)", axis_label(data.keys[0], data),
                  "max |e| [deg]", log_y=True, log_x=_log_x(data))
    for c, d in data.controllers.items():
        ax.series.append(Series(x[order], max_abs_error(d["final_error"])[order], c, c))
    ax.hlines.append((data.success_bound, "success bound"))
    return FigureSpec("error_over_value", f"{_title(data)}: final error over {axis_label(data.keys[0], data)}", [ax])


def _robustness(data: SweepData) -> FigureSpec:
    """Robustness curves (``combine: each``): per axis, each controller's share of runs that succeed at each of
    the axis's values (its repeats pooled; the leaderboard's robustness plots) and its max |final error| per run
    against the value (the other keys at the base's); a repeat's seed key is no axis of its own."""
    axes = []
    swept = {a.get("key") for a in data.sweep.get("axes") or []}
    for j, key in enumerate(data.keys):
        if key not in swept:
            continue
        rows = np.flatnonzero(np.isfinite(data.values[:, j]) & data.done)
        rows = rows[np.argsort(data.values[rows, j], kind="stable")]
        x, label, log_x = data.values[rows, j], axis_label(key, data), _log_x(data, j)
        levels, level = np.unique(x, return_inverse=True)
        success = AxesSpec("share of runs that succeed", label, "success", log_x=log_x, ylim=(-0.1, 1.1))
        error = AxesSpec("max |final error| (diverged runs not drawn)", label, "max |e| [deg]", log_y=True,
                         log_x=log_x, hlines=[(data.success_bound, "success bound")])
        for c, d in data.controllers.items():
            share = np.bincount(level, d["success"][rows].astype(float)) / np.bincount(level)
            success.series.append(Series(levels, share, c, c, markevery=1))
            error.series.append(Series(x, max_abs_error(d["final_error"])[rows], c, c, markevery=1))
        axes += [success, error]
    return FigureSpec("robustness", f"{_title(data)}: success and final error, one perturbation at a "
                      f"time", axes, ncols=2)


def _solver_timing_over_value(data: SweepData, c: str) -> FigureSpec:
    """An online controller's compute time per sample (median, longest) and deadline misses against the
    swept value."""
    x = data.values[:, 0]
    order = np.argsort(x)
    d = {k: v[order] for k, v in data.controllers[c].items()}
    log_x = _log_x(data)
    time_ax = AxesSpec(f"{c.upper()} compute time per sample (the deadline is T_S)", axis_label(data.keys[0], data),
                       "time [ms]", [Series(x[order], d["compute_median_ms"], "median", "desired"),
                                     Series(x[order], d["compute_max_ms"], "longest", c),
                                     Series(x[order], d["T_S_ms"], "T_S", "ff", dashed=True)],
                       log_y=True, log_x=log_x)
    miss_ax = AxesSpec("samples whose optimisation took longer than T_S", axis_label(data.keys[0], data), "samples",
                       [Series(x[order], d["deadline_misses"], "deadline misses", c)], log_x=log_x)
    missed = d["deadline_misses"][np.isfinite(d["deadline_misses"])]
    axes = [time_ax, miss_ax] if missed.size and missed.max() > 0 else [time_ax]  # no panel of zeros only
    return FigureSpec(f"{c}_timing_over_value", f"{_title(data)}: {legend_label(c)} timing over "
                      f"{axis_label(data.keys[0], data)}",
                      axes)


def _error_boxes(data: SweepData) -> FigureSpec:
    ax = AxesSpec("max |final error| per point (diverged points left out)", "controller", "max |e| [deg]",
                  log_y=True)
    for c, d in data.controllers.items():
        e = max_abs_error(d["final_error"])
        ax.box[c] = e[data.done & np.isfinite(e)]
    ax.hlines.append((data.success_bound, "success bound"))
    return FigureSpec("error_distribution", f"{_title(data)}: final errors", [ax])
