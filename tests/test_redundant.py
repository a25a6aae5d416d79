"""Arms that are not six-joint: redundant arms with a null-space task, reduced tasks, locked joints.

Oracles: Pinocchio (``pin``) for the dynamics (``aba``, ``crba``, ``rnea``,
frame Jacobians and accelerations), MuJoCo as the plant, finite differences
of the forward kinematics for the task rows, and the closed-form solutions of
the closed loops (``exp(t V0) g0``, ``exp(-lambda t)``).

Robots from example-robot-data: the Franka Panda (to ``panda_link8``, the
fingers locked at zero), the xArm7, and the SO-100 (its gripper joint locked
with :meth:`~chasles.SerialRobot.locked`, 5 joints; 3 joints with its wrist
locked too).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from chasles import SerialRobot, dynamics, load_urdf, metrics, paths, se3, simulate
from chasles._compiled import api as fast
from chasles.algorithms.task import task_rows
from chasles.control import (
    AcceleratingGeodesicController,
    GeodesicController,
    Posture,
    ScrewTrackingController,
    StabilizedGeodesicController,
    TaskSpaceInverseDynamicsController,
)
from chasles.errors import SingularConfigurationError
from chasles.ik import inverse_kinematics, joint_state

from .conftest import robots_dir

pin = pytest.importorskip("pinocchio")

Q_PANDA = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
Q_SO100 = np.array([-1.114, 1.556, -0.844, -1.053, 1.571])


def _load(rel, **options):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # joints beyond the tip, locked at zero
        return load_urdf(robots_dir() / rel, **options)


def panda():
    return _load("panda_description/urdf/panda.urdf", tip_link="panda_link8")


def so100():
    return _load("so_arm_description/urdf/so100.urdf").locked({"gripper": 0.0})


def pin_panda():
    path = str(robots_dir() / "panda_description/urdf/panda.urdf")
    full = pin.buildModelFromUrdf(path)
    ids = [full.getJointId(n) for n in ("panda_finger_joint1", "panda_finger_joint2")]
    model = pin.buildReducedModel(full, ids, pin.neutral(full))
    return model, model.createData(), model.getFrameId("panda_link8")


def pin_twist_rate(model, data, fid, q, qd, qdd):
    """Spatial ``dV/dt`` of the frame, ``(omega, v)``, from Pinocchio's WORLD-frame acceleration."""
    pin.forwardKinematics(model, data, q, qd, qdd)
    pin.updateFramePlacements(model, data)
    a = pin.getFrameAcceleration(model, data, fid, pin.WORLD)
    return np.concatenate([a.angular, a.linear])


def laws(robot, path, **options):
    """Every twist law, built on the same path (gains that make the commands non-trivial)."""
    s = path.screw
    return {
        "geodesic": GeodesicController(robot, **options),
        "stabilized": StabilizedGeodesicController(robot, s, gain=5.0, **options),
        "accelerating": AcceleratingGeodesicController(robot, s, acceleration=0.5, gain=5.0, **options),
        "tracking": ScrewTrackingController(robot, path, kp=100.0, kv=20.0, **options),
        "task_space": TaskSpaceInverseDynamicsController(robot, path, kp=100.0, kv=20.0, **options),
    }


def _helix(g0, rate=0.3):
    return paths.helix(g0, point=g0[:3, 3] + [0.05, 0.0, 0.0], axis=[0.0, 0.0, 1.0], pitch=0.005, rate=rate)


# ------------------------------------------------ the task loop, n = 7
@pytest.mark.slow
@pytest.mark.parametrize("law", ["geodesic", "stabilized", "accelerating", "tracking", "task_space"])
@pytest.mark.parametrize("null_space", ["none", "posture", "callable"])
@pytest.mark.parametrize("inverse", ["dynamic", "pseudo"])
def test_every_twist_law_holds_dV_dt_on_the_panda_whatever_the_null_space(law, null_space, inverse):
    """Along a continuous-control run, Pinocchio's dV/dt under the law's torque equals dV*/dt to 1e-8."""
    robot = panda()
    model, data, fid = pin_panda()
    g0 = robot.fk(Q_PANDA)
    path = _helix(g0)
    ns = (lambda t, q, qd: np.sin(np.arange(7.0) + 3 * t)) if null_space == "callable" else null_space
    ctrl = laws(robot, path, null_space=ns, inverse=inverse)[law]
    qd0 = ctrl.joint_velocity(Q_PANDA, path.twist(0.0)) + 0.05  # some self-motion too
    res = simulate(robot, ctrl, Q_PANDA, qd0, duration=0.4, control_period=None, sample_period=0.05)
    assert res.status == "ok", res.message
    nulls = []
    # backwards in time: evaluated at the samples in order, the law would take them for a 20 Hz hold and
    # compensate its friction for that period (dynamics.held_friction_torque); this checks the continuous law
    for t, q, qd in reversed(list(zip(res.t, res.q, res.qd, strict=True))):
        tau = ctrl.torque(t, q, qd)
        qdd = pin.aba(model, data, q, qd, tau - robot.viscous * qd)
        g = robot.fk(q)
        commanded = ctrl.twist_rate(t, g, robot.jacobian(q) @ qd)
        # the issue asks for 1e-8; measured 4e-13
        np.testing.assert_allclose(pin_twist_rate(model, data, fid, q, qd, qdd), commanded, rtol=0, atol=5e-12)
        # the null-space term is really there (not zero) when one is asked for
        nulls.append(np.abs(qdd - _no_null_qdd(robot, ctrl, t, q, qd)).max())
    if null_space == "none":
        assert max(nulls) < 1e-9
    else:
        assert max(nulls) > 1e-3


def _no_null_qdd(robot, ctrl, t, q, qd):
    J, T = robot.jacobian(q), ctrl.task_map(robot.fk(q))
    Jt = T @ J
    A = dynamics.mass_matrix(robot, q)
    X = np.linalg.solve(A, Jt.T) if ctrl.inverse == "dynamic" else Jt.T
    dV = ctrl.twist_rate(t, robot.fk(q), J @ qd)
    return X @ np.linalg.solve(Jt @ X, T @ (dV - robot.jacobian_rate(q, qd) @ qd))


def test_geodesic_law_keeps_the_panda_tool_on_exp_t_V0_g0():
    """The paper's claim, for the tool of a redundant arm: g(t) = exp(t V0) g0 to 1e-10 over 3 s."""
    robot = panda()
    ctrl = GeodesicController(robot, null_space="none")
    g0 = robot.fk(Q_PANDA)
    V0 = _helix(g0).screw
    qd0 = ctrl.joint_velocity(Q_PANDA, V0)
    res = simulate(robot, ctrl, Q_PANDA, qd0, duration=3.0, control_period=None, sample_period=0.1)
    assert res.status == "ok", res.message
    expected = np.array([se3.exp(t * V0) @ g0 for t in res.t])
    # the issue asks for 1e-10; measured 1.4e-12 (pose), 8e-13 (twist), integrator tolerances 1e-12
    assert np.abs(res.poses - expected).max() < 1e-11
    assert np.abs(res.twists - V0).max() < 1e-11
    assert np.abs(res.q[-1] - Q_PANDA).max() > 0.1  # it did move


def test_stabilized_law_twist_error_decays_as_exp_minus_gain_t_with_a_posture_task():
    robot = panda()
    s = _helix(robot.fk(Q_PANDA)).screw
    ctrl = StabilizedGeodesicController(robot, s, gain=4.0, q_rest=Q_PANDA + 0.2)
    res = simulate(robot, ctrl, Q_PANDA, np.zeros(7), duration=1.0, control_period=None, sample_period=0.1)
    assert res.status == "ok", res.message
    expected = s - np.exp(-4.0 * res.t)[:, None] * s
    assert np.abs(res.twists - expected).max() < 2e-11  # measured 2e-12


@pytest.mark.parametrize("inverse", ["dynamic", "pseudo"])
def test_generalised_inverse_matches_pinocchio_crba_and_jacobians(inverse, rng):
    """qdd* = J# (dV* - Jdot qd) + N qdd0 with J# from Pinocchio's A and J in numpy; tau by Pinocchio's rnea."""
    robot = panda()
    model, data, fid = pin_panda()
    path = _helix(robot.fk(Q_PANDA))
    for _ in range(10):
        q = Q_PANDA + rng.uniform(-0.3, 0.3, 7)
        qd, qdd0 = rng.normal(size=7), rng.normal(size=7)
        A = pin.crba(model, data, q)
        A = np.triu(A) + np.triu(A, 1).T
        Jp = pin.computeFrameJacobian(model, data, q, fid, pin.WORLD)
        J = np.vstack([Jp[3:], Jp[:3]])
        jdqd = pin_twist_rate(model, data, fid, q, qd, np.zeros(7))
        W = A if inverse == "dynamic" else np.eye(7)
        Jsharp = np.linalg.solve(W, J.T) @ np.linalg.inv(J @ np.linalg.solve(W, J.T))
        N = np.eye(7) - Jsharp @ J
        for method in ("compiled", "numpy"):
            ctrl = ScrewTrackingController(
                robot, path, kp=50.0, kv=10.0, inverse=inverse, method=method, null_space=lambda t, q, qd, x=qdd0: x
            )
            dV = ctrl.twist_rate(0.2, robot.fk(q), J @ qd)
            qdd = Jsharp @ (dV - jdqd) + N @ qdd0
            expected = pin.rnea(model, data, q, qd, qdd) + robot.viscous * qd
            # round-off: measured 6e-14 of the largest torque
            np.testing.assert_allclose(ctrl.torque(0.2, q, qd), expected, rtol=0, atol=5e-13 * np.abs(expected).max())
        # the defining properties, on Pinocchio's numbers
        np.testing.assert_allclose(J @ Jsharp, np.eye(6), atol=1e-12)
        np.testing.assert_allclose(J @ N, 0, atol=1e-12)
        if inverse == "dynamic":  # the null-space torque A N x exerts no force on the tool
            np.testing.assert_allclose(Jsharp.T @ A @ N, 0, atol=1e-11)


@pytest.mark.parametrize("kinds", ["RRR", "RPRRR", "RRRRRRR", "RRPRRRHR"])
@pytest.mark.parametrize("task", ["full", "position", "position+axis", ("omega_y", "v_z")])
def test_compiled_kernel_matches_numpy_for_any_n_and_task(kinds, task, rng, random_robot):
    robot = random_robot(rng, kinds)
    if len(task_rows(task, 6)) > robot.n:
        with pytest.raises(ValueError, match=f"but the robot has only {robot.n} joints"):
            StabilizedGeodesicController(robot, np.ones(6), gain=1.0, task=task)
        return
    q, qd, s = rng.normal(size=robot.n), rng.normal(size=robot.n), rng.normal(size=6)
    for inverse in ("dynamic", "pseudo"):
        make = lambda m, inverse=inverse: StabilizedGeodesicController(  # noqa: E731
            robot, s, gain=2.0, task=task, inverse=inverse, method=m, singularity="damped",
            null_space=lambda t, q, qd: np.cos(q),
        )  # fmt: skip
        taus = [make(m).torque(0.1, q, qd) for m in ("compiled", "numpy", "tensor")]
        scale = np.abs(taus[1]).max()
        np.testing.assert_allclose(taus[0], taus[1], rtol=0, atol=1e-11 * scale)
        np.testing.assert_allclose(taus[2], taus[1], rtol=0, atol=1e-10 * scale)


def test_fast_twist_control_torque_takes_any_n_of_six_or_more(rng, random_robot):
    robot = random_robot(rng, "RRRRRRRR")
    q, qd, rate = rng.normal(size=8), rng.normal(size=8), rng.normal(size=6)
    tau, sigma = fast.twist_control_torque(robot, q, qd, rate)
    qdd = dynamics.forward_dynamics(robot, q, qd, tau)
    J = robot.jacobian(q)
    np.testing.assert_allclose(J @ qdd + robot.jacobian_rate(q, qd) @ qd, rate, atol=1e-9)
    assert sigma == pytest.approx(np.linalg.svd(J, compute_uv=False)[-1], rel=1e-12)


# ------------------------------------------------- the null-space posture
def test_posture_task_settles_the_self_motion_without_drift_or_oscillation():
    """Tool held still (geodesic law, V0 = 0); a pure self-motion starts at 0.5 rad/s and must settle.

    Without a null-space task it floats (keeps moving); with the default
    posture spring (critically damped, 5 rad/s) it is carried out, comes
    back and stops at the rest posture without overshooting it, the tool
    held to 1e-9 m meanwhile.
    """
    robot = panda()
    z = np.linalg.svd(robot.jacobian(Q_PANDA))[2][-1]
    qd0 = 0.5 * z  # pure self-motion: J qd0 = 0, |qd0| = 0.5 rad/s
    for null_space, moving in (("none", True), ("posture", False)):
        ctrl = GeodesicController(robot, null_space=null_space)
        res = simulate(robot, ctrl, Q_PANDA, qd0, duration=3.0, control_period=None, sample_period=0.01)
        assert res.status == "ok", res.message
        assert np.abs(res.poses - res.poses[0]).max() < 1e-9
        speed = np.linalg.norm(res.qd, axis=1)
        if moving:
            assert speed[-1] > 0.3 * speed[0]
            continue
        assert speed[-1] < 1e-4 * speed[0]
        assert np.all(np.diff(speed[res.t >= 0.5]) <= 0.0)  # past the turn-back, only slowing down
        out = (res.q - Q_PANDA) @ z  # along the self-motion
        peak = out.max()
        # critically damped at omega = 5 rad/s from 0.5 rad/s: peak v0 / (e omega) = 0.0368 rad
        assert peak == pytest.approx(0.5 / (np.e * 5.0), rel=0.05)
        assert out.min() > -1e-3 * peak  # no overshoot through q_rest
        assert np.abs(res.q[-1] - Q_PANDA).max() < 1e-3 * peak


def test_joint_limit_push_only_acts_near_the_limits():
    robot = panda()
    posture = Posture(q_rest=Q_PANDA, kp=0.0, kd=0.0, limit_gain=10.0, limit_margin=0.1).bind(robot)
    assert np.all(posture(0.0, Q_PANDA, np.zeros(7)) == 0.0)
    q = Q_PANDA.copy()
    q[0] = robot.upper[0] - 0.01
    push = posture(0.0, q, np.zeros(7))
    span = robot.upper[0] - robot.lower[0]
    assert push[0] == pytest.approx(-10.0 * (0.1 * span - 0.01))
    assert np.all(push[1:] == 0.0)


# ------------------------------------------------ reduced tasks (n < 6)
def test_task_rows_are_the_tool_frame_twist_at_the_tool_point_by_finite_differences(rng):
    """T J qd = (R' omega, R' dp/dt) and T (J qdd + Jdot qd) = d/dt of it, from FK alone."""
    robot = so100()
    h = 1e-5
    for _ in range(5):
        q, qd, qdd = Q_SO100 + rng.uniform(-0.2, 0.2, 5), rng.normal(size=5), rng.normal(size=5)

        def body_twist(t, q=q, qd=qd, qdd=qdd):
            # (R' omega, R' dp/dt) of the path q(s) = q + s qd + s^2/2 qdd at s = t, by central differences of FK
            x = lambda s: q + s * qd + 0.5 * s * s * qdd  # noqa: E731
            g, gp, gm = robot.fk(x(t)), robot.fk(x(t + h)), robot.fk(x(t - h))
            R = g[:3, :3]
            W = (gp[:3, :3] - gm[:3, :3]) / (2 * h) @ R.T
            omega = se3.unskew(0.5 * (W - W.T))
            return np.concatenate([R.T @ omega, R.T @ (gp[:3, 3] - gm[:3, 3]) / (2 * h)])

        g = robot.fk(q)
        T = se3.Ad(se3.inverse(g))
        np.testing.assert_allclose(T @ robot.jacobian(q) @ qd, body_twist(0.0), atol=1e-8)
        dV = robot.jacobian(q) @ qdd + robot.jacobian_rate(q, qd) @ qd
        H = 1e-4
        rate = (body_twist(H) - body_twist(-H)) / (2 * H)
        np.testing.assert_allclose(T @ dV, rate, atol=1e-5)
        for task in ("position", "position+axis"):
            rows = list(task_rows(task, 5))
            ctrl = GeodesicController(robot, task=task)
            np.testing.assert_allclose(ctrl.task_map(g), T[rows], atol=1e-15)
        # the approach axis a = R e_z moves as omega x a: its rate is fixed by the omega_x, omega_y rows
        Vb = body_twist(0.0)
        a_rate = g[:3, :3] @ np.cross(Vb[:3] * [1, 1, 0], [0, 0, 1])
        x = lambda s, q=q, qd=qd: robot.fk(q + s * qd)[:3, 2]  # noqa: E731
        np.testing.assert_allclose(a_rate, (x(h) - x(-h)) / (2 * h), atol=1e-8)


def test_five_joint_so100_reports_free_directions_and_holds_the_controlled_rows():
    robot = so100()
    assert robot.n == 5
    ctrl = GeodesicController(robot)
    assert ctrl.task == "position+axis"
    assert ctrl.free_directions == ("omega_z",)
    assert ctrl.controlled_directions == ("omega_x", "omega_y", "v_x", "v_y", "v_z")
    path = paths.helix(
        robot.fk(Q_SO100), point=robot.fk(Q_SO100)[:3, 3] + [0.02, 0, 0], axis=[0, 0, 1], pitch=0.003, rate=1.0
    )
    for name, law in laws(robot, path).items():
        q, qd = Q_SO100, law.joint_velocity(Q_SO100, path.twist(0.0))
        qdd = dynamics.forward_dynamics(robot, q, qd, law.torque(0.3, q, qd))
        g = robot.fk(q)
        T = law.task_map(g)
        commanded = law.twist_rate(0.3, g, robot.jacobian(q) @ qd)
        achieved = robot.jacobian(q) @ qdd + robot.jacobian_rate(q, qd) @ qd
        np.testing.assert_allclose(T @ achieved, T @ commanded, atol=1e-9, err_msg=name)


def test_too_many_task_rows_for_the_joints_is_refused_with_the_numbers():
    robot = so100()
    with pytest.raises(ValueError, match=r"controls 6 directions .* only 5 joints"):
        GeodesicController(robot, task="full")
    with pytest.raises(ValueError, match="task must be one of"):
        GeodesicController(robot, task="orientation")
    with pytest.raises(ValueError, match="distinct"):
        GeodesicController(robot, task=("v_x", "v_x"))
    with pytest.raises(ValueError, match="null_space must be"):
        GeodesicController(panda(), null_space="hold")
    with pytest.raises(ValueError, match=r"q_rest must have shape \(7,\)"):
        GeodesicController(panda(), q_rest=np.zeros(6))
    with pytest.raises(ValueError, match="inverse must be one of"):
        GeodesicController(panda(), inverse="weighted")


def _axis_angle_deg(res, path):
    gd = metrics.desired_poses(res, path)
    a, ad = res.poses[:, :3, 2], gd[:, :3, 2]
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, ad), axis=1), np.einsum("mi,mi->m", a, ad)))


@pytest.mark.slow
def test_so100_tracks_a_helix_point_and_axis_in_mujoco_and_reports_the_free_rotation():
    pytest.importorskip("mujoco")
    from chasles.plants import MujocoPlant

    robot = so100()
    g0 = robot.fk(Q_SO100)
    path = paths.helix(g0, point=g0[:3, 3] + [0.02, 0.0, 0.0], axis=[0.0, 0.0, 1.0], pitch=0.003, rate=1.0)
    ctrl = ScrewTrackingController(robot, path, kp=400.0, kv=40.0, task="position+axis")
    qd0 = ctrl.joint_velocity(Q_SO100, path.twist(0.0))
    plant = MujocoPlant(robot, timestep=1e-3, substeps=4)
    res = simulate(plant, ctrl, Q_SO100, qd0, duration=6.0, control_period=1e-3)
    assert res.status == "ok", res.message
    err = metrics.task_error(res, path, ctrl)
    # the issue asks for 0.1 mm / 0.05 deg; measured 0.0023 mm, 0.0013 deg
    assert err.position_controlled.max() < 0.02  # mm
    assert err.angle_controlled.max() < 0.013  # deg
    np.testing.assert_allclose(err.angle_controlled, _axis_angle_deg(res, path), atol=1e-9)
    assert np.all(err.position_free == 0.0)
    # The tool does not turn with the helix about its approach axis: reported, and large.
    assert err.angle_free.max() > 30.0
    assert metrics.orientation_error(res, path).max() > 30.0


@pytest.mark.slow
def test_three_joint_arm_tracks_a_helix_point_with_the_position_task():
    robot = _load("so_arm_description/urdf/so100.urdf").locked(
        {"wrist_flex": -1.053, "wrist_roll": 1.571, "gripper": 0}
    )
    assert robot.n == 3
    q0 = Q_SO100[:3]
    g0 = robot.fk(q0)
    path = paths.helix(g0, point=g0[:3, 3] + [0.02, 0.0, 0.0], axis=[0.0, 0.0, 1.0], pitch=0.003, rate=1.0)
    ctrl = ScrewTrackingController(robot, path, kp=400.0, kv=40.0)
    assert ctrl.task == "position"
    assert ctrl.free_directions == ("omega_x", "omega_y", "omega_z")
    qd0 = ctrl.joint_velocity(q0, path.twist(0.0))
    res = simulate(robot, ctrl, q0, qd0, duration=3.0, control_period=None, sample_period=0.01)
    assert res.status == "ok", res.message
    err = metrics.task_error(res, path, "position")
    assert err.position_controlled.max() < 1e-8  # mm: exact up to the integrator
    assert err.angle_free.max() > 1.0


# --------------------------------------------------- MuJoCo at 1 kHz, n = 7
@pytest.mark.slow
@pytest.mark.parametrize("arm", ["panda", "xarm7"])
def test_seven_joint_arms_track_a_helix_in_mujoco_within_limits(arm):
    pytest.importorskip("mujoco")
    from chasles.plants import MujocoPlant

    if arm == "panda":
        robot, q0 = panda(), Q_PANDA
    else:
        # The URDF's <dynamics damping="10" friction="1"> are simulator settings; a sampled law cannot
        # cancel a 10 N m s/rad damping on a 1e-4 kg m^2 wrist (b dt / I = 100 > 2), and MuJoCo's
        # frictionloss is not coulomb * sign(qd): both are set to zero for a perfect model.
        robot = _load("xarm_description/urdf/xarm7.urdf")
        robot = robot.replace(viscous=np.zeros(7), coulomb=np.zeros(7))
        q0 = np.array([0.0, -0.3, 0.0, 0.6, 0.0, 0.9, 0.0])
    g0 = robot.fk(q0)
    path = _helix(g0, rate=0.3)
    ctrl = ScrewTrackingController(robot, path, kp=400.0, kv=40.0)
    plant = MujocoPlant(robot, timestep=1e-3, substeps=4)
    res = simulate(plant, ctrl, q0, ctrl.joint_velocity(q0, path.twist(0.0)), duration=10.0, control_period=1e-3)
    assert res.status == "ok", res.message
    position, angle = metrics.pose_error(res, path)
    # the issue asks for 0.05 mm / 0.01 deg; measured 0.0003-0.0006 mm, 0.00012-0.00016 deg
    assert position.max() < 0.006, position.max()  # mm
    assert angle.max() < 0.002, angle.max()  # deg
    assert np.all(robot.within_limits(res.q))
    excursion = np.abs(res.q - ctrl.null_space.q_rest).max(axis=0)
    print(f"{arm}: largest joint excursion from q_rest {np.round(excursion, 3).tolist()} rad")
    # the self-motion is bounded: only joint 7 (the tool's rotation about the helix) travels far
    assert np.all(excursion[:6] < 0.6)


# ------------------------------------------------------------- locking
def _pin_compare(robot, model, frame, rng, n_states=10):
    data = model.createData()
    fid = model.getFrameId(frame)
    for _ in range(n_states):
        q = rng.uniform(np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi))
        qd, qdd, tau = rng.normal(size=robot.n), rng.normal(size=robot.n), rng.normal(size=robot.n)
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(robot.fk(q), data.oMf[fid].homogeneous, atol=1e-12)
        Jp = pin.computeFrameJacobian(model, data, q, fid, pin.WORLD)
        np.testing.assert_allclose(robot.jacobian(q), np.vstack([Jp[3:], Jp[:3]]), atol=1e-12)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(dynamics.mass_matrix(robot, q), M, atol=1e-12 * np.abs(M).max())
        rnea = pin.rnea(model, data, q, qd, qdd)
        np.testing.assert_allclose(
            dynamics.inverse_dynamics(robot, q, qd, qdd, friction=False), rnea, atol=1e-11 * np.abs(rnea).max()
        )
        aba = pin.aba(model, data, q, qd, tau)
        np.testing.assert_allclose(
            dynamics.forward_dynamics(robot, q, qd, tau, friction=False), aba, atol=1e-10 * np.abs(aba).max()
        )


@pytest.mark.parametrize(
    "lock", [{"elbow_joint": 0.4}, {"shoulder_pan_joint": -0.7}, {"wrist_3_joint": 1.2, "wrist_1_joint": -0.5}]
)
def test_locked_joints_match_pinocchio_reduced_model(lock, rng):
    path = robots_dir() / "ur_description/urdf/ur5_robot.urdf"
    robot = load_urdf(path, tip_link="tool0")
    small = robot.locked(lock)
    assert small.n == 6 - len(lock)
    assert set(small.joint_names) == set(robot.joint_names) - set(lock)
    full = pin.buildModelFromUrdf(str(path))
    q_ref = pin.neutral(full)
    for name, value in lock.items():
        q_ref[full.joints[full.getJointId(name)].idx_q] = value
    model = pin.buildReducedModel(full, [full.getJointId(n) for n in lock], q_ref)
    _pin_compare(small, model, "tool0", rng)


def test_locked_robot_is_the_full_robot_restricted(rng, random_robot):
    robot = random_robot(rng, "RPRHRR").replace(armature=rng.uniform(0, 0.3, 6), viscous=rng.uniform(0, 1, 6))
    lock = {1: 0.3, 4: -1.1}
    small = robot.locked(lock)
    keep = [0, 2, 3, 5]
    for _ in range(5):
        q, qd, qdd = rng.normal(size=4), rng.normal(size=4), rng.normal(size=4)
        Q, QD, QDD = np.zeros(6), np.zeros(6), np.zeros(6)
        Q[keep], QD[keep], QDD[keep] = q, qd, qdd
        Q[1], Q[4] = 0.3, -1.1
        np.testing.assert_allclose(small.fk(q), robot.fk(Q), atol=1e-14)
        np.testing.assert_allclose(small.jacobian(q), robot.jacobian(Q)[:, keep], atol=1e-14)
        A = dynamics.mass_matrix(robot, Q)
        np.testing.assert_allclose(dynamics.mass_matrix(small, q), A[np.ix_(keep, keep)], atol=1e-13)
        tau = dynamics.inverse_dynamics(robot, Q, QD, QDD)
        np.testing.assert_allclose(dynamics.inverse_dynamics(small, q, qd, qdd), tau[keep], atol=1e-12)


def test_lock_a_seven_joint_arm_to_six_and_run_the_paper_laws_unchanged():
    robot = panda().locked({"panda_joint3": 0.0})
    assert robot.n == 6
    ctrl = GeodesicController(robot)
    assert ctrl.redundancy == 0 and ctrl.task == "full"
    q = np.delete(Q_PANDA, 2)
    assert np.all(np.isfinite(ctrl.torque(0.0, q, np.zeros(6))))


def test_locked_refuses_bad_joints_and_values():
    robot = panda()
    with pytest.raises(ValueError, match="no joint 'elbow'"):
        robot.locked({"elbow": 0.0})
    with pytest.raises(ValueError, match=r"within its limits \[-1.76"):
        robot.locked({"panda_joint2": 3.0})
    with pytest.raises(ValueError, match="leaves no robot"):
        middle = 0.5 * (robot.lower + robot.upper)
        robot.locked(dict(zip(robot.joint_names, middle, strict=True)))
    with pytest.raises(ValueError, match="locked twice"):
        robot.locked({"panda_joint1": 0.0, 0: 0.1})


# ------------------------------------------ every arm of example-robot-data
ARMS = [  # (file, base link, tip link); None: the loader's default
    ("panda_description/urdf/panda.urdf", None, "panda_link8"),
    ("panda_description/urdf/panda.urdf", None, "panda_hand"),
    ("xarm_description/urdf/xarm7.urdf", None, None),
    ("z1_description/urdf/z1.urdf", None, None),
    ("z1_description/urdf/z1.urdf", None, "link06"),
    ("b1_description/urdf/b1-z1.urdf", "trunk", "link06"),
    ("so_arm_description/urdf/so100.urdf", None, None),
    ("so_arm_description/urdf/so100.urdf", None, "gripper"),
    ("so_arm_description/urdf/so101.urdf", None, "gripper_link"),
    ("ur_description/urdf/ur5_robot.urdf", None, "tool0"),
    ("ur_description/urdf/ur3_robot.urdf", None, "tool0"),
    ("ur_description/urdf/ur10_robot.urdf", None, "tool0"),
    ("ur_description/urdf/ur5_gripper.urdf", None, "tool0"),
    ("kinova_description/robots/kinova.urdf", None, "j2s6s200_end_effector"),
    ("tiago_description/robots/tiago.urdf", "torso_lift_link", "arm_tool_link"),
    ("tiago_pro_description/robots/tiago_pro.urdf", "torso_lift_link", "arm_left_tool_link"),
    ("pr2_description/urdf/pr2.urdf", "torso_lift_link", "l_gripper_palm_link"),
    ("baxter_description/urdf/baxter.urdf", "torso", "left_gripper"),
    ("talos_data/robots/talos_left_arm.urdf", None, "gripper_left_base_link"),
    ("finger_edu_description/robots/finger_edu.urdf", None, None),
    ("hextilt_description/urdf/hextilt_flying_arm_5.urdf", None, None),
]


@pytest.mark.parametrize(("urdf", "base", "tip"), ARMS)
def test_every_serial_arm_gets_a_twist_law(urdf, base, tip, rng):
    options = {key: value for key, value in (("base_link", base), ("tip_link", tip)) if value}
    robot = _load(urdf, **options)
    ctrl = GeodesicController(robot)
    assert len(ctrl.task_rows) == min(robot.n, 6) or (robot.n == 4 and ctrl.task == "position")
    q = rng.uniform(np.maximum(robot.lower, -1.0), np.minimum(robot.upper, 1.0))
    try:
        tau = ctrl.torque(0.0, q, np.zeros(robot.n))
    except SingularConfigurationError:
        return
    assert tau.shape == (robot.n,) and np.all(np.isfinite(tau))


def test_task_space_baseline_names_itself_when_singular():
    robot = panda()
    path = _helix(robot.fk(Q_PANDA))
    ctrl = TaskSpaceInverseDynamicsController(robot, path, kp=10.0, kv=5.0)
    q = np.zeros(7)  # the Panda stretched up: singular
    assert robot.smallest_singular_value(q) < 1e-3
    with pytest.raises(SingularConfigurationError, match="task-space inverse dynamics"):
        ctrl.torque(0.0, q, np.zeros(7))


def test_kinematic_only_robot_is_refused_before_any_work():
    robot = SerialRobot.from_screws(panda().screws, panda().home_pose)
    with pytest.raises(ValueError, match="no link inertias"):
        GeodesicController(robot)


# ----------------------------------------- inverse kinematics and baselines
def test_redundant_inverse_kinematics_is_the_solution_nearest_the_rest_posture(rng):
    robot = panda()
    for _ in range(3):
        q_rest = Q_PANDA + rng.uniform(-0.2, 0.2, 7)
        target = robot.fk(Q_PANDA + rng.uniform(-0.1, 0.1, 7))
        q = inverse_kinematics(robot, target, Q_PANDA, q_rest=q_rest)
        np.testing.assert_allclose(robot.fk(q), target, atol=1e-12)
        # nearest: q - q_rest is orthogonal to the null space of J (first-order optimality), by SVD
        z = np.linalg.svd(robot.jacobian(q))[2][-1]
        assert abs(z @ (q - q_rest)) < 1e-10


@pytest.mark.parametrize("arm", ["panda", "so100"])
def test_joint_state_rates_are_the_derivatives_of_the_ik_trajectory(arm):
    """qd_d and qdd_d against central differences of q_d(t) and qd_d(t) (h = 1 ms: error ~h^2)."""
    if arm == "panda":
        robot, q0 = panda(), Q_PANDA
        path, options = _helix(robot.fk(q0)), {"q_rest": Q_PANDA}
    else:
        robot, q0 = so100(), Q_SO100
        g0 = robot.fk(q0)
        path, options = (
            paths.helix(g0, point=g0[:3, 3] + [0.02, 0, 0], axis=[0, 0, 1], pitch=0.003, rate=1.0),
            {"task": "position+axis"},
        )
    t, h = 0.3, 1e-3
    q, qd, qdd = joint_state(robot, path, t, q0, **options)
    qp, qdp, _ = joint_state(robot, path, t + h, q, **options)
    qm, qdm, _ = joint_state(robot, path, t - h, q, **options)
    np.testing.assert_allclose((qp - qm) / (2 * h), qd, atol=1e-7)
    np.testing.assert_allclose((qdp - qdm) / (2 * h), qdd, atol=1e-7)
    assert np.abs(qdd).max() > 1e-3  # not trivially zero


def test_joint_state_refuses_a_singular_configuration_with_the_twist_laws_threshold():
    robot = panda()
    q = np.zeros(7)  # stretched up: the Jacobian is singular
    path = paths.line(robot.fk(q), direction=[1.0, 0.0, 0.0], speed=1e-3)
    with pytest.raises(SingularConfigurationError, match=r"inverse kinematics rates .* threshold 0.001"):
        joint_state(robot, path, 0.0, q, q_rest=q)


@pytest.mark.slow
@pytest.mark.parametrize("arm", ["panda", "so100"])
def test_joint_space_inverse_dynamics_baseline_tracks_on_any_n(arm):
    from chasles.control import InverseDynamicsController

    if arm == "panda":
        robot, q0 = panda(), Q_PANDA
        path = _helix(robot.fk(q0))
    else:
        robot, q0 = so100(), Q_SO100
        g0 = robot.fk(q0)
        path = paths.helix(g0, point=g0[:3, 3] + [0.02, 0, 0], axis=[0, 0, 1], pitch=0.003, rate=1.0)
    ctrl = InverseDynamicsController(robot, path, kp=400.0, kv=40.0)
    _, qd0, _ = joint_state(robot, path, 0.0, q0, task=None, q_rest=q0 if robot.n > 6 else None)
    res = simulate(robot, ctrl, q0, qd0, duration=0.3, control_period=1e-3)
    assert res.status == "ok", res.message
    err = metrics.task_error(res, path, ctrl)
    print(f"{arm}: {err.position_controlled.max():.2g} mm, {err.angle_controlled.max():.2g} deg")
    assert err.position_controlled.max() < 5e-3  # mm (measured 4e-4 to 6e-4)
    assert err.angle_controlled.max() < 8e-3  # deg (measured 1e-4 to 8e-4)


# ------------------------------------------------------------ the model
def test_builtin_panda_is_the_urdf_and_franka_published_dh_table(rng):
    from chasles import models

    robot = models.panda()
    assert robot.n == 7 and "franka" in robot.source.lower()
    urdf = _load("panda_description/urdf/panda.urdf", tip_link="panda_hand_tcp")
    np.testing.assert_allclose(robot.inertias, urdf.inertias, atol=1e-15)
    np.testing.assert_allclose(robot.screws, urdf.screws, atol=1e-15)
    np.testing.assert_allclose(robot.home_pose, urdf.home_pose, atol=1e-15)
    for key in ("lower", "upper", "velocity_limits", "effort_limits", "viscous"):
        np.testing.assert_array_equal(getattr(robot, key), getattr(urdf, key))

    # Franka's published (Craig, modified) DH table: a, d, alpha; flange d = 0.107; hand -45 deg; TCP 0.1034
    table = [(0, 0.333, 0), (0, 0, -np.pi / 2), (0, 0.316, np.pi / 2), (0.0825, 0, np.pi / 2)]
    table += [(-0.0825, 0.384, -np.pi / 2), (0, 0, np.pi / 2), (0.088, 0, np.pi / 2)]

    def mdh(a, d, alpha, theta):
        ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
        return np.array(
            [[ct, -st, 0, a], [st * ca, ct * ca, -sa, -d * sa], [st * sa, ct * sa, ca, d * ca], [0, 0, 0, 1.0]]
        )

    for _ in range(5):
        q = rng.uniform(robot.lower, robot.upper)
        g = np.eye(4)
        for (a, d, alpha), theta in zip(table, q, strict=True):
            g = g @ mdh(a, d, alpha, theta)
        g = g @ mdh(0, 0.107, 0, -np.pi / 4) @ mdh(0, 0.1034, 0, 0)
        np.testing.assert_allclose(robot.fk(q), g, atol=1e-12)


def test_redundant_law_at_a_singularity_raises_or_damps():
    robot = panda()
    q = np.zeros(7)  # stretched up
    with pytest.raises(SingularConfigurationError, match=r"twist law: the Jacobian of 'panda' is near-singular"):
        GeodesicController(robot).torque(0.0, q, np.zeros(7))
    ctrl = GeodesicController(robot, singularity="damped")
    tau = ctrl.torque(0.0, q, np.full(7, 0.1))
    assert np.all(np.isfinite(tau)) and ctrl.diagnostics.damped_steps == 1
    assert ctrl.diagnostics.sigma_min == pytest.approx(robot.smallest_singular_value(q), abs=1e-12)


def test_task_error_splits_a_known_pose_error():
    """A tool 2 mm off along its own x and 3 mm along z, its z axis tilted 4 deg, then turned 30 deg about it."""
    from types import SimpleNamespace

    gd = np.eye(4)
    gd[:3, 3] = [0.1, 0.2, 0.3]
    tilt = se3.exp(np.radians(4.0) * np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0]))[:3, :3]
    twist = se3.exp(np.radians(30.0) * np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]))[:3, :3]
    g = np.eye(4)
    g[:3, :3] = tilt @ twist  # axis a = tilt e_z, 4 deg from a_d = e_z
    g[:3, 3] = gd[:3, 3] - g[:3, :3] @ [0.002, 0.0, 0.003]  # p_d - p = R (2, 0, 3) mm in tool axes
    result = SimpleNamespace(t=np.array([0.0]), poses=g[None])
    path = SimpleNamespace(pose=lambda t: gd)
    err = metrics.task_error(result, path, "position+axis")
    assert err.position_controlled[0] == pytest.approx(np.hypot(2.0, 3.0), rel=1e-12)
    assert err.position_free[0] == 0.0
    assert err.angle_controlled[0] == pytest.approx(4.0, rel=1e-12)
    assert err.angle_free[0] == pytest.approx(30.0, rel=1e-9)
    err = metrics.task_error(result, path, ("v_x", "omega_x", "omega_y", "omega_z"))
    assert err.position_controlled[0] == pytest.approx(2.0, rel=1e-12)
    assert err.position_free[0] == pytest.approx(3.0, rel=1e-12)
    assert err.angle_controlled[0] == pytest.approx(np.degrees(metrics.rotation_angle(g[:3, :3])), rel=1e-12)
    assert err.angle_free[0] == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("arm", ["panda", "so100"])
def test_pictures_draw_arms_of_any_joint_count(arm, tmp_path):
    pytest.importorskip("matplotlib")
    from chasles.output import plot

    robot, q0 = (panda(), Q_PANDA) if arm == "panda" else (so100(), Q_SO100)
    path = paths.helix(robot.fk(q0), point=robot.fk(q0)[:3, 3] + [0.02, 0, 0], axis=[0, 0, 1], pitch=0.003, rate=1.0)
    ctrl = ScrewTrackingController(robot, path, kp=100.0, kv=20.0)
    res = simulate(robot, ctrl, q0, ctrl.joint_velocity(q0, path.twist(0.0)), duration=0.05)
    run = plot.Run(label="tracking", result=res, robot=robot, path=path)
    for make in (plot.torques_figure, plot.path_figure, plot.errors_figure):
        out = tmp_path / f"{make.__name__}.png"
        make([run], out)
        assert out.stat().st_size > 10_000, make.__name__


def _tool_frame_twist_errors(res, rows, target):
    """Rows of ``Ad(g^-1) (V - V_d)`` at the samples of ``res`` (``target(t)``: the commanded twist V_d)."""
    out = [se3.Ad_inv(g) @ (V - target(t)) for t, g, V in zip(res.t, res.poses, res.twists, strict=True)]
    return np.array(out)[:, list(rows)]


@pytest.mark.parametrize("locked", [{"gripper": 0.0}, {"wrist_flex": -1.053, "wrist_roll": 1.571, "gripper": 0.0}])
@pytest.mark.parametrize("law", ["stabilized", "accelerating"])
def test_reduced_task_twist_error_rows_decay_as_exp_minus_gain_t_while_the_free_rows_turn(locked, law):
    # A reduced task holds rows of the tool-frame twist; the commanded twist seen from the tool turns as
    # the free rotation moves it. The closed loop: the controlled rows of Ad(g^-1)(V - V_d) decay as
    # exp(-gain t) exactly (before: they lagged by |omega_free| |v| / gain, 5.5 mm on the finger_edu helix).
    robot = _load("so_arm_description/urdf/so100.urdf").locked(locked)
    q0 = Q_SO100[: robot.n]
    g0 = robot.fk(q0)
    s = paths.helix(g0, point=g0[:3, 3] + [0.02, 0.0, 0.0], axis=[0.0, 0.0, 1.0], pitch=0.003, rate=1.0).screw
    gain, a = 4.0, 0.5
    if law == "stabilized":
        ctrl, target = StabilizedGeodesicController(robot, s, gain=gain), lambda t: s
    else:
        ctrl, target = AcceleratingGeodesicController(robot, s, acceleration=a, gain=gain), lambda t: a * t * s
    rows = ctrl.task_rows
    assert len(rows) < 6
    qd0 = ctrl.joint_velocity(q0, 0.3 * s)  # off the commanded twist: an error to decay
    res = simulate(robot, ctrl, q0, qd0, duration=1.5, control_period=None, sample_period=0.05)
    assert res.status == "ok", res.message
    e = _tool_frame_twist_errors(res, rows, target)
    expected = np.exp(-gain * res.t)[:, None] * e[0]
    assert np.abs(e[0]).max() > 1e-3 and np.abs(e - expected).max() < 1e-9 * np.abs(e[0]).max()  # measured 1e-10
    free = [i for i in range(6) if i not in rows]
    free_twist = np.array([(se3.Ad_inv(g) @ V)[free] for g, V in zip(res.poses, res.twists, strict=True)])
    assert np.ptp(free_twist, axis=0).max() > 0.02  # rad/s: the free rows do move (what made the old law lag)


def test_reduced_task_stabilised_law_keeps_the_tool_point_on_the_helix_from_the_path():
    # From the helix's own twist, the tool point follows the helix (the task holds its velocity field).
    robot = _load("so_arm_description/urdf/so100.urdf").locked(
        {"wrist_flex": -1.053, "wrist_roll": 1.571, "gripper": 0}
    )
    q0 = Q_SO100[:3]
    g0 = robot.fk(q0)
    path = paths.helix(g0, point=g0[:3, 3] + [0.02, 0.0, 0.0], axis=[0.0, 0.0, 1.0], pitch=0.003, rate=1.0)
    ctrl = StabilizedGeodesicController(robot, path.screw, gain=10.0)
    res = simulate(robot, ctrl, q0, ctrl.joint_velocity(q0, path.twist(0.0)), duration=3.0, control_period=None)
    assert res.status == "ok", res.message
    err = metrics.task_error(res, path, "position")
    assert err.position_controlled.max() < 1e-9  # mm: measured 3e-11 (without the bracket: 6.2 mm in 3 s)
    assert err.angle_free.max() > 1.0
