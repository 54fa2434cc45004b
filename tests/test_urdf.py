"""Planar arms from URDF: the extracted parameters against hand-derived ones, the planar model's M(q) and
gravity against the URDF's own 3-D kinematics, the double-pendulum benchmark's identified model, bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from underact_cli.robots.chain import RobotFileError
from underact_cli.robots.urdf_chain import read_chain

DATA = Path(__file__).parent / "data" / "double_pendulum"


def _link(name: str, mass: float, xyz: str, rpy: str = "0 0 0",
          inertia: tuple[float, ...] = (0.01, 0.02, 0.03, 0.0, 0.0, 0.0)) -> str:
    """A link with its inertial: ``inertia`` = (ixx, iyy, izz, ixy, ixz, iyz) [kg m^2]."""
    tensor = " ".join(f'{k}="{v}"' for k, v in zip(("ixx", "iyy", "izz", "ixy", "ixz", "iyz"), inertia))
    return (f'<link name="{name}"><inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{mass}"/>'
            f'<inertia {tensor}/></inertial></link>')


def _joint(name: str, parent: str, child: str, xyz: str, rpy: str = "0 0 0", axis: str = "0 1 0",
           kind: str = "revolute", dynamics: str = "") -> str:
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>{dynamics}</joint>')


def _robot(*parts: str, driven: tuple[str, ...] = ()) -> str:
    transmissions = "".join(f'<transmission name="t_{j}"><joint name="{j}"/></transmission>' for j in driven)
    return f'<robot name="test">{"".join(parts)}{transmissions}</robot>'


#: A 3-link arm turning about the root's y axis (a vertical plane): joint 2's frame pitched by 0.4 rad about
#: the axis and 0.05 m out of the plane, joint 3's frame flipped about x (its axis written as -y), centres of
#: mass off the links' lines, link 1's inertia tensor turned, a tip frame ending link 3.
THREE_LINK = _robot(
    _link("base", 1.0, "0 0 0"),
    _link("l1", 1.2, "0.15 0 0.02", rpy="0.3 0.2 0.1", inertia=(0.012, 0.02, 0.03, 0.001, -0.0005, 0.002)),
    _link("l2", 0.8, "0.1 0 -0.03"),
    _link("l3", 0.5, "0.12 0 0.01"),
    '<link name="tip"/>',
    _joint("j1", "base", "l1", "0 0 0", dynamics='<dynamics damping="0.01" friction="0.05"/>'),
    _joint("j2", "l1", "l2", "0.3 0.05 0", rpy="0 0.4 0"),
    _joint("j3", "l2", "l3", "0.25 0 0", rpy="3.141592653589793 0 0", axis="0 -1 0"),
    _joint("tip_joint", "l3", "tip", "0.2 0 0", kind="fixed"),
    driven=("j1", "j3"))

#: A 4-link arm in the horizontal plane (axes along the root's z), joint 3's axis written as -z, a payload
#: fixed to link 4.
FOUR_LINK = _robot(
    _link("base", 1.0, "0 0 0"),
    *[_link(f"l{i}", 0.5 + 0.1 * i, f"{0.1 + 0.01 * i} {0.01 * i} 0", inertia=(0.01, 0.01, 0.002 * i, 0, 0, 0))
      for i in range(1, 5)],
    _link("payload", 0.3, "0 0 0", inertia=(0.001, 0.001, 0.0004, 0, 0, 0)),
    _joint("j1", "base", "l1", "0 0 0.1", axis="0 0 1"),
    _joint("j2", "l1", "l2", "0.3 0 0", rpy="0 0 0.5", axis="0 0 1"),
    _joint("j3", "l2", "l3", "0.3 0 0", axis="0 0 -1"),
    _joint("j4", "l3", "l4", "0.25 0 0", axis="0 0 1"),
    _joint("fix", "l4", "payload", "0.2 0 0", kind="fixed"),
    driven=("j1", "j2", "j4"))


def _write(tmp_path: Path, text: str, name: str = "arm.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_three_link_arm_in_a_vertical_plane_has_its_hand_derived_parameters(tmp_path):
    chain = read_chain(_write(tmp_path, THREE_LINK))
    # the plane: normal +y, its y the root's +z, so its x is the root's -x; gravity wholly in the plane
    np.testing.assert_allclose(chain.plane, [[-1, 0, 0], [0, 0, 1], [0, 1, 0]], atol=1e-15)
    assert chain.gravity == pytest.approx(9.81)
    l1, l2, l3 = chain.links
    assert [link.length for link in chain.links] == pytest.approx([0.3, 0.25, 0.2], abs=1e-14)  # 0.05 m off: out
    assert [link.mass for link in chain.links] == [1.2, 0.8, 0.5]
    # along and across each link's line (across: -z of the link's frame; link 3's frame is flipped)
    assert (l1.com, l1.com_offset) == pytest.approx((0.15, -0.02), abs=1e-14)
    assert (l2.com, l2.com_offset) == pytest.approx((0.1, 0.03), abs=1e-14)
    assert (l3.com, l3.com_offset) == pytest.approx((0.12, 0.01), abs=1e-14)
    assert (l2.inertia, l3.inertia) == pytest.approx((0.02, 0.02))  # iyy: their frames turn about y
    # link 1's turned tensor: n^T R I R^T n with R of rpy (0.3, 0.2, 0.1)
    roll, pitch, yaw = 0.3, 0.2, 0.1
    Rx = np.array([[1, 0, 0], [0, np.cos(roll), -np.sin(roll)], [0, np.sin(roll), np.cos(roll)]])
    Ry = np.array([[np.cos(pitch), 0, np.sin(pitch)], [0, 1, 0], [-np.sin(pitch), 0, np.cos(pitch)]])
    Rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    row = (Rz @ Ry @ Rx)[1]
    tensor = np.array([[0.012, 0.001, -0.0005], [0.001, 0.02, 0.002], [-0.0005, 0.002, 0.03]])
    assert l1.inertia == pytest.approx(row @ tensor @ row, rel=1e-14)
    assert [j.offset for j in chain.joints] == pytest.approx([-np.pi, 0.4, 0.0], abs=1e-14)
    assert [j.sign for j in chain.joints] == [1.0, 1.0, 1.0]  # j3's -y, flipped with its frame, is +y
    assert [link.active for link in chain.links] == [True, False, True]
    assert (l1.viscous, l1.dry, l2.viscous, l2.dry) == (0.01, 0.05, 0.0, 0.0)


def test_a_four_link_horizontal_arm_lumps_its_payload_and_turns_a_reversed_joint(tmp_path):
    chain = read_chain(_write(tmp_path, FOUR_LINK), tip="payload")
    assert chain.gravity == 0.0  # vertical axes: a horizontal plane
    assert [j.sign for j in chain.joints] == [1.0, 1.0, -1.0, 1.0]
    assert [link.length for link in chain.links] == pytest.approx([0.3, 0.3, 0.25, 0.2], abs=1e-14)
    assert [j.offset for j in chain.joints] == pytest.approx([0.0, 0.5, 0.0, 0.0], abs=1e-14)
    l4 = chain.links[3]
    m4 = 0.9
    assert l4.mass == pytest.approx(m4 + 0.3)
    com = (m4 * np.array([0.14, 0.04]) + 0.3 * np.array([0.2, 0.0])) / (m4 + 0.3)
    assert (l4.com, l4.com_offset) == pytest.approx(tuple(com), abs=1e-14)
    parallel = m4 * np.sum((np.array([0.14, 0.04]) - com) ** 2) + 0.3 * np.sum((np.array([0.2, 0]) - com) ** 2)
    assert l4.inertia == pytest.approx(0.008 + 0.0004 + parallel, rel=1e-13)
    assert [link.active for link in chain.links] == [True, True, False, True]


# -- the planar model against the URDF's own 3-D kinematics ----------------------------------------------
def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    k = axis / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _urdf_bodies(path: Path, q_urdf: np.ndarray, chain_joints: list[str]):
    """Every massive link's mass, world centre of mass, world inertia tensor and angular-velocity Jacobian
    (the world axes of the chain's joints above it) at the URDF joint angles, from the file alone (an
    independent reading: ElementTree, Rodrigues' rotation about each joint's axis)."""
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()

    def floats(e, key, default):
        return np.array([float(v) for v in (e.get(key, default) if e is not None else default).split()])

    def pose(origin):
        r, p, y = floats(origin, "rpy", "0 0 0")
        T = np.eye(4)
        T[:3, :3] = _rotation(np.array([0, 0, 1.0]), y) @ _rotation(np.array([0, 1.0, 0]), p) \
            @ _rotation(np.array([1.0, 0, 0]), r)
        T[:3, 3] = floats(origin, "xyz", "0 0 0")
        return T

    joints = {j.find("child").get("link"): j for j in root.findall("joint")}
    angle = dict(zip(chain_joints, q_urdf))
    world: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # link -> (pose, angular-velocity Jacobian)

    def frame(link):
        if link not in world:
            j = joints.get(link)
            if j is None:
                world[link] = (np.eye(4), np.zeros((3, len(chain_joints))))
            else:
                above, jw = frame(j.find("parent").get("link"))
                T = above @ pose(j.find("origin"))
                axis = floats(j.find("axis"), "xyz", "1 0 0")
                turn = np.eye(4)
                turn[:3, :3] = _rotation(axis, angle.get(j.get("name"), 0.0))
                jw = jw.copy()
                if j.get("name") in angle:
                    jw[:, chain_joints.index(j.get("name"))] = T[:3, :3] @ axis / np.linalg.norm(axis)
                world[link] = (T @ turn, jw)
        return world[link]

    bodies = []
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None or float(inertial.find("mass").get("value")) == 0:
            continue
        T_link, jw = frame(link.get("name"))
        T = T_link @ pose(inertial.find("origin"))
        t = inertial.find("inertia")
        ixx, iyy, izz, ixy, ixz, iyz = (float(t.get(k, "0")) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"))
        tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        bodies.append((float(inertial.find("mass").get("value")), T[:3, 3], T[:3, :3] @ tensor @ T[:3, :3].T, jw))
    return bodies


def _urdf_mass_matrix_and_gravity(path: Path, q: np.ndarray, names: list[str], g: float, h: float = 1e-6):
    """M(q) = sum m Jv^T Jv + Jw^T I Jw and the gradient of the potential g sum m z, in the URDF's angles, the
    linear Jacobians by central differences of the centres of mass."""
    n = len(q)
    base = _urdf_bodies(path, q, names)
    jv = [np.zeros((3, n)) for _ in base]
    grad = np.zeros(n)
    for k in range(n):
        e = np.zeros(n)
        e[k] = h
        for b, ((m, cp, _, _), (_, cm, _, _)) in enumerate(zip(_urdf_bodies(path, q + e, names),
                                                               _urdf_bodies(path, q - e, names))):
            jv[b][:, k] = (cp - cm) / (2 * h)
            grad[k] += g * m * (cp[2] - cm[2]) / (2 * h)
    M = sum(m * v.T @ v + w.T @ inertia @ w for (m, _, inertia, w), v in zip(base, jv))
    return M, grad


@pytest.mark.parametrize("urdf, tip", [(THREE_LINK, None), (FOUR_LINK, "payload")], ids=["3-link", "4-link"])
def test_the_planar_model_has_the_urdfs_own_mass_matrix_and_gravity(tmp_path, urdf, tip, rng):
    """In the URDF's angles: M_urdf = S M(q) S and the potential's gradient is S g(q), S the joints' signs and
    q their planar angles; at random configurations, by the file's 3-D kinematics (the base included)."""
    from underact_cli.core.models import PlanarArm

    path = _write(tmp_path, urdf)
    chain = read_chain(path, tip=tip)
    arm = PlanarArm(chain.links, gravity=chain.gravity)
    names = [j.name for j in chain.joints]
    S = np.diag([j.sign for j in chain.joints])
    for _ in range(3):
        q_urdf = rng.uniform(-np.pi, np.pi, len(names))
        M, grad = _urdf_mass_matrix_and_gravity(path, q_urdf, names, 9.81)
        q = chain.to_planar(q_urdf)
        np.testing.assert_allclose(S @ arm.mass_matrix(q) @ S, M, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(S @ arm.gravity_torque(q), grad, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(chain.to_file(q), q_urdf, atol=1e-12)


# -- the double-pendulum benchmark's identified model ------------------------------------------------------
def test_the_double_pendulum_urdf_gives_its_identified_parameters():
    """design C.1, model 1.0 of the public double-pendulum benchmark: the URDF read with the inertias about the
    joints gives the parameters of the model_parameters.yml beside it."""
    chain = read_chain(DATA / "pendubot.urdf", inertia_about="joint")
    p = yaml.safe_load((DATA / "model_parameters.yml").read_text())
    l1, l2 = chain.links
    assert (l1.mass, l2.mass) == (p["m1"], p["m2"])
    assert l1.length == pytest.approx(p["l1"], abs=1e-15)
    assert (l1.com, np.hypot(l2.com, l2.com_offset)) == pytest.approx((p["r1"], p["r2"]), abs=1e-15)
    about_joint = [link.inertia + link.mass * (link.com**2 + link.com_offset**2) for link in chain.links]
    assert about_joint == pytest.approx([p["I1"], p["I2"]], rel=1e-13)
    assert [(link.viscous, link.dry) for link in chain.links] == [(p["b1"], p["cf1"]), (p["b2"], p["cf2"])]
    assert chain.gravity == pytest.approx(p["g"], rel=1e-15)
    assert [link.active for link in chain.links] == [True, False]  # its one <transmission>: a pendubot
    # their q = 0 hangs down: link 1 at -90 deg in our plane, link 2 along it (the file's rpy -3.1416 rounds pi)
    assert chain.joints[0].offset == pytest.approx(-np.pi / 2, abs=1e-15)
    assert abs(chain.joints[1].offset) < 1e-5 and [j.sign for j in chain.joints] == [1.0, 1.0]


# -- bad files: one line naming the file and the element ---------------------------------------------------
_TWO = (_link("base", 1.0, "0 0 0"), _link("a", 1.0, "0.1 0 0"), _link("b", 1.0, "0.1 0 0"),
        _joint("j1", "base", "a", "0 0 0"), _joint("j2", "a", "b", "0.3 0 0"))


@pytest.mark.parametrize("text, kwargs, expected", [
    ("<robot><link name='a'>", {}, "not XML"),
    (_robot(*_TWO, driven=("j1",)), {"joints": ["j1", "nope"]}, "no joint 'nope' in the file"),
    (_robot(*_TWO[:4], _joint("j2", "a", "b", "0.3 0 0", kind="prismatic"), driven=("j1",)), {},
     "joint 'j2' is prismatic; an arm's joints are revolute or continuous"),
    (_robot(*_TWO[:4], _joint("j2", "a", "b", "0.3 0 0", axis="0 0 1"), driven=("j1",)), {},
     "joint 'j2': its axis is 90 deg off that of joint 'j1'; a planar arm's axes are parallel"),
    (_robot(*_TWO, _link("c", 1.0, "0.1 0 0"), _joint("j3", "a", "c", "0.3 0 0"), driven=("j1",)), {},
     "the chain branches at link 'a' (joints 'j2', 'j3')"),
    (_robot(*_TWO[:2], '<link name="b"/>', *_TWO[3:], driven=("j1",)), {},
     "link 'b': no <inertial> (joint 'j2' moves it)"),
    (_robot(_TWO[0], _link("a", -1.0, "0.1 0 0"), *_TWO[2:], driven=("j1",)), {},
     "link 'a': mass -1 kg; a mass is positive"),
    (_robot(_TWO[0], _link("a", 1.0, "0.1 0 0", inertia=(0.01, 0.01, 0.01, 0.05, 0, 0)), *_TWO[2:],
            driven=("j1",)), {}, "link 'a': its inertia tensor is not positive semidefinite"),
    (_robot(*_TWO), {}, "no <transmission> says which joints are driven: name the passive ones in robot.passive"),
])
def test_a_bad_urdf_is_one_line_naming_the_file_and_the_element(tmp_path, text, kwargs, expected):
    path = _write(tmp_path, text)
    with pytest.raises(RobotFileError) as err:
        read_chain(path, **kwargs)
    message = str(err.value)
    assert message.startswith(f"{path}: ") and expected in message and "\n" not in message, message


def test_a_config_with_a_bad_urdf_fails_in_one_line_naming_the_config_and_the_key(tmp_path):
    from .conftest import run_cli

    _write(tmp_path, _robot(*_TWO[:4], _joint("j2", "a", "b", "0.3 0 0", kind="prismatic"), driven=("j1",)))
    config = tmp_path / "arm.yaml"
    config.write_text("name: a\nrobot: {kind: urdf, file: arm.urdf}\nmotion: {start: [0, 0], goal: [10, 0]}\n"
                      "timing: {T: 0.2, m: 4, m_S: 4}\ncontrollers: {el: {mu: 0.001}, no: {mu: 0.01}}\n")
    proc = run_cli("validate", str(config))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith(f"error: {config}: robot.file: {tmp_path / 'arm.urdf'}: joint 'j2' is prismatic"), line


def test_underact_robot_prints_a_planar_arm_block_that_builds_the_same_arm(tmp_path, rng):
    from underact_cli.robots.planar_arm import PlanarArmConfig
    from underact_cli.robots.urdf import UrdfArmConfig

    from .conftest import run_cli

    path = _write(tmp_path, THREE_LINK)
    proc = run_cli("robot", str(path))
    assert proc.returncode == 0, proc.stderr
    assert "com_offset [m]" in proc.stdout and "q at the file's 0 [deg]" in proc.stdout
    block = yaml.safe_load(proc.stdout[proc.stdout.index("robot:"):])["robot"]
    from_block = PlanarArmConfig(**block).build()
    from_urdf = UrdfArmConfig(kind="urdf", file=str(path)).build()
    q, qd = rng.uniform(-np.pi, np.pi, 3), rng.normal(size=3)
    np.testing.assert_allclose(from_block.mass_matrix(q), from_urdf.mass_matrix(q), rtol=1e-15)
    np.testing.assert_allclose(from_block.bias(q, qd), from_urdf.bias(q, qd), rtol=1e-15)


def test_the_urdf_example_is_planned_and_simulated_end_to_end(tmp_path):
    """examples/urdf_arm: VI-A's motion on an arm read from its URDF; NO ends on target (FF does not, the
    plant's passive links being heavier than the model's)."""
    import h5py

    from .conftest import ROOT, run_cli

    out = tmp_path / "urdf.h5"
    proc = run_cli("simulate", str(ROOT / "examples" / "urdf_arm" / "three_link.yaml"), "-o", str(out),
                   "--controllers", "ff,no")
    assert proc.returncode == 0, proc.stderr
    with h5py.File(out, "r") as f:
        no, ff = f["runs/no/final_error"][()], f["runs/ff/final_error"][()]
    assert np.all(np.abs(np.degrees(no)) < 2.0) and np.abs(np.degrees(ff)).max() > 2.0


def _benchmark_model(p: dict, q: np.ndarray, qd: np.ndarray, tau: np.ndarray):
    """The double-pendulum benchmark's equations of motion (its 'UnderactuatedLecture' formulas: q = 0 hangs
    down, q2 relative, inertias about the joints, motor inertia Ir and gear ratio gr): M, C qd, the gravity
    vector G (M qdd + C qd = G + tau - F) and the accelerations; written out here from its published formulas."""
    m1, m2, l1, r1, r2, I1, I2, Ir, gr, g = (p[k] for k in ("m1", "m2", "l1", "r1", "r2", "I1", "I2", "Ir", "gr",
                                                               "g"))
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    M = np.array([[I1 + I2 + m2 * l1**2 + 2 * m2 * l1 * r2 * c2 + gr**2 * Ir + Ir, I2 + m2 * l1 * r2 * c2 - gr * Ir],
                  [I2 + m2 * l1 * r2 * c2 - gr * Ir, I2 + gr**2 * Ir]])
    C = np.array([[-2 * m2 * l1 * r2 * s2 * qd[1], -m2 * l1 * r2 * s2 * qd[1]], [m2 * l1 * r2 * s2 * qd[0], 0.0]])
    G = np.array([-m1 * g * r1 * np.sin(q[0]) - m2 * g * (l1 * np.sin(q[0]) + r2 * np.sin(q[0] + q[1])),
                  -m2 * g * r2 * np.sin(q[0] + q[1])])
    return M, C @ qd, G, np.linalg.solve(M, G + tau - C @ qd)


def test_the_double_pendulum_has_the_benchmarks_equations_of_motion(rng):
    """With the benchmark's simulation settings (motor inertia, damping and Coulomb friction zero), our arm of its
    identified parameters has its M(q), Coriolis, gravity and accelerations to 1e-12 at random states and
    torques, as a pendubot and as an acrobot; our angles are theirs with link 1 turned by -90 deg (their zero
    hangs down), our inertias theirs moved from the joints to the centres of mass. The arm read from the URDF
    has them to 1e-4 (the file's rpy of -3.1416 for pi turns link 2 by 7e-6 rad)."""
    from dataclasses import replace

    from underact_cli.core.models import Link, PlanarArm, forward_dynamics

    p = dict(yaml.safe_load((DATA / "model_parameters.yml").read_text()), Ir=0.0)
    ours = (Link(p["l1"], p["m1"], p["r1"], p["I1"] - p["m1"] * p["r1"] ** 2, True),
            Link(p["l2"], p["m2"], p["r2"], p["I2"] - p["m2"] * p["r2"] ** 2, True))
    chain = read_chain(DATA / "pendubot.urdf", inertia_about="joint")
    from_urdf = tuple(replace(link, viscous=0.0, dry=0.0) for link in chain.links)
    offsets = np.array([-np.pi / 2, 0.0])
    for links, to_planar, tolerance in ((ours, lambda q: q + offsets, 1e-12), (from_urdf, chain.to_planar, 1e-4)):
        for active in ((True, False), (False, True)):  # pendubot and acrobot
            arm = PlanarArm(tuple(replace(link, active=a) for link, a in zip(links, active)), gravity=p["g"])
            for _ in range(10):
                q_theirs, qd, tau = rng.uniform(-np.pi, np.pi, 2), rng.normal(0.0, 3.0, 2), rng.normal(0.0, 3.0, 2)
                tau[[not a for a in active]] = 0.0
                M, coriolis, G, qdd = _benchmark_model(p, q_theirs, qd, tau)
                q = to_planar(q_theirs)
                np.testing.assert_allclose(arm.mass_matrix(q), M, rtol=tolerance, atol=1e-14)
                np.testing.assert_allclose(arm.coriolis(q, qd), coriolis, rtol=tolerance, atol=tolerance)
                np.testing.assert_allclose(arm.gravity_torque(q), -G, rtol=tolerance, atol=tolerance)
                np.testing.assert_allclose(forward_dynamics(arm, q, qd, tau[list(active)]), qdd, rtol=tolerance,
                                           atol=tolerance)
