"""Figures of a simulation file (headless matplotlib, PNG).

:func:`figure_specs` turns a :class:`~underact_cli.storage.ResultData` into
:class:`FigureSpec` objects that hold exactly the data to be drawn;
:func:`draw` renders one with matplotlib. Tests check the specs against the
stored data, so what is plotted is what is stored.

Figures (file stems are stable):

``passive_over_active``  the paper's Fig. 5 / 6 view, passive joints over the
                         active one, desired and every controller, markers at
                         every second sub-interval start as in the paper
``joints_over_time``     every joint's angle and error over time (lines, no markers)
``inputs``               the applied input per controller with the feedforward drawn
                         over it, every other sub-interval shaded (Fig. 2-4 from data)
``<c>_statistics``       every online controller's statistics per sample, the panels its registry
                         entry declares (NO: LM steps, residuals, compute time on a log axis against ``T_S``)
``arm_snapshots``        the arm (or cart-pole) in the plane at every ``T``, fading from the
                         start to the end, desired behind each controller, a tight workspace
``arm_motion.gif``       (:func:`write_animation`, optional) the arm moving

Figures of a sweep file (:func:`sweep_figure_specs`):

``roc_map``               2-axis grid: success (two colours) and final-error maps per controller
``error_over_value``      1 axis: max |final error| per controller against the value
``no_timing_over_value``  1 axis, with NO: compute time (median, longest) against
                          ``T_S`` and deadline misses against the value
``error_distribution``    every sweep: box plots of the final errors per controller, with their counts

Sweep axes are named by the paper's symbol and unit (``e1(0) [deg]``, ``mu_EL``), see :func:`axis_label`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .core.simulation import RunResult
from .errors import OutputError
from .registry import CONTROLLERS, DESIRED_STYLE, Style
from .report import joint_units, max_abs_error
from .storage import ResultData, SweepData, atomic_path

Array = NDArray[np.float64]


def style(key: str) -> Style:
    """The line of a trajectory: the desired one, or a controller's from the registry."""
    return DESIRED_STYLE if key == "desired" else CONTROLLERS[key].style


@dataclass
class Series:
    """One line: ``y`` over ``x``, drawn as a step function if ``step``."""

    x: Array
    y: Array
    label: str
    key: str = "desired"  # selects the style: "desired" or a controller's name
    markevery: int | None = None  # markers every so many points; None: a plain line
    step: bool = False
    dashed: bool = False
    alpha: float = 1.0
    width: float = 1.5
    zorder: float = 2.0


@dataclass
class AxesSpec:
    title: str
    xlabel: str
    ylabel: str
    series: list[Series] = field(default_factory=list)
    vlines: list[float] = field(default_factory=list)
    hlines: list[tuple[float, str]] = field(default_factory=list)
    log_y: bool = False
    log_x: bool = False
    equal: bool = False
    image: Array | None = None  # heat map, (len(image_y), len(image_x)), drawn over the grid values
    image_x: Array | None = None
    image_y: Array | None = None
    clabel: str = ""
    log_color: bool = False
    box: dict[str, Array] = field(default_factory=dict)  # box plot, one box per label
    bands: list[tuple[float, float]] = field(default_factory=list)  # shaded x spans
    xlim: tuple[float, float] | None = None
    ylim: tuple[float, float] | None = None
    rectangles: list[tuple[float, float, float, float, float]] = field(default_factory=list)  # x, y, w, h, alpha
    categories: tuple[str, str] | None = None  # a two-colour map of 0 / 1: the names of its two values


@dataclass
class FigureSpec:
    name: str
    title: str
    axes: list[AxesSpec]
    ncols: int = 1


def figure_specs(data: ResultData) -> list[FigureSpec]:
    """The figures of a simulation file, as data."""
    specs = [_passive_over_active(data), _joints_over_time(data), _inputs(data)]
    specs += [_solver_statistics(data, c) for c in data.runs if CONTROLLERS[c].online]
    specs += [_measured(data, c) for c, run in data.runs.items() if _measured_differs(run)]
    specs.append(_arm_snapshots(data))
    return [spec for spec in specs if spec.axes]


def _to_units(data: ResultData, q: Array) -> Array:
    """Positions (..., n) from rad to the config's units (deg, m)."""
    return data.config.from_si(q)


def _passive_over_active(data: ResultData) -> FigureSpec:
    robot = data.config.build_robot()
    n, a = robot.n, int(robot.active[0])
    units = joint_units(data.config)
    every = 2 * data.plan_attrs["m_S"]
    axes = []
    for p in (i for i in range(n) if i not in robot.active):
        ax = AxesSpec(f"q{p + 1}(q{a + 1})", f"q{a + 1} [{units[a]}]", f"q{p + 1} [{units[p]}]")
        for key, x in [("desired", data.x_hat), *((c, r.x) for c, r in data.runs.items())]:
            q = _to_units(data, x[:, :n])
            ax.series.append(Series(q[:, a], q[:, p], key if key != "desired" else "desired", key, every))
        axes.append(ax)
    return FigureSpec("passive_over_active", f"{data.config.name}: passive joints over the active joint "
                      f"(markers every {every} samples)", axes, ncols=len(axes))


def coordinate_names(data: ResultData) -> list[tuple[str, str]]:
    """Per coordinate, its name and symbol: ``("joint 1 (active)", "q1")``, or the cart-pole's
    ``("cart position", "s")`` and ``("pole angle from upright", "phi")``."""
    return [(c.name, c.symbol) for c in data.config.robot_kind.coordinates(data.config.build_robot())]


def _joints_over_time(data: ResultData) -> FigureSpec:
    robot = data.config.build_robot()
    n, units = robot.n, joint_units(data.config)
    q_hat = _to_units(data, data.x_hat[:, :n])
    axes = []
    for i, (name, symbol) in enumerate(coordinate_names(data)):
        unit = units[i]
        ax = AxesSpec(name, "t [s]", f"{symbol} [{unit}]", [Series(data.t, q_hat[:, i], "desired", zorder=3)])
        err = AxesSpec(f"{name}: error", "t [s]", f"{symbol} - {symbol}_hat [{unit}]")
        for c, run in data.runs.items():
            q = _to_units(data, run.x[:, :n])
            ax.series.append(Series(data.t, q[:, i], c, c))
            err.series.append(Series(data.t, q[:, i] - q_hat[:, i], c, c))
        axes += [ax, err] if data.runs else [ax]  # a plan file: the plan only
    kind = data.config.robot_kind.coordinates_title
    if not data.runs:
        return FigureSpec("joints_over_time", f"{data.config.name}: {kind}, as planned", axes, ncols=2)
    return FigureSpec("joints_over_time", f"{data.config.name}: {kind} and errors (desired in black)", axes,
                      ncols=2)


def _measured_differs(run: RunResult) -> bool:
    """Whether what the controller measured (noise, encoders, velocity estimate, delay) is not the state."""
    ran = np.all(np.isfinite(run.y), axis=1) & np.all(np.isfinite(run.x), axis=1)
    return bool(np.any(run.y[ran] != run.x[ran]))


def _measured(data: ResultData, c: str) -> FigureSpec:
    """The controller ``c``'s view beside the truth: each position and velocity as the plant had it and as
    measured (or estimated)."""
    run, n = data.runs[c], data.config.robot.n
    units = joint_units(data.config)
    true, seen = _to_units(data, run.x[:, :n]), _to_units(data, run.y[:, :n])
    true_v, seen_v = _to_units(data, run.x[:, n:]), _to_units(data, run.y[:, n:])
    axes = []
    for i, (name, symbol) in enumerate(coordinate_names(data)):
        for label, a, b, unit in ((symbol, true, seen, units[i]), (f"{symbol}'", true_v, seen_v, f"{units[i]}/s")):
            axes.append(AxesSpec(f"{name}: {label}", "t [s]", f"{label} [{unit}]",
                                 [Series(data.t, a[:, i], "plant", c),
                                  Series(data.t, b[:, i], "measured", "desired", dashed=True, width=1.0)]))
    return FigureSpec(f"measured_{c}", f"{data.config.name}: what {c.upper()} measured (black) and the plant's "
                      f"state", axes, ncols=2)


def _input_label(data: ResultData) -> str:
    cfg = data.config
    return f"u [{cfg.robot_kind.inputs[cfg.robot.input].unit}]"


def _inputs(data: ResultData) -> FigureSpec:
    T_S, m_S = data.plan_attrs["T_S"], data.plan_attrs["m_S"]
    t_in = data.t[:-1]
    length = m_S * T_S
    bands = [(float(start), float(start) + length) for start in data.t[m_S:-1:2 * m_S]]  # every other one
    axes = []
    for c, run in data.runs.items():
        ax = AxesSpec(f"{c}: applied input (wide), u_hat over it (thin black)", "t [s]", _input_label(data),
                      [Series(t_in, run.u[:, 0], c, c, step=True, width=2.6, alpha=0.75),
                       Series(t_in, data.u_samples[:, 0], "u_hat", "desired", step=True, width=1.0, zorder=3)],
                      bands=bands)
        axes.append(ax)
    return FigureSpec("inputs", f"{data.config.name}: inputs (shaded: every other sub-interval of {m_S} T_S = "
                      f"{length:g} s)", axes)


def _solver_statistics(data: ResultData, c: str) -> FigureSpec:
    """The panels the registry declares for the online controller ``c`` (:attr:`ControllerEntry.panels`), of the
    statistics its run recorded."""
    s, T_S = data.runs[c].statistics, data.plan_attrs["T_S"]
    t_in = data.t[:-1]
    axes = [AxesSpec(panel.title, "t [s]", panel.ylabel,
                     [Series(t_in, s[key].astype(float) * panel.scale, label, "desired" if desired else c,
                             step=panel.step) for key, label, desired in panel.series],
                     hlines=[(T_S * 1e3, "T_S")] if panel.deadline else [], log_y=panel.log_y)
            for panel in CONTROLLERS[c].panels]
    axes = [ax for ax in axes if not all(_constant(series.y) for series in ax.series)]  # a count zero throughout
    return FigureSpec(f"{c}_statistics", f"{data.config.name}: {c.upper()} per sample", axes)


def _constant(y: Array) -> bool:
    """Whether a series holds one value throughout (where it has values)."""
    finite = y[np.isfinite(y)]
    return finite.size == 0 or bool(np.all(finite == finite[0]))


def arm_frames(data: ResultData, x: Array) -> list[Array]:
    """Joint positions (n + 1, 2) [m] at every ``T`` along the states ``x``."""
    robot = data.config.build_robot()
    every = int(round(data.plan_attrs["T"] / data.plan_attrs["T_S"]))
    return [robot.joint_positions(x[k, :robot.n]) for k in range(0, len(x), every) if np.all(np.isfinite(x[k]))]


#: The least margin around the snapshots [m].
MIN_MARGIN = 0.05


def _fading(i: int, count: int) -> float:
    """Opacity of snapshot ``i`` of ``count``: faint at the start, full at the end."""
    return min(0.2 + 0.8 * i / max(count - 1, 1), 1.0)


def _arm_snapshots(data: ResultData) -> FigureSpec:
    kind, robot = data.config.robot_kind, data.config.build_robot()
    desired = arm_frames(data, data.x_hat)
    axes = []
    for c, run in data.runs.items():
        frames = arm_frames(data, run.x)
        ax = AxesSpec(c, "x [m]", "y [m]", equal=True, xlim=_span([*desired, *frames], 0),
                      ylim=_span([*desired, *frames], 1))
        for i, frame in enumerate(desired):
            ax.series.append(Series(frame[:, 0], frame[:, 1], "desired" if i == 0 else "", "desired", 1, alpha=0.15,
                                    width=1.0))
        for i, frame in enumerate(frames):
            alpha = _fading(i, len(frames))
            ax.series.append(Series(frame[:, 0], frame[:, 1], c if i == len(frames) - 1 else "", c, 1, alpha=alpha))
            ax.rectangles += [(*body, alpha) for body in kind.bodies(robot, frame)]
        axes.append(ax)
    return FigureSpec("arm_snapshots", f"{data.config.name}: {kind.title} at every T, faint at t = 0 to solid at m T "
                      f"(desired grey)", axes, ncols=len(axes))


def _span(frames: list[Array], axis: int, margin: float = 0.08) -> tuple[float, float]:
    """The range of the points of ``frames`` along ``axis`` with a margin (:data:`MIN_MARGIN` at least)."""
    values = np.concatenate([f[:, axis] for f in frames]) if frames else np.zeros(1)
    lo, hi = float(values.min()), float(values.max())
    pad = max(margin * (hi - lo), MIN_MARGIN)
    return lo - pad, hi + pad


# -- drawing -------------------------------------------------------------------
#: Resolution of the PNG files [dots per inch].
DPI = 110


def draw(spec: FigureSpec, path: Path) -> Path:
    """Render one figure to ``path`` (PNG), atomically.

    Parameters
    ----------
    spec : FigureSpec
        What to draw.
    path : Path
        The PNG file.

    Returns
    -------
    Path
    """
    import matplotlib.pyplot as plt

    fig = build_figure(spec)
    try:
        return _write_atomically(path, lambda tmp: fig.savefig(tmp, dpi=DPI, format="png"))
    finally:
        plt.close(fig)


def _write_atomically(path: Path, write: Callable[[Path], Any]) -> Path:
    """``write`` into a temporary file beside ``path``, then rename it (:func:`~underact_cli.storage.atomic_path`)."""
    with atomic_path(path) as tmp:
        write(tmp)
    return path


def build_figure(spec: FigureSpec):  # -> matplotlib.figure.Figure
    """The matplotlib figure of one spec (headless); :func:`draw` saves it.

    Parameters
    ----------
    spec : FigureSpec
        What to draw.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    nrows = -(-len(spec.axes) // spec.ncols)
    fig, axs = plt.subplots(nrows, spec.ncols, figsize=(max(7.0, 5.0 * spec.ncols), 3.2 * nrows), squeeze=False)
    for ax, a in zip(axs.flat, spec.axes):
        if a.image is not None:
            _draw_image(fig, ax, a)
        if a.box:
            ax.boxplot(list(a.box.values()), tick_labels=[f"{k}\nn = {len(v)}" for k, v in a.box.items()])
        for s in a.series:
            line = style(s.key)
            kw = dict(label=s.label or None, color=line.color, alpha=s.alpha, linewidth=s.width, zorder=s.zorder)
            if s.step:
                ax.step(s.x, s.y, where="post", linestyle="--" if s.dashed else "-", **kw)
            else:
                ax.plot(s.x, s.y, linestyle=line.linestyle, marker=line.marker if s.markevery else None,
                        markevery=s.markevery, markersize=4, **kw)
        for v in a.vlines:
            ax.axvline(v, color="0.8", linewidth=0.6, zorder=0)
        for lo, hi in a.bands:
            ax.axvspan(lo, hi, color="0.93", zorder=0, linewidth=0)
        for x0, y0, w, h, alpha in a.rectangles:
            ax.add_patch(Rectangle((x0, y0), w, h, facecolor="0.5", edgecolor="0.2", alpha=alpha, zorder=1))
        for value, label in a.hlines:
            ax.axhline(value, color="tab:red", linewidth=1.0, label=label)
        if a.log_y:
            ax.set_yscale("log")
        if a.log_x:
            ax.set_xscale("log")
        if a.xlim is not None:
            ax.set_xlim(*a.xlim)
        if a.ylim is not None:
            ax.set_ylim(*a.ylim)
        if a.equal:
            ax.set_aspect("equal", adjustable="box" if a.xlim is not None else "datalim")
        ax.set(title=a.title, xlabel=a.xlabel, ylabel=a.ylabel)
        ax.grid(True, linewidth=0.3)
        if any(s.label for s in a.series) or a.hlines:
            ax.legend(fontsize=7)
    for ax in list(axs.flat)[len(spec.axes):]:
        ax.set_visible(False)
    fig.suptitle(spec.title, fontsize=10)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.35 / fig.get_figheight()))  # 0.35 in for the title
    return fig


def _draw_image(fig, ax, a: AxesSpec) -> None:
    from matplotlib.colors import BoundaryNorm, ListedColormap, LogNorm, Normalize

    image = np.ma.masked_invalid(a.image)
    if a.categories is not None:  # two colours: 0 and 1
        mesh = ax.pcolormesh(_edges(a.image_x), _edges(a.image_y), image, shading="flat",
                             cmap=ListedColormap(["tab:red", "tab:green"]), norm=BoundaryNorm([-0.5, 0.5, 1.5], 2))
        bar = fig.colorbar(mesh, ax=ax, ticks=[0, 1])
        bar.ax.set_yticklabels(list(a.categories))
        return
    norm = Normalize(0.0, 1.0)  # a linear map is a fraction: on [0, 1] even where all cells agree
    if a.log_color:
        norm = LogNorm(vmin=float(np.ma.min(image)), vmax=float(np.ma.max(image))) \
            if image.count() and np.ma.min(image) > 0 else None
    mesh = ax.pcolormesh(_edges(a.image_x), _edges(a.image_y), image, norm=norm, shading="flat",
                         cmap="viridis" if a.log_color else "RdYlGn")
    fig.colorbar(mesh, ax=ax, label=a.clabel)


def _edges(centres: Array) -> Array:
    """Cell edges around grid values (for pcolormesh)."""
    c = np.asarray(centres, dtype=float)
    if len(c) == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = (c[1:] + c[:-1]) / 2
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def write_figures(data: ResultData | SweepData, directory: str | Path) -> list[Path]:
    """Every figure of :func:`figure_specs` (or :func:`sweep_figure_specs`) as ``DIRECTORY/<name>.png``.

    Raises
    ------
    OutputError
        Where a figure cannot be written (a full disk), naming the figures written before it.
    """
    directory = Path(directory)
    specs = sweep_figure_specs(data) if isinstance(data, SweepData) else figure_specs(data)
    written: list[Path] = []
    for spec in specs:
        try:
            written.append(draw(spec, directory / f"{spec.name}.png"))
        except OutputError as exc:
            before = (f"{len(written)} of {len(specs)} figures were written before it: "
                      f"{', '.join(p.name for p in written)}" if written else "no figure was written")
            raise OutputError(f"{exc}; {before}") from None
    return written


# -- sweeps ----------------------------------------------------------------------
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
    axes = []
    for c, d in data.controllers.items():
        success = np.full((len(ys), len(xs)), np.nan)
        error = np.full((len(ys), len(xs)), np.nan)
        ran = data.done
        success[iy[ran], ix[ran]] = d["success"][ran].astype(float)
        error[iy[ran], ix[ran]] = max_abs_error(d["final_error"])[ran]
        axes.append(AxesSpec(f"{c}: reached (every |e| < {data.success_bound:g})", axis_label(kx, data),
                             axis_label(ky, data), image=success, image_x=xs, image_y=ys, clabel="reached",
                             categories=("missed or diverged", "reached")))
        axes.append(AxesSpec(f"{c}: max |final error| (blank: diverged)", axis_label(kx, data), axis_label(ky, data),
                             image=error,
                             image_x=xs, image_y=ys, clabel="max |e| [deg]", log_color=True))
    return FigureSpec("roc_map", f"{data.attrs.get('name')}: region of convergence", axes, ncols=2)


def _log_x(data: SweepData, axis: int = 0) -> bool:
    """A logarithmic value axis for a ``logspace`` axis or positive values spanning two decades or more."""
    x = data.values[:, axis]
    x = x[np.isfinite(x)]
    spans_decades = bool(x.size and np.all(x > 0) and x.max() >= 100 * x.min())
    return data.sweep["axes"][axis].get("logspace") is not None or spans_decades


def _error_over_value(data: SweepData) -> FigureSpec:
    x = data.values[:, 0]
    order = np.argsort(x)
    ax = AxesSpec("max |final error| against the swept value (diverged runs not drawn)", axis_label(data.keys[0], data),
                  "max |e| [deg]", log_y=True, log_x=_log_x(data))
    for c, d in data.controllers.items():
        ax.series.append(Series(x[order], max_abs_error(d["final_error"])[order], c, c))
    ax.hlines.append((data.success_bound, "success bound"))
    return FigureSpec("error_over_value", f"{data.attrs.get('name')}: final error over {data.keys[0]}", [ax])


def _robustness(data: SweepData) -> FigureSpec:
    """Robustness curves (``combine: each``): per axis, each controller's success and its max |final error|
    against the axis's value (the other keys at the base's)."""
    axes = []
    for j, key in enumerate(data.keys):
        rows = np.flatnonzero(np.isfinite(data.values[:, j]) & data.done)
        rows = rows[np.argsort(data.values[rows, j])]
        x, label, log_x = data.values[rows, j], axis_label(key, data), _log_x(data, j)
        success = AxesSpec("success", label, "reached (1) or not (0)", log_x=log_x, ylim=(-0.1, 1.1))
        error = AxesSpec("max |final error| (diverged runs not drawn)", label, "max |e| [deg]", log_y=True,
                         log_x=log_x, hlines=[(data.success_bound, "success bound")])
        for c, d in data.controllers.items():
            success.series.append(Series(x, d["success"][rows].astype(float), c, c, markevery=1))
            error.series.append(Series(x, max_abs_error(d["final_error"])[rows], c, c, markevery=1))
        axes += [success, error]
    return FigureSpec("robustness", f"{data.attrs.get('name')}: success and final error, one perturbation at a "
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
    return FigureSpec(f"{c}_timing_over_value", f"{data.attrs.get('name')}: {c.upper()} timing over {data.keys[0]}",
                      [time_ax, miss_ax])


def _error_boxes(data: SweepData) -> FigureSpec:
    ax = AxesSpec("max |final error| per point (diverged points left out)", "controller", "max |e| [deg]",
                  log_y=True)
    for c, d in data.controllers.items():
        e = max_abs_error(d["final_error"])
        ax.box[c] = e[data.done & np.isfinite(e)]
    ax.hlines.append((data.success_bound, "success bound"))
    return FigureSpec("error_distribution", f"{data.attrs.get('name')}: final errors", [ax])


def animation_frames(data: ResultData, every: int = 2) -> list[dict[str, Array]]:
    """Per frame (every ``every`` samples), the joint positions (n + 1, 2) of the desired arm and of
    each controller's run that is still finite."""
    robot = data.config.build_robot()
    n = robot.n
    trajectories = {"desired": data.x_hat, **{c: r.x for c, r in data.runs.items()}}
    return [{k: robot.joint_positions(x[i, :n]) for k, x in trajectories.items() if np.all(np.isfinite(x[i]))}
            for i in range(0, len(data.t), every)]


def write_animation(data: ResultData, path: str | Path, every: int = 2, fps: int = 15) -> Path:
    """An animated GIF of the arm: desired (faint) and every controller, one frame every ``every`` samples."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    frames = animation_frames(data, every)
    reach = max(np.max(np.abs(p)) for f in frames for p in f.values()) * 1.1
    fig, ax = plt.subplots(figsize=(5, 5))
    ax.set(xlim=(-reach, reach), ylim=(-reach, reach), xlabel="x [m]", ylabel="y [m]", aspect="equal")
    ax.grid(True, linewidth=0.3)
    lines = {}
    for key in frames[0]:
        line = style(key)
        (lines[key],) = ax.plot([], [], linestyle=line.linestyle, marker=line.marker, color=line.color, label=key,
                                alpha=0.4 if key == "desired" else 1.0)
    ax.legend(fontsize=7, loc="upper left")
    title = ax.set_title("")

    def update(i: int) -> list:
        for key, line in lines.items():
            p = frames[i].get(key)
            line.set_data(([], []) if p is None else (p[:, 0], p[:, 1]))
        title.set_text(f"{data.config.name}: t = {data.t[i * every]:.2f} s")
        return [*lines.values(), title]

    anim = FuncAnimation(fig, update, frames=len(frames), blit=False)
    try:
        return _write_atomically(Path(path), lambda tmp: anim.save(tmp, writer=PillowWriter(fps=fps)))
    finally:
        plt.close(fig)
