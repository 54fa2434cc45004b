"""The CasADi peers: their model of the robots agrees with the compiled kernels."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import underact_cli as ua
from underact_cli.errors import UnderactError
from underact_cli.peers import require_casadi

from .conftest import (
    CONFIGS,
    cart_pole,
    invoke,
    leaves_nothing,
    one_line,
    paper_plan,
    random_arm,
)

casadi = pytest.importorskip("casadi")
from underact_cli.peers.casadi_model import SymbolicModel  # noqa: E402 (after the skip without casadi)


def _robots():
    rng = np.random.default_rng(2024)
    yield "VI-B", ua.load_config(CONFIGS / "paper_vi_b_2link.yaml").build_robot()
    yield "VI-A", ua.load_config(CONFIGS / "paper_vi_a_3link.yaml").build_robot()
    for n in (2, 3, 4):
        for mode in ("torque", "acceleration"):
            yield f"{n}-link {mode}", random_arm(n, rng, mode, gravity=9.81 if n == 3 else 0.0)
    yield "cart-pole torque", cart_pole("torque")
    yield "cart-pole acceleration", cart_pole("acceleration")


ROBOTS = dict(_robots())


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_the_casadi_map_and_its_jacobians_agree_with_the_compiled_kernels(name):
    """``f^[m]``, ``A`` and ``S`` over 5 blocks of 3 samples from a random state, to 1e-10 of their size."""
    robot = ROBOTS[name]
    rng = np.random.default_rng(7)
    x0 = 0.5 * rng.standard_normal(2 * robot.n)
    u = rng.standard_normal((5, robot.n_u))
    xm, A, S = ua.DiscreteModel(robot, 0.032, 4).rollout(x0, u, 3)
    xc, Ac, Sc = (np.array(v) for v in SymbolicModel(robot, 0.032, 4).rollout(5, 3)(x0, u.T))
    for ours, theirs in ((xm, xc.ravel()), (A, Ac), (S, Sc)):
        np.testing.assert_allclose(theirs, ours, rtol=0, atol=1e-10 * max(1.0, np.abs(ours).max()))


def test_without_casadi_the_error_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "casadi", None)  # import casadi then fails
    with pytest.raises(UnderactError, match=r"pip install 'underact\[casadi\]'"):
        require_casadi()


# -- the IPOPT planner ---------------------------------------------------------------------
def test_ipopt_and_the_lm_planner_reach_the_same_local_solution_from_the_same_start():
    """VI-B from the LM plan's ``u_hat`` perturbed by 5 %: the LM planner's attempt (feasibility, then the
    minimum-norm Newton iterations) and IPOPT on the multiple-shooting problem end at the same KKT point,
    to 1e-7 of its norm."""
    from underact_cli.core.planning import MotionProblem, min_norm_solve
    from underact_cli.peers.ipopt_planner import _solve, _Start

    config, plan = paper_plan("paper_vi_b_2link.yaml")
    robot, timing, settings = config.build_robot(), config.build_timing(), config.planning.settings()
    ff = plan.feedforward
    start = ff.u_hat * (1.0 + 0.05 * np.random.default_rng(3).standard_normal(ff.u_hat.shape))
    problem = MotionProblem(robot, timing, ff.x_start, ff.x_goal)
    lm = min_norm_solve(problem, start, settings, "search", "lm")
    ipopt = _solve(_Start(problem, start, None, settings, "ipopt"))
    assert lm.converged and ipopt.converged
    assert lm.stationarity < 1e-10 and ipopt.stationarity < 1e-10
    np.testing.assert_allclose(ipopt.u, lm.u, rtol=0, atol=1e-7 * np.linalg.norm(lm.u))


def test_planning_with_ipopt_finds_the_lm_planners_least_norm_plan_on_vi_b(monkeypatch):
    from underact_cli.runtime.plan_cache import ENVIRONMENT

    _, plan = paper_plan("paper_vi_b_2link.yaml")
    monkeypatch.delenv(ENVIRONMENT)  # planned here, with its progress reports
    reports = []
    by_ipopt = ua.plan(ua.load_config(CONFIGS / "paper_vi_b_2link.yaml", ["planning.solver=ipopt"]),
                       progress=reports.append)
    ff = by_ipopt.feedforward
    assert {r.stage for r in reports} == {"ipopt starts"} and [r.done for r in reports] == list(range(8))
    assert ff.strategy.startswith("ipopt") and ff.residual < 1e-10 and ff.stationarity < 1e-8
    np.testing.assert_allclose(ff.u_hat, plan.feedforward.u_hat, rtol=0, atol=1e-7)


def test_planning_with_ipopt_without_casadi_is_one_line_naming_the_extra(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "casadi", None)
    with leaves_nothing(tmp_path):
        proc = invoke("plan", str(CONFIGS / "paper_vi_b_2link.yaml"), "--set", "planning.solver=ipopt",
                      "-o", str(tmp_path / "plan.h5"))
    assert "pip install 'underact[casadi]'" in one_line(proc)


# -- the NMPC peer ---------------------------------------------------------------------------
def _nmpc_run(overrides: list[str]):
    config = ua.load_config(CONFIGS / "paper_vi_b_2link.yaml", ["simulation.controllers=[nmpc]", *overrides])
    _, plan = paper_plan("paper_vi_b_2link.yaml")
    return ua.run_experiment(config, plan).runs["nmpc"]


def test_nmpc_converges_from_the_vi_b_initial_error():
    """The paper's VI-B case (q2 off by -20 deg at the start): within 1 deg at the end, every sample solved
    or stopped at its iteration cap."""
    from underact_cli.peers.nmpc import CAPPED, SOLVED

    run = _nmpc_run([])
    assert not run.diverged
    assert np.all(np.abs(np.degrees(run.final_error)) < 1.0), np.degrees(run.final_error)
    assert set(run.statistics["status"]) <= {SOLVED, CAPPED}
    assert np.all(np.isfinite(run.statistics["compute_time"][:-1]))


def test_the_real_time_iteration_agrees_with_ipopt_for_a_small_initial_error():
    """From a 0.5 deg error the one SQP step per sample tracks as IPOPT's converged solves do: inputs to 1 %
    of their peak, final errors to 1e-3 deg."""
    ipopt, rti = (_nmpc_run(["perturbations.initial_error=[0.5, 0]", f"controllers.nmpc.scheme={s}"])
                  for s in ("ipopt", "rti"))
    np.testing.assert_allclose(rti.u, ipopt.u, rtol=0, atol=0.01 * np.abs(ipopt.u).max())
    np.testing.assert_allclose(np.degrees(rti.final_error), np.degrees(ipopt.final_error), rtol=0, atol=1e-3)
    assert set(rti.statistics["iterations"][1:]) == {1}  # one SQP step a sample, after the first solve


def test_simulate_runs_no_and_nmpc_side_by_side_and_the_report_shows_both(tmp_path):
    out = tmp_path / "sim.h5"
    proc = invoke("simulate", str(CONFIGS / "paper_vi_b_2link.yaml"), "--controllers", "no,nmpc", "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "NMPC:" in proc.stdout and "solver iterations per sample" in proc.stdout
    report = invoke("report", str(out))
    assert report.returncode == 0 and "nmpc" in report.stdout and "NMPC per sample" in report.stdout
    import h5py

    with h5py.File(out, "r") as f:
        assert {"iterations", "compute_time", "status"} <= set(f["runs/nmpc/statistics"])
    # each online controller's figure draws the statistics it records, as its registry entry declares them
    plots = invoke("report", str(out), "--plots", str(tmp_path / "figs"))
    assert plots.returncode == 0, plots.stderr
    assert {"no_statistics.png", "nmpc_statistics.png"} <= {p.name for p in (tmp_path / "figs").iterdir()}
    from underact_cli.analysis.figures import figure_specs
    from underact_cli.config.controllers import CONTROLLERS
    from underact_cli.storage import read_result

    data = read_result(out)
    specs = {spec.name: spec for spec in figure_specs(data)}
    for c in ("no", "nmpc"):
        stats = data.runs[c].statistics
        axes = specs[f"{c}_statistics"].axes
        # the registry's panels but one whose statistics are zero throughout (NMPC's status where every solve ended)
        panels = [panel for panel in CONTROLLERS[c].panels
                  if not all(np.all(np.nan_to_num(stats[key]) == 0) for key, _, _ in panel.series)]
        assert [ax.title for ax in axes] == [panel.title for panel in panels]
        for ax, panel in zip(axes, panels):
            for series, (key, _, _) in zip(ax.series, panel.series, strict=True):
                np.testing.assert_array_equal(series.y, data.runs[c].statistics[key] * panel.scale)
