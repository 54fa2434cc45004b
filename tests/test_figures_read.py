"""Figures that read at a glance: sweep axes by symbol and unit, a two-colour success map, counted boxes, the
cart-pole drawn and named as one."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest
import yaml

from underact_cli.analysis.figures import (
    arm_frames,
    build_figure,
    figure_specs,
    sweep_figure_specs,
)
from underact_cli.analysis.figures.draw import OUTCOME_COLOURS
from underact_cli.runtime.experiment import run_experiment
from underact_cli.storage import read_result, read_sweep, save_simulation
from underact_cli.sweep import load_sweep, run_sweep

from .conftest import CONFIGS, paper_plan

pytestmark = pytest.mark.slow


def test_sweep_maps_name_their_axes_and_tell_reached_missed_and_diverged_apart(tmp_path):
    """The outcome map in three colours of Okabe and Ito's palette (not red against green); the error maps of
    every controller on one colour scale, the success bound drawn on them."""
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(yaml.safe_dump({"name": "t", "base": str(CONFIGS / "paper_vi_b_2link.yaml"), "controllers": ["el"],
                                     "axes": [{"key": "perturbations.initial_error.0", "values": [-1, 1]},
                                              {"key": "perturbations.initial_error.1", "values": [-40, 0]}]}))
    out = tmp_path / "sweep.h5"
    run_sweep(load_sweep(sweep), out, workers=1)
    data = read_sweep(out)
    roc, boxes = sweep_figure_specs(data)
    success, error = roc.axes
    assert (success.xlabel, success.ylabel) == ("e1(0) [deg]", "e2(0) [deg]") == (error.xlabel, error.ylabel)
    assert success.categories == ("diverged", "missed", "reached")
    assert set(np.unique(success.image[np.isfinite(success.image)])) <= {0.0, 1.0, 2.0}
    assert error.contour == data.success_bound and error.clim is not None
    fig = build_figure(roc)
    mesh = fig.axes[0].collections[0]
    assert mesh.cmap.N == 3  # three colours, not a gradient
    assert [matplotlib.colors.to_hex(mesh.cmap(i)) for i in range(3)] == [
        OUTCOME_COLOURS[k].lower() for k in ("diverged", "missed", "reached")]
    assert [t.get_text() for t in mesh.colorbar.ax.get_yticklabels()] == ["diverged", "missed", "reached"]
    matplotlib.pyplot.close(fig)
    fig = build_figure(boxes)
    finite = np.isfinite(np.max(np.abs(data.controllers["el"]["final_error"]), axis=1)).sum()
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == [f"el\nn = {finite}"]
    matplotlib.pyplot.close(fig)


def test_the_cart_pole_is_drawn_and_named_as_one(tmp_path):
    config, motion_plan = paper_plan("cart_pole_transfer.yaml")
    result = run_experiment(config, motion_plan, ["ff", "el"])
    path = tmp_path / "cart.h5"
    save_simulation(path, config, "cart_pole_transfer.yaml", motion_plan, result.plant, result.x0,
                    list(result.runs.values()))
    data = read_result(path)
    specs = {s.name: s for s in figure_specs(data)}
    joints = specs["joints_over_time"]
    assert [ax.title for ax in joints.axes[::2]] == ["cart position", "pole angle from upright"]
    assert [ax.ylabel for ax in joints.axes[::2]] == ["s [m]", "phi [deg]"]
    assert "cart-pole" in joints.title and "joint" not in joints.title
    snapshots = specs["arm_snapshots"]
    assert "the cart-pole" in snapshots.title and "arm" not in snapshots.title
    for ax, run in zip(snapshots.axes, data.runs.values()):
        carts = [x0 + w / 2 for x0, _, w, _, _ in ax.rectangles]  # one cart per frame, centred on the cart
        np.testing.assert_allclose(carts, [frame[0, 0] for frame in arm_frames(data, run.x)])
    fig = build_figure(snapshots)
    assert len(fig.axes[0].patches) == len(snapshots.axes[0].rectangles)
    matplotlib.pyplot.close(fig)
