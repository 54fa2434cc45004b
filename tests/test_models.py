"""Closed-form dynamics against independent derivations."""

from __future__ import annotations

import numpy as np
import pytest

from underact_cli.core.discretization import DiscreteModel
from underact_cli.core.models import Link, PlanarArm, forward_dynamics

from .conftest import cart_pole, random_arm


def textbook_two_link(arm: PlanarArm, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """M and c of the 2-link planar arm as in Spong, Hutchinson & Vidyasagar, sec. 7.4."""
    l1 = arm.links[0].length
    m1, m2 = arm.links[0].mass, arm.links[1].mass
    lc1, lc2 = arm.links[0].com, arm.links[1].com
    I1, I2 = arm.links[0].inertia, arm.links[1].inertia
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    M = np.array([[m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I1 + I2,
                   m2 * (lc2**2 + l1 * lc2 * c2) + I2],
                  [m2 * (lc2**2 + l1 * lc2 * c2) + I2, m2 * lc2**2 + I2]])
    h = -m2 * l1 * lc2 * s2
    c = np.array([h * (2 * qd[0] * qd[1] + qd[1] ** 2), -h * qd[0] ** 2])
    return M, c


def mass_matrix_from_jacobians(arm: PlanarArm, q: np.ndarray) -> np.ndarray:
    """M = sum_i m_i Jv_i^T Jv_i + I_i Jw_i^T Jw_i with Jacobians of the centres of mass."""
    n = arm.n
    theta = np.cumsum(q)
    M = np.zeros((n, n))
    for i, link in enumerate(arm.links):
        Jv = np.zeros((2, n))
        for j in range(i + 1):  # joint j moves everything from link j on
            # position of the centre of mass relative to joint j
            r = sum(arm.links[k].length * np.array([np.cos(theta[k]), np.sin(theta[k])]) for k in range(j, i))
            r = r + link.com * np.array([np.cos(theta[i]), np.sin(theta[i])]) \
                + link.com_offset * np.array([-np.sin(theta[i]), np.cos(theta[i])])  # left of the line
            Jv[:, j] = [-r[1], r[0]]
        Jw = (np.arange(n) <= i).astype(float)
        M += link.mass * Jv.T @ Jv + link.inertia * np.outer(Jw, Jw)
    return M


def coriolis_from_christoffel(arm: PlanarArm, q: np.ndarray, qd: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """c_k = sum_ij Gamma_ijk qd_i qd_j with dM/dq by central differences of the Jacobian-built M."""
    n = arm.n
    dM = np.zeros((n, n, n))  # dM[p] = dM/dq_p
    for p in range(n):
        e = np.zeros(n)
        e[p] = eps
        dM[p] = (mass_matrix_from_jacobians(arm, q + e) - mass_matrix_from_jacobians(arm, q - e)) / (2 * eps)
    c = np.zeros(n)
    for k in range(n):
        for i in range(n):
            for j in range(n):
                c[k] += 0.5 * (dM[i][k, j] + dM[j][k, i] - dM[k][i, j]) * qd[i] * qd[j]
    return c


def test_two_link_matches_textbook(rng):
    arm = random_arm(2, rng, offset=False)  # the textbook's centres of mass lie on the links' lines
    for _ in range(5):
        q, qd = rng.uniform(-np.pi, np.pi, 2), rng.normal(size=2)
        M, c = textbook_two_link(arm, q, qd)
        np.testing.assert_allclose(arm.mass_matrix(q), M, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(arm.coriolis(q, qd), c, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("n", [3, 4, 5])
def test_n_link_matches_jacobian_and_christoffel_derivation(n, rng):
    arm = random_arm(n, rng)
    q, qd = rng.uniform(-np.pi, np.pi, n), rng.normal(size=n)
    np.testing.assert_allclose(arm.mass_matrix(q), mass_matrix_from_jacobians(arm, q), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(arm.coriolis(q, qd), coriolis_from_christoffel(arm, q, qd), rtol=1e-6, atol=1e-9)


def test_gravity_torque_is_gradient_of_potential(rng):
    arm = random_arm(3, rng, gravity=9.81)
    q = rng.uniform(-np.pi, np.pi, 3)

    def potential(q):
        y = np.cumsum(q)
        heights, base = [], 0.0
        for i, link in enumerate(arm.links):
            heights.append(base + link.com * np.sin(y[i]) + link.com_offset * np.cos(y[i]))
            base += link.length * np.sin(y[i])
        return 9.81 * sum(link.mass * h for link, h in zip(arm.links, heights))

    eps = 1e-6
    grad = [(potential(q + eps * e) - potential(q - eps * e)) / (2 * eps) for e in np.eye(3)]
    np.testing.assert_allclose(arm.gravity_torque(q), grad, rtol=1e-7, atol=1e-9)


def _potential(arm: PlanarArm, q: np.ndarray) -> float:
    """g sum_i m_i y_i from the centres of mass's positions (offsets to the left of the links' lines)."""
    theta, base, energy = np.cumsum(q), 0.0, 0.0
    for i, link in enumerate(arm.links):
        energy += link.mass * (base + link.com * np.sin(theta[i]) + link.com_offset * np.cos(theta[i]))
        base += link.length * np.sin(theta[i])
    return arm.gravity * energy


def test_an_arm_under_gravity_with_offset_centres_of_mass_conserves_its_energy(rng):
    """Without friction and input, 1/2 q'^T M q' (M built from the centres of mass's Jacobians) plus the
    potential of their heights stays constant over a second of free swinging, to the integrator's error."""
    arm = random_arm(3, rng, gravity=9.81, friction=False)
    assert all(link.com_offset != 0.0 for link in arm.links)
    X = DiscreteModel(arm, 0.01, substeps=8).trajectory(np.array([0.4, -0.8, 1.1, 0.0, 0.5, -0.3]),
                                                         np.zeros((100, 1)))

    def energy(x: np.ndarray) -> float:
        q, qd = x[:3], x[3:]
        return 0.5 * qd @ mass_matrix_from_jacobians(arm, q) @ qd + _potential(arm, q)

    energies = np.array([energy(x) for x in X])
    swing = np.ptp([_potential(arm, x[:3]) for x in X])
    assert swing > 1.0  # the arm does swing: energy moves between its kinetic and potential parts
    assert np.ptp(energies) < 1e-6 * swing


def test_acceleration_mode_realises_the_commanded_acceleration(rng):
    arm = random_arm(3, rng, input_mode="acceleration")
    q, qd, u = rng.normal(size=3), rng.normal(size=3), np.array([1.7])
    qdd = forward_dynamics(arm, q, qd, u)
    assert qdd[0] == pytest.approx(1.7)
    # the implied torque, applied in torque mode, gives the same accelerations
    tau = arm.implied_torque(q, qd, qdd)
    np.testing.assert_allclose(forward_dynamics(arm.with_input_mode("torque"), q, qd, tau), qdd, rtol=1e-10)
    # and the passive joints carry no torque
    residual = arm.mass_matrix(q) @ qdd + arm.bias(q, qd)
    np.testing.assert_allclose(residual[1:], 0.0, atol=1e-12)


@pytest.mark.parametrize("mode", ["torque", "acceleration"])
@pytest.mark.parametrize("robot_kind", ["arm3", "arm4", "cartpole"])
def test_compiled_dynamics_match_numpy_model(robot_kind, mode, rng):
    robot = {"arm3": lambda: random_arm(3, rng, mode, gravity=2.0),
             "arm4": lambda: random_arm(4, rng, mode),
             "cartpole": lambda: cart_pole(mode)}[robot_kind]()
    dm = DiscreteModel(robot, 0.01)
    for _ in range(5):
        x = rng.normal(size=2 * robot.n)
        u = rng.normal(size=robot.n_u)
        xdot, _, _ = dm.continuous_jacobians(x, u)
        np.testing.assert_allclose(xdot[robot.n:], forward_dynamics(robot, x[:robot.n], x[robot.n:], u),
                                   rtol=1e-10, atol=1e-12)


def test_cart_pole_energy_with_gravity_is_conserved(rng):
    """Without friction and input the cart-pole conserves kinetic plus potential energy."""
    cp = cart_pole()
    from dataclasses import replace
    cp = replace(cp, cart_viscous=0.0, cart_dry=0.0, pole_viscous=0.0, pole_dry=0.0)
    dm = DiscreteModel(cp, 0.01, substeps=4)
    x0 = np.array([0.0, 0.3, 0.2, -0.5])
    X = dm.trajectory(x0, np.zeros((200, 1)))

    def energy(x):
        return cp.kinetic_energy(x[:2], x[2:]) + cp.pole_mass * cp.gravity * cp.pole_com * np.cos(x[1])

    E = np.array([energy(x) for x in X])
    assert np.max(np.abs(E - E[0])) < 1e-7 * abs(E[0])


def test_links_need_an_active_joint():
    link = Link(0.3, 1.0, 0.15, 0.01, active=False)
    with pytest.raises(ValueError, match="active"):
        PlanarArm((link, link))


def test_cart_pole_config_builds_the_model():
    from underact_cli.robots.cart_pole import CartPoleConfig
    cfg = CartPoleConfig(kind="cart_pole", cart_mass=1.0, pole_mass=0.3, pole_com=0.25, pole_inertia=0.006,
                         pole_length=0.5, cart_dry=0.2, input="acceleration")
    robot = cfg.build()
    assert robot.cart_dry == 0.2 and robot.input_mode == "acceleration" and robot.pole_com == 0.25
