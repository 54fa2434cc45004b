"""Writes ``shipped_results.json``: the final errors of every shipped config and sweep.

The suite (``tests/test_shipped_results.py``) checks that the code still gives these results.
Regenerate them, after a change that is meant to change results, with

    python tests/data/make_shipped_results.py [SWEEP ...]                        # final errors
    python tests/data/make_shipped_results.py sensitivity [CONTROLLER ...] [SWEEP ...]  # rounding sensitivity

(naming shipped sweeps by their file's stem records those alone and keeps the rest as recorded).

The first runs the command line as a user does: ``underact simulate`` of every shipped config with
every controller, and ``underact sweep`` of every shipped sweep, and reads the final errors [deg; m
for a cart] from the files written.

The second measures, for every sweep point and online controller (NO, NMPC; the ones named, else every
one), how far its final error moves under rounding: when the plan changes at the level of rounding
(``u_hat`` scaled by ``1 + k 1e-15``, k = -2, 1, 3, its trajectory and gains recomputed), and when the
sweep runs as on another processor (``tests/another_processor.py``: other BLAS kernels and libm
variants, which also reach a solver's own linear algebra). Where an online controller iterates on a
problem whose minimum is not unique (large errors that a sub-interval cannot remove) or stops at an
iteration cap, its result moves by far more than the printed digits under such changes; the suite
allows those points the larger of the two spreads, and of the spreads recorded on earlier machines.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import h5py
import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[2]
CONTROLLERS = "ff,el,el_initial,no"


def underact(*args: str, env: dict[str, str] | None = None) -> None:
    subprocess.run([sys.executable, "-m", "underact_cli", *args], check=True, capture_output=True, env=env)


def degrees(is_angle: list[bool], values: np.ndarray) -> list[float]:
    """Per joint: degrees for an angle, metres for the cart."""
    return [float(np.degrees(v)) if angle else float(v) for v, angle in zip(values, is_angle)]


CONFIGS = sorted((ROOT / "configs").glob("*.yaml"))
#: Sweeps that are benchmarks, too large for the suite: roc_vi_b_fine is roc_vi_b's motion and controllers on
#: a 100 x 100 grid (bench/bench_limits.py times it; the suite validates its points, tests/test_sweep.py).
BENCHMARKS = {"roc_vi_b_fine"}
SWEEPS = sorted(p for p in (ROOT / "configs" / "sweeps").glob("*.yaml") if p.stem not in BENCHMARKS)


def config_result(config: Path, tmp: Path) -> dict:
    """``|u_hat|`` and every controller's final errors of one shipped config, simulated into ``tmp``."""
    path = tmp / f"{config.stem}.h5"
    underact("simulate", str(config), "--controllers", CONTROLLERS, "-o", str(path))
    with h5py.File(path, "r") as f:
        n = f["plan/x_start"].shape[0] // 2
        angle = [False, True] if yaml.safe_load(f["config"][()])["robot"]["kind"] == "cart_pole" else [True] * n
        return {"u_hat_norm": float((f["plan/u_hat"][()] ** 2).sum() ** 0.5),
                "final_errors": {c: degrees(angle, f[f"runs/{c}/final_error"][()]) for c in f["runs"]}}


def sweep_result(sweep: Path, tmp: Path, env: dict[str, str] | None = None) -> dict:
    """Every point's final errors per controller of one shipped sweep, run into ``tmp`` (in the environment
    ``env``, else this one)."""
    path = tmp / f"{sweep.stem}.h5"
    path.unlink(missing_ok=True)
    underact("sweep", str(sweep), "-o", str(path), "-j", "2", env=env)
    with h5py.File(path, "r") as f:
        points = f["points"]
        return {c: points[f"{c}/final_error"][()].tolist() for c in points if isinstance(points[c], h5py.Group)}


def collect(tmp: Path) -> dict:
    """Every shipped config's and sweep's final errors, run by the command line into ``tmp``."""
    return {"configs": {c.stem: config_result(c, tmp) for c in CONFIGS},
            "sweeps": {s.stem: sweep_result(s, tmp) for s in SWEEPS}}


#: Relative perturbations of ``u_hat`` at the level of rounding.
ROUNDING = (-2e-15, 1e-15, 3e-15)


#: Feedforwards of this process, by motion (the points of a sweep share a few motions).
_FEEDFORWARDS: dict = {}


def _point_spread(config: object, controller: str) -> float:
    """The largest move of ``controller``'s final error [deg] under the :data:`ROUNDING` perturbations of the
    plan."""
    from dataclasses import replace

    import underact_cli as ua
    from underact_cli.runtime.experiment import motion_key

    plan = ua.plan(config, _FEEDFORWARDS.get(motion_key(config)))
    _FEEDFORWARDS[motion_key(config)] = plan.feedforward
    base = ua.run_experiment(config, plan, [controller]).runs[controller].final_error
    spread = 0.0
    for k in ROUNDING:
        ff = replace(plan.feedforward, u_hat=plan.u_hat * (1.0 + k))
        moved = ua.run_experiment(config, ua.plan(config, ff), [controller]).runs[controller].final_error
        spread = max(spread, float(np.nanmax(np.abs(np.degrees(moved - base)), initial=0.0)))
    return spread


def _processor_spread(sweep: Path, tmp: Path) -> dict[str, np.ndarray]:
    """Per controller, the move of every point's final error [deg] when the sweep runs as on another processor."""
    sys.path.insert(0, str(ROOT))
    from tests.another_processor import environment

    here, there = sweep_result(sweep, tmp), sweep_result(sweep, tmp, environment())
    return {c: np.nan_to_num(np.nanmax(np.abs(np.array(there[c], dtype=float) - np.array(here[c], dtype=float)),
                                       axis=1, initial=0.0)) for c in here}


def sensitivity(only: list[str], sweeps: list[Path], tmp: Path) -> dict:
    """Per online controller (those in ``only``, else every one) and sweep of ``sweeps`` that runs it, every
    point's spread under rounding: the larger of :func:`_point_spread` and :func:`_processor_spread`."""
    from concurrent.futures import ProcessPoolExecutor
    from functools import partial

    from underact_cli.config.controllers import CONTROLLERS
    from underact_cli.sweep import load_sweep

    out: dict = {}
    with ProcessPoolExecutor(2) as pool:
        for path in sweeps:
            sweep = load_sweep(path)
            online = [c for c in sweep.config.controllers if CONTROLLERS[c].online and (not only or c in only)]
            if not online:
                continue
            processor = _processor_spread(path, tmp)
            for c in online:
                plan_spread = np.array(list(pool.map(partial(_point_spread, controller=c), sweep.configs)))
                out.setdefault(c, {})[path.stem] = np.maximum(plan_spread, processor[c]).tolist()
    return out


def widest(recorded: dict, measured: dict) -> dict:
    """Per controller, sweep and point, the larger of the recorded and the measured spread: a point's spread
    differs from machine to machine (its final error is what rounding makes it), and the record keeps the
    widest seen."""
    out = {c: dict(sweeps) for c, sweeps in recorded.items()}
    for c, sweeps in measured.items():
        for name, spread in sweeps.items():
            before = out.setdefault(c, {}).get(name)
            out[c][name] = spread if before is None or len(before) != len(spread) else \
                np.maximum(before, spread).tolist()
    return dict(sorted(out.items()))


def main() -> None:
    target = Path(__file__).with_name("shipped_results.json")
    recorded = json.loads(target.read_text())
    args = sys.argv[1:]
    measure = args[:1] == ["sensitivity"]
    names = {s.stem: s for s in SWEEPS}
    chosen = [names[a] for a in args[measure:] if a in names] or SWEEPS
    with tempfile.TemporaryDirectory() as tmp:
        if measure:
            controllers = [a for a in args[1:] if a not in names]
            out = recorded | {"sensitivity": widest(recorded["sensitivity"],
                                                    sensitivity(controllers, chosen, Path(tmp)))}
        elif chosen is SWEEPS:
            out = collect(Path(tmp)) | {"sensitivity": recorded["sensitivity"]}
        else:
            out = recorded | {"sweeps": recorded["sweeps"] | {s.stem: sweep_result(s, Path(tmp)) for s in chosen}}
            out["sweeps"] = dict(sorted(out["sweeps"].items()))
    target.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {target}")


if __name__ == "__main__":
    main()
