"""Benchmark: ``underact plan`` on every shipped config and reference arm, as a user runs it.

A fresh process per plan (compile cache warm, start-up included), the default settings, the
machine's cores. Printed per config: the wall time (best and worst of the repeats, the configs
interleaved so that machine drift hits all of them), ``|u_hat|``, its stationarity, the number of
attempts and whether the wide search was needed. The planning budget is ``underact plan`` on VI-A
within 10 s warm on 2 cores.

    python bench/bench_planning.py [REPEATS]
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = sorted((ROOT / "configs").glob("*.yaml")) + sorted((ROOT / "tests" / "data" / "arms").glob("*.yaml"))


def plan_once(config: Path, out: Path) -> float:
    """Wall time of one ``underact plan``; a failed plan leaves no file (its row says so)."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "underact_cli.cli", "plan", str(config), "-o", str(out),
                    "--overwrite"],
                   capture_output=True)
    return time.perf_counter() - t0


def main() -> None:
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 2
    print(f"underact plan, defaults; {date.today()}, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as tmp:
        outs = {c.stem: Path(tmp) / f"{c.stem}.h5" for c in CONFIGS}
        plan_once(CONFIGS[0], outs[CONFIGS[0].stem])  # warms the compile cache
        times: dict[str, list[float]] = {c.stem: [] for c in CONFIGS}
        for _ in range(repeats):
            for config in CONFIGS:
                times[config.stem].append(plan_once(config, outs[config.stem]))
        print(f"  {'config':<26} {'wall [s]':>14} {'|u_hat|':>10} {'stationarity':>13} {'attempts':>9} {'wide':>5}")
        for config in CONFIGS:
            t = times[config.stem]
            if not outs[config.stem].exists():
                print(f"  {config.stem:<26} {min(t):>6.2f}-{max(t):<7.2f} {'planning failed':>35}")
                continue
            with h5py.File(outs[config.stem]) as f:
                g = f["plan"]
                strategies = [s.decode() for s in g["attempts/strategy"][()]]
                wide = any(s.startswith("wide search") for s in strategies)
                print(f"  {config.stem:<26} {min(t):>6.2f}-{max(t):<7.2f} {np.linalg.norm(g['u_hat'][()]):>10.5g} "
                      f"{g.attrs['stationarity']:>13.1e} {len(strategies):>9} {'yes' if wide else 'no':>5}")


if __name__ == "__main__":
    main()
