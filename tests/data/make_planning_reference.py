"""Writes ``planning_reference.json``: the best local minimum-norm solutions an exhaustive search finds.

For every shipped config and every reference arm of ``tests/data/arms/``, the planner runs from many
seeded random starts at three scales (0.3, 1 and 3 times its own start scale), each followed by a long
search (30 rounds of hops from the best and random starts, none cut short), and the distinct local
solutions of all converged attempts are kept. The suite checks that a default ``underact plan`` finds
the best of them (to 0.1 %). Run once, after a change of the model or the planner's solution set (names of
configs or arms as
arguments redo only those):

    python tests/data/make_planning_reference.py [NAME ...]
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import underact_cli as ua
from underact_cli.core.planning import MotionProblem, local_solutions, start_scale
from underact_cli.runtime.workers import worker_pool

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = sorted((ROOT / "configs").glob("*.yaml")) + sorted((ROOT / "tests" / "data" / "arms").glob("*.yaml"))
STARTS = {"paper_vi_a_3link": 40, "four_link_three_passive": 40}  # per scale; the rest take DEFAULT_STARTS
DEFAULT_STARTS = 60
SCALES = (0.3, 1.0, 3.0)
SEARCH = {"search_rounds": 30, "patience": 30, "time_budget": 1e9}
#: Arms whose attempts need the wide search's iterations from the first start on.
LONG = {"four_link_three_passive": {"max_iterations": 1000, "search_rounds": 12, "patience": 12}}


def search(path: Path, pool) -> dict:
    config = ua.load_config(path)
    robot, timing = config.build_robot(), config.build_timing()
    sigma = start_scale(robot, timing, config.q_start, config.q_goal)
    starts = STARTS.get(config.name, DEFAULT_STARTS)
    attempts, t0 = [], time.perf_counter()
    for k, scale in enumerate(SCALES):
        settings = replace(config.planning.settings(), random_starts=starts, seed=1000 + k, start_scale=scale * sigma,
                           **{**SEARCH, **LONG.get(config.name, {})})
        try:
            attempts += ua.plan_feedforward(robot, timing, config.q_start, config.q_goal, settings, pool.map).attempts
        except ua.PlanningError:
            pass
    converged = [a for a in attempts if a.converged]
    solutions = local_solutions(MotionProblem.rest_to_rest(robot, timing, config.q_start, config.q_goal), converged)
    return {"attempts": len(attempts), "converged": len(converged), "seconds": round(time.perf_counter() - t0, 1),
            "solutions": [{"norm": s.norm, "attempts": s.attempts, "peak_input": s.peak_input} for s in solutions[:10]],
            "max_stationarity": max((a.stationarity for a in converged), default=None)}


def main() -> None:
    only = set(sys.argv[1:])  # names to redo; the others keep their stored result
    target = Path(__file__).with_name("planning_reference.json")
    previous = json.loads(target.read_text())["configs"] if only and target.exists() else {}
    out = {"command": "python tests/data/make_planning_reference.py", "scales": SCALES, "search": SEARCH,
           "long": LONG, "configs": {}}
    with worker_pool(2) as pool:
        for path in CONFIGS:
            if only and path.stem not in only:
                out["configs"][path.stem] = previous[path.stem]
                continue
            out["configs"][path.stem] = search(path, pool)
            print(path.stem, out["configs"][path.stem]["solutions"][:3], file=sys.stderr)
    target.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {target}")


if __name__ == "__main__":
    main()
