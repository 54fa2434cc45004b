"""Benchmark: the wall time per controller sample of a closed loop with every lab perturbation on against the
same loop without.

VI-A (3 links, 180 samples) and VI-B (2 links, 72 samples), FF, EL and NO: each run once with the ideal plant
and once with encoders, the filtered velocity estimate, measurement and input delays, motor lag and gain,
torque noise and pushes, interleaved, the median of ROUNDS each. A perturbed run may diverge and stop early
(the column ``stops`` gives the sample): the time is per sample run. The ratio is with over without. FF's
inputs do not depend on what it measures, so where both of its runs go the whole way the ratio is the lab's
own cost; EL and NO do other work under the lab (NO other LM steps: ``steps`` per sample, without / with), on
the estimate of the state estimator that such sensing turns on (``estimator.kind: auto``), in the Python loop.

    python bench/bench_lab.py [--quick] [--json]
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from harness import Bench

import underact_cli as ua
from underact_cli.runtime.experiment import build_plant, initial_state, make_controller

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
ROUNDS = 15
#: Every lab perturbation.
LAB = ["perturbations.encoder.counts_per_rev=16384", "perturbations.velocity.estimate=filtered",
       "perturbations.velocity.cutoff=15", "perturbations.delay.measurement=0.002",
       "perturbations.delay.input=0.002", "perturbations.motor.time_constant=0.002", "perturbations.motor.gain=0.98",
       "perturbations.torque_noise=0.01", "perturbations.pushes.count=1", "perturbations.pushes.amplitude=[0.01, 0.02]"]


def _run(config: ua.ExperimentConfig, plan: ua.MotionPlan, controller: str) -> tuple[float, int, float]:
    """Seconds per sample run, the sample at which the run stopped (-1: none), LM steps per sample."""
    plant, x0 = build_plant(config), initial_state(config, plan)
    start = time.perf_counter()
    run = ua.simulate(plan, make_controller(controller, config, plan), plant, x0)
    seconds = time.perf_counter() - start
    iterations = run.statistics.get("iterations")  # NO's; an estimated run also keeps its estimates there
    steps = float(np.nanmean(iterations[:run.diverged_at])) if iterations is not None else 0.0
    return seconds / (run.diverged_at if run.diverged else plan.timing.n_samples), run.diverged_at, steps


def main() -> None:
    out = Bench(__doc__)
    out.line(f"{'config':<18} {'controller':<10} {'ideal [us]':>10} {'lab [us]':>9} {'ratio':>6} {'stops':>11} "
             f"{'steps':>11}  per sample")
    for name in ("paper_vi_a_3link.yaml", "paper_vi_b_2link.yaml"):
        ideal = ua.load_config(CONFIGS / name)
        lab = ua.load_config(CONFIGS / name, LAB)
        plan = ua.plan(ideal)
        for controller in ("ff", "el", "no"):
            times: dict[str, list[float]] = {"ideal": [], "lab": []}
            runs = {}
            for _ in range(out.pick(ROUNDS, 1)):
                for label, config in (("ideal", ideal), ("lab", lab)):
                    seconds, *runs[label] = _run(config, plan, controller)
                    times[label].append(seconds)
            a, b = (float(np.median(times[k])) for k in ("ideal", "lab"))
            stops = "/".join(str(runs[k][0]) for k in ("ideal", "lab"))
            steps = "/".join(f"{runs[k][1]:.1f}" for k in ("ideal", "lab"))
            out.line(f"{ideal.name:<18} {controller:<10} {a * 1e6:>10.0f} {b * 1e6:>9.0f} {b / a:>6.3f} "
                     f"{stops:>11} {steps:>11}")
            out.figure(f"lab_over_ideal_{controller}_{ideal.name}", b / a)
            out.figure(f"ideal_us_per_sample_{controller}_{ideal.name}", a * 1e6)
    out.done()


if __name__ == "__main__":
    main()
