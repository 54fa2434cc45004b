"""``underact identify``: a robot's parameters from its recordings (registered by :mod:`.app`)."""

from __future__ import annotations

import json
from contextlib import ExitStack
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from ..config.experiment import load_config
from ..errors import UnderactError
from .common import OverwriteOption, PlotsOption, console, err_console, shipped_or_file
from .outputs import writing
from .terminal import write_stdout

#: The report's formats.
FORMATS = ("table", "json")
#: How recordings are filtered (:class:`~underact_cli.core.signals.FilterSettings`).
FILTERINGS = ("parallel", "signals")


def identify(
    recordings: Annotated[list[str], typer.Argument(
        metavar="RECORDING...", show_default=False,
        help="Recordings to fit: CSV in the double-pendulum benchmark's layout or the generic one (time, q<i>, "
             "tau<i>), or a simulation result (FILE.h5: every run; FILE.h5:RUN: one).")],
    robot: Annotated[Path, typer.Option(
        "--robot", metavar="CONFIG", show_default=False, callback=shipped_or_file,
        help="The config of the arm (its lengths, gear ratio and limits; its parameters are the prior).")],
    holdout: Annotated[list[str] | None, typer.Option(
        "--holdout", metavar="RECORDING", show_default=False,
        help="A recording to judge the models on, not fitted (repeatable).")] = None,
    output: Annotated[Path | None, typer.Option(
        "-o", "--output", metavar="PATH", show_default=False,
        help="Write the --robot config with the identified arm (YAML).")] = None,
    fix: Annotated[list[str] | None, typer.Option(
        "--fix", metavar="PARAMETER", show_default=False,
        help="Hold a parameter at the prior's value, e.g. motor_inertia, mass_2 (repeatable).")] = None,
    cutoff: Annotated[float, typer.Option("--cutoff", metavar="HZ", help="The low-pass's cutoff [Hz].")] = 5.0,
    order: Annotated[int, typer.Option("--order", metavar="N", min=1, max=10,
                                       help="The Butterworth low-pass's order.")] = 3,
    trim: Annotated[float, typer.Option("--trim", metavar="S", min=0.0,
                                        help="Time cut off at each end of a recording, in seconds.")] = 0.1,
    filtering: Annotated[str, typer.Option(
        "--filtering", metavar="parallel|signals",
        help="parallel: the regression low-passed at --cutoff, of positions low-passed at --signal-cutoff; "
             "signals: positions and torques low-passed at --cutoff, the regression of those.")] = "parallel",
    signal_cutoff: Annotated[float, typer.Option("--signal-cutoff", metavar="HZ",
                                                 help="With --filtering parallel: the positions' low-pass [Hz]."
                                                 )] = 20.0,
    format_: Annotated[str, typer.Option("--format", "-f", metavar="table|json")] = "table",
    plots: PlotsOption = None, overwrite: OverwriteOption = False,
) -> None:
    """Identify the arm's parameters from recordings of it: a bounded least squares of the inverse dynamics,
    linear in the parameters; the torque error and open-loop drift of the fit and of the prior.

    Example: underact identify run1.csv run2.csv --holdout run3.csv --robot configs/benchmarks/hardware_c1.yaml
    -o results/c1_identified.yaml
    """
    from ..analysis.identification import IdentifySettings
    from ..analysis.identification import identify as fit_recordings
    from ..analysis.identification_output import figure_specs, identified_config, render_report
    from ..core.models import PlanarArm
    from ..core.signals import FilterSettings
    from ..storage.atomic import atomic_path
    from ..storage.recordings import read_recordings

    if format_ not in FORMATS:
        raise UnderactError(f"--format: expected one of {', '.join(FORMATS)} (got {format_!r})")
    if filtering not in FILTERINGS:
        raise UnderactError(f"--filtering: expected one of {', '.join(FILTERINGS)} (got {filtering!r})")
    for option, value in (("--cutoff", cutoff), ("--signal-cutoff", signal_cutoff)):
        if not value > 0:
            raise UnderactError(f"{option}: a frequency above 0 Hz (got {value:g})")
    cfg = load_config(robot)
    arm = cfg.build_robot()
    if not isinstance(arm, PlanarArm):
        raise UnderactError(f"{robot}: robot.kind {cfg.robot.kind}: identification takes a planar arm")
    with ExitStack() as held:  # every output checked and held before the work
        if output is not None:
            held.enter_context(writing(output, replace=overwrite))
        if plots is not None:
            held.enter_context(writing(plots, directory=True))
        train = [r for source in recordings for r in read_recordings(source, arm.n)]
        held_out = [r for source in holdout or [] for r in read_recordings(source, arm.n)]
        settings = IdentifySettings(FilterSettings(order, cutoff, trim, filtering == "parallel", signal_cutoff),
                                    frozenset(fix or []))
        report = fit_recordings(train, held_out, arm, settings)
        if output is not None:
            text = identified_config(report, cfg, robot, output)
            with atomic_path(output, replace=overwrite) as tmp:
                tmp.write_text(text)
        if plots is not None:
            from ..analysis.figures import write_specs

            for path in write_specs(figure_specs(report), plots):
                err_console.print(f"wrote {escape(str(path))}", highlight=False)
    if format_ == "json":
        write_stdout(json.dumps(report.to_dict(), indent=2) + "\n")
    else:
        console.print(render_report(report))
    if output is not None:
        err_console.print(f"wrote {escape(str(output))}", highlight=False)
