"""Drawing a :class:`~.spec.FigureSpec` with matplotlib (headless) and writing the figures of a file."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import OutputError
from ..storage import ResultData, SweepData, atomic_path
from .results import animation_frames, figure_specs
from .spec import Array, AxesSpec, FigureSpec, style
from .sweeps import sweep_figure_specs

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
