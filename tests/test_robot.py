"""SerialRobot: kinematics against finite differences and modern_robotics, validation, immutability."""

from __future__ import annotations

import dataclasses

import modern_robotics as mr
import numpy as np
import pytest
import scipy.linalg

from chasles import SerialRobot, SpatialInertia, se3

KINDS = ["RRRRRR", "RPHRHR", "HHPRRP", "PRH", "HRPRH"]
# Central differences: truncation h^2 |d^3 fk| / 6 ~ 1e-10 and rounding
# eps / h ~ 1e-11 for a step of 1e-5 on these metre-sized robots.
H = 1e-5
FD_ATOL = 1e-8


def spatial_velocity_fd(robot, q, dq):
    """vee(dg/dt g^-1) along the direction dq, by central differences of fk."""
    dg = (robot.fk(q + H * dq) - robot.fk(q - H * dq)) / (2 * H)
    return se3.vee(dg @ np.linalg.inv(robot.fk(q)))


@pytest.mark.parametrize("kinds", KINDS)
def test_fk_and_jacobian_match_modern_robotics(kinds, rng, random_robot):
    robot = random_robot(rng, kinds)
    for _ in range(3):
        q = rng.uniform(-2, 2, robot.n)
        np.testing.assert_allclose(robot.fk(q), mr.FKinSpace(robot.home_pose, robot.screws.T, q), atol=1e-12)
        np.testing.assert_allclose(robot.jacobian(q), mr.JacobianSpace(robot.screws.T, q), atol=1e-12)


@pytest.mark.parametrize("kinds", KINDS)
def test_joint_screws_are_the_spatial_velocity_of_fk(kinds, rng, random_robot):
    robot = random_robot(rng, kinds)
    for _ in range(3):
        q = rng.uniform(-2, 2, robot.n)
        J = robot.joint_screws(q)
        assert J.shape == (6, robot.n)
        for i in range(robot.n):
            np.testing.assert_allclose(spatial_velocity_fd(robot, q, np.eye(robot.n)[i]), J[:, i], atol=FD_ATOL)
        # The screws keep their joint type as they move: unit axis, pitch unchanged.
        for i, kind in enumerate(robot.joint_types):
            if kind == "prismatic":
                np.testing.assert_allclose(J[:3, i], 0.0, atol=1e-15)
            else:
                np.testing.assert_allclose(se3.pitch(J[:, i]), se3.pitch(robot.screws[i]), atol=1e-12)


@pytest.mark.parametrize("kinds", KINDS)
def test_tool_twist_is_J_qd_and_the_spatial_velocity(kinds, rng, random_robot):
    robot = random_robot(rng, kinds)
    q, qd = rng.uniform(-2, 2, (2, robot.n))
    V = robot.tool_twist(q, qd)
    np.testing.assert_allclose(V, robot.jacobian(q) @ qd, atol=1e-14)
    np.testing.assert_allclose(V, spatial_velocity_fd(robot, q, qd), atol=FD_ATOL * np.abs(qd).sum())


@pytest.mark.parametrize("kinds", KINDS)
def test_jacobian_rate_matches_finite_differences_of_joint_screws(kinds, rng, random_robot):
    robot = random_robot(rng, kinds)
    for _ in range(3):
        q, qd = rng.uniform(-2, 2, (2, robot.n))
        fd = (robot.joint_screws(q + H * qd) - robot.joint_screws(q - H * qd)) / (2 * H)
        Jdot = robot.jacobian_rate(q, qd)
        assert Jdot.shape == (6, robot.n)
        np.testing.assert_allclose(Jdot, fd, atol=FD_ATOL * np.abs(qd).sum())
        # The first joint screw never moves.
        np.testing.assert_array_equal(Jdot[:, 0], 0.0)


def test_link_poses_shape_and_consistency(rng, random_robot):
    robot = random_robot(rng, "RPHRH")
    q = rng.uniform(-2, 2, robot.n)
    P = robot.link_poses(q)
    assert P.shape == (robot.n, 4, 4)
    # Products of exponentials, built here with scipy's expm.
    expected = np.eye(4)
    for i in range(robot.n):
        expected = expected @ scipy.linalg.expm(q[i] * se3.hat(robot.screws[i]))
        np.testing.assert_allclose(P[i], expected, atol=1e-12)
    np.testing.assert_allclose(robot.fk(q), P[-1] @ robot.home_pose, atol=1e-14)
    # s_i(q) = Ad(P_{i-1}) s_i(0)
    J = robot.joint_screws(q)
    for i in range(1, robot.n):
        np.testing.assert_allclose(J[:, i], se3.Ad(P[i - 1]) @ robot.screws[i], atol=1e-14)
    # At q = 0 every link is home and the tool is at M.
    np.testing.assert_allclose(robot.link_poses(np.zeros(robot.n)), np.tile(np.eye(4), (robot.n, 1, 1)), atol=0)
    np.testing.assert_array_equal(robot.fk(np.zeros(robot.n)), robot.home_pose)
    np.testing.assert_array_equal(robot.joint_screws(np.zeros(robot.n)), robot.screws.T)


def test_kinematics_accept_stacks_of_configurations(rng, random_robot):
    robot = random_robot(rng, "RHPRRH")
    q, qd = rng.uniform(-2, 2, (2, 3, 2, robot.n))
    P, G = robot.link_poses(q), robot.fk(q)
    J, V, Jd = robot.joint_screws(q), robot.tool_twist(q, qd), robot.jacobian_rate(q, qd)
    sig = robot.smallest_singular_value(q)
    assert P.shape == (3, 2, robot.n, 4, 4) and G.shape == (3, 2, 4, 4)
    assert J.shape == (3, 2, 6, robot.n) and V.shape == (3, 2, 6) and Jd.shape == (3, 2, 6, robot.n)
    for a in range(3):
        for b in range(2):
            np.testing.assert_allclose(P[a, b], robot.link_poses(q[a, b]), atol=1e-15)
            np.testing.assert_allclose(G[a, b], robot.fk(q[a, b]), atol=1e-15)
            np.testing.assert_allclose(J[a, b], robot.joint_screws(q[a, b]), atol=1e-15)
            np.testing.assert_allclose(V[a, b], robot.tool_twist(q[a, b], qd[a, b]), atol=1e-14)
            np.testing.assert_allclose(Jd[a, b], robot.jacobian_rate(q[a, b], qd[a, b]), atol=1e-14)
            np.testing.assert_allclose(sig[a, b], np.linalg.svd(J[a, b], compute_uv=False)[-1], rtol=1e-12)


def test_puma_like_layout(puma_like, puma_q0):
    S = puma_like.screws
    # Joints 2 and 3 are parallel; 4, 5, 6 meet at the wrist centre.
    np.testing.assert_allclose(np.cross(S[1, :3], S[2, :3]), 0.0, atol=1e-15)
    wrist = np.array([0.86, 0.15, 0.68])
    for i in (3, 4, 5):
        # The velocity of a point on the axis is pitch * omega = 0.
        np.testing.assert_allclose(S[i, 3:] + np.cross(S[i, :3], wrist), 0.0, atol=1e-15)
    assert puma_like.joint_types == ("revolute",) * 6
    assert puma_like.smallest_singular_value(puma_q0) > 0.1


def test_puma_like_with_inertias_is_consistent(puma_like_with_inertias, puma_like):
    robot = puma_like_with_inertias
    assert robot.has_dynamics and robot.inertias.shape == (6, 6, 6)
    np.testing.assert_array_equal(robot.screws, puma_like.screws)
    for i, N in enumerate(robot.inertias):
        body = SpatialInertia.from_matrix(N, name=f"link {i + 1}")
        assert body.mass > 0 and np.all(np.linalg.eigvalsh(N) > 0)


def test_wrist_singularity_of_the_puma_like_arm(puma_like, puma_q0):
    q = puma_q0.copy()
    q[4] = 0.0
    J = puma_like.jacobian(q)
    # At q5 = 0 joints 4 and 6 have the same screw, so J loses rank.
    np.testing.assert_allclose(J[:, 3], J[:, 5], atol=1e-15)
    assert np.linalg.matrix_rank(J) == 5
    assert puma_like.smallest_singular_value(q) < 1e-14


def test_kinematics_work_for_fewer_than_six_joints(rng, random_robot):
    robot = random_robot(rng, "RPH")
    q, qd = rng.uniform(-1, 1, (2, 3))
    assert robot.jacobian(q).shape == (6, 3)
    np.testing.assert_allclose(robot.tool_twist(q, qd), spatial_velocity_fd(robot, q, qd), atol=1e-8)
    assert robot.jacobian_rate(q, qd).shape == (6, 3)
    assert robot.smallest_singular_value(q) > 0


# ------------------------------------------------------------------ construction and validation
def test_joint_types_are_inferred_and_inertias_accepted(rng):
    screws = [se3.screw([0, 0, 1], [0, 0, 0]), se3.translation([1, 0, 0]), se3.screw([0, 1, 0], [1, 0, 0], 0.1)]
    links = [
        SpatialInertia.from_mass_com_inertia(1.0, [0, 0, 0.1], np.diag([0.01, 0.01, 0.01])),
        SpatialInertia.from_mass_com_inertia(2.0, [0.2, 0, 0], np.diag([0.02, 0.03, 0.04])).matrix,
        SpatialInertia.from_mass_com_inertia(0.5, [0.4, 0, 0]),
    ]
    robot = SerialRobot.from_screws(screws, np.eye(4), inertias=links)
    assert robot.joint_types == ("revolute", "prismatic", "helical")
    assert robot.n == 3 and robot.has_dynamics
    assert robot.inertias.shape == (3, 6, 6)
    np.testing.assert_array_equal(robot.inertias[0], links[0].matrix)
    assert repr(robot) == "SerialRobot(name='robot', n=3, joints=RPH)"
    assert robot.within_limits(np.zeros(3))


def test_robot_is_immutable(puma_like):
    robot = SerialRobot.from_screws(
        puma_like.screws, puma_like.home_pose, inertias=[SpatialInertia.from_mass_com_inertia(1.0, [0, 0, 0])] * 6
    )
    with pytest.raises(dataclasses.FrozenInstanceError):
        robot.screws = np.zeros((6, 6))
    with pytest.raises(dataclasses.FrozenInstanceError):
        robot.name = "other"
    for array in (robot.screws, robot.home_pose, robot.inertias, robot.lower, robot.viscous):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 1.0
    with pytest.raises(TypeError):
        robot.configurations["x"] = np.zeros(6)


def test_robot_copies_its_inputs():
    screws = np.array([se3.screw([0, 0, 1], [0, 0, 0]), se3.screw([0, 0, 1], [1, 0, 0])])
    M = np.eye(4)
    robot = SerialRobot.from_screws(screws, M)
    screws[0, 0] = 7.0
    M[0, 3] = 7.0
    assert robot.screws[0, 0] == 0.0 and robot.home_pose[0, 3] == 0.0


def test_replace_checks_like_a_new_robot(puma_like):
    renamed = puma_like.replace(name="other", lower=-np.ones(6), upper=np.ones(6))
    assert renamed.name == "other" and puma_like.name == "puma_like"
    assert not renamed.within_limits(np.full(6, 2.0))
    with pytest.raises(ValueError, match="lower limits must be below upper"):
        puma_like.replace(lower=np.ones(6), upper=np.zeros(6))


def _two_joint(screws, **kwargs):
    return SerialRobot.from_screws(screws, np.eye(4), **kwargs)


def test_bad_screws_raise_naming_the_joint():
    good = se3.screw([0, 0, 1], [0, 0, 0])
    with pytest.raises(ValueError, match=r"screws must have shape \(\.\.\., 6\).*got shape \(2, 5\)"):
        _two_joint(np.zeros((2, 5)))
    with pytest.raises(ValueError, match=r"screws must have shape \(n, 6\) with n >= 1, got shape \(6,\)"):
        _two_joint(good)
    with pytest.raises(ValueError, match=r"screws must be finite.*nan"):
        _two_joint([good, [0, 0, 1, np.nan, 0, 0]])
    with pytest.raises(ValueError, match=r"joint 1 \('joint2'\) is revolute.*unit vector; \|omega\| = 2"):
        _two_joint([good, [0, 0, 2, 0, 0, 0]], joint_types=["revolute", "revolute"])
    with pytest.raises(ValueError, match=r"joint 1 \('elbow'\) is revolute, so its screw must have pitch 0.*0\.3"):
        _two_joint(
            [good, se3.screw([0, 0, 1], [1, 0, 0], 0.3)], joint_types=["revolute"] * 2, joint_names=["a", "elbow"]
        )
    with pytest.raises(ValueError, match=r"joint 0 \('joint1'\) is prismatic, so its screw must have omega = 0"):
        _two_joint([good, good], joint_types=["prismatic", "revolute"])
    with pytest.raises(ValueError, match=r"prismatic, so its direction v must be a unit vector; \|v\| = 2"):
        _two_joint([good, [0, 0, 0, 0, 0, 2.0]])
    with pytest.raises(ValueError, match="helical, so its axis omega must be a unit vector"):
        _two_joint([good, [0, 0.5, 0, 0, 0.5, 0]])
    with pytest.raises(ValueError, match="has type 'spherical'; expected one of"):
        _two_joint([good, good], joint_types=["revolute", "spherical"])
    with pytest.raises(ValueError, match="joint_types must have 2 entries, got 1"):
        _two_joint([good, good], joint_types=["revolute"])
    with pytest.raises(ValueError, match="joint_names must name 2 joints, got 3"):
        _two_joint([good, good], joint_names=["a", "b", "c"])
    with pytest.raises(ValueError, match=r"viscous must have shape \(2,\), one value per joint, got shape \(3,\)"):
        _two_joint([good, good], viscous=[1, 2, 3])
    with pytest.raises(ValueError, match=r"armature must be finite and non-negative; joint 0 .*-1.0"):
        _two_joint([good, good], armature=[-1, 0])


def test_bad_home_pose_raises():
    good = [se3.screw([0, 0, 1], [0, 0, 0])]
    with pytest.raises(ValueError, match=r"home_pose\[:3, :3\] must be a rotation matrix"):
        SerialRobot.from_screws(good, np.diag([1.0, 2.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match=r"home_pose must have shape \(\.\.\., 4, 4\), got shape \(3, 4\)"):
        SerialRobot.from_screws(good, np.eye(4)[:3])
    with pytest.raises(ValueError, match="home_pose must be finite"):
        SerialRobot.from_screws(good, np.full((4, 4), np.nan))


def test_bad_configurations_raise(puma_like):
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 6\) for this 6-joint robot, got shape \(5,\)"):
        puma_like.fk(np.zeros(5))
    with pytest.raises(ValueError, match=r"q must be finite, got .*nan"):
        puma_like.jacobian([0, 0, np.nan, 0, 0, 0])
    with pytest.raises(ValueError, match=r"qd must have shape \(\.\.\., 6\)"):
        puma_like.tool_twist(np.zeros(6), np.zeros(7))
    with pytest.raises(ValueError, match="qd must be finite"):
        puma_like.jacobian_rate(np.zeros(6), [np.inf, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match=r"configurations\['qz'\] must have shape"):
        puma_like.replace(configurations={"qz": np.zeros(3)})


def test_bad_inertias_raise_naming_the_link(puma_like):
    screws, M = puma_like.screws, puma_like.home_pose
    ok = SpatialInertia.from_mass_com_inertia(1.0, [0, 0, 0], np.eye(3) * 0.01).matrix
    with pytest.raises(ValueError, match=r"inertias must have one entry per link \(6\), got 5"):
        SerialRobot.from_screws(screws, M, inertias=[ok] * 5)
    negative_mass = ok.copy()
    negative_mass[3:, 3:] *= -1
    with pytest.raises(ValueError, match=r"mass of link 2 \('joint3'\) in inertias must be positive, got -1\.0"):
        SerialRobot.from_screws(screws, M, inertias=[ok, ok, negative_mass, ok, ok, ok])
    triangle = ok.copy()
    triangle[:3, :3] = np.diag([0.01, 0.01, 0.05])
    with pytest.raises(ValueError, match=r"of link 4 \('joint5'\) in inertias breaks the triangle inequality"):
        SerialRobot.from_screws(screws, M, inertias=[ok, ok, ok, ok, triangle, ok])
    asym = ok.copy()
    asym[0, 1] = 0.5
    with pytest.raises(ValueError, match=r"of link 0 \('joint1'\) in inertias is not of the form"):
        SerialRobot.from_screws(screws, M, inertias=[asym, ok, ok, ok, ok, ok])
    # a 0-d array (the API fuzz): refused naming inertias, not "iteration over a 0-d array"
    with pytest.raises(TypeError, match=r"inertias must be a sequence of 6 spatial inertias, got array\(nan\)"):
        SerialRobot.from_screws(screws, M, inertias=np.array(np.nan))


def test_refusals_are_chasles_argument_errors(puma_like):
    from chasles.errors import ArgumentError, ArgumentTypeError
    from chasles.model.robot import check_method

    with pytest.raises(ArgumentError, match=r"no joint 'nope' in"):
        puma_like.locked({"nope": 0.0})
    with pytest.raises(ArgumentError, match="is locked twice"):
        puma_like.locked({0: 0.0, puma_like.joint_names[0]: 0.1})
    with pytest.raises(ArgumentError, match=r"locking all 6 joints .* leaves no robot"):
        puma_like.locked(dict.fromkeys(range(6), 0.0))
    with pytest.raises(ArgumentError, match=r"method must be one of \('compiled', 'numpy'\), got 'fast'"):
        check_method("fast")
    with pytest.raises(ArgumentTypeError, match="name must be a string"):
        puma_like.replace(name=5)
    with pytest.raises(ArgumentError, match=r"q must have shape \(\.\.\., 6\)"):
        puma_like.fk(np.zeros(5), method="numpy")
