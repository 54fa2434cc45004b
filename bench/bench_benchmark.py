"""Benchmark: NO's and LQR's compute per controller sample on the double-pendulum benchmark's swing-ups, against
the sample time T_S.

The shipped configs configs/benchmarks/{pendubot,acrobot}_swingup.yaml (T_S = 2 ms, the plant's step at the
benchmark's 2 ms): NO tracks the swing-up and holds the goal (`no`), or LQR holds it
(`no+lqr`). NO's time is its own statistic (the compiled sample's clock), over the motion's samples and the
hold's; LQR's is the wall time of its step (u = u_g - K (y - x_g), saturated) over the hold's measurements, the
median of ROUNDS passes. Each on the ideal plant, where the plan is exact and NO's iterations stop at once, and
with the noise of the benchmark's robustness protocol at a tenth of its range (velocity noise 0.05 rad/s, torque
noise 0.11 N m), where they work.

    python bench/bench_benchmark.py [--quick] [--json]

``--quick`` plans an easier motion (the torque limit lifted) with the planner's first attempts only, and times
one round.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from harness import QUICK_SWINGUP, Bench

import underact_cli as ua
from underact_cli.config.controllers import CONTROLLERS
from underact_cli.runtime.experiment import controller_model

CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "benchmarks"
ROUNDS = 5
NOISE = ["perturbations.noise.velocity=2.865", "perturbations.torque_noise=0.11", "perturbations.seed=1"]


def _lqr_step_times(config: ua.ExperimentConfig, plan: ua.MotionPlan, y: np.ndarray, rounds: int) -> np.ndarray:
    """Seconds of each of LQR's steps over the measurements ``y`` (the median of ``rounds`` passes)."""
    lqr = CONTROLLERS["lqr"].build(plan, controller_model(config), config.controllers.lqr)
    passes = np.empty((rounds, len(y)))
    for r in range(rounds):
        for k, measured in enumerate(y):
            t0 = time.perf_counter()
            lqr.step(k, measured)
            passes[r, k] = time.perf_counter() - t0
    return np.median(passes, axis=0)


def _row(out: Bench, label: str, seconds: np.ndarray, T_S: float, steps: np.ndarray | None = None) -> None:
    seconds = seconds[np.isfinite(seconds)]
    us = seconds * 1e6
    text = (f"{label:<34} {np.median(us):>9.1f} {np.percentile(us, 99):>9.1f} {us.max():>9.1f} "
            f"{T_S / seconds.max():>10.0f}")
    out.line(text + (f" {np.mean(steps):>7.2f}" if steps is not None else ""))
    key = label.replace(":", "").replace(" ", "_")
    out.figure(f"{key}_median_us", float(np.median(us)))
    out.figure(f"{key}_max_us", float(us.max()))


def main() -> None:
    out = Bench(__doc__)
    rounds = out.pick(ROUNDS, 1)
    out.line(f"{'config / controller / samples':<34} {'median us':>9} {'p99 us':>9} {'max us':>9} "
             f"{'T_S / max':>10} {'steps':>7}")
    planning = QUICK_SWINGUP if out.quick else []
    for robot in ("pendubot", "acrobot"):
        plan = ua.plan(ua.load_config(CONFIGS / f"{robot}_swingup.yaml", planning))
        for label, overrides in (("ideal", []), ("noisy", NOISE)):
            config = ua.load_config(CONFIGS / f"{robot}_swingup.yaml",
                                    ["simulation.controllers=[no, no+lqr]", *planning, *overrides])
            runs = [ua.run_experiment(config, plan).runs for _ in range(rounds)]
            k, T_S = plan.motion_samples, plan.timing.T_S
            compute = np.median([r["no"].statistics["compute_time"] for r in runs], axis=0)
            steps = runs[0]["no"].statistics["iterations"]
            _row(out, f"{robot} {label} no: motion", compute[:k], T_S, steps[:k])
            _row(out, f"{robot} {label} no: hold", compute[k:], T_S, steps[k:])
            held = runs[0]["no+lqr"]
            _row(out, f"{robot} {label} lqr: hold", _lqr_step_times(config, plan, held.y[k:-1], rounds), T_S)
    out.done()


if __name__ == "__main__":
    main()
