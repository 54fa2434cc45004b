"""Every robot kind (underact_cli.robots) declares what the tool asks of it, consistently with its model."""

from __future__ import annotations

from importlib.resources import files

import numpy as np
import pytest

from underact_cli.config.experiment import load_config
from underact_cli.core.models import KIND_CART_POLE, KIND_PLANAR_ARM
from underact_cli.core.plant import perturbed_robot
from underact_cli.robots import KINDS, kind_of

#: A shipped config of each kind.
EXAMPLES = {"planar_arm": "configs/paper_vi_a_3link.yaml", "cart_pole": "configs/cart_pole_transfer.yaml",
            "urdf": "examples/urdf_arm/three_link.yaml", "mjcf": "examples/mjcf_arm/pendubot.yaml"}
#: Kinds whose model is another kind's: the arms read from description files are planar arms.
BUILDS = {"urdf": "planar_arm", "mjcf": "planar_arm"}


def test_every_kind_has_an_example_and_a_kernel():
    assert set(EXAMPLES) == set(KINDS)
    kernels = {load_config(path).build_robot().kind for path in EXAMPLES.values()}
    assert kernels == {KIND_PLANAR_ARM, KIND_CART_POLE}


@pytest.mark.parametrize("name", sorted(KINDS))
def test_a_kind_builds_its_model_and_names_each_coordinate(name):
    cfg = load_config(EXAMPLES[name])
    kind, robot = cfg.robot_kind, cfg.build_robot()
    assert kind.name == name and isinstance(robot, kind.model)
    assert kind_of(robot) is KINDS[BUILDS.get(name, name)]
    coordinates = kind.coordinates(robot)
    assert len(coordinates) == robot.n == cfg.robot.n
    assert [c.unit == "deg" for c in coordinates] == list(robot.coordinate_is_angle)
    assert len({c.symbol for c in coordinates}) == robot.n
    assert set(kind.inputs) == {"torque", "acceleration"}
    assert cfg.robot.n_active == robot.n_u
    assert files("underact_cli.export").joinpath("c", kind.c_dynamics).is_file()


@pytest.mark.parametrize("name", sorted(KINDS))
def test_a_kinds_bodies_follow_the_robot(name):
    """What is drawn besides the links moves with the first point (a cart's box with the cart)."""
    cfg = load_config(EXAMPLES[name])
    kind, robot = cfg.robot_kind, cfg.build_robot()
    q = np.linspace(0.1, 0.4, robot.n)
    here, there = robot.joint_positions(q), robot.joint_positions(q + np.r_[0.3, np.zeros(robot.n - 1)])
    for a, b in zip(kind.bodies(robot, here), kind.bodies(robot, there), strict=True):
        assert b[0] - a[0] == pytest.approx(there[0, 0] - here[0, 0]) and a[2:] == b[2:]


@pytest.mark.parametrize("name", sorted(KINDS))
def test_a_kinds_symbolic_dynamics_are_its_models(name, rng):
    """The CasADi terms (the peers' model) against the model's numpy M(q) and c + g + d at random states."""
    ca = pytest.importorskip("casadi")
    cfg = load_config(EXAMPLES[name])
    robot = perturbed_robot(cfg.build_robot(), {}, {"viscous": 0.05, "dry": 0.02})  # friction terms too
    q, qd = ca.SX.sym("q", robot.n), ca.SX.sym("qd", robot.n)
    terms = ca.Function("terms", [q, qd], list(cfg.robot_kind.symbolic_terms(ca, robot, q, qd)))
    for _ in range(5):
        qv, qdv = rng.uniform(-2, 2, robot.n), rng.uniform(-3, 3, robot.n)
        M, h = (np.array(v) for v in terms(qv, qdv))
        np.testing.assert_allclose(M, robot.mass_matrix(qv), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(h.ravel(), robot.bias(qv, qdv), rtol=1e-12, atol=1e-12)
