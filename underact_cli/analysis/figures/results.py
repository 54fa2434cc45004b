"""The figures of a plan or simulation file (:func:`figure_specs`) and the arm's animation."""

from __future__ import annotations

import numpy as np

from ...config.controllers import CONTROLLERS
from ...core.simulation import RunResult
from ...storage import ResultData
from ..report import joint_units
from .spec import Array, AxesSpec, FigureSpec, Series, experiment_title


def figure_specs(data: ResultData) -> list[FigureSpec]:
    """The figures of a simulation file, as data."""
    specs = [_passive_over_active(data), _joints_over_time(data), _inputs(data)]
    specs += [_solver_statistics(data, c) for c in data.runs if CONTROLLERS[c].online]
    specs += [_measured(data, c) for c, run in data.runs.items() if _measured_differs(run)]
    if data.config.simulation.success == "swingup":
        specs.append(_swingup(data))
    specs.append(_arm_snapshots(data))
    return [spec for spec in specs if spec.axes]


def _to_units(data: ResultData, q: Array) -> Array:
    """Positions (..., n) from rad to the config's units (deg, m)."""
    return data.config.from_si(q)


def _passive_over_active(data: ResultData) -> FigureSpec:
    robot = data.config.build_robot()
    n, a = robot.n, int(robot.active[0])
    units = joint_units(data.config)
    every = 2 * data.plan_attrs["m_S"]
    axes = []
    for p in (i for i in range(n) if i not in robot.active):
        ax = AxesSpec(f"q{p + 1}(q{a + 1})", f"q{a + 1} [{units[a]}]", f"q{p + 1} [{units[p]}]")
        for key, x in [("desired", data.x_hat), *((c, r.x) for c, r in data.runs.items())]:
            q = _to_units(data, x[:, :n])
            ax.series.append(Series(q[:, a], q[:, p], key if key != "desired" else "desired", key, every))
        q_hat = _to_units(data, data.x_hat[:, :n])
        ax.points = [(float(q_hat[0, a]), float(q_hat[0, p]), "o", "start"),
                     (float(q_hat[-1, a]), float(q_hat[-1, p]), "*", "goal")]
        axes.append(ax)
    return FigureSpec("passive_over_active", f"{experiment_title(data)}: passive joints over the active joint "
                      f"(markers every {every} samples)", axes, ncols=len(axes))


def coordinate_names(data: ResultData) -> list[tuple[str, str]]:
    """Per coordinate, its name and symbol: ``("joint 1 (active)", "q1")``, or the cart-pole's
    ``("cart position", "s")`` and ``("pole angle from upright", "phi")``."""
    return [(c.name, c.symbol) for c in data.config.robot_kind.coordinates(data.config.build_robot())]


def _joints_over_time(data: ResultData) -> FigureSpec:
    robot = data.config.build_robot()
    n, units = robot.n, joint_units(data.config)
    q_hat = _to_units(data, data.x_hat[:, :n])
    axes = []
    for i, (name, symbol) in enumerate(coordinate_names(data)):
        unit = units[i]
        ax = AxesSpec(name, "t [s]", f"{symbol} [{unit}]", [Series(data.t, q_hat[:, i], "desired", zorder=3)])
        err = AxesSpec(f"{name}: error", "t [s]", f"{symbol} - {symbol}_hat [{unit}]")
        for c, run in data.runs.items():
            q = _to_units(data, run.x[:, :n])
            ax.series.append(Series(data.t, q[:, i], c, c))
            err.series.append(Series(data.t, q[:, i] - q_hat[:, i], c, c))
        axes += [ax, err] if data.runs else [ax]  # a plan file: the plan only
    kind = data.config.robot_kind.coordinates_title
    if not data.runs:
        return FigureSpec("joints_over_time", f"{experiment_title(data)}: {kind}, as planned", axes, ncols=2)
    return FigureSpec("joints_over_time", f"{experiment_title(data)}: {kind} and errors (desired in black)", axes,
                      ncols=2)


def _measured_differs(run: RunResult) -> bool:
    """Whether what the controller measured (noise, encoders, velocity estimate, delay) or estimated is not the
    state."""
    if "estimate_1" in run.statistics:
        return True
    ran = np.all(np.isfinite(run.y), axis=1) & np.all(np.isfinite(run.x), axis=1)
    return bool(np.any(run.y[ran] != run.x[ran]))


def _measured(data: ResultData, c: str) -> FigureSpec:
    """The controller ``c``'s view beside the truth: each position and velocity as the plant had it and as
    measured (or estimated)."""
    run, n = data.runs[c], data.config.robot.n
    units = joint_units(data.config)
    true, seen = _to_units(data, run.x[:, :n]), _to_units(data, run.y[:, :n])
    true_v, seen_v = _to_units(data, run.x[:, n:]), _to_units(data, run.y[:, n:])
    estimate = _estimate(run, 2 * n)
    axes = []
    for i, (name, symbol) in enumerate(coordinate_names(data)):
        for j, (label, a, b, unit) in enumerate(((symbol, true, seen, units[i]),
                                                 (f"{symbol}'", true_v, seen_v, f"{units[i]}/s"))):
            series = [Series(data.t, a[:, i], "plant", c),
                      Series(data.t, b[:, i], "measured", "desired", dashed=True, width=1.0)]
            if estimate is not None:  # the estimator's view, which the controller acted on
                k = len(estimate)
                series.append(Series(data.t[:k], _to_units(data, estimate[:, j * n:(j + 1) * n])[:, i], "estimated",
                                     "identified", width=1.0))
            axes.append(AxesSpec(f"{name}: {label}", "t [s]", f"{label} [{unit}]", series))
    seen_by = "measured (black) and estimated (blue)" if estimate is not None else "measured (black)"
    return FigureSpec(f"measured_{c}", f"{experiment_title(data)}: what {c.upper()} {seen_by} and the plant's "
                      f"state", axes, ncols=2)


def _estimate(run: RunResult, nx: int) -> Array | None:
    """The estimator's estimate of each sample, (N, nx), from the run's statistics (None without one)."""
    if "estimate_1" not in run.statistics:
        return None
    return np.column_stack([run.statistics[f"estimate_{i + 1}"] for i in range(nx)])


def _input_label(data: ResultData) -> str:
    cfg = data.config
    return f"u [{cfg.robot_kind.inputs[cfg.robot.input].unit}]"


def _inputs(data: ResultData) -> FigureSpec:
    T_S, m_S = data.plan_attrs["T_S"], data.plan_attrs["m_S"]
    t_in = data.t[:-1]
    length = m_S * T_S
    bands = [(float(start), float(start) + length) for start in data.t[m_S:-1:2 * m_S]]  # every other one
    axes = []
    for c, run in data.runs.items():
        ax = AxesSpec(f"{c}: applied input (wide), u_hat over it (thin black)", "t [s]", _input_label(data),
                      [Series(t_in, run.u[:, 0], c, c, step=True, width=2.6, alpha=0.75),
                       Series(t_in, data.u_samples[:, 0], "u_hat", "desired", step=True, width=1.0, zorder=3)],
                      bands=bands)
        axes.append(ax)
    return FigureSpec("inputs", f"{experiment_title(data)}: inputs (shaded: every other sub-interval of {m_S} T_S = "
                      f"{length:g} s)", axes)


def _swingup(data: ResultData) -> FigureSpec:
    """A swing-up by the benchmark's rule: the angles, the active joint's torque within its limit and the end
    effector's height against the threshold 0.9 (l1 + l2)."""
    robot = data.config.build_robot()
    n, a = robot.n, int(robot.active[0])
    reach = sum(link.length for link in robot.links)
    limit = data.feedforward.limits.input
    angles = AxesSpec("joint angles", "t [s]", "q [deg]", [Series(data.t, np.degrees(data.x_hat[:, i]), f"q{i + 1} "
                                                                 "desired", "desired", dashed=i > 0)
                                                          for i in range(n)])
    torque = AxesSpec(f"torque of joint {a + 1} and its limit", "t [s]", "tau [N m]",
                      hlines=[] if limit is None else [(float(limit[0]), "limit"), (-float(limit[0]), "")])
    height = AxesSpec("end effector's height and the benchmark's threshold", "t [s]", "y [m]",
                      hlines=[(0.9 * reach, "0.9 (l1 + l2)")])
    for c, run in data.runs.items():
        for i in range(n):
            angles.series.append(Series(data.t, np.degrees(run.x[:, i]), f"q{i + 1} {c}" if i == 0 else "", c,
                                        dashed=i > 0))
        torque.series.append(Series(data.t[:-1], run.u[:, 0], c, c, step=True))
        ends = np.array([robot.joint_positions(x[:n])[-1, 1] if np.all(np.isfinite(x)) else np.nan for x in run.x])
        height.series.append(Series(data.t, ends, c, c))
    return FigureSpec("swingup", f"{experiment_title(data)}: the swing-up (q2 dashed)", [angles, torque, height])


def _solver_statistics(data: ResultData, c: str) -> FigureSpec:
    """The panels the registry declares for the online controller ``c`` (:attr:`ControllerEntry.panels`), of the
    statistics its run recorded."""
    s, T_S = data.runs[c].statistics, data.plan_attrs["T_S"]
    t_in = data.t[:-1]
    axes = [AxesSpec(panel.title, "t [s]", panel.ylabel,
                     [Series(t_in, s[key].astype(float) * panel.scale, label, "desired" if desired else c,
                             step=panel.step) for key, label, desired in panel.series],
                     hlines=[(T_S * 1e3, "T_S")] if panel.deadline else [], log_y=panel.log_y)
            for panel in CONTROLLERS[c].panels]
    axes = [ax for ax in axes if not all(_zero(series.y) for series in ax.series)]  # a count zero throughout
    return FigureSpec(f"{c}_statistics", f"{experiment_title(data)}: {c.upper()} per sample", axes)


def _zero(y: Array) -> bool:
    """Whether a series is zero throughout (where it has values): a panel that says nothing."""
    finite = y[np.isfinite(y)]
    return bool(np.all(finite == 0.0))


def arm_frames(data: ResultData, x: Array) -> list[Array]:
    """Joint positions (n + 1, 2) [m] at every ``T`` along the states ``x``."""
    robot = data.config.build_robot()
    every = int(round(data.plan_attrs["T"] / data.plan_attrs["T_S"]))
    return [robot.joint_positions(x[k, :robot.n]) for k in range(0, len(x), every) if np.all(np.isfinite(x[k]))]


#: The least margin around the snapshots [m].
MIN_MARGIN = 0.05


def _fading(i: int, count: int) -> float:
    """Opacity of snapshot ``i`` of ``count``: faint at the start, full at the end."""
    return min(0.2 + 0.8 * i / max(count - 1, 1), 1.0)


def _arm_snapshots(data: ResultData) -> FigureSpec:
    kind, robot = data.config.robot_kind, data.config.build_robot()
    desired = arm_frames(data, data.x_hat)
    axes = []
    for c, run in data.runs.items():
        frames = arm_frames(data, run.x)
        ax = AxesSpec(c, "x [m]", "y [m]", equal=True, xlim=_span([*desired, *frames], 0),
                      ylim=_span([*desired, *frames], 1))
        for i, frame in enumerate(desired):
            ax.series.append(Series(frame[:, 0], frame[:, 1], "desired" if i == 0 else "", "desired", 1, alpha=0.15,
                                    width=1.0))
        for i, frame in enumerate(frames):
            alpha = _fading(i, len(frames))
            ax.series.append(Series(frame[:, 0], frame[:, 1], c if i == len(frames) - 1 else "", c, 1, alpha=alpha))
            ax.rectangles += [(*body, alpha) for body in kind.bodies(robot, frame)]
        axes.append(ax)
    return FigureSpec("arm_snapshots", f"{experiment_title(data)}: {kind.title} at every T, faint at t = 0 to solid "
                      f"at m T (desired grey)", axes, ncols=len(axes))


def _span(frames: list[Array], axis: int, margin: float = 0.08) -> tuple[float, float]:
    """The range of the points of ``frames`` along ``axis`` with a margin (:data:`MIN_MARGIN` at least)."""
    values = np.concatenate([f[:, axis] for f in frames]) if frames else np.zeros(1)
    lo, hi = float(values.min()), float(values.max())
    pad = max(margin * (hi - lo), MIN_MARGIN)
    return lo - pad, hi + pad


def animation_frames(data: ResultData, every: int = 2) -> list[dict[str, Array]]:
    """Per frame (every ``every`` samples), the joint positions (n + 1, 2) of the desired arm and of
    each controller's run that is still finite."""
    robot = data.config.build_robot()
    n = robot.n
    trajectories = {"desired": data.x_hat, **{c: r.x for c, r in data.runs.items()}}
    return [{k: robot.joint_positions(x[i, :n]) for k, x in trajectories.items() if np.all(np.isfinite(x[i]))}
            for i in range(0, len(data.t), every)]
