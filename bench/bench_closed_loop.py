"""Benchmark: closed-loop figures of the shipped paper configs.

1. Wall time of ``underact simulate`` with FF, EL and NO, as a user runs it
   (a fresh process, compile cache warm, start-up included): planning afresh,
   and reusing a plan file with ``--plan``.
2. The NO controller's compute time per sample against ``T_S``, for the
   config's iteration budget and for 100 LM steps per sample.

    python bench/bench_closed_loop.py
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import underact_cli as ua

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
NAMES = ["paper_vi_a_3link", "paper_vi_b_2link"]


def wall(*args: str) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "underact_cli.cli", *args, "--overwrite"], check=True, capture_output=True)
    return time.perf_counter() - t0


def simulate_wall_times(tmp: Path) -> None:
    print("underact simulate, FF + EL + NO, wall time [s] (fresh process, compile cache warm)")
    print(f"  {'config':<18} {'planning afresh':>16} {'--plan reused':>14}")
    for name in NAMES:
        config = str(CONFIGS / f"{name}.yaml")
        plan_file, out = str(tmp / f"{name}_plan.h5"), str(tmp / f"{name}.h5")
        wall("plan", config, "-o", plan_file)  # also warms the compile cache
        fresh = wall("simulate", config, "-o", out)
        reused = min(wall("simulate", config, "-o", out, "--plan", plan_file) for _ in range(3))
        print(f"  {name:<18} {fresh:>16.2f} {reused:>14.2f}")


def no_compute_times() -> None:
    print("\nNO compute time per sample [ms] against T_S (in-process, one run of the whole motion)")
    print(f"  {'config':<18} {'LM steps':>8} {'median':>8} {'p95':>8} {'max':>8} {'T_S':>6} {'final |e| [deg]':>24}")
    for name in NAMES:
        base = ua.load_config(CONFIGS / f"{name}.yaml")
        plan = ua.plan(base)
        for steps in (base.controllers.no.iterations, 100):
            config = ua.load_config(CONFIGS / f"{name}.yaml", [f"controllers.no.iterations={steps}"])
            run = ua.run_experiment(config, plan, ["no"]).runs["no"]
            ct = run.statistics["compute_time"] * 1e3
            err = np.array2string(np.abs(config.from_si(run.final_error)), precision=2)
            print(f"  {name:<18} {steps:>8} {np.median(ct):>8.2f} {np.percentile(ct, 95):>8.2f} {ct.max():>8.2f} "
                  f"{plan.timing.T_S * 1e3:>6.1f} {err:>24}")


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        simulate_wall_times(Path(tmp))
    no_compute_times()
