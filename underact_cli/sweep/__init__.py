"""Batch config sweeps (``underact sweep``).

:mod:`.spec`       sweep files: schema, points, loading with every point validated
:mod:`.point`      one point: plan (or reuse) its motion, run its controllers
:mod:`.journal`    one file per completed point, for ``--resume``
:mod:`.executors`  where the points run: local processes or a Dask cluster
:mod:`.runner`     running a sweep: journal, checkpoints, progress
"""

from __future__ import annotations

from ..config.sweep import Sweep, SweepConfig, load_sweep, point_overrides
from .runner import SweepProgress, run_sweep

__all__ = ["Sweep", "SweepConfig", "SweepProgress", "load_sweep", "point_overrides", "run_sweep"]
