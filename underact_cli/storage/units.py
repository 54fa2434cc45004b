"""The unit of every dataset, in its ``units`` attribute (docs/hdf5_layout.md has the same column).

A dataset of states holds one unit per column (``rad, rad, rad/s, rad/s``; a cart's ``m`` and ``m/s``), one of
positions per coordinate, one of inputs the input's unit (``N m``, ``rad/s^2``); the rest ``s``, ``ms``,
``mixed`` (a residual over states of several units), ``config`` (a swept key's own unit), ``-`` (a count, a
ratio), ``bool`` or ``text``. Final errors are in SI units in plan and simulation files (``rad``; ``m``) and in
the config's units in sweep files (``deg``; ``m``), as the tables show them.
"""

from __future__ import annotations

import re

import h5py

from ..config.experiment import ExperimentConfig

#: Each dataset's kind of unit, by the first pattern its path matches (resolved per robot by :func:`resolve`).
UNIT_KINDS: tuple[tuple[str, str], ...] = (
    (r"/plan/t", "s"),
    (r"/plan/(x_hat|x_start|x_goal|integration_error)", "state"),
    (r"/plan/(u_hat|u_samples)", "input"),
    (r"/plan/(attempts|solutions)/(u|norm|peak_input)", "input"),
    (r"/plan/(torque_hat|solutions/peak_torque)", "torque"),
    (r"/plan/(attempts|solutions)/residual", "mixed"),
    (r"/plant/(x0|noise)", "state"),
    (r"/plant/torque_noise", "input"),
    (r"/plant/pushes", "force"),
    (r"/runs/[^/]+/[xy]", "state"),
    (r"/runs/[^/]+/u", "input"),
    (r"/runs/[^/]+/final_error", "position"),
    (r"/runs/[^/]+/statistics/compute_time", "s"),
    (r"/runs/[^/]+/statistics/residual_(before|after)", "mixed"),
    (r"/points/wall_time", "s"),
    (r"/points/values", "config"),
    (r"/points/[^/]+/final_error", "position_in_config_units"),
    (r"/points/[^/]+/\w+_ms", "ms"),
    (r"/signals/\d+/[^/]+/x", "state"),
    (r"/signals/\d+/[^/]+/u", "input"),
)


def resolve(kind: str, config: ExperimentConfig) -> str:
    """The ``units`` attribute of a dataset of unit ``kind`` for the robot of ``config``."""
    robot_kind = config.robot_kind
    coordinates = robot_kind.coordinates(config.build_robot())
    table = [c.unit for c in coordinates]  # deg or m
    si = ["rad" if u == "deg" else u for u in table]
    per_coordinate = {"state": si + [f"{u}/s" for u in si], "position": si, "position_in_config_units": table,
                      "force": ["N" if u == "m" else "N m" for u in si]}
    if kind in per_coordinate:
        return ", ".join(per_coordinate[kind])
    if kind == "input":
        return robot_kind.inputs[config.robot.input].unit
    if kind == "torque":
        return robot_kind.inputs["torque"].unit
    return kind


def kind_of(path: str, dataset: h5py.Dataset) -> str:
    """A dataset's kind of unit: from :data:`UNIT_KINDS`, else ``text``, ``bool`` or ``-`` by its type."""
    for pattern, kind in UNIT_KINDS:
        if re.fullmatch(pattern, path):
            return kind
    if dataset.dtype.kind in "OSU":
        return "text"
    return "bool" if dataset.dtype.kind == "b" else "-"


def label_units(f: h5py.File, config: ExperimentConfig) -> None:
    """Give every dataset of ``f`` its ``units`` attribute (soft links are their targets')."""
    def visit(name: str, obj: h5py.HLObject) -> None:
        if isinstance(obj, h5py.Dataset):
            obj.attrs["units"] = resolve(kind_of(f"/{name}", obj), config)

    f.visititems(visit)
