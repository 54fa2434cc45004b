"""The ``underact`` command line."""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, Optional

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from .config import ExperimentConfig, load_config
from .errors import UnderactError

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Discrete-time control of underactuated manipulators (FF, EL, NO).")
console = Console()
err_console = Console(stderr=True)

SetOption = Annotated[Optional[list[str]], typer.Option(
    "--set", help="Override a config key, e.g. --set robot.links.1.mass=1.2 (repeatable).")]
OutOption = Annotated[Optional[Path], typer.Option("-o", "--output", help="Output HDF5 file.")]


@app.callback()
def _root() -> None:
    """Discrete-time control of underactuated manipulators (FF, EL, NO)."""


def _one_line_errors(func: Callable[..., Any]) -> Callable[..., Any]:
    """Report user-facing errors as one line on stderr with a non-zero exit."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from .core.discretization import RolloutError
        from .core.planning import PlanningError

        try:
            return func(*args, **kwargs)
        except UnderactError as exc:
            err_console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
            raise typer.Exit(exc.exit_code) from None
        except (PlanningError, RolloutError) as exc:
            source = kwargs.get("config", "")
            err_console.print(f"[bold red]error:[/] {source}: {exc}", highlight=False, soft_wrap=True)
            raise typer.Exit(3) from None
        except KeyboardInterrupt:
            err_console.print("[bold red]error:[/] interrupted; no result file was written", highlight=False)
            raise typer.Exit(130) from None

    return wrapper


def _default_output(config: ExperimentConfig, suffix: str) -> Path:
    return Path("results") / f"{config.name}_{suffix}.h5"


def _fmt_range(values: np.ndarray) -> str:
    return f"{np.min(values):.4g} .. {np.max(values):.4g}"


@app.command()
@_one_line_errors
def plan(config: Annotated[Path, typer.Argument(help="Experiment config (YAML).")],
         output: OutOption = None, set_: SetOption = None) -> None:
    """Plan the feedforward, the ideal trajectory and the EL gains; write them to HDF5."""
    from . import plan as plan_motion
    from .storage import save_plan

    cfg = load_config(config, set_ or [])
    out = output or _default_output(cfg, "plan")
    with console.status(f"planning {cfg.name} ..."):
        result = plan_motion(cfg)
    save_plan(out, cfg, str(config), result)
    _print_plan_summary(cfg, result, out)


def _print_plan_summary(cfg: ExperimentConfig, result: Any, out: Path) -> None:
    t, ff = result.timing, result.feedforward
    cond = np.array([g.condition for g in result.gains])
    unit = "rad/s^2 (acceleration)" if cfg.robot.input == "acceleration" else "N m (torque)"
    table = Table(title=f"plan: {cfg.name}", show_header=False)
    table.add_column(style="bold")
    table.add_column()
    table.add_row("motion", f"{cfg.motion.start} -> {cfg.motion.goal} (deg; m for a cart), rest to rest")
    table.add_row("duration", f"m T = {t.m} x {t.T:g} s = {t.duration:g} s")
    table.add_row("sampling", f"a = {t.a}, m_S = {t.m_S}, T_S = {t.T_S:g} s, {t.n_sub_intervals} sub-intervals")
    table.add_row("terminal residual", f"{ff.residual:.3e}")
    table.add_row("found by", f"{ff.strategy} ({len(ff.attempts)} attempts, {ff.iterations} iterations)")
    table.add_row("u_hat range", f"{_fmt_range(ff.u_hat)} {unit}")
    table.add_row("|u_hat|", f"{np.linalg.norm(ff.u_hat):.4g} (min-norm stationarity {ff.stationarity:.1e})")
    if cfg.robot.input == "acceleration":
        table.add_row("implied torque", f"{_fmt_range(result.torque_hat)} N m")
    table.add_row("cond(S_j)", f"min {cond.min():.3g}, median {np.median(cond):.3g}, max {cond.max():.3g}")
    table.add_row("cond(S) one-shot", f"{result.initial_gain.condition:.3g}")
    table.add_row("mu_EL", f"{result.mu_EL:g}")
    table.add_row("written", str(out))
    console.print(table)


def main() -> None:
    """Console-script entry point."""
    app(prog_name="underact")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
