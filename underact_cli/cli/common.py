"""What every command shares: the Typer application, the consoles, the common options and the one-line
error reporting."""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.text import Text

from ..config.experiment import ExperimentConfig
from ..errors import UnderactError
from .outputs import begin, interrupted
from .progress import compiling_note, progress_line
from .terminal import stdout_console

app = typer.Typer(add_completion=True, no_args_is_help=True, pretty_exceptions_enable=False,
                  context_settings={"help_option_names": ["-h", "--help"]},
                  help="Discrete-time control of underactuated manipulators (FF, EL, NO).")
# tables piped to a file or a test keep all their columns (rich would squeeze them to 80)
console = stdout_console(width=None if sys.stdout.isatty() else 160)
err_console = Console(stderr=True)

SetOption = Annotated[list[str] | None, typer.Option(
    "--set", metavar="KEY=VALUE", help="Override a config key, e.g. --set robot.links.1.mass=1.2 (repeatable).")]
OverwriteOption = Annotated[bool, typer.Option("--overwrite", help="Replace an existing output file.")]

def shipped_or_file(path: Path) -> Path:
    """A config argument: the file, or where no such file exists the shipped config of that name."""
    from .shipped import resolve

    return resolve(path)


ConfigArgument = Annotated[Path, typer.Argument(
    metavar="CONFIG", help="Experiment config (YAML), or the name of a shipped one (underact init lists them).",
    show_default=False, callback=shipped_or_file)]


def out_option(default: str) -> Any:
    return Annotated[Path | None, typer.Option("-o", "--output", metavar="PATH",
                                                  help=f"Output HDF5 file (default: {default}).")]


def _show_version(value: bool) -> None:
    if value:
        from ..version import __version__

        console.print(f"underact {__version__}", highlight=False)
        raise typer.Exit()


@app.callback()
def _root(version: Annotated[bool, typer.Option("--version", help="Print the version and exit.", is_eager=True,
                                                callback=_show_version)] = False) -> None:
    """Discrete-time control of underactuated manipulators (FF, EL, NO)."""


def one_line_errors(func: Callable[..., Any]) -> Callable[..., Any]:
    """Report user-facing errors as one line on stderr with a non-zero exit."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        begin()
        try:
            return func(*args, **kwargs)
        except UnderactError as exc:
            source = kwargs.get("config")  # the core's errors know no file: name the config's
            prefix = f"{source}: " if source is not None and not exc.names_file else ""
            err_console.print(f"[bold red]error:[/] {escape(f'{prefix}{exc}')}", highlight=False, soft_wrap=True)
            raise typer.Exit(exc.exit_code) from None
        except KeyboardInterrupt:
            err_console.print(f"[bold red]error:[/] {escape(interrupted())}", highlight=False, soft_wrap=True)
            raise typer.Exit(130) from None

    return wrapper


WorkersOption = Annotated[int | None, typer.Option("--workers", "-j", metavar="N",
                                                      help="Parallel worker processes (default: the cores).")]


def worker_count(workers: int | None) -> int:
    """The number of worker processes: ``-j`` (at least 1), or the cores."""
    import os

    if workers is not None and workers < 1:
        raise UnderactError(f"-j/--workers: at least 1 worker process, got {workers}")
    return workers or os.cpu_count() or 1


@contextmanager
def _planning_map(workers: int) -> Iterator[Callable[..., Any]]:
    """A process pool's ``map`` for the planner's independent attempts (plain ``map`` for one worker)."""
    from ..runtime.workers import pool_map, worker_pool

    if workers == 1:
        yield map
        return
    with worker_pool(workers) as pool:
        yield pool_map(pool)


def plan_with_status(cfg: ExperimentConfig, workers: int) -> Any:
    """Plan the config's motion, its attempts over ``workers`` processes, with a status line of its progress; a
    search that stopped at ``planning.time_budget`` is noted on stderr (its plan depends on the machine)."""
    from ..runtime.experiment import plan

    def show(progress: Any) -> None:
        status.update(Text(f"planning {cfg.name}: {progress_line(progress)}", no_wrap=True, overflow="ellipsis"))

    with console.status(Text(f"planning {cfg.name}{compiling_note(cfg)} ...")) as status, \
            _planning_map(workers) as parallel_map:
        result = plan(cfg, parallel_map=parallel_map, progress=show)
    if result.feedforward.budget_reached:
        from ..analysis.report import budget_note

        err_console.print(f"note: planning {escape(cfg.name)}: {escape(budget_note(cfg))}", highlight=False)
    return result


def default_output(config: ExperimentConfig, suffix: str) -> Path:
    return Path("results") / f"{config.name}_{suffix}.h5"


FormatOption = Annotated[str, typer.Option("--format", "-f", metavar="table|markdown|json|csv",
                                           help="How to print the tables.")]
PlotsOption = Annotated[Path | None, typer.Option("--plots", metavar="DIR",
                                                     help="Write the figures into this folder.")]
FigureFormatOption = Annotated[str, typer.Option("--figure-format", metavar="png|pdf|svg",
                                                 help="With --plots: the figures' format (pdf, svg: for a paper).")]
DpiOption = Annotated[int, typer.Option("--dpi", metavar="N", min=30, max=1200,
                                        help="With --plots: the resolution of PNG figures [dots per inch].")]


def figure_settings(plots: Path | None, figure_format: str, dpi: int) -> None:
    """Check ``--figure-format`` and ``--dpi`` (they need ``--plots``)."""
    from ..analysis.figures import DPI, FIGURE_FORMATS

    if figure_format not in FIGURE_FORMATS:
        raise UnderactError(f"--figure-format: expected one of {', '.join(FIGURE_FORMATS)} (got {figure_format!r})")
    if plots is None and (figure_format != "png" or dpi != DPI):
        raise UnderactError("--figure-format and --dpi: need --plots DIR")
