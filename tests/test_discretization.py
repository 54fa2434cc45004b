"""The discrete map: exact Jacobians against finite differences, energy, RK4 order."""

from __future__ import annotations

import numpy as np
import pytest

from underact_cli.core.discretization import DiscreteModel
from underact_cli.core.models import PlanarArm

from .conftest import cart_pole, random_arm


def central_differences(func, x: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e.flat[i] = eps
        cols.append((func(x + e) - func(x - e)) / (2 * eps))
    return np.stack(cols, axis=-1)


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


@pytest.mark.parametrize("mode", ["torque", "acceleration"])
@pytest.mark.parametrize("n", [2, 3, 4])
def test_m_step_jacobians_match_central_differences(n, mode, rng):
    arm = random_arm(n, rng, mode)
    dm = DiscreteModel(arm, 0.032, substeps=4)
    m = 6
    for _ in range(3):
        x0 = np.concatenate([rng.uniform(-np.pi, np.pi, n), rng.normal(scale=0.5, size=n)])
        u = rng.normal(scale=0.5, size=(m, arm.n_u))
        _, A, S = dm.rollout(x0, u)
        A_fd = central_differences(lambda x: dm.rollout(x, u, jacobians=False)[0], x0)
        S_fd = central_differences(lambda v: dm.rollout(x0, v.reshape(u.shape), jacobians=False)[0], u.ravel())
        assert A.shape == (2 * n, 2 * n) and S.shape == (2 * n, m * arm.n_u)
        assert rel_err(A, A_fd) < 1e-6
        assert rel_err(S, S_fd) < 1e-6


@pytest.mark.parametrize("mode", ["torque", "acceleration"])
def test_cart_pole_jacobians_match_central_differences(mode, rng):
    dm = DiscreteModel(cart_pole(mode), 0.02, substeps=3)
    x0 = np.array([0.1, 0.4, -0.2, 0.3])
    u = rng.normal(size=(5, 1))
    _, A, S = dm.rollout(x0, u)
    assert rel_err(A, central_differences(lambda x: dm.rollout(x, u, jacobians=False)[0], x0)) < 1e-6
    assert rel_err(S, central_differences(lambda v: dm.rollout(x0, v[:, None], jacobians=False)[0],
                                          u.ravel())) < 1e-6


def test_held_blocks_jacobian_is_sum_of_sample_columns(rng):
    """S over blocks held for L samples equals the per-sample S with its columns summed per block."""
    arm = random_arm(3, rng)
    dm = DiscreteModel(arm, 0.032)
    x0 = np.concatenate([rng.normal(size=3), np.zeros(3)])
    u_blocks = rng.normal(size=(4, 1))
    xm, A, S_blocks = dm.rollout(x0, u_blocks, block_len=3)
    xm2, A2, S_samples = dm.rollout(x0, np.repeat(u_blocks, 3, axis=0))
    np.testing.assert_allclose(xm, xm2, rtol=1e-14)
    np.testing.assert_allclose(A, A2, rtol=1e-12)
    np.testing.assert_allclose(S_blocks, S_samples.reshape(6, 4, 3).sum(axis=2), rtol=1e-10, atol=1e-14)


def test_kinetic_energy_is_conserved_without_friction_and_torque(rng):
    arm = random_arm(3, rng, friction=False)
    x0 = np.concatenate([rng.uniform(-1, 1, 3), rng.normal(size=3)])
    E0 = arm.kinetic_energy(x0[:3], x0[3:])
    drifts = []
    for substeps in (2, 4):
        dm = DiscreteModel(arm, 0.032, substeps=substeps)
        X = dm.trajectory(x0, np.zeros((100, 1)))
        E = np.array([arm.kinetic_energy(x[:3], x[3:]) for x in X])
        drifts.append(np.max(np.abs(E - E0)) / E0)
    assert drifts[1] < 1e-6
    # RK4 is fourth order: halving the step shrinks the drift by about 2^4 (or it is at rounding level)
    assert drifts[1] < drifts[0] / 8 or drifts[1] < 1e-12


def test_friction_dissipates_energy(rng):
    arm = random_arm(2, rng)
    dm = DiscreteModel(arm, 0.032)
    x0 = np.array([0.0, 0.5, 1.0, -2.0])
    X = dm.trajectory(x0, np.zeros((50, 1)))
    E = np.array([arm.kinetic_energy(x[:2], x[2:]) for x in X])
    assert np.all(np.diff(E) < 0)


def test_rk4_global_error_is_fourth_order(rng):
    arm = random_arm(2, rng, friction=False)  # smooth: the asymptotic regime starts at coarse steps
    x0 = np.array([0.2, -0.4, 1.0, 0.5])
    u = np.full((10, 1), 0.3)
    ref = DiscreteModel(arm, 0.032, substeps=128).rollout(x0, u, jacobians=False)[0]
    errs = [np.linalg.norm(DiscreteModel(arm, 0.032, substeps=s).rollout(x0, u, jacobians=False)[0] - ref)
            for s in (2, 4)]
    assert 10 < errs[0] / errs[1] < 24  # ~16 for fourth order


def test_lm_step_matches_numpy_formula(rng):
    arm = random_arm(3, rng)
    dm = DiscreteModel(arm, 0.032)
    x0 = np.concatenate([rng.normal(size=3), rng.normal(scale=0.3, size=3)])
    r = rng.normal(scale=0.3, size=(6, 1))
    target = rng.normal(size=6)
    xm, _, S = dm.rollout(x0, r)
    e = xm - target
    mu = 0.01
    expected = r.ravel() - S.T @ np.linalg.solve(S @ S.T + mu**2 * np.eye(6), e)  # eq. (15)
    r_new, norm = dm.lm_step(x0, r, target, mu)
    np.testing.assert_allclose(r_new.ravel(), expected, rtol=1e-9, atol=1e-12)
    assert norm == pytest.approx(np.linalg.norm(e))


def test_non_physical_parameters_are_reported():
    from underact_cli.core.discretization import RolloutError
    from underact_cli.core.models import Link
    bad = PlanarArm((Link(0.3, 1.0, 0.1, -1.0, True), Link(0.3, 1.0, 0.1, -1.0, False)))
    with pytest.raises(RolloutError):
        DiscreteModel(bad, 0.01).step(np.zeros(4), 0.0)


@pytest.mark.parametrize("shape", [(4, 6), (6, 6), (6, 18)])
def test_the_compiled_regularized_solve_is_the_numpy_one(shape, rng):
    """kernels.regularized_solve is the compiled twin of pseudoinverse.regularized_solve (eq. 10, 15)."""
    from underact_cli.core import kernels
    from underact_cli.core.pseudoinverse import regularized_solve

    p, q = shape
    S = rng.normal(size=(p, q)) * np.logspace(0, -3, q)  # weak directions, like the passive joints'
    e = rng.normal(size=p)
    Z = np.hstack([rng.normal(size=(p, p)), S])  # the kernels keep [A | S] side by side
    for mu in (1e-4, 1e-2, 1.0):
        out = np.empty(q)
        kernels.regularized_solve(Z, p, e[:, None].copy(), mu, out)
        ref = regularized_solve(S, e, mu)
        cond = np.linalg.cond(S @ S.T + mu**2 * np.eye(p))
        np.testing.assert_allclose(out, ref, rtol=0, atol=1e-13 * cond * np.linalg.norm(ref))
        # both solve the regularised problem: its normal equation S^T (S v - e) + mu^2 v = 0
        normal = S.T @ (S @ out - e) + mu**2 * out
        assert np.linalg.norm(normal) < 1e-13 * cond * np.linalg.norm(S) * np.linalg.norm(e)
