"""Closed loops on MuJoCo, an engine independent of chasles' dynamics, at 1 kHz with a perfect model.

The controllers' model is ``puma560()`` and MuJoCo simulates the same robot
(RK4, four sub-steps of 0.25 ms per control period, torque held between
ticks). The model's dry friction is set to zero in both: MuJoCo's
``frictionloss`` is a soft constraint, not the ``coulomb * sign(qd)`` torque
chasles models (see :mod:`chasles.sim.plants.mjcf`), so with it the model would
not be perfect. The tool's twist and pose are read back from MuJoCo's own
kinematics (its ``tool`` site), not from chasles' forward kinematics.

- :class:`~chasles.control.StabilizedGeodesicController`, started at rest:
  after convergence (``t >= 1 s``, ten time constants) the tool's spatial twist
  stays within 3e-4 (relative) of the commanded one;
- :class:`~chasles.control.ScrewTrackingController`, started off the path
  (every joint 0.01 rad away) and at rest: after convergence (``t >= 1.5 s``)
  the tool stays within 5 um and 5e-4 deg of ``g_d(t)``.
"""

from __future__ import annotations

import numpy as np
import pytest

from chasles import metrics, models, paths, simulate
from chasles.control import ScrewTrackingController, StabilizedGeodesicController

mujoco = pytest.importorskip("mujoco")
from chasles.plants import MujocoPlant  # noqa: E402

RATE = 1000.0  # Hz


def _robot():
    return models.puma560().replace(coulomb=np.zeros(6))


def _helix(robot, q0):
    """The study's helix: about the base x axis, 10 cm below the tool, 2 cm/rad, 0.5 rad/s."""
    g0 = robot.fk(q0)
    return paths.helix(g0, point=g0[:3, 3] + [0.0, 0.0, -0.1], axis=[1.0, 0.0, 0.0], pitch=0.02, rate=0.5)


def _plant(robot):
    return MujocoPlant(robot, timestep=1.0 / RATE, integrator="RK4", substeps=4, joint_limits=False)


def _mujoco_tool(plant, q, qd):
    """MuJoCo's pose (4, 4) and spatial twist (omega, v at the base origin) of the tool site."""
    model, data = plant.model, plant.data
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tool")
    data.qpos[:], data.qvel[:] = q, qd
    mujoco.mj_forward(model, data)
    g = np.eye(4)
    g[:3, :3] = data.site_xmat[site].reshape(3, 3)
    g[:3, 3] = data.site_xpos[site]
    vel = np.zeros(6)  # (angular, linear velocity of the site's origin), world axes
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, site, vel, 0)
    omega, v_site = vel[:3], vel[3:]
    return g, np.concatenate([omega, v_site - np.cross(omega, g[:3, 3])])


def test_stabilized_geodesic_law_holds_the_commanded_twist_in_mujoco():
    robot = _robot()
    q0 = robot.configurations["qn"]
    path = _helix(robot, q0)
    plant = _plant(robot)
    ctrl = StabilizedGeodesicController(robot, path.screw, gain=10.0)
    res = simulate(plant, ctrl, q0, np.zeros(6), duration=1.3, control_period=1.0 / RATE)
    assert res.status == "ok", res.message
    s_d = path.screw
    settled = np.flatnonzero(res.t >= 1.0)
    twists = np.array([_mujoco_tool(plant, res.q[k], res.qd[k])[1] for k in settled])
    relative = np.linalg.norm(twists - s_d, axis=1) / np.linalg.norm(s_d)
    # e^-10 = 4.5e-5 of the initial 100 % error is left after ten time constants,
    # plus the 1 kHz sampling: 6.0e-5 achieved; the bound is 5x that.
    assert relative.max() < 3e-4, relative.max()
    # MuJoCo's twist is chasles' J qd: the reading is of the same tool.
    np.testing.assert_allclose(twists, res.twists[settled], rtol=0, atol=1e-12)
    # And the law did work: it started at rest, 100 % away from s_d.
    assert np.linalg.norm(res.twists[0] - s_d) / np.linalg.norm(s_d) == pytest.approx(1.0)


@pytest.mark.slow
def test_screw_tracking_law_holds_the_tool_on_the_path_in_mujoco():
    robot = _robot()
    q_path = robot.configurations["qn"]
    path = _helix(robot, q_path)
    q0 = q_path + 0.01  # off the path, at rest
    plant = _plant(robot)
    ctrl = ScrewTrackingController(robot, path, kp=100.0, kv=20.0)
    res = simulate(plant, ctrl, q0, np.zeros(6), duration=1.8, control_period=1.0 / RATE)
    assert res.status == "ok", res.message
    settled = np.flatnonzero(res.t >= 1.5)
    position_mm, angle_deg = [], []
    for k in settled:
        g, _ = _mujoco_tool(plant, res.q[k], res.qd[k])
        gd = path.pose(res.t[k])
        position_mm.append(1e3 * np.linalg.norm(g[:3, 3] - gd[:3, 3]))
        angle_deg.append(np.degrees(metrics.rotation_angle(g[:3, :3] @ gd[:3, :3].T)))
    # Achieved 1.2e-3 mm and 8.8e-5 deg (the 1 kHz zero-order hold on a moving
    # target); the bounds are about 4x and 6x that.
    assert max(position_mm) < 5e-3, max(position_mm)
    assert max(angle_deg) < 5e-4, max(angle_deg)
    # It started well away: the feedback brought it there.
    start_error = 1e3 * np.linalg.norm(robot.fk(q0)[:3, 3] - path.pose(0.0)[:3, 3])
    assert start_error > 5.0


@pytest.mark.slow
def test_dry_friction_of_a_light_arm_in_mujoco_is_the_model_s():
    # The Unitree Z1 from its URDF carries <dynamics damping friction> on every joint, ideal dry friction
    # (coulomb_velocity 0) that MuJoCo simulates as frictionloss. Screw tracking with the exact model
    # compensates coulomb * sign(qd); when MuJoCo's friction constraint was soft (its default impedance)
    # the light wrist slid at 0.63 of it and the tool ended 69 deg off in MuJoCo, 0.016 deg in chasles.
    import warnings

    from chasles import load_urdf

    from .conftest import robots_dir

    urdf = robots_dir() / "z1_description" / "urdf" / "z1.urdf"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the gripper joint beyond link06, locked
        robot = load_urdf(urdf, tip_link="link06")
    assert np.all(robot.coulomb > 0) and np.all(robot.coulomb_velocity == 0)
    q0 = np.array([0.3, 1.2, -1.0, -0.3, 0.4, 0.2])
    g0 = robot.fk(q0)
    path = paths.helix(g0, point=g0[:3, 3] + [0, 0.03, 0], axis=[0, 0, 1], pitch=0.01, rate=0.3)
    peaks = {}
    for name, plant in (("chasles", robot), ("mujoco", _plant(robot))):
        ctrl = ScrewTrackingController(robot, path, kp=100.0, kv=20.0)
        res = simulate(plant, ctrl, q0, ctrl.joint_velocity(q0, path.twist(0.0)), duration=1.0, control_period=1e-3)
        assert res.status == "ok", res.message
        position, angle = metrics.pose_error(res, path)
        peaks[name] = (position.max(), angle.max())
    # measured: chasles 0.0041 mm and 0.0155 deg, MuJoCo 0.0041 mm and 0.0148 deg
    for position, angle in peaks.values():
        assert position < 0.02 and angle < 0.08, peaks
