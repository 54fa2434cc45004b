"""Benchmark: a 400-point sweep of the VI-B config (EL and NO), serially and on 2 local workers.

Prints points per second for each and the speed-up, measured in the same run;
each figure is the best of ``REPEATS`` runs, serial and parallel interleaved, as
this machine's timing varies by tens of percent from run to run. The machine's
ceiling (pure compiled work alone and on two busy cores) is measured before and
after. Planning the base motion (once per sweep) is
included in both.

    python bench/bench_sweep.py [--quick] [--json]

``--quick``: a 16-point sweep, once each, and a ceiling of 200 evaluations.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import yaml
from harness import Bench

from underact_cli.sweep import load_sweep, run_sweep

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
REPEATS = 3


def _kernel_work(evaluations: int) -> float:
    """CPU-bound work with no I/O, long enough for sustained clocks: ``evaluations`` (20000) evaluations of the
    3-link f^[m_S], A, S [s]."""
    import numpy as np

    import underact_cli as ua
    from underact_cli.core.discretization import DiscreteModel

    config = ua.load_config(CONFIGS / "paper_vi_a_3link.yaml")
    model = DiscreteModel(config.build_robot(), 0.032, 4)
    x0, r = np.zeros(6), np.full((6, 1), 0.1)
    model.rollout(x0, r)
    t0 = time.perf_counter()
    for _ in range(evaluations):
        model.rollout(x0, r)
    return time.perf_counter() - t0


def ceiling(out: Bench, when: str) -> None:
    """How much two busy cores of this machine give for pure compiled work, the sweep's ceiling."""
    from concurrent.futures import ProcessPoolExecutor

    evaluations = out.pick(20000, 200)
    one = _kernel_work(evaluations)
    with ProcessPoolExecutor(2) as pool:
        two = list(pool.map(_kernel_work, [evaluations, evaluations]))
    out.line(f"  ceiling: the same compiled work takes {one:.2f} s alone and {two[0]:.2f} s, {two[1]:.2f} s on two "
             f"busy cores: at most {2 * one / max(two):.2f}x from 2 workers on this machine")
    out.figure(f"ceiling_{when}", 2 * one / max(two))


def main() -> None:
    out = Bench(__doc__)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.yaml"
        grid = {"start": -30, "stop": 30, "num": out.pick(20, 4)}
        path.write_text(yaml.safe_dump({
            "name": "bench_vi_b", "base": str(CONFIGS / "paper_vi_b_2link.yaml"), "controllers": ["el", "no"],
            "axes": [{"key": "perturbations.initial_error.0", "linspace": grid},
                     {"key": "perturbations.initial_error.1", "linspace": grid}]}))
        sweep = load_sweep(path)
        ceiling(out, "before")
        out.line(f"{len(sweep.points)}-point sweep of paper_vi_b_2link, controllers el + no")
        out.line(f"  {'workers':>8} {'wall [s]':>9} {'points/s':>9} {'planning [s]':>13} {'points phase [s]':>17} "
                 f"{'points/s there':>15}")
        runs: dict[int, list[tuple[float, float, float]]] = {1: [], 2: []}
        for repeat in range(out.pick(REPEATS, 1)):  # interleaved, so that a drift of the machine's speed hits both
            for workers in (1, 2):
                marks: list[float] = []
                t0 = time.perf_counter()
                run_sweep(sweep, Path(tmp) / f"out{workers}_{repeat}.h5", workers,
                          on_progress=lambda p: marks.append(time.perf_counter() - t0))
                # marks[0]: before planning; marks[1]: first point done (planning and one point behind)
                runs[workers].append((time.perf_counter() - t0, marks[1], marks[-1] - marks[1]))
        rates, phase_rates = {}, {}
        for workers in (1, 2):
            wall, planning, phase = min(runs[workers])
            rates[workers] = len(sweep.points) / wall
            phase_rates[workers] = (len(sweep.points) - 1) / min(r[2] for r in runs[workers])
            out.line(f"  {workers:>8} {wall:>9.1f} {rates[workers]:>9.2f} {planning:>13.1f} {phase:>17.1f} "
                     f"{phase_rates[workers]:>15.2f}")
            out.figure(f"points_per_second_{workers}_workers", rates[workers])
        pairs = ", ".join(f"{one[0] / two[0]:.2f}x" for one, two in zip(runs[1], runs[2]))
        out.line(f"  speed-up of 2 workers: {rates[2] / rates[1]:.2f}x in all (best against best; run by run "
                 f"{pairs}), {phase_rates[2] / phase_rates[1]:.2f}x once the base motion is planned")
        out.figure("speed_up_2_workers", rates[2] / rates[1])
        ceiling(out, "after")
    out.done()


if __name__ == "__main__":
    main()
