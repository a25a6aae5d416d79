"""URDF import and export: round trips, hand-computed merges, every error case."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from chasles import SerialRobot, SpatialInertia, se3
from chasles.errors import URDFError
from chasles.urdf import load_urdf, rotation_to_rpy, rpy_to_rotation, to_urdf

from .conftest import robots_dir

DATA = Path(__file__).parent / "data"


# ---------------------------------------------------------------- helpers
def Rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def pose(R=None, p=(0, 0, 0)):
    g = np.eye(4)
    g[:3, :3] = np.eye(3) if R is None else R
    g[:3, 3] = p
    return g


def random_robot(rng, n: int) -> SerialRobot:
    kinds = ["prismatic" if rng.random() < 0.3 else "revolute" for _ in range(n)]
    screws = []
    for kind in kinds:
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        screws.append(np.concatenate([np.zeros(3), d]) if kind == "prismatic" else se3.screw(d, rng.normal(size=3)))
    inertias = []
    for _ in range(n):
        A = rng.normal(size=(3, 3)) * 0.1
        S = A @ A.T
        inertias.append(
            SpatialInertia.from_mass_com_inertia(rng.uniform(0.5, 5), rng.normal(size=3), np.trace(S) * np.eye(3) - S)
        )
    bounded = rng.random(n) < 0.5
    one_sided = rng.random(n) < 0.3
    return SerialRobot.from_screws(
        screws,
        se3.exp(rng.normal(size=6)),
        joint_types=kinds,
        inertias=inertias,
        viscous=rng.uniform(0, 1, n),
        coulomb=rng.uniform(0, 1, n),
        lower=np.where(bounded | one_sided, -rng.uniform(0.5, 3, n), -np.inf),
        upper=np.where(bounded, rng.uniform(0.5, 3, n), np.inf),
        velocity_limits=np.where(rng.random(n) < 0.5, rng.uniform(1, 5, n), np.inf),
        effort_limits=np.where(rng.random(n) < 0.5, rng.uniform(10, 100, n), np.inf),
        joint_names=[f"j{i}" for i in range(n)],
        name="random_arm",
    )


def assert_same_robot(a: SerialRobot, b: SerialRobot, atol=1e-12):
    assert a.n == b.n
    assert a.joint_types == b.joint_types
    assert a.joint_names == b.joint_names
    np.testing.assert_allclose(a.screws, b.screws, rtol=0, atol=atol)
    np.testing.assert_allclose(a.home_pose, b.home_pose, rtol=0, atol=atol)
    scale = np.max(np.abs(b.inertias))
    np.testing.assert_allclose(a.inertias, b.inertias, rtol=0, atol=atol * scale)
    for key in ("lower", "upper", "velocity_limits", "effort_limits", "viscous", "coulomb"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)


# ---------------------------------------------------------------- rotations
def test_rpy_is_fixed_axis_roll_pitch_yaw():
    rng = np.random.default_rng(0)
    for rpy in rng.uniform(-np.pi, np.pi, (50, 3)):
        expected = Rotation.from_euler("xyz", rpy).as_matrix()  # extrinsic x, y, z: Rz Ry Rx
        np.testing.assert_allclose(rpy_to_rotation(rpy), expected, atol=1e-15)
        np.testing.assert_allclose(rpy_to_rotation(rotation_to_rpy(expected)), expected, atol=1e-15)


@pytest.mark.parametrize("pitch", [np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-9, -np.pi / 2 + 1e-12])
def test_rotation_to_rpy_at_gimbal_lock_reproduces_the_rotation(pitch):
    R = Rotation.from_euler("xyz", [0.7, pitch, -1.2]).as_matrix()
    np.testing.assert_allclose(rpy_to_rotation(rotation_to_rpy(R)), R, atol=1e-15)


# ---------------------------------------------------------------- round trips
@pytest.mark.parametrize("seed", range(5))
def test_to_urdf_then_load_urdf_gives_the_same_robot(seed, tmp_path):
    rng = np.random.default_rng(seed)
    robot = random_robot(rng, int(rng.integers(1, 8)))
    path = tmp_path / "arm.urdf"
    text = to_urdf(robot, path)
    assert path.read_text() == text
    back = load_urdf(path)
    assert back.name == "random_arm"
    assert_same_robot(back, robot)


def test_unlimited_revolute_joint_is_written_continuous():
    robot = SerialRobot.from_screws(
        [se3.screw([0, 0, 1], [0, 0, 0]), se3.screw([1, 0, 0], [0, 0, 1])],
        pose(p=(1, 0, 1)),
        lower=[-np.inf, -1.0],
        upper=[np.inf, 1.0],
    )
    root = ET.fromstring(to_urdf(robot))
    kinds = {j.get("name"): j.get("type") for j in root.iter("joint")}
    assert kinds == {"joint1": "continuous", "joint2": "revolute", "tool_joint": "fixed"}
    assert root.find("link[@name='link1']/inertial") is None  # kinematic robot: no inertials


def test_loaded_ur5_survives_a_round_trip(tmp_path):
    ur5 = load_urdf(robots_dir() / "ur_description/urdf/ur5_robot.urdf", tip_link="tool0")
    to_urdf(ur5, tmp_path / "ur5.urdf")
    back = load_urdf(tmp_path / "ur5.urdf")
    assert_same_robot(back, ur5)


def test_helical_joint_cannot_be_written():
    robot = SerialRobot.from_screws([se3.screw([0, 0, 1], [0, 0, 0], pitch=0.01)], np.eye(4), joint_names=["screw"])
    with pytest.raises(ValueError, match=r"helical joints \['screw'\].*URDF cannot"):
        to_urdf(robot)


# ------------------------------------------------- hand computation of a merge
def hand_urdf_frames():
    """Home poses of hand.urdf's links, composed by hand from the file's origins."""
    T1 = pose(p=(0, 0, 0.5))
    T2 = T1 @ pose(p=(0.5, 0, 0)) @ pose(Rx(np.pi / 2))
    hand = T2 @ pose(p=(0.4, 0, 0)) @ pose(Rz(np.pi / 2))
    return {
        "link1": T1,
        "link2": T2,
        "hand": hand,
        "finger": hand @ pose(p=(0, 0.02, 0.08)),
        "tcp": hand @ pose(p=(0, 0, 0.1)),
    }


def test_hand_urdf_kinematics_and_limits_by_hand():
    frames = hand_urdf_frames()
    with pytest.warns(UserWarning, match=r"hand\.urdf: joints \['finger_joint'\].*locked at zero"):
        robot = load_urdf(DATA / "hand.urdf", tip_link="tcp")
    assert robot.name == "arm_with_hand"
    assert robot.joint_names == ("shoulder", "elbow")
    assert robot.joint_types == ("revolute", "revolute")
    # Axis (0, 0, 2) normalised; the elbow's z axis turned to -y by the roll of pi/2.
    np.testing.assert_allclose(robot.screws[0], se3.screw([0, 0, 1], [0, 0, 0.5]), atol=1e-15)
    np.testing.assert_allclose(robot.screws[1], se3.screw([0, -1, 0], [0.5, 0, 0.5]), atol=1e-15)
    np.testing.assert_allclose(robot.home_pose, frames["tcp"], atol=1e-15)
    np.testing.assert_array_equal(robot.lower, [-2.0, -np.inf])
    np.testing.assert_array_equal(robot.upper, [2.5, np.inf])
    np.testing.assert_array_equal(robot.effort_limits, [10.0, 5.0])
    np.testing.assert_array_equal(robot.velocity_limits, [3.0, 4.0])
    np.testing.assert_array_equal(robot.viscous, [0.1, 0.05])
    np.testing.assert_array_equal(robot.coulomb, [0.2, 0.0])


@pytest.mark.parametrize("tip", ["link2", "hand", "tcp"])
def test_hand_beyond_tip_counts_in_the_last_link(tip):
    """Mass, centre of mass and inertia of link2 + hand + finger by the parallel-axis theorem."""
    frames = hand_urdf_frames()
    parts = [  # (mass, com in the link frame, inertia about the com in the link frame, link)
        (1.0, [0.2, 0, 0], np.diag([0.001, 0.002, 0.003]), "link2"),
        (0.5, [0, 0, 0.05], Rx(0.3) @ [[0.004, 0.0001, 0], [0.0001, 0.005, 0], [0, 0, 0.006]] @ Rx(0.3).T, "hand"),
        (0.1, [0, 0, 0.01], np.eye(3) * 1e-4, "finger"),
    ]
    mass = sum(m for m, *_ in parts)
    coms = [frames[link][:3, :3] @ c + frames[link][:3, 3] for _, c, _, link in parts]
    com = sum(m * c for (m, *_), c in zip(parts, coms, strict=True)) / mass
    inertia = np.zeros((3, 3))
    for (m, _, I, link), c in zip(parts, coms, strict=True):
        R, d = frames[link][:3, :3], c - com
        inertia += R @ I @ R.T + m * (d @ d * np.eye(3) - np.outer(d, d))
    with pytest.warns(UserWarning, match="finger_joint"):
        robot = load_urdf(DATA / "hand.urdf", tip_link=tip)
    np.testing.assert_allclose(robot.home_pose, frames[tip], atol=1e-15)
    last = SpatialInertia(robot.inertias[1])
    assert last.mass == pytest.approx(mass, rel=1e-15)
    np.testing.assert_allclose(last.com, com, atol=1e-15)
    np.testing.assert_allclose(last.rotational_inertia, inertia, atol=1e-16)
    first = SpatialInertia(robot.inertias[0])
    assert first.mass == 2.0
    np.testing.assert_allclose(first.com, [0.25, 0, 0.5], atol=1e-15)
    np.testing.assert_allclose(first.rotational_inertia, np.diag([0.01, 0.02, 0.03]), atol=1e-16)


def test_base_link_other_than_the_root():
    with pytest.warns(UserWarning):
        robot = load_urdf(DATA / "hand.urdf", base_link="link1", tip_link="tcp")
    frames = hand_urdf_frames()
    assert robot.joint_names == ("elbow",)
    np.testing.assert_allclose(robot.home_pose, np.linalg.inv(frames["link1"]) @ frames["tcp"], atol=1e-15)


def test_kinematics_only_without_inertials():
    robot = load_urdf(DATA / "no_inertial.urdf", dynamics=False)
    assert not robot.has_dynamics
    assert robot.joint_types == ("revolute", "prismatic")
    np.testing.assert_array_equal(robot.screws[1], [0, 0, 0, 1, 0, 0])
    np.testing.assert_array_equal(robot.home_pose, pose(p=(0.5, 0, 0)))


def test_off_chain_arm_on_the_base_is_locked_with_a_warning():
    with pytest.warns(UserWarning, match=r"\['right_joint'\].*locked"):
        robot = load_urdf(DATA / "tree.urdf", tip_link="left")
    assert robot.joint_names == ("left_joint",)
    assert SpatialInertia(robot.inertias[0]).mass == 1.0  # the right arm is not carried by the left one


# ---------------------------------------------------------------- errors
@pytest.mark.parametrize(
    ("file", "kwargs", "match"),
    [
        ("missing.urdf", {}, r"missing\.urdf: no such file"),
        ("broken.urdf", {}, r"broken\.urdf: not an XML file"),
        ("not_urdf.urdf", {}, r"not_urdf\.urdf: not a URDF file: the root element is <sdf>"),
        ("tree.urdf", {}, r"tree\.urdf: the tree below base_link 'base' is not a chain .*'left'.*'right'.*tip_link="),
        ("tree.urdf", {"tip_link": "nope"}, r"tree\.urdf: tip_link 'nope' does not exist"),
        ("tree.urdf", {"base_link": "nope"}, r"tree\.urdf: base_link 'nope' does not exist"),
        ("tree.urdf", {"base_link": "left", "tip_link": "right"}, r"tip_link 'right' is not below base_link 'left'"),
        ("dangling.urdf", {}, r"dangling\.urdf: joint 'j2' refers to link 'ghost', which does not exist"),
        ("mimic.urdf", {}, r"mimic\.urdf: joint 'j2' on the chain .* mimics joint 'j1'"),
        ("free_joints.urdf", {"tip_link": "body_arm"}, r"free_joints\.urdf: joint 'free' .* is floating"),
        ("free_joints.urdf", {"tip_link": "cart_arm"}, r"free_joints\.urdf: joint 'slide' .* is planar"),
        ("no_inertial.urdf", {}, r"no_inertial\.urdf: link 'link2', moved by joint 'j2', has no mass"),
        ("bad_inertia.urdf", {}, r"bad_inertia\.urdf: .*link 'link1'.*triangle inequality"),
    ],
)
def test_bad_urdf_raises_an_error_naming_file_and_element(file, kwargs, match):
    with pytest.raises(URDFError, match=match):
        load_urdf(DATA / file, **kwargs)


def test_urdf_error_is_a_value_error():
    with pytest.raises(ValueError, match="no such file"):
        load_urdf(DATA / "missing.urdf")


@pytest.mark.parametrize(
    ("joint_xml", "match"),
    [
        ('<joint name="j" type="screw">', r"joint 'j' has type 'screw'"),
        ('<joint name="j" type="revolute"><axis xyz="0 0 0"/>', r"joint 'j' has a zero axis"),
        ('<joint name="j" type="revolute"><axis xyz="0 1"/>', r"joint 'j' <axis>: xyz='0 1' must be 3"),
        ('<joint name="j" type="revolute"><limit lower="1" upper="-1"/>', r"joint 'j' has lower limit 1.0 above"),
        (
            '<joint name="j" type="revolute"><dynamics damping="-1"/>',
            r"joint 'j' <dynamics> must have finite, non-negative damping",
        ),
        ('<joint name="j" type="revolute"><origin xyz="0 0 x"/>', r"joint 'j' <origin>: xyz='0 0 x' is not 3"),
        # #12: accepted before
        ('<joint name="j" type="revolute"><limit lower="0.5" upper="0.5"/>', r"joint 'j' has lower limit = upper"),
        ('<joint name="j" type="revolute"><dynamics damping="inf"/>', r"joint 'j' <dynamics> must have finite"),
        ('<joint name="j" type="revolute"><dynamics friction="1e400"/>', r"joint 'j' <dynamics> must have finite"),
    ],
)
def test_malformed_joint_is_named(tmp_path, joint_xml, match):
    text = f"""<robot name="r"><link name="a"/>
      {joint_xml}<parent link="a"/><child link="b"/></joint>
      <link name="b"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1"/></inertial></link></robot>"""
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(URDFError, match=r"bad\.urdf: " + match):
        load_urdf(path)


@pytest.mark.parametrize("seed", range(3))
def test_to_urdf_loads_in_mujoco_with_the_same_kinematics_and_mass_matrix(seed, tmp_path):
    """MuJoCo's own URDF importer as a second oracle: tool body pose, mass matrix, gravity torque."""
    mujoco = pytest.importorskip("mujoco")
    from chasles import dynamics

    rng = np.random.default_rng(100 + seed)
    robot = random_robot(rng, 5)
    to_urdf(robot, tmp_path / "arm.urdf")
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "arm.urdf"))
    assert model.nv == robot.n
    model.dof_armature[:] = robot.armature
    data = mujoco.MjData(model)
    tool = model.body("tool").id
    for _ in range(5):
        q = rng.uniform(-1, 1, robot.n)
        data.qpos[:] = q
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        g = robot.fk(q)
        np.testing.assert_allclose(data.xpos[tool], g[:3, 3], atol=1e-12)
        np.testing.assert_allclose(data.xmat[tool].reshape(3, 3), g[:3, :3], atol=1e-12)
        A = np.zeros((robot.n, robot.n))
        mujoco.mj_fullM(model, data, A)
        np.testing.assert_allclose(A, dynamics.mass_matrix(robot, q), rtol=0, atol=1e-9 * np.abs(A).max())
        np.testing.assert_allclose(
            data.qfrc_bias, dynamics.gravity_torque(robot, q), rtol=0, atol=1e-9 * np.abs(data.qfrc_bias).max()
        )


def test_arguments_of_the_wrong_type_are_refused_naming_them():
    from chasles import models
    from chasles.errors import ArgumentTypeError

    with pytest.raises(ArgumentTypeError, match=r"path must be a str or os\.PathLike"):
        load_urdf(3.0)
    with pytest.raises(ArgumentTypeError, match=r"tip_link must be a link name \(str\) or None, got \['tcp'\]"):
        load_urdf(DATA / "hand.urdf", tip_link=["tcp"])
    with pytest.raises(ArgumentTypeError, match=r"robot must be a chasles\.SerialRobot, got dict"):
        to_urdf({"name": "x"})
    assert "<robot" in to_urdf(models.ur5())
