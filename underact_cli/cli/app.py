"""The ``underact`` command line."""

from __future__ import annotations

import sys
from contextlib import ExitStack, nullcontext
from functools import partial
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.markup import escape

from ..config.controllers import CONTROLLER_NAMES, CONTROLLERS, HOLDERS, check_names_option
from ..config.experiment import ExperimentConfig, load_config
from ..errors import UnderactError
from ..runtime.workers import interrupt, reraise_lost_interrupts
from .command_line import built_command
from .common import (
    ConfigArgument,
    DpiOption,
    FigureFormatOption,
    FormatOption,
    OverwriteOption,
    PlotsOption,
    SetOption,
    WorkersOption,
    app,
    console,
    default_output,
    err_console,
    figure_settings,
    one_line_errors,
    out_option,
    plan_with_status,
    shipped_or_file,
    worker_count,
)
from .identify import identify
from .outputs import writing
from .progress import SweepBar, compiling_note
from .terminal import stdout_console, write_stdout

__all__ = ["app", "main", "run"]


@app.command()
@one_line_errors
def plan(config: ConfigArgument, output: out_option("results/NAME_plan.h5") = None,
         overwrite: OverwriteOption = False, set_: SetOption = None, workers: WorkersOption = None) -> None:
    """Plan the feedforward, the ideal trajectory and the EL gains; write them to HDF5.

    Example: underact plan configs/paper_vi_b_2link.yaml --set timing.m=8
    """
    from ..storage import save_plan

    cfg = load_config(config, set_ or [])
    out = output or default_output(cfg, "plan")
    with writing(out, replace=overwrite):
        result = plan_with_status(cfg, worker_count(workers))
        save_plan(out, cfg, str(config), result, replace=overwrite)
    from ..analysis.report import plan_summary

    console.print(plan_summary(cfg, result, out))


ControllersOption = Annotated[str | None, typer.Option(
    "--controllers", metavar="NAMES",
    help=f"Comma-separated controllers to run: {', '.join(CONTROLLER_NAMES)}, or one then a holder "
         f"({', '.join(HOLDERS)}) after the motion: no+lqr (default: the config's).")]
PlanOption = Annotated[Path | None, typer.Option(
    "--plan", metavar="PATH", help="Reuse the feedforward of this plan or simulation file instead of planning.")]


@app.command()
@one_line_errors
def simulate(config: ConfigArgument, controllers: ControllersOption = None,
             output: out_option("results/NAME_simulation.h5") = None, overwrite: OverwriteOption = False,
             plan_file: PlanOption = None, set_: SetOption = None, workers: WorkersOption = None) -> None:
    """Run FF, EL and NO on the perturbed plant; write every run to HDF5 and print the final errors.

    Example: underact simulate configs/paper_vi_b_2link.yaml --controllers el,no
    """
    from ..runtime.experiment import run_experiment
    from ..storage import save_simulation

    overrides = list(set_ or [])
    if controllers is not None:
        try:
            names = check_names_option(controllers)
        except ValueError as exc:
            raise UnderactError(f"--controllers: {exc}") from None
        overrides.append(f"simulation.controllers=[{', '.join(names)}]")
    cfg = load_config(config, overrides)
    out = output or default_output(cfg, "simulation")
    with writing(out, replace=overwrite):
        if plan_file is not None:
            motion_plan = _reuse_plan(cfg, plan_file)
        else:
            motion_plan = plan_with_status(cfg, worker_count(workers))
        with console.status(f"simulating {', '.join(cfg.simulation.controllers)} ..."):
            result = run_experiment(cfg, motion_plan)
        save_simulation(out, cfg, str(config), result.plan, result.plant, result.x0, list(result.runs.values()),
                        replace=overwrite)
    from ..analysis.report import error_table, online_sections, run_content

    content = run_content(cfg, result.runs)
    console.print(error_table(content, cfg.name))
    if cfg.reference:
        console.print(f"paper: {escape(cfg.reference.source)}", highlight=False)
    for name in online_sections(content):
        s = content[name]
        if np.isnan(s["compute_median_ms"]):
            console.print(f"{name.upper()}: no sample ran (the run diverged at once)")
            continue
        console.print(f"{name.upper()}: {s['iterations_median']:.0f} {CONTROLLERS[name].iterations} per sample "
                      f"(max {s['iterations_max']}), "
                      f"compute {s['compute_median_ms']:.2f} ms median, {s['compute_max_ms']:.2f} ms max per "
                      f"sample, T_S = {s['T_S_ms']:.1f} ms ({s['deadline_misses']} samples over it)"
                      + (f"; {s['fallbacks']} samples started from a fallback" if s["fallbacks"] else ""))
    console.print(f"written {escape(str(out))}", highlight=False)


def _reuse_plan(cfg: ExperimentConfig, path: Path) -> Any:
    """The plan of ``cfg`` from the feedforward stored in ``path``, after checking it is this motion's."""
    from ..runtime.experiment import check_same_motion, plan
    from ..storage import read_result

    stored = read_result(path)
    check_same_motion(cfg, stored.config, str(path))
    return plan(cfg, stored.feedforward)


@app.command()
@one_line_errors
def report(result: Annotated[Path, typer.Argument(metavar="RESULT", show_default=False,
                                                  help="Result file (HDF5) of underact plan, simulate or sweep.")],
           plots: PlotsOption = None, format_: FormatOption = "table",
           gif: Annotated[bool, typer.Option("--gif", help="With --plots: also an animated GIF of the arm.")]
           = False,
           precision: Annotated[int, typer.Option("--precision", "-p", metavar="N", min=0, max=15,
                                                  help="Decimals of the final errors in table and markdown.")] = 2,
           points: Annotated[bool, typer.Option("--points", help="A sweep file: one row per point (its overrides, "
                                                "status, final errors, NO's timing), with --format csv or json.")]
           = False, figure_format: FigureFormatOption = "png", dpi: DpiOption = 110) -> None:
    """Print the paper-style tables of a result file (no recomputation); optionally write its figures.

    Example: underact report results/paper_vi_b_2link_simulation.h5 --plots figures/
    """
    from ..analysis.report import FORMATS, emit, render, render_points, render_sweep, summarize, sweep_summary
    from ..storage import holder, read_result, read_sweep, result_kind

    if format_ not in FORMATS:
        raise UnderactError(f"--format: expected one of {', '.join(FORMATS)} (got {format_!r})")
    if gif and plots is None:
        raise UnderactError("--gif: needs --plots DIR")
    if points and format_ not in ("csv", "json"):
        raise UnderactError("--points: needs --format csv or --format json")
    figure_settings(plots, figure_format, dpi)
    with writing(plots, directory=True) if plots is not None else nullcontext():
        kind = result_kind(result)
        if points and kind != "sweep":
            raise UnderactError(f"--points: {result} is a {kind} file; per-point rows are of a sweep file")
        writer = holder(result)
        if kind == "sweep":
            data: Any = read_sweep(result)
            if writer is not None:
                err_console.print(f"note: {escape(str(result))} is being written by {writer}: its last checkpoint, "
                                  f"{sum(data.done)} of {len(data.done)} points", highlight=False)
            emit(console, render_points(data.to_records(), format_) if points
                 else render_sweep(sweep_summary(data), format_))
        else:
            data = read_result(result)
            emit(console, render(summarize(data), format_, precision))
        if plots is not None:
            _write_figures(data, plots, gif, figure_format, dpi)


def _write_figures(data: Any, plots: Path, gif: bool, figure_format: str, dpi: int) -> None:
    """The figures of ``data`` (and its animation, with ``gif``) into ``plots``, each named as written."""
    from ..analysis.figures import write_animation, write_figures
    from ..storage import SweepData

    paths = write_figures(data, plots, figure_format, dpi)
    if gif and not isinstance(data, SweepData):
        paths.append(write_animation(data, plots / "arm_motion.gif"))
    for path in paths:
        err_console.print(f"wrote {escape(str(path))}", highlight=False)


@app.command()
@one_line_errors
def compare(results: Annotated[list[Path], typer.Argument(metavar="RESULT...", show_default=False,
                                                        help="Two or more plan or simulation files (HDF5).")],
            plots: PlotsOption = None,
            format_: Annotated[str, typer.Option("--format", "-f", metavar="table|markdown|json",
                                                 help="How to print the tables.")] = "table",
            precision: Annotated[int, typer.Option("--precision", "-p", metavar="N", min=0, max=15,
                                                   help="Decimals of the final errors.")] = 2,
            figure_format: FigureFormatOption = "png", dpi: DpiOption = 110) -> None:
    """Several runs side by side: outcomes, final errors and solver statistics, and how their configs differ.

    Example: underact compare results/a_simulation.h5 results/b_simulation.h5 --plots figs/
    """
    from ..analysis.compare import compare_content, compare_figures, render_compare
    from ..analysis.report import emit
    from ..storage import read_result, result_kind

    if len(results) < 2:
        raise UnderactError("compare: needs two or more result files")
    figure_settings(plots, figure_format, dpi)
    for path in results:
        if result_kind(path) == "sweep":
            raise UnderactError(f"{path}: a sweep file; compare takes plan and simulation files (report a sweep)")
    files = [read_result(path) for path in results]
    emit(console, render_compare(compare_content(files), format_, precision))
    if plots is not None:
        with writing(plots, directory=True):
            for path in compare_figures(files, plots, figure_format, dpi):
                err_console.print(f"wrote {escape(str(path))}", highlight=False)


@app.command()
@one_line_errors
def sweep(sweep_file: Annotated[Path, typer.Argument(metavar="SWEEP", show_default=False,
                                                     help="Sweep file (YAML), or the name of a shipped one.",
                                                     callback=shipped_or_file)],
          output: out_option("results/NAME_sweep.h5") = None,
          workers: WorkersOption = None,
          executor: Annotated[str, typer.Option("--executor", metavar="local|dask",
                                                help="Run the points on local processes or a Dask cluster.")]
          = "local",
          scheduler: Annotated[str | None, typer.Option(
              "--scheduler", metavar="ADDRESS",
              help="Dask scheduler address, e.g. tcp://host:8786 (default: a local cluster).")] = None,
          connect_timeout: Annotated[float, typer.Option(
              "--connect-timeout", metavar="SECONDS", min=0.1,
              help="With --scheduler: how long to try to reach it before giving up.")] = 10.0,
          resume: Annotated[bool, typer.Option("--resume", help="Run only the points the journal lacks.")] = False,
          keep_signals: Annotated[bool, typer.Option("--keep-signals", help="Store every run's states and inputs.")]
          = False,
          overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace an existing results file.")]
          = False,
          dry_run: Annotated[bool, typer.Option("--dry-run", help="Validate every point and list them; run nothing.")]
          = False,
          checkpoint: Annotated[float, typer.Option(
              "--checkpoint", metavar="SECONDS", min=0.0,
              help="Seconds between two rewrites of the results file while the sweep runs (each completed "
                   "point is journaled at once).")] = 5.0,
          set_: Annotated[list[str] | None, typer.Option(
              "--set", metavar="KEY=VALUE",
              help="Override a key of the base config, after the sweep's own set: (repeatable).")] = None) -> None:
    """Run every point of a sweep (grid and/or Monte Carlo) in parallel; store them in one HDF5 file.

    Example: underact sweep configs/sweeps/roc_vi_b.yaml -j 2
    """
    from ..sweep import load_sweep, run_sweep

    if executor not in ("local", "dask"):
        raise UnderactError(f"--executor: expected local or dask (got {executor!r})")
    if scheduler is not None and executor != "dask":
        raise UnderactError("--scheduler: needs --executor dask")
    if connect_timeout != 10.0 and scheduler is None:
        raise UnderactError("--connect-timeout: needs --scheduler")
    sw = load_sweep(sweep_file, set_ or [])
    out = output or Path("results") / f"{sw.config.name}_sweep.h5"
    if dry_run:
        from ..analysis.report import dry_run_points
        from ..storage import check_output

        check_output(out)
        console.print(dry_run_points(sw, out))
        return
    n_workers = worker_count(workers)
    plural = "s" * (n_workers != 1)
    bar = SweepBar(f"{escape(sw.config.name)} ({executor}, {n_workers} worker{plural})", len(sw.points),
                   compiling_note(sw.base), err_console)
    with writing(out), bar:
        records = run_sweep(sw, out, n_workers, executor, scheduler, resume, keep_signals, checkpoint,
                            on_progress=bar.update, overwrite=overwrite, connect_timeout=connect_timeout)
        failed = sum(not r.ok for r in records.values())
        from ..analysis.report import render_sweep, sweep_summary
        from ..storage import read_sweep

        summary = sweep_summary(read_sweep(out))
    console.print(f"{len(records)} points, {failed} failed; written {escape(str(out))}", highlight=False)
    console.print(render_sweep(summary, "table"))


@app.command()
@one_line_errors
def score(file: Annotated[Path, typer.Argument(metavar="FILE", show_default=False,
                                               help="A simulation file (HDF5), a trajectory CSV of the "
                                                    "double-pendulum leaderboard's layout, or a robustness "
                                                    "sweep's file.")],
          controller: Annotated[str | None, typer.Option("--controller", metavar="NAME", show_default=False,
                                                         help="The run to score (default: every run).")] = None,
          robot: Annotated[Path | None, typer.Option("--robot", metavar="CONFIG", show_default=False,
                                                     help="For a CSV: the config of its two-link arm.",
                                                     callback=lambda p: p and shipped_or_file(p))] = None,
          weights: Annotated[str | None, typer.Option("--weights", metavar="KEY=VALUE,...", show_default=False,
                                                      help="Weights over the simulation leaderboard v2's.")] = None,
          normalize: Annotated[str | None, typer.Option("--normalize", metavar="KEY=VALUE,...",
                                                        show_default=False, help="Normalisations over v2's.")]
          = None, format_: Annotated[str, typer.Option("--format", "-f", metavar="table|json|csv")] = "table",
          csv_out: Annotated[Path | None, typer.Option("--csv", metavar="OUT", show_default=False,
                                                       help="Write the run as a leaderboard trajectory CSV.")]
          = None,
          against: Annotated[list[str] | None, typer.Option("--against", metavar="[NAME=]CSV", show_default=False,
                                                            help="A published run (trajectory CSV) to score and "
                                                                 "draw beside (repeatable).")] = None,
          plots: PlotsOption = None,
          published: Annotated[str | None, typer.Option("--published", metavar="pendubot|acrobot",
                                                        show_default=False,
                                                        help="A robustness sweep: the published entries' scores "
                                                             "below ours.")] = None) -> None:
    """Score runs by the double-pendulum benchmark's leaderboard rules: success, swing-up time, energy,
    torques, smoothness, velocity cost, RealAI scores v1 and v2; a sweep by its robustness rules.

    Example: underact score results/pendubot_swingup_simulation.h5 --controller no+lqr --against
    history_sac=sim_swingup.csv --plots figures/
    """
    from ..analysis.scoring import score_file

    outputs = [(csv_out, False), (plots, True)]
    with ExitStack() as held:  # checked and held before any work
        for out, directory in outputs:
            if out is not None:
                held.enter_context(writing(out, directory=directory))
        draw = None if plots is None else partial(_draw_against_published, directory=plots, source=file.stem)
        rendered = score_file(file, controller, robot, weights, normalize, format_, csv_out, against or (), draw,
                              published)
    if isinstance(rendered, str):
        write_stdout(rendered)
    else:
        console.print(rendered)
    if csv_out is not None:
        err_console.print(f"written {escape(str(csv_out))}", highlight=False)


def _draw_against_published(ours: dict, published: dict, directory: Path, source: str) -> None:
    """``score --plots``: the scored runs against the published ones (the figures import only when drawing)."""
    from ..analysis.figures.benchmark import write_against_published

    write_against_published(ours, published, directory, source)


app.command(name="identify")(one_line_errors(identify))


@app.command()
@one_line_errors
def export(result: Annotated[Path, typer.Argument(metavar="RESULT", show_default=False,
                                                  help="Result file (HDF5) of underact plan or simulate.")],
           output: Annotated[Path, typer.Option("-o", "--output", metavar="DIR", show_default=False,
                                                help="Folder to write the files into.")],
           format_: Annotated[str, typer.Option("--format", "-f", metavar="c|json",
                                                help="c: C99 sources, a driver and a README; json: the tables.")]
           = "c",
           overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace the files of an earlier export.")]
           = False) -> None:
    """Export the motion's FF, EL and NO controllers as dependency-free C99 (or their tables as JSON).

    Example: underact export results/paper_vi_b_2link_simulation.h5 -o controller/
    """
    from ..export import export_controller

    for path in export_controller(result, format_, output, overwrite):
        err_console.print(f"wrote {escape(str(path))}", highlight=False)


@app.command()
@one_line_errors
def robot(file: Annotated[Path, typer.Argument(metavar="FILE", show_default=False, help="A URDF or MJCF file.")],
          passive: Annotated[str | None, typer.Option(metavar="JOINTS", help="Comma-separated passive joints "
                                                      "(default: those without a <transmission>).")] = None,
          tip: Annotated[str | None, typer.Option(metavar="LINK", help="The link that ends the chain.")] = None,
          inertia_about: Annotated[str, typer.Option(metavar="com|joint", help="What the file's inertia tensors "
                                                     "are about.")] = "com",
          gravity: Annotated[float, typer.Option(metavar="G", help="Gravity along the URDF's -z, in m/s^2.")] = 9.81,
          ) -> None:
    """Print the planar arm of a URDF or MJCF file: its parameters as a table, then as a config's robot block.

    Example: underact robot arm.urdf --passive elbow
    """
    from ..analysis.robot_info import parameter_table, planar_arm_block, read_description

    if inertia_about not in ("com", "joint"):
        raise UnderactError(f"--inertia-about: expected com or joint (got {inertia_about!r})")
    chain = read_description(file, passive.split(",") if passive is not None else None, tip, inertia_about,
                             gravity)
    stdout_console().print(parameter_table(chain, file))
    write_stdout(planar_arm_block(chain))


@app.command()
@one_line_errors
def schema(kind: Annotated[str, typer.Argument(metavar="[config|sweep]",
                                               help="config (experiment configs) or sweep (sweep files).")]
           = "config",
           table: Annotated[bool, typer.Option("--table", help="Every key with its type, default and meaning, as "
                                               "a markdown table (docs/configs.md), instead of the JSON Schema.")]
           = False) -> None:
    """Print the JSON Schema of experiment configs or sweep files, for editors that check YAML as it is typed.

    Example: underact schema config > underact-config.schema.json
    """
    import json

    from ..schema import key_table
    from ..sweep import SweepConfig

    models = {"config": ExperimentConfig, "sweep": SweepConfig}
    if kind not in models:
        raise UnderactError(f"schema: expected config or sweep (got {kind!r})")
    model = models[kind]
    write_stdout(key_table(model) if table else json.dumps(model.model_json_schema(), indent=2) + "\n")


@app.command()
@one_line_errors
def init(name: Annotated[str | None, typer.Argument(metavar="[NAME]", show_default=False,
                                                   help="A shipped config or sweep (none: list them).")] = None,
         folder: Annotated[Path, typer.Argument(metavar="[DIR]", help="Where to copy it.")] = Path("."),
         overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace files of the same names.")]
         = False) -> None:
    """Copy a shipped config (a sweep with its base config) to edit, or list the shipped ones.

    Example: underact init paper_vi_b_2link my_arm/
    """
    from rich.table import Table

    from .shipped import copy_shipped, shipped_configs, summary

    if name is None:
        table = Table("name", "kind", "what it runs", box=None, pad_edge=False)
        for key, path in shipped_configs().items():
            table.add_row(key, *summary(path))
        console.print(table)
        return
    for path in copy_shipped(name, folder, overwrite):
        err_console.print(f"wrote {escape(str(path))}", highlight=False)


@app.command()
@one_line_errors
def validate(file: Annotated[Path, typer.Argument(metavar="FILE", show_default=False,
                                                help="Experiment config or sweep file (YAML), or a shipped one's "
                                                     "name.", callback=shipped_or_file)],
             set_: SetOption = None) -> None:
    """Check a config or sweep file and print it resolved: every key, with the defaults that apply.

    A config prints as YAML; a sweep file as its resolved YAML, its base config's, and the count of its
    points (each validated). Nothing is planned or written.

    Example: underact validate configs/paper_vi_b_2link.yaml --set timing.m=8
    """
    from ..config.experiment import config_to_yaml
    from ..config.yaml_input import read_yaml

    data = read_yaml(file)
    if "base" in data and "robot" not in data:
        from ..config.sweep import sweep_to_yaml
        from ..sweep import load_sweep

        sw = load_sweep(file, set_ or [])
        write_stdout(f"# {file}: a sweep of {len(sw.points)} points, every one valid\n{sweep_to_yaml(sw)}"
                         f"# base {sw.config.base}, resolved (controllers from the sweep)\n"
                         f"{config_to_yaml(sw.base)}")
        return
    cfg = load_config(file, set_ or [])
    write_stdout(f"# {file}: valid{' with ' + ' '.join(set_) if set_ else ''}; resolved\n{config_to_yaml(cfg)}")


def main() -> None:
    """Console-script entry point. SIGTERM (a job scheduler's or ``kill``'s stop) is handled as Ctrl-C:
    the workers are stopped, no partial result is left, and the exit status is 130. Floating-point
    warnings are not printed: an overflow shows in the results (a diverged run, a failed plan)."""
    import signal
    import warnings

    signal.signal(signal.SIGTERM, interrupt)
    sys.unraisablehook = reraise_lost_interrupts
    np.seterr(all="ignore")
    warnings.filterwarnings("ignore", category=RuntimeWarning)
    code = run()
    for stop in (signal.SIGINT, signal.SIGTERM):  # the command has ended and said so: its status stands
        signal.signal(stop, signal.SIG_IGN)
    # CPython (3.11) flags an interrupt that ends source run by exec() as unhandled, even where the caller
    # catches it (one landing in a dataclass's or numba's generated code, handled as any other), and then
    # ends the process by SIGINT however the command ended; its next exec() clears the flag
    exec("")
    sys.exit(code)


def run(argv: list[str] | None = None) -> int:
    """Run the command line on ``argv`` (default: ``sys.argv[1:]``); the exit status. A usage error (an
    unknown option, a value of the wrong type, a missing argument) is one line, as every other error."""
    try:
        code = built_command(app).main(args=argv, prog_name="underact", standalone_mode=False)
    except typer.TyperException as exc:
        if not exc.format_message():  # no arguments at all: the help was printed
            return int(getattr(exc, "exit_code", 2))
        context = getattr(exc, "ctx", None)
        where = f"{context.command_path}: " if context is not None else ""
        hint = f" (see {context.command_path} --help)" if context is not None else ""
        err_console.print(f"[bold red]error:[/] {escape(where + exc.format_message() + hint)}", highlight=False,
                          soft_wrap=True)
        return int(getattr(exc, "exit_code", 2))
    except typer.Abort:
        err_console.print("[bold red]error:[/] interrupted", highlight=False)
        return 130
    return code if isinstance(code, int) else 0


if __name__ == "__main__":  # pragma: no cover
    main()
