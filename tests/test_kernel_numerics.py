"""The kernels' own numerics against independent truths: their tanh against libm's, their LDL^T solve against
numpy's, the planar arm's angle differences against cos and sin of the differences, and a known joint's rows
of ``A`` and ``S`` (which the rollout propagates without their structural zeros) against the double
integrator's closed form."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from underact_cli.core import kernels
from underact_cli.core.discretization import DiscreteModel
from underact_cli.core.models import planar_arm
from underact_cli.core.models.scratch import CD, COS, SD, SIN, tanh

from .conftest import random_arm


@njit
def _tanh_all(x: np.ndarray) -> np.ndarray:
    out = np.empty_like(x)
    for i in range(x.size):
        out[i] = tanh(x[i])
    return out


def test_the_kernels_tanh_is_within_two_ulp_of_libms_everywhere(rng):
    x = np.concatenate([rng.uniform(-30, 30, 100_000), rng.uniform(-1, 1, 100_000), rng.uniform(-1e-6, 1e-6, 1000),
                        np.linspace(-0.7, 0.7, 20_001), [0.625, -0.625, np.nextafter(0.625, 1), 22.0, -22.0]])
    got, libm = _tanh_all(x), np.tanh(x)
    ulp = np.abs(got - libm) / np.spacing(np.abs(libm))
    assert ulp.max() <= 2.0
    np.testing.assert_array_equal(_tanh_all(-x), -got)  # odd
    edges = _tanh_all(np.array([0.0, -0.0, 1e-300, 40.0, -40.0, np.inf, -np.inf, np.nan]))
    assert edges[0] == 0.0 and edges[2] == 1e-300 and list(edges[3:7]) == [1.0, -1.0, 1.0, -1.0]
    assert np.isnan(edges[7])


@njit
def _ldl_solve(A: np.ndarray, B: np.ndarray) -> tuple[bool, np.ndarray]:
    F, X = A.copy().reshape(1, *A.shape), B.copy()
    ok = kernels.ldl_inplace(F, 0, A.shape[0])
    if ok:
        kernels.ldl_solve_inplace(F, 0, A.shape[0], X, 0, X.shape[1])
    return ok, X


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_the_ldl_solve_is_numpys_for_spd_matrices_and_refuses_indefinite_ones(n, rng):
    for _ in range(20):
        G = rng.normal(size=(n, n))
        A, B = G @ G.T + 0.1 * np.eye(n), rng.normal(size=(n, 3))
        ok, X = _ldl_solve(A, B)
        assert ok
        np.testing.assert_allclose(X, np.linalg.solve(A, B), rtol=1e-10, atol=1e-12)
    indefinite = np.eye(n)
    indefinite[-1, -1] = -1.0
    assert not _ldl_solve(indefinite, np.ones((n, 1)))[0]


@njit
def _differences(params: np.ndarray, n: int, x: np.ndarray, first: int) -> tuple[np.ndarray, np.ndarray]:
    mats, vec = np.full((6, n, n), np.nan), np.zeros((6, n))
    planar_arm._angle_differences(params, n, x, mats, vec, first)
    return mats, vec


@pytest.mark.parametrize("gravity", [0.0, 9.81])
def test_the_angle_differences_are_cos_and_sin_of_the_differences(gravity, rng):
    arm = random_arm(4, rng, gravity=gravity)
    for first in range(4):
        q = rng.uniform(-np.pi, np.pi, 4)
        mats, vec = _differences(arm.kernel_params(), 4, np.concatenate([q, np.zeros(4)]), first)
        theta = np.cumsum(q)
        delta = theta[:, None] - theta[None, :]
        np.testing.assert_allclose(mats[CD, first:], np.cos(delta)[first:], rtol=0, atol=1e-14)
        np.testing.assert_allclose(mats[SD, first:], np.sin(delta)[first:], rtol=0, atol=1e-14)
        assert np.all(np.diag(mats[CD])[first:] == 1.0) and np.all(np.diag(mats[SD])[first:] == 0.0)
        if gravity:
            np.testing.assert_allclose(vec[COS], np.cos(theta), rtol=0, atol=1e-14)
            np.testing.assert_allclose(vec[SIN], np.sin(theta), rtol=0, atol=1e-14)
        else:
            assert not vec[COS].any() and not vec[SIN].any()  # no absolute angle needed in the plane


def test_a_known_joints_rows_of_a_and_s_are_the_double_integrators(rng):
    """In acceleration mode an active joint is a double integrator of its input, which RK4 integrates exactly:
    ``q(T) = q0 + v0 T + sum_b u_b dt (T - (b + 1/2) dt)``, ``v(T) = v0 + sum_b u_b dt``."""
    arm = random_arm(4, rng, "acceleration", gravity=9.81)
    model = DiscreteModel(arm, 0.02, substeps=3)
    m, n = 7, arm.n
    x0 = np.concatenate([rng.uniform(-1, 1, n), rng.normal(size=n)])
    _, A, S = model.rollout(x0, rng.normal(size=(m, model.n_u)))
    T, dt = m * model.dt, model.dt
    for r, i in enumerate(arm.active):
        A_q, A_v = np.zeros(2 * n), np.zeros(2 * n)
        A_q[i], A_q[n + i], A_v[n + i] = 1.0, T, 1.0
        np.testing.assert_allclose(A[i], A_q, rtol=0, atol=1e-14)
        np.testing.assert_allclose(A[n + i], A_v, rtol=0, atol=1e-14)
        S_q, S_v = np.zeros((m, model.n_u)), np.zeros((m, model.n_u))
        S_q[:, r] = dt * (T - (np.arange(m) + 0.5) * dt)
        S_v[:, r] = dt
        np.testing.assert_allclose(S[i], S_q.ravel(), rtol=0, atol=1e-14)
        np.testing.assert_allclose(S[n + i], S_v.ravel(), rtol=0, atol=1e-14)
