"""The identification's regressor against the model's own inverse dynamics, its base parameters against the
directions of parameter space the torques cannot see, and a simulated arm identified back."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import underact_cli as ua
from underact_cli.core import identification as ident
from underact_cli.core import signals
from underact_cli.storage import recordings

from .conftest import ROOT, random_arm


def _states(rng: np.random.Generator, N: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return rng.uniform(-np.pi, np.pi, (N, n)), rng.normal(0, 3, (N, n)), rng.normal(0, 10, (N, n))


def _inverse_dynamics(arm, q, qd, qdd) -> np.ndarray:
    """All joints' torques of the model's closed-form numpy statement, M q'' + c + g + friction."""
    return np.array([arm.mass_matrix(a) @ c + arm.bias(a, b) for a, b, c in zip(q, qd, qdd)])


@pytest.mark.parametrize(("n", "gravity", "rotor"), [(2, 9.81, 0.0), (2, 9.81, 8e-5), (3, 0.0, 0.0), (3, 9.81, 2e-4),
                                                     (4, 9.81, 1e-4)])
def test_the_regressor_times_the_parameters_is_the_models_inverse_dynamics(n, gravity, rotor):
    rng = np.random.default_rng(n)
    arm = replace(random_arm(n, rng, gravity=gravity), motor_inertia=rotor, gear_ratio=6.0 if rotor else 1.0)
    q, qd, qdd = _states(rng, 50, n)
    tau = _inverse_dynamics(arm, q, qd, qdd)
    Y = ident.regressor(arm, q, qd, qdd)
    assert Y.shape == (50, n, 6 * n + 1)
    assert np.abs(Y @ ident.physical_parameters(arm) - tau).max() <= 1e-10 * np.abs(tau).max()


def test_an_arm_rebuilt_from_its_parameters_is_the_arm():
    arm = random_arm(3, np.random.default_rng(1), gravity=9.81)
    rebuilt = ident.arm_with_parameters(arm, ident.physical_parameters(arm))
    for a, b in zip(arm.links, rebuilt.links):
        for key in ("mass", "com", "com_offset", "inertia", "viscous", "dry"):
            assert getattr(b, key) == pytest.approx(getattr(a, key), rel=1e-12, abs=1e-15)
    with pytest.raises(ValueError, match="mass_2"):
        ident.arm_with_parameters(arm, np.where(np.arange(19) == 4, -1.0, ident.physical_parameters(arm)))


def _base(arm, rng):
    q, qd, qdd = _states(rng, 200, arm.n)
    return ident.base_parameters(ident.stacked(ident.regressor(arm, q, qd, qdd)), ident.parameter_names(arm))


def test_the_base_parameters_of_a_two_link_arm_under_gravity_are_the_known_combinations():
    """The first link's mass is unseen; the first link's inertia about its joint, its first moment and the
    second link's mass are seen only as J_1 + l_1^2 m_2 and m_1 r_1 + l_1 m_2: one direction of the three is
    invisible. Every other parameter is seen on its own: 13 - 2 = 11 base parameters."""
    rng = np.random.default_rng(2)
    arm = replace(random_arm(2, rng, gravity=9.81), motor_inertia=1e-4, gear_ratio=6.0)
    base = _base(arm, rng)
    names = ident.parameter_names(arm)
    assert [names[i] for i in base.unseen] == ["mass_1"]
    assert len(base.independent) == 11
    l1 = arm.links[0].length
    p = ident.physical_parameters(arm)
    invisible = np.zeros_like(p)  # Delta m_2 = 1, Delta J_1 = -l_1^2, Delta m_1 r_1 = -l_1, Delta m_1 anything
    invisible[[names.index("mass_2"), names.index("joint_inertia_1"), names.index("first_moment_1"),
               names.index("mass_1")]] = [1.0, -l1**2, -l1, 0.7]
    assert np.allclose(base.combination @ (p + invisible), base.combination @ p, rtol=0, atol=1e-12)
    seen = np.zeros_like(p)
    seen[names.index("joint_inertia_1")] = 1.0
    assert np.abs(base.combination @ (p + seen) - base.combination @ p).max() > 0.5
    combined = [name for name in base.names if " " in name]  # the two combinations, named with their factors
    assert len(combined) == 2 and all(name.count(" ") == 3 for name in combined), base.names


def test_in_the_horizontal_plane_the_moments_of_the_first_link_are_unseen_too():
    """Without gravity the first link's first moments move nothing (its centre of mass turns about a fixed
    joint); the rotors' inertia still shows in the accelerations."""
    rng = np.random.default_rng(3)
    arm = random_arm(2, rng, gravity=0.0)
    base = _base(arm, rng)
    names = ident.parameter_names(arm)
    assert {names[i] for i in base.unseen} == {"mass_1", "first_moment_1", "offset_moment_1"}
    assert len(base.independent) == 13 - 3 - 1  # and J_1 + l_1^2 m_2 one combination


def _excitation(rng: np.random.Generator, n: int, t: np.ndarray) -> tuple[np.ndarray, ...]:
    """A sum of sines per joint: its angles, velocities and accelerations, exact."""
    w = rng.uniform(1.0, 6.0, (n, 4))
    a = rng.uniform(0.2, 0.8, (n, 4)) / np.arange(1, 5)
    phase = rng.uniform(0, 2 * np.pi, (n, 4))
    arg = w[None] * t[:, None, None] + phase[None]
    q = np.sum(a * np.sin(arg), -1)
    qd = np.sum(a * w * np.cos(arg), -1)
    qdd = -np.sum(a * w**2 * np.sin(arg), -1)
    return q, qd, qdd


def test_a_simulated_arm_with_noise_is_identified_back_within_its_standard_errors():
    rng = np.random.default_rng(4)
    truth = replace(random_arm(2, rng, gravity=9.81), motor_inertia=8e-5, gear_ratio=6.0)
    q, qd, qdd = _excitation(rng, 2, np.arange(0, 20, 0.002))
    noise = 0.02
    tau = _inverse_dynamics(truth, q, qd, qdd) + rng.normal(0, noise, q.shape)
    prior = truth.perturbed({"mass": np.array([1.2, 0.8]), "inertia": np.array([1.3, 0.7]),
                             "length": np.ones(2), "com": np.array([0.9, 1.1]), "viscous": np.array([2.0, 0.5]),
                             "dry": np.array([0.5, 2.0])},
                            {k: np.zeros(2) for k in ("mass", "inertia", "length", "com", "viscous", "dry")})
    Y = ident.stacked(ident.regressor(prior, q, qd, qdd))
    result = ident.fit(prior, Y, tau.ravel())
    true_base = result.base.combination @ ident.physical_parameters(truth)
    z = (result.base_values - true_base) / result.standard_errors
    assert np.all(np.abs(z) < 4.5), dict(zip(result.base.names, z))
    assert result.residual_rms == pytest.approx(noise, rel=0.05)
    assert np.isfinite(result.condition) and result.condition > 1
    unseen = ident.parameter_names(prior).index("mass_1")
    assert result.parameters[unseen] == pytest.approx(ident.physical_parameters(prior)[unseen], rel=1e-9)  # held


def test_fixed_parameters_keep_the_priors_values_and_an_unknown_name_is_refused():
    rng = np.random.default_rng(5)
    truth = random_arm(2, rng, gravity=9.81)
    q, qd, qdd = _excitation(rng, 2, np.arange(0, 5, 0.01))
    tau = _inverse_dynamics(truth, q, qd, qdd)
    prior = replace(truth, links=(replace(truth.links[0], viscous=0.3), truth.links[1]))
    Y = ident.stacked(ident.regressor(prior, q, qd, qdd))
    result = ident.fit(prior, Y, tau.ravel(), fixed={"viscous_1"})
    assert result.parameters[ident.parameter_names(prior).index("viscous_1")] == 0.3
    with pytest.raises(ValueError, match="fixed: no parameter 'viscosity_1'"):
        ident.fit(prior, Y, tau.ravel(), fixed={"viscosity_1"})


# -- the signals ----------------------------------------------------------------------
def test_filtered_derivatives_of_smooth_noisy_positions_match_the_exact_ones():
    """Sines below the cutoff sampled at the benchmark's 500 Hz with encoder-like noise: the derivatives of the
    filtered positions are the analytic ones, to a small fraction of their size."""
    rng = np.random.default_rng(6)
    t = np.arange(0, 10, 0.002)
    q, qd, qdd = _excitation(rng, 2, t)
    tau = 0.5 * qdd
    d = signals.derivatives(t, q + rng.normal(0, 2e-4, q.shape), tau, signals.FilterSettings(3, 10.0, 0.1))
    keep = (t >= 0.1) & (t <= t[-1] - 0.1)
    assert np.allclose(d.t, t[keep])
    for got, exact in ((d.q, q[keep]), (d.qd, qd[keep]), (d.qdd, qdd[keep]), (d.tau, tau[keep])):
        assert np.sqrt(np.mean((got - exact) ** 2)) < 0.02 * np.sqrt(np.mean(exact**2))


def test_a_late_sample_is_put_back_on_the_grid():
    """A real-time loop's late sample (3.5 ms for 2 ms, as in the benchmark's recordings) is interpolated onto the
    grid of the median interval: the derivatives are those of the uniform record."""
    t = np.arange(0, 4, 0.002)
    late = t.copy()
    late[1000] += 0.0015
    q, _, qdd = _excitation(np.random.default_rng(7), 2, t)
    q_late = _excitation(np.random.default_rng(7), 2, late)[0]
    settings = signals.FilterSettings(3, 10.0, 0.1)
    d, d_late = (signals.derivatives(a, b, b, settings) for a, b in ((t, q), (late, q_late)))
    assert np.allclose(d_late.t, d.t)
    assert np.abs(d_late.qdd - d.qdd).max() < 1e-3 * np.abs(qdd).max()


@pytest.mark.parametrize(("t", "settings", "message"), [
    (np.array([0.0, 0.002, 0.001, 0.003]), signals.FilterSettings(), "time: runs back or stands still at sample 2"),
    (np.arange(0, 1, 0.002), signals.FilterSettings(cutoff=300.0), "cutoff: 300 Hz is not between 0 and the Nyquist"),
    (np.arange(0, 0.03, 0.002), signals.FilterSettings(), "time: 15 samples are too few"),
    (np.arange(0, 0.2, 0.002), signals.FilterSettings(trim=0.1), "leave nothing after trimming"),
])
def test_a_recording_the_filter_cannot_take_is_one_line_naming_why(t, settings, message):
    q = np.zeros((len(t), 2))
    with pytest.raises(ValueError, match=message):
        signals.derivatives(t, q, q, settings)


# -- reading recordings ---------------------------------------------------------------
def _write(path, header, rows):
    path.write_text(",".join(header) + "\n" + "".join(",".join(repr(float(v)) for v in r) + "\n" for r in rows))
    return path


def test_the_benchmarks_layout_is_read_onto_our_angles_and_the_generic_as_it_is(tmp_path):
    t = np.arange(200) * 0.002
    header = ["time", "pos_meas1", "pos_meas2", "vel_meas1", "vel_meas2", "tau_meas1", "tau_meas2"]
    rows = np.column_stack([t, 0.1 + t, -t, np.ones_like(t), -np.ones_like(t), 2 * t, 3 * t])
    rec = recordings.read_recording(_write(tmp_path / "b.csv", header, rows), 2)
    assert rec.layout == "benchmark"
    assert np.allclose(rec.q[:, 0], 0.1 + t - np.pi / 2) and np.allclose(rec.q[:, 1], -t)
    assert np.allclose(rec.tau, np.column_stack([2 * t, 3 * t]))
    generic = recordings.read_recording(_write(tmp_path / "g.csv", ["time", "q1", "q2", "tau1", "tau2"],
                                               np.column_stack([t, t, -t, 2 * t, 3 * t])), 2)
    assert generic.layout == "generic" and np.allclose(generic.q[:, 0], t)


@pytest.mark.parametrize(("edit", "message"), [
    (lambda h, r: (h[:-1], r[:, :-1]), r"no column 'tau2' \(a generic recording of 2 joints needs time, q1, q2"),
    (lambda h, r: (h, np.where(np.arange(len(r))[:, None] == 7, np.nan, r)), "row 9 holds a value that is not"),
    (lambda h, r: (h, r[::-1]), "time runs back or stands still at row 3"),
    (lambda h, r: (h, r[:50]), "50 samples; identification needs at least 100"),
])
def test_a_recording_identification_cannot_use_is_one_line_naming_the_file(tmp_path, edit, message):
    t = np.arange(200) * 0.002
    header, rows = edit(["time", "q1", "q2", "tau1", "tau2"], np.column_stack([t, t, -t, 2 * t, 3 * t]))
    path = _write(tmp_path / "r.csv", header, rows)
    with pytest.raises(ua.UnderactError, match=f"{path}: {message}"):
        recordings.read_recording(path, 2)
    with pytest.raises(ua.UnderactError, match="cannot be read"):
        recordings.read_recording(tmp_path / "absent.csv", 2)


def test_a_model_replayed_under_its_own_torques_does_not_drift_and_a_wrong_one_does():
    rng = np.random.default_rng(8)
    truth = random_arm(2, rng, gravity=9.81)
    both = replace(truth, links=tuple(replace(link, active=True) for link in truth.links))
    dt = 0.002
    tau = 0.3 * np.sin(np.arange(1500)[:, None] * dt * np.array([[3.0, 5.0]]))
    X = ua.DiscreteModel(both, dt, 1).trajectory(np.array([-1.5, 0.2, 0.0, 0.0]), tau)
    t = np.arange(1501) * dt
    own = ident.replay_error(truth, t, X[:, :2], X[:, 2:], np.vstack([tau, tau[-1]]))
    assert set(own) == {0.1, 0.5, 1.0} and all(len(e) == 5 for e in own.values())  # from 0, 0.5, ..., 2 s
    assert max(e.max() for e in own.values()) < 1e-10
    heavier = replace(truth, links=(truth.links[0], replace(truth.links[1], mass=1.2 * truth.links[1].mass)))
    drift = ident.replay_error(heavier, t, X[:, :2], X[:, 2:], np.vstack([tau, tau[-1]]))
    median = {h: np.median(e) for h, e in drift.items()}
    assert 1e-4 < median[0.1] < median[0.5] < median[1.0]


def test_velocities_derived_from_a_real_recordings_positions_match_its_motors_own_velocity_readings():
    """An excerpt of a system-identification run of the benchmark's real robot (tests/data/double_pendulum/
    SOURCE.md): the velocities the regression differentiates from the encoders' positions (low-passed at
    ``signal_cutoff``) against the motors' own velocity readings, an independent measurement, through a fast
    swing (6 rad/s RMS): within a few per cent."""
    path = ROOT / "tests" / "data" / "double_pendulum" / "sysid_20230629-154220_excerpt.csv"
    recording = recordings.read_recording(path, 2)
    assert recording.layout == "benchmark" and recording.q[0, 0] == pytest.approx(0.2531090257 - np.pi / 2)
    arm = ua.load_config(ROOT / "configs" / "benchmarks" / "hardware_c1.yaml").build_robot()
    r = ident.regression(arm, recording.t, recording.q, recording.tau, signals.FilterSettings())
    raw = np.loadtxt(path, delimiter=",", skiprows=1)
    measured = np.column_stack([np.interp(r.signals.t, raw[:, 0], raw[:, k]) for k in (3, 4)])
    error = np.sqrt(np.mean((r.signals.qd - measured) ** 2, axis=0))
    assert np.all(error < 0.06 * np.sqrt(np.mean(measured**2, axis=0))), error
