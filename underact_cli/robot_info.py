"""What ``underact robot FILE.urdf`` prints: a URDF arm's planar parameters as a table, and as the config's
``robot:`` block of kind ``planar_arm`` (the same arm with its numbers written out)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from rich.table import Table
from rich.text import Text

from .errors import UnderactError
from .robots.chain import PlanarChain, RobotFileError
from .robots.urdf_chain import read_chain


def read_urdf(file: Path, passive: list[str] | None, tip: str | None, inertia_about: str,
              world_gravity: float) -> PlanarChain:
    """The URDF's planar chain (:func:`~.robots.urdf_chain.read_chain`).

    Raises
    ------
    UnderactError
        One line naming the file and the element.
    """
    if not file.is_file():
        raise UnderactError(f"{file}: no such file")
    try:
        return read_chain(file, tip=tip, passive=passive, inertia_about=inertia_about, gravity=world_gravity)
    except RobotFileError as exc:
        raise UnderactError(str(exc)) from None


def parameter_table(chain: PlanarChain, file: Path) -> Table:
    """One column per joint: its URDF name, active or passive, its link's planar parameters and its angle's
    map (``q = q at URDF 0 + sign * q_urdf``)."""
    table = Table(title=f"{file}: a planar arm, gravity {chain.gravity:.6g} m/s^2 in its plane",
                  title_justify="left")
    table.add_column("")
    for i in range(len(chain.joints)):
        table.add_column(f"joint {i + 1}", justify="right")
    rows = {"URDF joint": [j.name for j in chain.joints],
            "actuator": ["active" if link.active else "passive" for link in chain.links]}
    for key, unit in (("length", "m"), ("mass", "kg"), ("com", "m"), ("com_offset", "m"), ("inertia", "kg m^2"),
                      ("viscous", "N m s/rad"), ("dry", "N m")):
        rows[f"{key} [{unit}]"] = [f"{getattr(link, key):.6g}" for link in chain.links]
    rows["q at URDF 0 [deg]"] = [f"{np.degrees(j.offset):.6g}" for j in chain.joints]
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
                   f"the URDF's angle\n" for i, j in enumerate(chain.joints))
    return note + yaml.safe_dump({"robot": robot}, sort_keys=False, default_flow_style=None, width=200)
