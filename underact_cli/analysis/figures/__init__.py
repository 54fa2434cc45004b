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

from .draw import (
    DPI,
    FIGURE_FORMATS,
    _write_atomically,
    build_figure,
    draw,
    write_animation,
    write_figures,
    write_specs,
)
from .results import animation_frames, arm_frames, coordinate_names, figure_specs
from .spec import AxesSpec, FigureSpec, Series, experiment_title, legend_label, style
from .sweeps import SYMBOLS, axis_label, sweep_figure_specs

__all__ = ["DPI", "FIGURE_FORMATS", "SYMBOLS", "AxesSpec", "FigureSpec", "Series", "_write_atomically",
           "animation_frames", "arm_frames", "axis_label", "build_figure", "coordinate_names", "draw",
           "experiment_title", "figure_specs", "legend_label", "style", "sweep_figure_specs", "write_animation",
           "write_figures", "write_specs"]
