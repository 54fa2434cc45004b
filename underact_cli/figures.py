"""Figures of a simulation file (headless matplotlib, PNG).

:func:`figure_specs` turns a :class:`~underact_cli.storage.ResultData` into
:class:`FigureSpec` objects that hold exactly the data to be drawn;
:func:`draw` renders one with matplotlib. Tests check the specs against the
stored data, so what is plotted is what is stored.

Figures (file stems are stable):

``passive_over_active``  the paper's Fig. 5 / 6 view, passive joints over the
                         active one, desired and every controller, markers at
                         every second sub-interval start as in the paper
``joints_over_time``     every joint's angle and error over time
``inputs``               feedforward (solid) and applied input (dashed) per
                         controller, sub-interval starts marked (Fig. 2-4 from data)
``no_statistics``        NO's iterations, residuals and compute time against ``T_S``
                         (``<c>_statistics`` for every online controller)
``arm_snapshots``        the arm in the plane at every ``T``, desired behind each controller
``arm_motion.gif``       (:func:`write_animation`, optional) the arm moving

Figures of a sweep file (:func:`sweep_figure_specs`):

``roc_map``               2-axis grid: success and final-error maps per controller
``error_over_value``      1 axis: max |final error| per controller against the value
``no_timing_over_value``  1 axis, with NO: compute time (median, longest) against
                          ``T_S`` and deadline misses against the value
``error_distribution``    every sweep: box plots of the final errors per controller
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .registry import CONTROLLERS, DESIRED_STYLE, Style
from .report import max_abs_error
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
    markevery: int | None = None
    step: bool = False
    dashed: bool = False
    alpha: float = 1.0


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


@dataclass
class FigureSpec:
    name: str
    title: str
    axes: list[AxesSpec]
    ncols: int = 1


def _unit(is_angle: bool) -> str:
    return "deg" if is_angle else "m"


def figure_specs(data: ResultData) -> list[FigureSpec]:
    """The figures of a simulation file, as data."""
    specs = [_passive_over_active(data), _joints_over_time(data), _inputs(data)]
    specs += [_solver_statistics(data, c) for c in data.runs if CONTROLLERS[c].online]
    specs.append(_arm_snapshots(data))
    return [spec for spec in specs if spec.axes]


def _to_units(data: ResultData, q: Array) -> Array:
    """Positions (..., n) from rad to the config's units (deg, m)."""
    return data.config.from_si(q)


def _passive_over_active(data: ResultData) -> FigureSpec:
    robot = data.config.build_robot()
    n, a = robot.n, int(robot.active[0])
    angle = robot.coordinate_is_angle
    every = 2 * data.plan_attrs["m_S"]
    axes = []
    for p in (i for i in range(n) if i not in robot.active):
        ax = AxesSpec(f"q{p + 1}(q{a + 1})", f"q{a + 1} [{_unit(angle[a])}]", f"q{p + 1} [{_unit(angle[p])}]")
        for key, x in [("desired", data.x_hat), *((c, r.x) for c, r in data.runs.items())]:
            q = _to_units(data, x[:, :n])
            ax.series.append(Series(q[:, a], q[:, p], key if key != "desired" else "desired", key, every))
        axes.append(ax)
    return FigureSpec("passive_over_active", f"{data.config.name}: passive joints over the active joint "
                      f"(markers every {every} samples)", axes, ncols=len(axes))


def _joints_over_time(data: ResultData) -> FigureSpec:
    robot = data.config.build_robot()
    n, angle = robot.n, robot.coordinate_is_angle
    q_hat = _to_units(data, data.x_hat[:, :n])
    axes = []
    for i in range(n):
        ax = AxesSpec(f"joint {i + 1}", "t [s]", f"q{i + 1} [{_unit(angle[i])}]",
                      [Series(data.t, q_hat[:, i], "desired")])
        err = AxesSpec(f"joint {i + 1} error", "t [s]", f"q{i + 1} - q_hat{i + 1} [{_unit(angle[i])}]")
        for c, run in data.runs.items():
            q = _to_units(data, run.x[:, :n])
            ax.series.append(Series(data.t, q[:, i], c, c))
            err.series.append(Series(data.t, q[:, i] - q_hat[:, i], c, c))
        axes += [ax, err]
    return FigureSpec("joints_over_time", f"{data.config.name}: joint angles and errors", axes, ncols=2)


def _input_label(data: ResultData) -> str:
    cfg = data.config
    if cfg.robot.input == "torque":
        return "u [N]" if cfg.robot.kind == "cart_pole" else "u [N m]"
    return "u [m/s^2]" if cfg.robot.kind == "cart_pole" else "u [rad/s^2]"


def _inputs(data: ResultData) -> FigureSpec:
    T_S, m_S = data.plan_attrs["T_S"], data.plan_attrs["m_S"]
    t_in = data.t[:-1]
    starts = list(data.t[:-1:m_S])
    axes = []
    for c, run in data.runs.items():
        ax = AxesSpec(f"{c}: feedforward (solid) and applied input (dashed)", "t [s]", _input_label(data),
                      [Series(t_in, data.u_samples[:, 0], "u_hat", "desired", step=True),
                       Series(t_in, run.u[:, 0], c, c, step=True, dashed=True)], vlines=starts)
        axes.append(ax)
    return FigureSpec("inputs", f"{data.config.name}: inputs (sub-interval starts every {m_S} T_S = "
                      f"{m_S * T_S:g} s marked)", axes)


def _solver_statistics(data: ResultData, c: str) -> FigureSpec:
    s, T_S = data.runs[c].statistics, data.plan_attrs["T_S"]
    t_in = data.t[:-1]
    axes = [AxesSpec("LM steps per sample", "t [s]", "steps", [Series(t_in, s["iterations"].astype(float),
                                                                       "steps", c, step=True)]),
            AxesSpec("residual of eq. (20)", "t [s]", "||e|| (rad, rad/s)",
                     [Series(t_in, s["residual_before"], "before", "desired"),
                      Series(t_in, s["residual_after"], "after", c)], log_y=True),
            AxesSpec("compute time per sample", "t [s]", "time [ms]",
                     [Series(t_in, s["compute_time"] * 1e3, c.upper(), c)], hlines=[(T_S * 1e3, "T_S")])]
    return FigureSpec(f"{c}_statistics", f"{data.config.name}: {c.upper()} per sample", axes)


def arm_frames(data: ResultData, x: Array) -> list[Array]:
    """Joint positions (n + 1, 2) [m] at every ``T`` along the states ``x``."""
    robot = data.config.build_robot()
    every = int(round(data.plan_attrs["T"] / data.plan_attrs["T_S"]))
    return [robot.joint_positions(x[k, :robot.n]) for k in range(0, len(x), every) if np.all(np.isfinite(x[k]))]


def _arm_snapshots(data: ResultData) -> FigureSpec:
    axes = []
    for c, run in data.runs.items():
        ax = AxesSpec(c, "x [m]", "y [m]", equal=True)
        for i, frame in enumerate(arm_frames(data, data.x_hat)):
            ax.series.append(Series(frame[:, 0], frame[:, 1], "desired" if i == 0 else "", "desired", 1, alpha=0.3))
        for i, frame in enumerate(arm_frames(data, run.x)):
            ax.series.append(Series(frame[:, 0], frame[:, 1], c if i == 0 else "", c, 1))
        axes.append(ax)
    return FigureSpec("arm_snapshots", f"{data.config.name}: the arm at every T (desired faint)", axes,
                      ncols=len(axes))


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

    nrows = -(-len(spec.axes) // spec.ncols)
    fig, axs = plt.subplots(nrows, spec.ncols, figsize=(max(7.0, 5.0 * spec.ncols), 3.2 * nrows), squeeze=False)
    for ax, a in zip(axs.flat, spec.axes):
        if a.image is not None:
            _draw_image(fig, ax, a)
        if a.box:
            ax.boxplot(list(a.box.values()), tick_labels=list(a.box.keys()))
        for s in a.series:
            line = style(s.key)
            kw = dict(label=s.label or None, color=line.color, alpha=s.alpha)
            if s.step:
                ax.step(s.x, s.y, where="post", linestyle="--" if s.dashed else "-", **kw)
            else:
                ax.plot(s.x, s.y, linestyle=line.linestyle, marker=line.marker, markevery=s.markevery, markersize=4,
                        **kw)
        for v in a.vlines:
            ax.axvline(v, color="0.8", linewidth=0.6, zorder=0)
        for value, label in a.hlines:
            ax.axhline(value, color="tab:red", linewidth=1.0, label=label)
        if a.log_y:
            ax.set_yscale("log")
        if a.log_x:
            ax.set_xscale("log")
        if a.equal:
            ax.set_aspect("equal", adjustable="datalim")
        ax.set(title=a.title, xlabel=a.xlabel, ylabel=a.ylabel)
        ax.grid(True, linewidth=0.3)
        if any(s.label for s in a.series) or a.hlines:
            ax.legend(fontsize=7)
    for ax in list(axs.flat)[len(spec.axes):]:
        ax.set_visible(False)
    fig.suptitle(spec.title, fontsize=10)
    fig.tight_layout()
    return fig


def _draw_image(fig, ax, a: AxesSpec) -> None:
    from matplotlib.colors import LogNorm, Normalize

    image = np.ma.masked_invalid(a.image)
    norm = Normalize(0.0, 1.0)  # a linear map is a fraction (success): on [0, 1] even where all cells agree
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
    """Every figure of :func:`figure_specs` (or :func:`sweep_figure_specs`) as ``DIRECTORY/<name>.png``."""
    directory = Path(directory)
    specs = sweep_figure_specs(data) if isinstance(data, SweepData) else figure_specs(data)
    return [draw(spec, directory / f"{spec.name}.png") for spec in specs]


# -- sweeps ----------------------------------------------------------------------
def sweep_figure_specs(data: SweepData) -> list[FigureSpec]:
    """Region-of-convergence maps for a 2-axis grid, error against the value for one axis,
    box plots of the errors for Monte Carlo."""
    axes = data.sweep.get("axes") or []
    specs = []
    if len(axes) == 2 and not data.sweep.get("random"):
        specs.append(_roc_maps(data))
    elif len(axes) == 1 and not data.sweep.get("random"):
        specs.append(_error_over_value(data))
        specs += [_solver_timing_over_value(data, c) for c, d in data.controllers.items()
                  if CONTROLLERS[c].online and "deadline_misses" in d]  # in a file that records deadlines
    specs.append(_error_boxes(data))
    return specs


def _label(key: str) -> str:
    return key.removeprefix("perturbations.").removeprefix("controllers.")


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
        axes.append(AxesSpec(f"{c}: success (every |e| < {data.success_bound:g})", _label(kx), _label(ky),
                             image=success, image_x=xs, image_y=ys, clabel="success"))
        axes.append(AxesSpec(f"{c}: max |final error| (blank: diverged)", _label(kx), _label(ky), image=error,
                             image_x=xs, image_y=ys, clabel="max |e| [deg]", log_color=True))
    return FigureSpec("roc_map", f"{data.attrs.get('name')}: region of convergence", axes, ncols=2)


def _log_x(data: SweepData) -> bool:
    """A logarithmic value axis for a ``logspace`` axis or positive values spanning two decades or more."""
    x = data.values[:, 0]
    spans_decades = bool(np.all(x > 0) and x.max() >= 100 * x.min())
    return data.sweep["axes"][0].get("logspace") is not None or spans_decades


def _error_over_value(data: SweepData) -> FigureSpec:
    x = data.values[:, 0]
    order = np.argsort(x)
    ax = AxesSpec("max |final error| against the swept value (diverged runs not drawn)", _label(data.keys[0]),
                  "max |e| [deg]", log_y=True, log_x=_log_x(data))
    for c, d in data.controllers.items():
        ax.series.append(Series(x[order], max_abs_error(d["final_error"])[order], c, c))
    ax.hlines.append((data.success_bound, "success bound"))
    return FigureSpec("error_over_value", f"{data.attrs.get('name')}: final error over {data.keys[0]}", [ax])


def _solver_timing_over_value(data: SweepData, c: str) -> FigureSpec:
    """An online controller's compute time per sample (median, longest) and deadline misses against the
    swept value."""
    x = data.values[:, 0]
    order = np.argsort(x)
    d = {k: v[order] for k, v in data.controllers[c].items()}
    log_x = _log_x(data)
    time_ax = AxesSpec(f"{c.upper()} compute time per sample (the deadline is T_S)", _label(data.keys[0]),
                       "time [ms]", [Series(x[order], d["compute_median_ms"], "median", "desired"),
                                     Series(x[order], d["compute_max_ms"], "longest", c),
                                     Series(x[order], d["T_S_ms"], "T_S", "ff", dashed=True)],
                       log_y=True, log_x=log_x)
    miss_ax = AxesSpec("samples whose optimisation took longer than T_S", _label(data.keys[0]), "samples",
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
