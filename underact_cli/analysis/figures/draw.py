"""Drawing a :class:`~.spec.FigureSpec` with matplotlib (headless) and writing the figures of a file."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ...config.controllers import OKABE_ITO
from ...errors import OutputError
from ...storage import ResultData, SweepData, atomic_path
from .results import animation_frames, figure_specs
from .spec import Array, AxesSpec, FigureSpec, experiment_title, legend_label, style
from .sweeps import sweep_figure_specs

#: Resolution of the raster figures by default [dots per inch].
DPI = 110
#: The formats a figure is written in: PNG, or vector graphics for a paper.
FIGURE_FORMATS = ("png", "pdf", "svg")
#: The classes of an outcome map, in the order of their values, and their colours (Okabe and Ito's).
OUTCOME_COLOURS = {"diverged": OKABE_ITO["black"], "missed": OKABE_ITO["orange"], "reached": OKABE_ITO["sky blue"]}


def draw(spec: FigureSpec, path: Path, fmt: str = "png", dpi: int = DPI) -> Path:
    """Render one figure to ``path`` in ``fmt`` (:data:`FIGURE_FORMATS`), atomically.

    Parameters
    ----------
    spec : FigureSpec
        What to draw.
    path : Path
        The file.
    fmt : str
        ``png``, ``pdf`` or ``svg``.
    dpi : int
        Resolution of a PNG [dots per inch] (and of a vector figure's images).

    Returns
    -------
    Path
    """
    import matplotlib.pyplot as plt

    fig = build_figure(spec)
    try:
        return _write_atomically(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format=fmt))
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
            kw = dict(label=legend_label(s.label) or None, color=line.color, alpha=s.alpha, linewidth=s.width,
                      zorder=s.zorder)
            if s.step:
                ax.step(s.x, s.y, where="post", linestyle="--" if s.dashed else "-", **kw)
            else:
                ax.plot(s.x, s.y, linestyle=line.linestyle, marker=line.marker if s.markevery else None,
                        markevery=s.markevery, markersize=4, **kw)
        stops = [(s, _stopped_at(s.y)) for s in a.series]
        for i, (s, stop) in enumerate((s, stop) for s, stop in stops if stop is not None):  # where a run diverged
            ax.plot(s.x[stop], s.y[stop], marker="X", markersize=8, color=style(s.key).color, linestyle="none",
                    label=None if i else "diverged", zorder=6)
        for x, y, marker, label in a.points:
            ax.plot(x, y, marker=marker, markersize=9, color="black", markerfacecolor="white", linestyle="none",
                    label=label, zorder=7)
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
        if any(s.label for s in a.series) or a.hlines or a.points:
            ax.legend(fontsize=7)
    for ax in list(axs.flat)[len(spec.axes):]:
        ax.set_visible(False)
    fig.suptitle(spec.title, fontsize=10)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.35 / fig.get_figheight()))  # 0.35 in for the title
    return fig


def _draw_image(fig, ax, a: AxesSpec) -> None:
    from matplotlib.colors import BoundaryNorm, ListedColormap, LogNorm, Normalize

    image = np.ma.masked_invalid(a.image)
    if a.categories is not None:  # one colour per class: 0, 1, ...
        k = len(a.categories)
        colours = [OUTCOME_COLOURS.get(name, "0.5") for name in a.categories]
        mesh = ax.pcolormesh(_edges(a.image_x), _edges(a.image_y), image, shading="flat",
                             cmap=ListedColormap(colours), norm=BoundaryNorm(np.arange(k + 1) - 0.5, k))
        bar = fig.colorbar(mesh, ax=ax, ticks=list(range(k)))
        bar.ax.set_yticklabels(list(a.categories))
        return
    lo, hi = a.clim if a.clim is not None else (float(np.ma.min(image)), float(np.ma.max(image))) \
        if image.count() else (np.nan, np.nan)
    norm = Normalize(0.0, 1.0)  # a linear map is a fraction: on [0, 1] even where all cells agree
    if a.log_color:
        norm = LogNorm(vmin=lo, vmax=hi) if lo > 0 else None
    mesh = ax.pcolormesh(_edges(a.image_x), _edges(a.image_y), image, norm=norm, shading="flat",
                         cmap="viridis" if a.log_color else "cividis")
    bar = fig.colorbar(mesh, ax=ax, label=a.clabel)
    if a.contour is not None and image.count() and lo < a.contour < hi:  # the level as a white line
        ax.contour(a.image_x, a.image_y, image, levels=[a.contour], colors="white", linewidths=1.2)
        bar.ax.axhline(a.contour, color="white", linewidth=1.5)


def _edges(centres: Array) -> Array:
    """Cell edges around grid values (for pcolormesh)."""
    c = np.asarray(centres, dtype=float)
    if len(c) == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = (c[1:] + c[:-1]) / 2
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def _stopped_at(y: Array) -> int | None:
    """The last value of a curve that ends in NaN after values (a run that diverged), or None."""
    finite = np.flatnonzero(np.isfinite(y))
    if finite.size == 0 or finite[-1] == len(y) - 1:
        return None
    return int(finite[-1])


def write_figures(data: ResultData | SweepData, directory: str | Path, fmt: str = "png",
                  dpi: int = DPI) -> list[Path]:
    """Every figure of :func:`figure_specs` (or :func:`sweep_figure_specs`) as ``DIRECTORY/<name>.<fmt>``
    (:func:`write_specs`)."""
    return write_specs(sweep_figure_specs(data) if isinstance(data, SweepData) else figure_specs(data), directory,
                       fmt, dpi)


def write_specs(specs: list[FigureSpec], directory: str | Path, fmt: str = "png", dpi: int = DPI) -> list[Path]:
    """Each figure as ``DIRECTORY/<name>.<fmt>`` (:func:`draw`), in order.

    Raises
    ------
    OutputError
        Where a figure cannot be written (a full disk), naming the figures written before it.
    """
    directory = Path(directory)
    written: list[Path] = []
    for spec in specs:
        try:
            written.append(draw(spec, directory / f"{spec.name}.{fmt}", fmt, dpi))
        except OutputError as exc:
            before = (f"{len(written)} of {len(specs)} figures were written before it: "
                      f"{', '.join(p.name for p in written)}" if written else "no figure was written")
            raise OutputError(f"{exc}; {before}") from None
    return written


#: The most frames of an animation: a long run is drawn at every ``ceil(N / MAX_FRAMES)`` samples.
MAX_FRAMES = 200


def write_animation(data: ResultData, path: str | Path, every: int = 2, fps: int = 15) -> Path:
    """An animated GIF of the arm: desired (faint) and every controller, one frame every ``every`` samples (more
    where that would make more than :data:`MAX_FRAMES`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    every = max(every, -(-len(data.t) // MAX_FRAMES))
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
        title.set_text(f"{experiment_title(data)}: t = {data.t[i * every]:.2f} s")
        return [*lines.values(), title]

    anim = FuncAnimation(fig, update, frames=len(frames), blit=False)
    try:
        return _write_atomically(Path(path), lambda tmp: anim.save(tmp, writer=PillowWriter(fps=fps)))
    finally:
        plt.close(fig)
