"""Benchmark: how planning's cost grows with the motion's length ``timing.m``.

For the paper's 2-link (VI-B) and 3-link (VI-A) configs with ``--set timing.m=M``: the time of one
rollout of the whole motion with its Jacobians at ``u = 0`` (one Levenberg-Marquardt iteration's
model work), and from it the estimated time of one minimum-norm (KKT) iteration, which takes one
rollout per free input (``m n_u - 2n``). The RK4 steps of that iteration are what the config's
size bound counts (``MAX_ITERATION_STEPS``, docs/planning.md).

    python bench/bench_planning_size.py [--quick] [--json]

``--quick`` times each length once, for the lengths up to 300.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from harness import Bench

import underact_cli as ua
from underact_cli.core.planning import MAX_ITERATION_STEPS, iteration_steps

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
LENGTHS = (30, 100, 300, 1000)


def rollout_time(model: ua.DiscreteModel, block_len: int, x0: np.ndarray, u: np.ndarray, least: int = 3) -> float:
    """Mean wall time of one rollout with Jacobians [s] over at least half a second and ``least`` runs (after a
    warm-up); ``least = 1``: one run."""
    model.rollout(x0, u, block_len)
    runs, start = 0, time.perf_counter()
    while (least > 1 and time.perf_counter() - start < 0.5) or runs < least:
        model.rollout(x0, u, block_len)
        runs += 1
    return (time.perf_counter() - start) / runs


def main() -> None:
    out = Bench(__doc__)
    out.line(f"{'config':<22} {'m':>5} {'rollout':>10} {'KKT iteration':>14} {'RK4 steps':>14}  within the bound")
    for name in ("paper_vi_b_2link.yaml", "paper_vi_a_3link.yaml"):
        config = ua.load_config(CONFIGS / name)
        robot, shipped = config.build_robot(), config.build_timing()
        x0 = np.concatenate([config.q_start, np.zeros(robot.n)])
        for m in LENGTHS[:3] if out.quick else LENGTHS:  # set on the time grid: the config refuses lengths
            # beyond the bound
            timing = ua.Timing(shipped.T, m, shipped.a, shipped.m_S, shipped.substeps)
            model = ua.DiscreteModel(robot, timing.T_S, timing.substeps)
            t = rollout_time(model, timing.samples_per_T, x0, np.zeros((m, robot.n_u)), out.pick(3, 1))
            steps = iteration_steps(timing, robot.n_u)
            out.line(f"{name:<22} {m:>5} {t * 1e3:>8.1f} ms {t * (m * robot.n_u - 2 * robot.n):>12.2f} s "
                     f"{steps:>14,}  {'yes' if steps <= MAX_ITERATION_STEPS else 'no'}")
            out.figure(f"rollout_ms_{config.name}_m{m}", t * 1e3)
    out.done()


if __name__ == "__main__":
    main()
