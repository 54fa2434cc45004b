"""``underact score SWEEP``: a robustness sweep's score by the double-pendulum benchmark's rules
(:mod:`~underact_cli.core.robustness`), per controller, as a table, JSON or CSV."""

from __future__ import annotations

import csv
import io
import json
from importlib import resources
from pathlib import Path
from typing import Any

from rich.table import Table

from ..config.sweep import SweepConfig
from ..core import robustness as rb
from ..errors import UnderactError
from ..storage.sweeps import SweepData, read_sweep


def sweep_scores(data: SweepData, controller: str | None) -> dict[str, tuple[dict[str, float], float]]:
    """Per controller (``controller`` alone where given), its groups' scores and its robustness score.

    Raises
    ------
    UnderactError
        Where the sweep is not one of axes stepped alone, has points not run, or lacks the controller.
    """
    source = data.path
    try:
        tested = SweepConfig.model_validate(data.sweep).tested_values()
    except ValueError as err:
        raise UnderactError(f"{source}: {err}; this one is a grid") from None
    missing = int((~data.done).sum())
    if missing:
        raise UnderactError(f"{source}: {missing} of its {len(data.done)} points have not run; complete it with "
                            "underact sweep --resume first")
    names = list(data.controllers)
    if controller is not None:
        if controller not in data.controllers:
            raise UnderactError(f"--controller: {source} holds no run of {controller!r}; it holds "
                                f"{', '.join(names)}")
        names = [controller]
    return {name: rb.robustness_scores({group: [[bool(data.controllers[name]["success"][i]) for i in value]
                                                for value in values] for group, values in tested.items()})
            for name in names}


def render_robustness(scores: dict[str, tuple[dict[str, float], float]], fmt: str, title: str) -> str | Table:
    """The scores as a rich table (per cent, as the leaderboard shows them), JSON or CSV (fractions)."""
    groups = list(next(iter(scores.values()))[0])
    if fmt == "json":
        return json.dumps({name: {"groups": g, "robustness": overall} for name, (g, overall) in scores.items()},
                          indent=2) + "\n"
    if fmt == "csv":
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(["controller", *groups, "robustness"])
        writer.writerows([name, *(repr(g[k]) for k in groups), repr(overall)] for name, (g, overall) in scores.items())
        return out.getvalue()
    table = Table(title=title, title_justify="left", caption_justify="left",
                  caption="a value passes where more than half of its runs succeed; a group's score is the share "
                          "of its values passing, the robustness score their mean")
    table.add_column("controller", justify="left")
    for group in groups:
        table.add_column(rb.HEADINGS.get(group, f"{group} [%]"), justify="right")
    table.add_column("robustness", justify="right")
    for name, (g, overall) in scores.items():
        table.add_row(name, *(f"{100 * g[k]:.1f}" for k in groups), f"{overall:.3f}")
    return table


#: The robots of the benchmark's robustness leaderboard v2 whose published entries ``--published`` adds.
PUBLISHED_ROBOTS = ("pendubot", "acrobot")


def published_scores(robot: str) -> dict[str, tuple[dict[str, float], float]]:
    """The published entries of the benchmark's robustness leaderboard v2 for ``robot`` (pendubot or acrobot):
    per entry its groups' scores and its robustness score, as the leaderboard publishes them
    (``published_robustness.json``, its source named there).

    Raises
    ------
    UnderactError
        For another robot.
    """
    if robot not in PUBLISHED_ROBOTS:
        raise UnderactError(f"--published: expected one of {', '.join(PUBLISHED_ROBOTS)} (got {robot!r})")
    table = json.loads(resources.files(__package__).joinpath("published_robustness.json").read_text())
    return {f"{entry} (published)": (scores["groups"], scores["robustness"])
            for entry, scores in table[robot].items()}


def score_sweep(path: Path, controller: str | None, fmt: str, ignored: dict[str, Any],
                published: str | None = None) -> str | Table:
    """``underact score SWEEP``: its rendered robustness scores, with ``published``'s entries
    (:func:`published_scores`) below; ``ignored`` the options that are a run's (each given one is an error)."""
    given = [option for option, value in ignored.items() if value is not None]
    if given:
        raise UnderactError(f"{given[0]}: {path} is a sweep file, scored by the robustness rules; "
                            f"{given[0]} is for a run")
    data = read_sweep(path)
    scores = sweep_scores(data, controller)
    if published is not None:
        theirs = published_scores(published)
        groups = set(next(iter(scores.values()))[0])
        if set(next(iter(theirs.values()))[0]) != groups:
            raise UnderactError(f"--published: {path}'s groups ({', '.join(sorted(groups))}) are not the "
                                "leaderboard's; --published is for the benchmark's own protocol")
        scores |= theirs
    return render_robustness(scores, fmt, f"robustness of {data.attrs.get('name', path.stem)}")
