"""Benchmark: closed-loop figures of the shipped paper configs.

1. Wall time of ``underact simulate`` with FF, EL and NO, as a user runs it
   (a fresh process, compile cache warm, start-up included): planning afresh,
   and reusing a plan file with ``--plan``.
2. The NO controller's compute time per sample against ``T_S``, for the
   config's iteration budget and for 100 LM steps per sample.

    python bench/bench_closed_loop.py [--quick] [--json]
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from harness import Bench

import underact_cli as ua

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
NAMES = ["paper_vi_a_3link", "paper_vi_b_2link"]


def wall(*args: str) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "underact_cli", *args, "--overwrite"], check=True, capture_output=True)
    return time.perf_counter() - t0


def simulate_wall_times(tmp: Path, out: Bench) -> None:
    out.line("underact simulate, FF + EL + NO, wall time [s] (fresh process, compile cache warm)")
    out.line(f"  {'config':<18} {'planning afresh':>16} {'--plan reused':>14}")
    for name in NAMES:
        config = str(CONFIGS / f"{name}.yaml")
        plan_file, result = str(tmp / f"{name}_plan.h5"), str(tmp / f"{name}.h5")
        wall("plan", config, "-o", plan_file)  # also warms the compile cache
        fresh = wall("simulate", config, "-o", result)
        reused = min(wall("simulate", config, "-o", result, "--plan", plan_file) for _ in range(out.pick(3, 1)))
        out.line(f"  {name:<18} {fresh:>16.2f} {reused:>14.2f}")
        out.figure(f"simulate_seconds_{name}", fresh)
        out.figure(f"simulate_plan_reused_seconds_{name}", reused)


def no_compute_times(out: Bench) -> None:
    out.line("\nNO compute time per sample [ms] against T_S (in-process, one run of the whole motion)")
    out.line(f"  {'config':<18} {'LM steps':>8} {'median':>8} {'p95':>8} {'max':>8} {'T_S':>6} "
             f"{'final |e| [deg]':>24}")
    for name in NAMES:
        base = ua.load_config(CONFIGS / f"{name}.yaml")
        plan = ua.plan(base)
        for label, steps in (("config", base.controllers.no.iterations), ("100", 100)):
            config = ua.load_config(CONFIGS / f"{name}.yaml", [f"controllers.no.iterations={steps}"])
            run = ua.run_experiment(config, plan, ["no"]).runs["no"]
            ct = run.statistics["compute_time"] * 1e3
            err = np.array2string(np.abs(config.from_si(run.final_error)), precision=2)
            out.line(f"  {name:<18} {steps:>8} {np.median(ct):>8.2f} {np.percentile(ct, 95):>8.2f} "
                     f"{ct.max():>8.2f} {plan.timing.T_S * 1e3:>6.1f} {err:>24}")
            out.figure(f"no_compute_median_ms_{name}_{label}_steps", float(np.median(ct)))
            out.figure(f"no_compute_max_ms_{name}_{label}_steps", float(ct.max()))


if __name__ == "__main__":
    bench = Bench(__doc__)
    with tempfile.TemporaryDirectory() as tmp:
        simulate_wall_times(Path(tmp), bench)
    no_compute_times(bench)
    bench.done()
