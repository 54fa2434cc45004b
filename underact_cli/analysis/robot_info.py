"""What ``underact robot FILE`` prints: a URDF's or MJCF's arm, its planar parameters as a table and as the
config's ``robot:`` block of kind ``planar_arm`` (the same arm with its numbers written out)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from rich.table import Table
from rich.text import Text

from ..errors import UnderactError
from ..robots.chain import PlanarChain, RobotFileError
from ..robots.urdf_chain import read_chain


def read_description(file: Path, passive: list[str] | None, tip: str | None, inertia_about: str,
                     world_gravity: float) -> PlanarChain:
    """The planar chain of a URDF (:func:`~.robots.urdf_chain.read_chain`) or, for a file whose root element is
    ``<mujoco>``, of an MJCF model (:func:`~.robots.mjcf.read_mjcf`; ``inertia_about`` and ``world_gravity``
    are the URDF's).

    Raises
    ------
    UnderactError
        One line naming the file and the element.
    """
    if not file.is_file():
        raise UnderactError(f"{file}: no such file")
    try:
        if _root_tag(file) == "mujoco":
            from ..robots.mjcf import read_mjcf

            return read_mjcf(file, tip=tip, passive=passive)
        return read_chain(file, tip=tip, passive=passive, inertia_about=inertia_about, gravity=world_gravity)
    except RobotFileError as exc:
        raise UnderactError(str(exc)) from None


def _root_tag(file: Path) -> str | None:
    """The file's root element's name, None where it is not XML (the URDF reader says so)."""
    import xml.etree.ElementTree as ET

    try:
        return next(ET.iterparse(file, events=("start",)))[1].tag
    except (ET.ParseError, StopIteration):
        return None


def parameter_table(chain: PlanarChain, file: Path) -> Table:
    """One column per joint: its name in the file, active or passive, its link's planar parameters and its
    angle's map (``q = q at the file's 0 + sign * q_file``)."""
    table = Table(title=f"{file}: a planar arm, gravity {chain.gravity:.6g} m/s^2 in its plane",
                  title_justify="left")
    table.add_column("")
    for i in range(len(chain.joints)):
        table.add_column(f"joint {i + 1}", justify="right")
    rows = {"joint in the file": [j.name for j in chain.joints],
            "actuator": ["active" if link.active else "passive" for link in chain.links]}
    for key, unit in (("length", "m"), ("mass", "kg"), ("com", "m"), ("com_offset", "m"), ("inertia", "kg m^2"),
                      ("viscous", "N m s/rad"), ("dry", "N m")):
        rows[f"{key} [{unit}]"] = [f"{getattr(link, key):.6g}" for link in chain.links]
    rows["q at the file's 0 [deg]"] = [f"{np.degrees(j.offset):.6g}" for j in chain.joints]
    rows["sign"] = [f"{j.sign:+.0f}" for j in chain.joints]
    for name, values in rows.items():
        table.add_row(Text(name), *values)
    return table


def planar_arm_block(chain: PlanarChain) -> str:
    """The ``robot:`` section of kind ``planar_arm`` for the same arm (full precision), as YAML."""
    links = [{"joint": "active" if link.active else "passive", "length": link.length, "mass": link.mass,
              "com": link.com, "com_offset": link.com_offset, "inertia": link.inertia, "viscous": link.viscous,
              "dry": link.dry} for link in chain.links]
    robot = {"kind": "planar_arm", "gravity": chain.gravity, "links": links}
    note = "".join(f"# joint {i + 1} ({j.name}): q = {np.degrees(j.offset):.9g} deg {'+' if j.sign > 0 else '-'} "
                   f"the file's angle\n" for i, j in enumerate(chain.joints))
    return note + yaml.safe_dump({"robot": robot}, sort_keys=False, default_flow_style=None, width=200)
