"""Benchmark: planning the pendubot's swing-up at sample times down to the plant's 2 ms.

The shipped benchmark config (`configs/benchmarks/pendubot_swingup.yaml`, its weights) with the swing-up's
1.5 s cut into values every ``T`` (ZOH or first-order hold, the controllers' ``T_S = 2 ms``): the search plans
30 values (``planning.search_values``, 50 ms each), the weighted problem goes on from its plan to the ``m``
values of ``T``. Printed per ``T``: the search's time, the weighted solve's time and iterations, its
stationarity and objective. The wall times are the planner's on this machine, counted work (iterations) ends
every search.

    python bench/bench_planning_fine.py [--quick] [--json]

``--quick``: ``T = 50 ms`` and ``10 ms`` alone, with the search's rounds left out.
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

from harness import Bench

import underact_cli as ua
from underact_cli.core.planning import search_plan, search_timing, smoothing_problem, weighted_plan

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "benchmarks" / "pendubot_swingup.yaml"
#: (T [s], m, hold): the same 1.5 s at finer knots.
GRIDS = ((0.05, 30, "first"), (0.01, 150, "first"), (0.002, 750, "zero"))


def main() -> None:
    out = Bench(__doc__)
    overrides = ["timing.m_S=25", "timing.m=30", "planning.search_values=30"]
    if out.quick:
        overrides.append("planning.search_rounds=0")
    config = ua.load_config(CONFIG, overrides)
    robot, limits, settings = config.build_robot(), config.build_limits(), config.planning.settings()
    coarse = config.build_timing()
    start = time.perf_counter()
    searched = search_plan(robot, search_timing(coarse, settings), config.q_start, config.q_goal, settings,
                           limits=limits)
    search_s = time.perf_counter() - start
    out.line(f"search: 30 values of 50 ms, {search_s:.1f} s, |u| {float((searched.u_hat**2).sum())**0.5:.4g}")
    out.figure("search_s", search_s)
    out.line(f"{'T':>7} {'m':>5} {'hold':>6} {'solve':>9} {'iterations':>11} {'stationarity':>13} {'objective':>10}")
    for T, m, hold in GRIDS[:2] if out.quick else GRIDS:
        timing = ua.Timing(T, m, 1, round(T / coarse.T_S), 1, hold)
        fine = replace(settings, search_values=30)
        problem = smoothing_problem(robot, timing, config.q_start, config.q_goal, fine, limits)
        assert problem is not None
        start = time.perf_counter()
        plan = weighted_plan(problem, searched, fine, search_timing(timing, fine))
        solve_s = time.perf_counter() - start
        last = plan.attempts[-1]
        out.line(f"{T * 1e3:>5.0f}ms {m:>5} {hold:>6} {solve_s:>7.1f} s {last.iterations:>11} "
                 f"{plan.stationarity:>13.1e} {plan.objective:>10.4g}")
        out.figure(f"solve_s_T{T * 1e3:.0f}ms", solve_s)
        out.figure(f"stationarity_T{T * 1e3:.0f}ms", plan.stationarity)
        out.figure(f"objective_T{T * 1e3:.0f}ms", plan.objective)
    out.done()


if __name__ == "__main__":
    main()
