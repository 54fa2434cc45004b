"""Benchmark: the exported C NO against the numba NO, compute time per controller sample.

VI-A (the 3-link arm, m_S = 6): the closed-loop run's measurements are replayed through both
controllers, with 10 and with 100 LM steps per sample, interleaved, three rounds each. One sample
is a whole ``step``: the output, the prediction ``f(y_k, u_k)`` and the LM iterations for the next
input. The C is compiled as the exported README says (``cc -std=c99 -O2``).

    python bench/bench_export.py [--quick] [--json]
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from harness import Bench

import underact_cli as ua
from underact_cli.export import export_controller
from underact_cli.runtime.experiment import make_controller, run_experiment
from underact_cli.storage import save_simulation

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "paper_vi_a_3link.yaml"
ROUNDS = 3

#: Times NO's output and preparation (ua_no_step's halves) at every sample of the replayed motion, `runs` times;
#: prints the per-sample median [us]
#: and the mean LM steps.
HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "ua_controller.h"

static double y[UA_N_SAMPLES][UA_NX], dt[UA_N_SAMPLES * 64];

static int by_value(const void *a, const void *b)
{
    const double x = *(const double *)a, z = *(const double *)b;
    return (x > z) - (x < z);
}

int main(int argc, char **argv)
{
    static ua_state s;
    struct timespec t0, t1;
    double u[UA_NU], sample;
    long steps = 0;
    int k, i, run, runs = atoi(argv[2]), n = 0;
    for (k = 0; k < UA_N_SAMPLES; ++k)
        for (i = 0; i < UA_NX + 1; ++i)
            if (scanf("%lf", i == 0 ? &sample : &y[k][i - 1]) != 1)
                return 1;
    for (run = 0; run < runs; ++run) {
        ua_init(&s);
        s.no_iterations = atoi(argv[1]);
        for (k = 0; k < UA_N_SAMPLES; ++k) {
            clock_gettime(CLOCK_MONOTONIC, &t0);
            if (ua_no_output(&s, k, y[k], u) != UA_OK)
                return 1;
            if (k == 0)
                steps += s.no_last.iterations; /* the solve of sample 0 */
            if (ua_no_prepare(&s) != UA_OK)
                return 1;
            clock_gettime(CLOCK_MONOTONIC, &t1);
            dt[n++] = (t1.tv_sec - t0.tv_sec) * 1e6 + (t1.tv_nsec - t0.tv_nsec) * 1e-3;
            if (k + 1 < UA_N_SAMPLES)
                steps += s.no_last.iterations; /* the solve of sample k + 1 */
        }
    }
    qsort(dt, n, sizeof *dt, by_value);
    printf("%.3f %.2f\n", dt[n / 2], (double)steps / n);
    return 0;
}
"""


def numba_no(config_path: Path, motion_plan, y: np.ndarray, iterations: int, runs: int = 3) -> tuple[float, float]:
    """Median wall time of one NO step [us] over ``runs`` runs and the mean LM steps per sample."""
    config = ua.load_config(config_path, [f"controllers.no.iterations={iterations}"])
    times, steps = [], []
    for _ in range(runs):
        controller = make_controller("no", config, motion_plan)
        controller.warm_up()
        for k in range(len(y)):
            t0 = time.perf_counter()
            controller.step(k, y[k])
            times.append(time.perf_counter() - t0)
        steps.append(controller.statistics()["iterations"].mean())
    return float(np.median(times) * 1e6), float(np.mean(steps))


def c_no(harness: Path, lines: str, iterations: int, runs: int = 3) -> tuple[float, float]:
    """Median time of one C NO step [us] over ``runs`` runs of the harness and the mean LM steps per sample."""
    out = subprocess.run([str(harness), str(iterations), str(runs)], input=lines, capture_output=True, text=True,
                         check=True).stdout.split()
    return float(out[0]), float(out[1])


def no_harness(config_path: Path, folder: Path):
    """The config's plan, its NO closed loop's measurements ``y`` (as the harness reads them: ``lines``) and
    the exported C NO compiled with the timing harness: ``(config, motion_plan, y, harness, lines)``."""
    config = ua.load_config(config_path)
    motion_plan = ua.plan(config)
    result = run_experiment(config, motion_plan, ["no"])
    y = result.runs["no"].y[:-1]
    lines = "".join(f"{k} " + " ".join(repr(float(v)) for v in row) + "\n" for k, row in enumerate(y))
    save_simulation(folder / "run.h5", config, str(config_path), motion_plan, result.plant, result.x0,
                    list(result.runs.values()))
    export_controller(folder / "run.h5", "c", folder / "c")
    (folder / "c" / "bench_no.c").write_text(HARNESS)
    harness = folder / "c" / "bench_no"
    sources = [str(p) for p in (folder / "c").glob("*.c") if p.name != "ua_example.c"]
    subprocess.run([shutil.which("cc") or "cc", "-std=c99", "-O2", *sources, "-lm", "-o", str(harness)],
                   check=True)
    return config, motion_plan, y, harness, lines


def main() -> None:
    out = Bench(__doc__)
    rounds, runs = out.pick(ROUNDS, 1), out.pick(3, 1)
    with tempfile.TemporaryDirectory() as tmp:
        config, motion_plan, y, harness, lines = no_harness(CONFIG, Path(tmp))
        cc = subprocess.run(["cc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
        out.line(f"{cc}; VI-A, {len(y)} samples of T_S = {config.build_timing().T_S * 1e3:g} ms, "
                 f"median of {rounds} rounds")
        out.line(f"{'LM steps':>9} {'numba NO [us]':>14} {'C NO [us]':>10} {'numba / C':>10} {'steps/sample':>13}")
        for iterations in (10, 100):
            numba, c = [], []
            for _ in range(rounds):  # interleaved
                numba.append(numba_no(CONFIG, motion_plan, y, iterations, runs))
                c.append(c_no(harness, lines, iterations, runs))
            t_numba, t_c = np.median([t for t, _ in numba]), np.median([t for t, _ in c])
            out.line(f"{iterations:>9} {t_numba:>14.0f} {t_c:>10.0f} {t_numba / t_c:>10.1f} "
                     f"{numba[0][1]:>6.2f} / {c[0][1]:.2f}")
            out.figure(f"numba_no_us_{iterations}_steps", float(t_numba))
            out.figure(f"c_no_us_{iterations}_steps", float(t_c))
            out.figure(f"numba_over_c_{iterations}_steps", float(t_numba / t_c))
    out.done()


if __name__ == "__main__":
    main()
