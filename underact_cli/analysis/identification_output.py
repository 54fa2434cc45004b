"""What ``underact identify`` prints and writes: its tables, the config of the identified arm, its figures."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml
from rich.console import Group
from rich.table import Table

from ..config.experiment import ExperimentConfig, validate_config
from ..config.yaml_input import read_yaml
from ..core.models import PlanarArm
from ..errors import ConfigError, IdentificationError
from ..version import __version__
from .figures.spec import AxesSpec, FigureSpec, Series
from .identification import Evaluation, IdentifyReport

MODELS = ("identified", "prior")


def render_report(report: IdentifyReport) -> Group:
    """The report as rich tables: torque errors, open-loop drift, the parameters and the base parameters."""
    sets = [("train", report.train)] + ([("held out", report.holdout)] if report.holdout else [])
    n = report.prior.n
    torque = Table(title="Torque error, RMS [N m]", title_justify="left")
    torque.add_column("model")
    for label, _ in sets:
        torque.add_column(f"{label}: all", justify="right")
        for j in range(n):
            torque.add_column(f"joint {j + 1}", justify="right")
    drift = Table(title="Open-loop drift replayed from measured states, median over windows [deg]",
                  title_justify="left")
    drift.add_column("model")
    for label, _ in sets:
        for h in report.settings.horizons:
            drift.add_column(f"{label}: {h:g} s", justify="right")
    for model in MODELS:
        torque.add_row(model, *[v for _, s in sets for v in _torque_cells(s[model])])
        drift.add_row(model, *[f"{np.degrees(s[model].replay[h]):.2f}" for _, s in sets
                               for h in report.settings.horizons])
    parts: list[Any] = [torque, drift, _parameter_table(report), _base_table(report)]
    return Group(*parts)


def _torque_cells(e: Evaluation) -> list[str]:
    return [f"{e.torque_rms:.4f}", *[f"{v:.4f}" for v in e.per_joint]]


def _parameter_table(report: IdentifyReport) -> Table:
    from ..core.identification import physical_parameters

    table = Table(title="Parameters", title_justify="left")
    for column, justify in (("parameter", "left"), ("prior", "right"), ("identified", "right"), ("", "left")):
        table.add_column(column, justify=justify)  # type: ignore[arg-type]
    notes = {u.name: ("moves nothing: the prior's" if u.reason == "unseen" else f"only within {u.within}")
             for u in report.unidentifiable}
    for name, prior, value in zip(report.names, physical_parameters(report.prior), report.result.parameters):
        note = "fixed" if name in report.settings.fixed else notes.get(name, "")
        table.add_row(name, f"{prior:.6g}", f"{value:.6g}", note)
    return table


def _base_table(report: IdentifyReport) -> Table:
    r = report.result
    table = Table(title=f"Base parameters (condition number {r.condition:.3g}, residual {r.residual_rms:.4f} N m)",
                  title_justify="left")
    for column in ("base parameter", "value", "standard error", "relative"):
        table.add_column(column, justify="left" if column == "base parameter" else "right")
    for name, value, error in zip(r.base.names, r.base_values, r.standard_errors):
        relative = f"{100 * error / abs(value):.2g} %" if value != 0 else "-"
        table.add_row(name, f"{value:.6g}", f"{error:.2g}", relative)
    return table


# -- the identified arm as a config ------------------------------------------------------
def robot_section(arm: PlanarArm, config: ExperimentConfig) -> dict[str, Any]:
    """The ``robot:`` mapping of ``arm`` as a planar arm, the limits and input of ``config``'s robot kept."""
    robot = config.robot
    links = []
    for link in arm.links:
        entry: dict[str, Any] = {"joint": "active" if link.active else "passive", "length": float(link.length),
                                 "mass": float(link.mass), "com": float(link.com)}
        if link.com_offset != 0.0:
            entry["com_offset"] = float(link.com_offset)
        entry.update(inertia=float(link.inertia), viscous=float(link.viscous), dry=float(link.dry))
        links.append(entry)
    section: dict[str, Any] = {"kind": "planar_arm", "gravity": float(arm.gravity), "input": arm.input_mode}
    for key in ("input_limit", "torque_limit"):
        if getattr(robot, key, None) is not None:
            section[key] = getattr(robot, key)
    section.update(friction_smoothing=float(arm.friction_smoothing), motor_inertia=float(arm.motor_inertia),
                   gear_ratio=float(arm.gear_ratio), links=links)
    return section


def identified_config(report: IdentifyReport, config: ExperimentConfig, config_path: Path, output: Path) -> str:
    """The ``--robot`` config's YAML with its robot replaced by the identified arm, and a header naming the
    recordings and the fit; checked to load as a config.

    Raises
    ------
    IdentificationError
        Where the identified arm is not a valid robot config (naming the key).
    """
    data = read_yaml(config_path)
    data["robot"] = robot_section(report.identified, config)
    data["name"] = f"{config.name}_identified"
    data.pop("reference", None)  # the paper's results are of the arm it states, not of this one
    try:
        validate_config(data, str(output))
    except ConfigError as exc:
        raise IdentificationError(f"the identified arm is not a valid robot config: {exc}") from None
    return _header(report, config_path) + yaml.safe_dump(data, sort_keys=False, width=100)


def _header(report: IdentifyReport, config_path: Path) -> str:
    f = report.settings.filter

    def rms(sets: dict[str, Evaluation], model: str) -> str:
        return f"{sets[model].torque_rms:.4f}" if sets else "-"

    lines = [f"The robot identified by underact {__version__} (underact identify) from {config_path}'s,",
             f"fitted to {len(report.train_sources)} recording(s): {', '.join(report.train_sources)}",
             f"(zero-phase Butterworth low-pass of order {f.order} at {f.cutoff:g} Hz, {f.trim:g} s trimmed at "
             "each end).",
             *([f"Held out: {', '.join(report.holdout_sources)}."] if report.holdout_sources else []),
             f"Torque error RMS [N m], train / held out: identified {rms(report.train, 'identified')} / "
             f"{rms(report.holdout, 'identified')}, prior {rms(report.train, 'prior')} / "
             f"{rms(report.holdout, 'prior')}.",
             *[f"Held at the prior's: {', '.join(sorted(report.settings.fixed))}."] * bool(report.settings.fixed),
             *[f"Not identifiable, from the prior: {u.name} ("
               + ("moves nothing" if u.reason == "unseen" else f"seen only within {u.within}") + ")."
               for u in report.unidentifiable]]
    return "".join(f"# {line}\n" for line in lines)


# -- figures ----------------------------------------------------------------------------
def figure_specs(report: IdentifyReport) -> list[FigureSpec]:
    """Per recording ``torques_<k>_<stem>``: each joint's measured torque against both models' predictions,
    and their residuals."""
    from ..core.identification import physical_parameters

    p = {model: physical_parameters(getattr(report, model)) for model in MODELS}
    specs = []
    for k, r in enumerate(report.recordings, start=1):
        t, tau = r.signals.t, r.tau
        predicted = {model: r.Y @ p[model] for model in MODELS}
        axes = []
        for j in range(report.prior.n):
            axes.append(AxesSpec(f"joint {j + 1}: torque", "t [s]", "[N m]",
                                 [Series(t, tau[:, j], "measured", "measured", width=1.0)]
                                 + [Series(t, predicted[m][:, j], m, m, width=1.0) for m in MODELS]))
            axes.append(AxesSpec(f"joint {j + 1}: measured - predicted", "t [s]", "[N m]",
                                 [Series(t, tau[:, j] - predicted[m][:, j], m, m, width=0.8) for m in MODELS]))
        stem = Path(r.source.split(".h5:")[0]).stem + (f"_{r.source.split('.h5:')[1]}" if ".h5:" in r.source else "")
        held = " (held out)" if r.source in report.holdout_sources else ""
        specs.append(FigureSpec(f"torques_{k:02d}_{stem}", f"{r.source}{held}", axes, ncols=2))
    return specs


__all__ = ["figure_specs", "identified_config", "render_report", "robot_section"]
