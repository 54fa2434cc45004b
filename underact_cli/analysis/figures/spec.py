"""What a figure shows, as data: :class:`FigureSpec` of :class:`AxesSpec` of :class:`Series`; tests check these
against the stored data, so what is plotted is what is stored."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ...config.controllers import CONTROLLERS, DESIRED_STYLE, OKABE_ITO, Style
from ...storage import ResultData

Array = NDArray[np.float64]


#: Lines of recorded data and of the models fitted to it (``underact identify``), and of published runs.
DATA_STYLES = {"measured": Style("-", "", "black"), "identified": Style("-", "", OKABE_ITO["blue"]),
               "prior": Style("--", "", OKABE_ITO["vermillion"]),
               "published": Style("-", "", "black"), "run": Style("-", "", OKABE_ITO["bluish green"])}


def style(key: str) -> Style:
    """The line of a trajectory: the desired one, a controller's from the registry, or recorded data and a
    model's prediction of it (:data:`DATA_STYLES`)."""
    if key in DATA_STYLES:
        return DATA_STYLES[key]
    return DESIRED_STYLE if key == "desired" else CONTROLLERS[key].style


def legend_label(label: str) -> str:
    """A controller's name as the paper writes it (``NO``, ``EL (initial)``); other labels as they are."""
    if label in CONTROLLERS:
        return "EL (initial)" if label == "el_initial" else label.upper()
    return label


def experiment_title(data: ResultData) -> str:
    """A figure's title: the experiment (the paper's section it reproduces, else its description's first clause),
    not its config file's name."""
    cfg = data.config
    if cfg.reference is not None:
        return cfg.reference.source[0].upper() + cfg.reference.source[1:]
    description = (cfg.description or "").strip()
    return description.split(";")[0].split(". ")[0].rstrip(".") if description else cfg.name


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
    categories: tuple[str, ...] | None = None  # a map of the values 0, 1, ...: the names of its classes
    clim: tuple[float, float] | None = None  # the colour scale's range (shared by maps side by side)
    contour: float | None = None  # a level of the image drawn as a white line (the success bound)
    points: list[tuple[float, float, str, str]] = field(default_factory=list)  # x, y, marker, label (start, goal)


@dataclass
class FigureSpec:
    name: str
    title: str
    axes: list[AxesSpec]
    ncols: int = 1
