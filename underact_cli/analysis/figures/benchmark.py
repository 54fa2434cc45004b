"""Runs in the double-pendulum benchmark's convention drawn beside published ones (``underact score --against
... --plots DIR``): the driven joint's torque and both joints' velocities over time, the leaderboard's torque,
smoothness and velocity criteria as lines."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...config.controllers import CONTROLLERS
from ...storage.leaderboard_csv import BenchmarkTrajectory
from .draw import write_specs
from .spec import AxesSpec, FigureSpec, Series

#: Panels: the quantity, its label and unit, and how to take it from a trajectory.
_PANELS = (("torque of the driven joint", "tau [N m]", lambda tr: tr.tau[:, int(np.argmax(np.abs(tr.tau).max(0)))]),
           ("velocity of joint 1", "q1' [rad/s]", lambda tr: tr.x[:, 2]),
           ("velocity of joint 2", "q2' [rad/s]", lambda tr: tr.x[:, 3]))


def against_published(ours: dict[str, BenchmarkTrajectory], published: dict[str, BenchmarkTrajectory],
                      title: str) -> FigureSpec:
    """The figure ``against_published``: each of ``ours`` (keyed by controller, drawn in its registry style; a
    trajectory CSV's run in green) and of ``published`` (keyed by entry, thin black) on the same time axis.

    Parameters
    ----------
    ours : dict of str to BenchmarkTrajectory
        Our runs, by controller name.
    published : dict of str to BenchmarkTrajectory
        The runs to compare with, by name.
    title : str
        The figure's title.

    Returns
    -------
    FigureSpec
    """
    axes = []
    for name, ylabel, take in _PANELS:
        series = [Series(tr.t, take(tr), c, c if c in CONTROLLERS else "run") for c, tr in ours.items()]
        series += [Series(tr.t, take(tr), entry, "published", width=1.0) for entry, tr in published.items()]
        axes.append(AxesSpec(name, "t [s]", ylabel, series))
    return FigureSpec("against_published", title, axes)


def write_against_published(ours: dict[str, BenchmarkTrajectory], published: dict[str, BenchmarkTrajectory],
                            directory: Path, source: str) -> Path:
    """:func:`against_published` of the runs of the file ``source`` drawn into ``DIRECTORY/against_published.png``;
    its path."""
    title = f"{source} against {', '.join(published)}" if published else source
    (path,) = write_specs([against_published(ours, published, title)], directory)
    return path
