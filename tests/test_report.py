"""`underact report`: the same numbers as the file in every format, figures from the stored data, bad files."""

from __future__ import annotations

import csv
import io
import json

import h5py
import matplotlib.pyplot
import numpy as np
import pytest
from PIL import Image

import underact_cli as ua
from underact_cli.analysis.figures import (
    DPI,
    arm_frames,
    build_figure,
    figure_specs,
    style,
    write_figures,
)
from underact_cli.analysis.report import render, summarize
from underact_cli.config.controllers import CONTROLLER_NAMES
from underact_cli.errors import ResultFileError
from underact_cli.storage import read_result, save_plan, save_simulation

from .conftest import (
    CONFIGS,
    assert_shown,
    damaged_copies,
    invoke,
    one_line,
    paper_plan,
)

pytestmark = pytest.mark.slow  # the command line on whole experiments


@pytest.fixture(scope="module", params=["paper_vi_b_2link", "paper_vi_a_3link"])
def simulated(request, tmp_path_factory):
    """A freshly simulated paper config, written as ``underact simulate`` writes it."""
    config, plan = paper_plan(f"{request.param}.yaml")
    result = ua.run_experiment(config, plan)
    path = tmp_path_factory.mktemp("sim") / f"{request.param}.h5"
    save_simulation(path, config, str(CONFIGS / f"{request.param}.yaml"), plan, result.plant, result.x0,
                    list(result.runs.values()))
    return config, path


def _stored_final_errors_deg(config, path) -> dict[str, np.ndarray]:
    with h5py.File(path, "r") as f:
        order = sorted(f["runs"], key=CONTROLLER_NAMES.index)  # the paper's order: ff, el, (el_initial), no
        return {c: config.from_si(f[f"runs/{c}/final_error"][()]) for c in order}


def test_every_format_carries_the_stored_final_errors(simulated):
    config, path = simulated
    stored = _stored_final_errors_deg(config, path)
    content = summarize(read_result(path))
    # json: full precision
    rows = json.loads(render(content, "json"))["final_errors"]
    for r in rows:
        value = stored[r["controller"]][r["joint"] - 1]
        if not np.isfinite(value):  # a diverged run has no final error: null, and no difference
            assert r["error"] is None and r["difference"] is None
            continue
        assert r["error"] == pytest.approx(value, abs=1e-9)
        paper = config.reference.final_errors.get(r["controller"])
        if paper:
            assert r["difference"] == pytest.approx(r["error"] - paper[r["joint"] - 1])
    assert {r["controller"] for r in rows} == set(stored)
    # csv: full precision, long form
    table = list(csv.DictReader(io.StringIO(render(content, "csv"))))
    errors = {row["key"]: float(row["value"] or "nan") for row in table if row["section"] == "final_errors"}
    for c, values in stored.items():
        for j, v in enumerate(values):
            assert errors[f"{c}.e{j + 1}"] == pytest.approx(v, abs=1e-9, nan_ok=True)
    # markdown and the rich table: two decimals, one row per controller in the paper's order
    md = render(content, "markdown")
    lines = [line for line in md.splitlines() if line.startswith("| ff ") or line.startswith("| el ")
             or line.startswith("| no ")]
    assert [line.split("|")[1].strip() for line in lines] == list(stored)
    for line, values in zip(lines, stored.values()):
        cells = [cell.strip() for cell in line.split("|")[2:-2]]  # e1, paper, diff, e2, ... (the outcome last)
        shown = cells[::3] if config.reference else cells
        for v, cell in zip(values, shown):
            assert_shown(cell, v)


def test_cli_report_formats_and_settings(simulated):
    config, path = simulated
    stored = _stored_final_errors_deg(config, path)
    proc = invoke("report", str(path))
    assert proc.returncode == 0, proc.stderr
    for c, values in stored.items():
        row = next(line for line in proc.stdout.splitlines() if line.strip("│ ").startswith(c + " "))
        cells = [cell.strip() for cell in row.split("│")[2:-2]]
        for v, cell in zip(values, cells[::3] if config.reference else cells):
            assert_shown(cell, v)
    rows = _key_value_rows(proc.stdout)  # the settings, perturbations and NO tables
    t = config.build_timing()
    assert float(rows["T_S [s]"]) == pytest.approx(t.T_S, rel=1e-3) and int(rows["m_S"]) == t.m_S
    assert float(rows["mu_EL"]) == pytest.approx(config.controllers.el.mu, rel=1e-3)
    assert float(rows["mu_NO"]) == pytest.approx(config.controllers.no.mu, rel=1e-3)
    units = "m, deg" if config.robot.kind == "cart_pole" else "deg"
    initial = config.perturbations.initial_error
    assert rows[f"initial_error [{units}]"] == (", ".join(f"{v:.4g}" for v in initial) if initial else "-")
    with h5py.File(path, "r") as f:
        longest = f["runs/no/statistics/compute_time"][()].max()
    assert float(rows["real_time_margin"]) == pytest.approx(t.T_S / longest, rel=1e-3)  # printed to 4 digits
    proc = invoke("report", str(path), "--format", "json")
    content = json.loads(proc.stdout)
    assert content["settings"]["T_S"] == pytest.approx(config.build_timing().T_S)
    assert content["no"]["T_S_ms"] == pytest.approx(32.0)
    with h5py.File(path, "r") as f:
        ct = f["runs/no/statistics/compute_time"][()]
    assert content["no"]["compute_max_ms"] == pytest.approx(ct.max() * 1e3)
    assert content["no"]["real_time_margin"] == pytest.approx(config.build_timing().T_S / ct.max())
    assert content["no"]["deadline_misses"] == int(np.sum(ct > config.build_timing().T_S))


def _key_value_rows(text: str) -> dict[str, str]:
    """``key -> value`` of the two-column rich tables in a printed report."""
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("│").split("│")]
        if len(cells) == 2 and cells[0]:
            rows[cells[0]] = cells[1]
    return rows


def test_figures_plot_the_stored_data(simulated, tmp_path):
    config, path = simulated
    data = read_result(path)
    specs = {s.name: s for s in figure_specs(data)}
    assert set(specs) == {"passive_over_active", "joints_over_time", "inputs", "no_statistics", "arm_snapshots"}
    n = config.robot.n
    with h5py.File(path, "r") as f:
        x_hat = f["plan/x_hat"][()]
        runs = {c: (f[f"runs/{c}/x"][()], f[f"runs/{c}/u"][()]) for c in sorted(f["runs"], key=CONTROLLER_NAMES.index)}
        stats = {k: v[()] for k, v in f["runs/no/statistics"].items()}
        t, u_samples, m_S = f["plan/t"][()], f["plan/u_samples"][()], f["plan"].attrs["m_S"]
    # Fig. 5 / 6: q_p over q_1 in degrees, one axes per passive joint
    poa = specs["passive_over_active"]
    assert len(poa.axes) == n - 1
    for p, ax in enumerate(poa.axes, start=1):
        by_label = {s.label: s for s in ax.series}
        np.testing.assert_array_equal(by_label["desired"].x, np.degrees(x_hat[:, 0]))
        np.testing.assert_array_equal(by_label["desired"].y, np.degrees(x_hat[:, p]))
        for c, (x, _) in runs.items():
            np.testing.assert_array_equal(by_label[c].y, np.degrees(x[:, p]))
        assert by_label["desired"].markevery == 2 * m_S
    jt = specs["joints_over_time"]
    for i in range(n):
        err = {s.label: s for s in jt.axes[2 * i + 1].series}
        for c, (x, _) in runs.items():
            np.testing.assert_allclose(err[c].y, np.degrees(x[:, i] - x_hat[:, i]), rtol=0, atol=1e-9)
            np.testing.assert_array_equal(err[c].x, t)
    for ax, (_, u) in zip(specs["inputs"].axes, runs.values()):
        applied, ff = ax.series  # the feedforward drawn over the applied input, thinner, so neither hides
        np.testing.assert_array_equal(ff.y, u_samples[:, 0])
        np.testing.assert_array_equal(applied.y, u[:, 0])
        assert ff.zorder > applied.zorder and ff.width < applied.width
        # every other sub-interval shaded (not lines that read as a grid): the 2nd, 4th, ... of m_S samples
        starts = t[:-1:m_S]
        np.testing.assert_allclose([lo for lo, _ in ax.bands], starts[1::2])
        np.testing.assert_allclose([hi - lo for lo, hi in ax.bands], m_S * (t[1] - t[0]))
        assert not ax.vlines
    no = specs["no_statistics"].axes
    np.testing.assert_array_equal(no[0].series[0].y, stats["iterations"])
    np.testing.assert_array_equal(no[2].series[0].y, stats["compute_time"] * 1e3)
    assert no[2].hlines[0][0] == pytest.approx(32.0) and no[2].log_y  # T_S marked on a log time axis
    # joints over time: lines without markers, the desired one on top
    for ax in specs["joints_over_time"].axes:
        assert all(series.markevery is None for series in ax.series)
    assert all(ax.series[0].zorder > s.zorder for ax in specs["joints_over_time"].axes[::2] for s in ax.series[1:])
    # arm snapshots: a workspace that holds every frame and little more, the frames fading in time order
    for ax, (c, (x, _)) in zip(specs["arm_snapshots"].axes, runs.items()):
        points = np.concatenate([*arm_frames(data, x_hat), *arm_frames(data, x)])
        (x0, x1), (y0, y1) = ax.xlim, ax.ylim
        assert x0 <= points[:, 0].min() and points[:, 0].max() <= x1 and y0 <= points[:, 1].min() <= y1
        assert x1 - x0 <= 1.3 * np.ptp(points[:, 0]) + 0.11
        alphas = [s.alpha for s in ax.series if s.key == c]
        assert alphas == sorted(alphas) and alphas[0] < 0.3 and alphas[-1] == pytest.approx(1.0)
    # arm snapshots: the tip is where the stored angles put it
    frames = arm_frames(data, x_hat)
    lengths = [link.length for link in config.robot.links]
    theta = np.cumsum(x_hat[-1, :n])
    np.testing.assert_allclose(frames[-1][-1], [np.sum(lengths * np.cos(theta)), np.sum(lengths * np.sin(theta))])
    # what matplotlib draws is the spec's data: every line of every axes, in order
    for spec in specs.values():
        fig = build_figure(spec)
        for ax, a in zip(fig.axes, spec.axes):
            drawn = ax.get_lines()[:len(a.series)]  # one line per series, before the marker lines
            assert len(drawn) == len(a.series)
            for line, series in zip(drawn, a.series):
                np.testing.assert_array_equal(line.get_xdata(), series.x)
                np.testing.assert_array_equal(line.get_ydata(), series.y)
                assert line.get_color() == style(series.key).color
        matplotlib.pyplot.close(fig)
    written = write_figures(data, tmp_path / "plots")
    assert sorted(p.name for p in written) == sorted(f"{name}.png" for name in specs)
    for p in written:
        with Image.open(p) as im:  # a PNG of the spec's size at the figures' resolution
            spec = specs[p.stem]
            nrows = -(-len(spec.axes) // spec.ncols)
            assert im.format == "PNG"
            assert im.size == (round(max(7.0, 5.0 * spec.ncols) * DPI), round(3.2 * nrows * DPI))
            assert len(im.convert("RGB").getcolors(maxcolors=1 << 20)) > 50  # drawn, not blank


def test_plan_file_reports_settings_without_runs(tmp_path):
    out = tmp_path / "plan.h5"
    config, plan = paper_plan("paper_vi_b_2link.yaml")
    save_plan(out, config, "x.yaml", plan)
    content = summarize(read_result(out))
    assert "final_errors" not in content and content["experiment"]["kind"] == "plan"
    assert content["settings"]["terminal_residual"] < 1e-8


def test_bad_result_files_give_one_line(simulated, tmp_path):
    _, path = simulated
    text = tmp_path / "a.h5"
    text.write_text("hello")
    assert "not an HDF5 file" in one_line(invoke("report", str(text)))
    assert "no such file" in one_line(invoke("report", str(tmp_path / "none.h5")))
    old = tmp_path / "old.h5"
    old.write_bytes(path.read_bytes())
    with h5py.File(old, "a") as f:
        f.attrs["layout_version"] = 0
    assert "layout version 0" in one_line(invoke("report", str(old)))
    broken = tmp_path / "broken.h5"
    broken.write_bytes(path.read_bytes())
    with h5py.File(broken, "a") as f:
        del f["runs"]
    assert "missing group or dataset /runs" in one_line(invoke("report", str(broken)))
    partial = tmp_path / "partial.h5"
    partial.write_bytes(path.read_bytes())
    with h5py.File(partial, "a") as f:
        del f["runs/ff/u"]
    assert "missing dataset /runs/ff/u" in one_line(invoke("report", str(partial)))
    cut = tmp_path / "cut.h5"
    cut.write_bytes(path.read_bytes())
    with h5py.File(cut, "a") as f:
        error = f["runs/no/final_error"][()]
        del f["runs/no/final_error"]
        f["runs/no/final_error"] = error[:-1]
    assert "dataset /runs/no/final_error has shape" in one_line(invoke("report", str(cut)))
    assert "--format" in one_line(invoke("report", str(path), "--format", "xml"))
    with pytest.raises(ResultFileError, match="not an HDF5 file"):
        read_result(text)


def test_animated_gif_frames_follow_the_stored_states(tmp_path):
    from underact_cli.analysis.figures import animation_frames, write_animation

    config, plan = paper_plan("paper_vi_b_2link.yaml")
    result = ua.run_experiment(config, plan, ["ff", "no"])
    path = tmp_path / "sim.h5"
    save_simulation(path, config, "x.yaml", plan, result.plant, result.x0, list(result.runs.values()))
    data = read_result(path)
    frames = animation_frames(data, every=4)
    assert len(frames) == len(range(0, len(data.t), 4))
    with h5py.File(path, "r") as f:
        x = f["runs/no/x"][()]
    l1, l2 = (link.length for link in config.robot.links)
    q1, q2 = x[8, :2]  # frame 2 is sample 8
    np.testing.assert_allclose(frames[2]["no"][-1], [l1 * np.cos(q1) + l2 * np.cos(q1 + q2),
                                                     l1 * np.sin(q1) + l2 * np.sin(q1 + q2)])
    gif = write_animation(data, tmp_path / "arm.gif", every=4)
    assert gif.read_bytes()[:6] == b"GIF89a"
    with Image.open(gif) as im:
        assert im.n_frames == len(frames)


def test_a_figure_write_that_fails_leaves_no_temporary_file(tmp_path):
    import errno

    from underact_cli.analysis.figures import _write_atomically
    from underact_cli.errors import OutputError

    def full_disk(tmp):
        tmp.write_bytes(b"partial")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OutputError, match="No space left on device"):
        _write_atomically(tmp_path / "figure.png", full_disk)
    assert list(tmp_path.iterdir()) == []


#: Datasets that the readers of a simulation file need, whose damage they name.
NEEDED = ("plan/t", "plan/x_hat", "plan/u_hat", "plan/u_samples", "gains/condition", "gains/R", "plan/attempts/u",
          "plan/solutions/norm", "runs/ff/x", "runs/el/u", "runs/no/y", "runs/no/final_error",
          "runs/no/statistics/iterations")


def test_every_damaged_dataset_is_one_error_naming_it_or_not_needed(simulated, tmp_path):
    """Each dataset of a simulation file deleted, or cut by a row, in turn: its reader (of the report, the export
    and ``simulate --plan``) either does not need it or fails with one line naming the file and the dataset;
    never another exception."""
    _, path = simulated
    named = set()
    for name, _, copy in damaged_copies(path, tmp_path):
        try:
            read_result(copy)
        except ResultFileError as exc:
            message = str(exc)
            assert message.startswith(str(copy)) and "\n" not in message, message
            if f"/{name}" in message:
                named.add(name)
    assert named >= set(NEEDED)
