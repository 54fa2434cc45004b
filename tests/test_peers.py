"""The CasADi peers: their model of the robots agrees with the compiled kernels."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import underact_cli as ua
from underact_cli.errors import UnderactError
from underact_cli.peers import require_casadi

from .conftest import CONFIGS, cart_pole, random_arm

casadi = pytest.importorskip("casadi")
from underact_cli.peers.casadi_model import SymbolicModel  # noqa: E402 (needs CasADi)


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
