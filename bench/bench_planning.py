"""Benchmark: ``underact plan`` on every shipped config and reference arm, as a user runs it.

A fresh process per plan (compile cache warm, start-up included), the default settings, the
machine's cores. Printed per config: the wall time (best and worst of the repeats, the configs
interleaved so that machine drift hits all of them), ``|u_hat|``, its stationarity, the number of
attempts and whether the wide search was needed. The planning budget is ``underact plan`` on VI-A
within 10 s warm on 2 cores.

    python bench/bench_planning.py [--repeats N] [--quick] [--json]

``--quick`` plans the paper's two configs once each, with their first attempts only.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np
from harness import FIRST_ATTEMPTS, Bench

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = sorted((ROOT / "configs").glob("*.yaml")) + sorted((ROOT / "tests" / "data" / "arms").glob("*.yaml"))
#: ``--quick``: the paper's configs, their first attempts only.
QUICK_CONFIGS = [ROOT / "configs" / "paper_vi_b_2link.yaml", ROOT / "configs" / "paper_vi_a_3link.yaml"]
QUICK_PLANNING = [word for override in FIRST_ATTEMPTS for word in ("--set", override)]


def plan_once(config: Path, out: Path, overrides: list[str]) -> float:
    """Wall time of one ``underact plan``; a failed plan leaves no file (its row says so)."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "underact_cli", "plan", str(config), "-o", str(out), "--overwrite",
                    *overrides], capture_output=True, env=_without_plan_cache())
    return time.perf_counter() - t0


def _without_plan_cache() -> dict[str, str]:
    from underact_cli.runtime.plan_cache import ENVIRONMENT

    return {k: v for k, v in os.environ.items() if k != ENVIRONMENT}


def main() -> None:
    out = Bench(__doc__, lambda parser: parser.add_argument("--repeats", type=int, default=2,
                                                            help="plans of each config (default 2)"))
    configs, overrides = (QUICK_CONFIGS, QUICK_PLANNING) if out.quick else (CONFIGS, [])
    repeats = 1 if out.quick else out.args.repeats
    out.line("underact plan, defaults" + (", first attempts only" if out.quick else ""))
    with tempfile.TemporaryDirectory() as tmp:
        outs = {c.stem: Path(tmp) / f"{c.stem}.h5" for c in configs}
        plan_once(configs[0], outs[configs[0].stem], overrides)  # warms the compile cache
        times: dict[str, list[float]] = {c.stem: [] for c in configs}
        for _ in range(repeats):
            for config in configs:
                times[config.stem].append(plan_once(config, outs[config.stem], overrides))
        out.line(f"  {'config':<26} {'wall [s]':>14} {'|u_hat|':>10} {'stationarity':>13} {'attempts':>9} "
                 f"{'wide':>5}")
        for config in configs:
            t = times[config.stem]
            out.figure(f"plan_seconds_{config.stem}", min(t))
            if not outs[config.stem].exists():
                out.line(f"  {config.stem:<26} {min(t):>6.2f}-{max(t):<7.2f} {'planning failed':>35}")
                out.figure(f"plan_norm_{config.stem}", None)
                continue
            with h5py.File(outs[config.stem]) as f:
                g = f["plan"]
                strategies = [s.decode() for s in g["attempts/strategy"][()]]
                wide = any(s.startswith("wide search") for s in strategies)
                norm = float(np.linalg.norm(g["u_hat"][()]))
                out.line(f"  {config.stem:<26} {min(t):>6.2f}-{max(t):<7.2f} {norm:>10.5g} "
                         f"{g.attrs['stationarity']:>13.1e} {len(strategies):>9} {'yes' if wide else 'no':>5}")
                out.figure(f"plan_norm_{config.stem}", norm)
    out.done()


if __name__ == "__main__":
    main()
