"""Friction that holds: exact-model runs with the viscous and dry friction URDFs carry.

The plant is the model (1 kHz zero-order hold). Dry friction is ideal (``coulomb sign(qd)``, stuck at
rest), which :class:`chasles.plants.RigidBodyPlant` integrates as stick-slip; the laws compensate the
friction for the period their torque is held (:func:`chasles.dynamics.held_friction_torque`).
Oracles: a one-joint arm whose stick-slip motion is computed by hand, the exact solution of a joint
with viscous friction under a held torque, and MuJoCo's ``frictionloss``.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import chasles
from chasles import dynamics, metrics, paths, se3, simulate
from chasles.control import (
    AdaptiveScrewTrackingController,
    GeodesicController,
    ScrewTrackingController,
    StabilizedGeodesicController,
)
from chasles.model.inertia import SpatialInertia
from chasles.model.robot import SerialRobot
from chasles.sim.plants.rigid_body import RigidBodyPlant, dry_friction_step, has_dry_friction

from .conftest import robots_dir

# ---------------------------------------------------------------- one joint, by hand

#: A wheel on a vertical axis (gravity does no work): inertia about the axis, Coulomb and viscous friction.
INERTIA, COULOMB = 0.02, 0.5


def _wheel(coulomb=COULOMB, viscous=0.0) -> SerialRobot:
    body = SpatialInertia.from_mass_com_inertia(1.0, [0.0, 0.0, 0.0], np.diag([0.01, 0.01, INERTIA]))
    return SerialRobot.from_screws(
        [se3.screw([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])], np.eye(4), inertias=[body], coulomb=[coulomb], viscous=[viscous]
    )


@pytest.mark.slow
def test_a_wheel_under_less_torque_than_its_dry_friction_stays_at_rest():
    wheel = _wheel()
    assert has_dry_friction(wheel)
    plant = RigidBodyPlant(wheel)
    plant.reset([0.3], [0.0])
    for _ in range(200):
        plant.advance([0.9 * COULOMB], 1e-3)
    q, qd = plant.state()
    # stuck: exactly at rest (an explicit integrator of coulomb sign(qd) chatters about rest instead)
    assert q[0] == 0.3 and qd[0] == 0.0


def test_a_spinning_wheel_stops_where_its_dry_friction_stops_it_and_stays():
    # Hand-computed: decelerates at COULOMB / INERTIA = 25 rad/s^2 from 2 rad/s, stops at t = 0.08 s after
    # turning v0^2 / (2 a) = 0.08 rad, and stays stopped (no torque). Moreau's step is first order: the
    # stop is within one 0.1 ms step.
    plant = RigidBodyPlant(_wheel())
    plant.reset([0.0], [2.0])
    rates = []
    for _ in range(150):
        plant.advance([0.0], 1e-3)
        rates.append(plant.state()[1][0])
    rates = np.array(rates)
    t = 1e-3 * np.arange(1, 151)
    sliding = t < 0.08 - 1e-4
    np.testing.assert_allclose(rates[sliding], 2.0 - 25.0 * t[sliding], atol=25.0 * 1e-4)
    assert np.all(rates[t > 0.08 + 1e-4] == 0.0)
    assert plant.state()[0][0] == pytest.approx(0.08, abs=2.0 * 1e-4)


def test_a_wheel_pushed_beyond_its_dry_friction_slides_at_the_net_torque():
    # 2 COULOMB from rest: qdd = (2 COULOMB - COULOMB) / INERTIA = 25 rad/s^2 exactly.
    plant = RigidBodyPlant(_wheel())
    plant.reset([0.0], [0.0])
    plant.advance([2.0 * COULOMB], 0.1)
    q, qd = plant.state()
    assert qd[0] == pytest.approx(2.5, rel=1e-12)
    assert q[0] == pytest.approx(0.5 * 25.0 * 0.01, rel=2e-3)  # first order: h / T = 1e-3


def test_held_friction_makes_a_stiff_viscous_joint_reach_the_commanded_rate():
    # m dv/dt = u - c v, u held over h, solved by hand: v(h) = u / c + (v0 - u / c) e^{-c h / m}.
    # The torque ID + held_friction_torque must bring v(h) to v0 + h a, for a stiff joint (c h / m = 50)
    # and a soft one (0.05); the friction at the sampled rate (period 0) misses it.
    for viscous in (1000.0 * INERTIA * 0.05, 1000.0 * INERTIA * 50.0):
        wheel = _wheel(coulomb=0.0, viscous=viscous)
        v0, a, h = 0.4, -3.0, 1e-3
        q = np.zeros(1)
        inertial = dynamics.inverse_dynamics(wheel, q, [v0], [a], friction=False)[0]
        lam = viscous / INERTIA

        def end_rate(u, lam=lam, viscous=viscous, v0=v0, h=h):
            return u / viscous + (v0 - u / viscous) * math.exp(-lam * h)

        held = dynamics.held_friction_torque(wheel, q, [v0], [a], h)[0]
        assert end_rate(inertial + held) == pytest.approx(v0 + h * a, rel=1e-12)
        sampled = dynamics.held_friction_torque(wheel, q, [v0], [a], 0.0)[0]
        assert sampled == pytest.approx(viscous * v0, rel=1e-15)
        miss = abs(end_rate(inertial + sampled) - (v0 + h * a)) / abs(h * a)
        assert miss > (0.5 if lam * h > 1 else 0.01), miss  # by hand: 0.98 (stiff), 0.025 (soft)


def test_held_friction_refuses_a_negative_period():
    with pytest.raises(
        chasles.ChaslesError, match=r"period must be a finite number >= 0 s, at most 10000, got -0\.001"
    ):
        dynamics.held_friction_torque(_wheel(), [0.0], [0.0], [0.0], -1e-3)


# ---------------------------------------------------------------- the three arms of example-robot-data


def _arm(name):
    urdf = {
        "xarm7": ("xarm_description/urdf/xarm7.urdf", None),
        "z1": ("z1_description/urdf/z1.urdf", "link06"),
        "b1_z1": ("b1_description/urdf/b1-z1.urdf", "link06"),
    }[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the gripper (and the legs) locked at zero
        robot = chasles.load_urdf(robots_dir() / urdf[0], tip_link=urdf[1])
    assert np.all(robot.coulomb > 0) and np.all(robot.coulomb_velocity == 0) and np.all(robot.viscous > 0)
    return robot


#: Start poses picked by hand: the helix below keeps every joint inside its limits, and the joints reverse.
STARTS = {
    "xarm7": [0.0, 0.3, 0.0, 1.0, 0.0, 0.7, 0.0],
    "z1": [0.0, 1.0, -1.0, 0.0, -0.9, 0.0],
    "b1_z1": [0.0, 1.0, -1.0, 0.0, -0.9, 0.0],
}


def _helix(robot, q0):
    """A helix about a vertical axis 40 % of the way from the tool to the arm's first joint axis (0.5 rad/s)."""
    g0 = robot.fk(q0)
    w, v = robot.screws[0][:3], robot.screws[0][3:]
    base = np.cross(w, v)  # the point of the first joint's axis nearest the origin (s = (w, r x w))
    point = g0[:3, 3] + 0.4 * (base - g0[:3, 3])
    return paths.helix(g0, point=point, axis=[0.0, 0.0, 1.0], pitch=0.01, rate=0.5)


def _law(kind, robot, path):
    if kind == "tracking":
        return ScrewTrackingController(robot, path, kp=100.0, kv=20.0)
    if kind == "adaptive":
        return AdaptiveScrewTrackingController(robot, path, kp=100.0, kv=20.0)
    if kind == "stabilized":
        return StabilizedGeodesicController(robot, twist=path.screw, gain=10.0)
    return GeodesicController(robot)


def _peak_errors(name, kind, robot=None, duration=3.0):
    robot = _arm(name) if robot is None else robot
    q0 = np.array(STARTS[name])
    path = _helix(robot, q0)
    law = _law(kind, robot, path)
    qd0 = ScrewTrackingController(robot, path, kp=100.0, kv=20.0).joint_velocity(q0, path.twist(0.0))
    run = simulate(robot, law, q0, qd0, duration=duration, control_period=1e-3)
    assert run.status == "ok", run.message
    position_mm, angle_deg = metrics.pose_error(run, path)
    reversals = np.sum(np.diff(np.sign(run.qd), axis=0) != 0)
    return position_mm.max(), angle_deg.max(), reversals


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "kind"),
    [("xarm7", "tracking"), ("z1", "tracking"), ("b1_z1", "tracking"), ("xarm7", "adaptive"), ("z1", "adaptive"),
     ("b1_z1", "adaptive")],
)  # fmt: skip
def test_pose_feedback_holds_a_helix_with_the_urdf_friction(name, kind):
    # Before: the friction compensated at the sampled rate, and the plant integrating coulomb sign(qd)
    # by RK4 (chattering about rest): screw tracking ended 4.9 mm / 27.6 deg off on Z1, 6.7 mm / 5.3 deg on xArm7.
    position, angle, reversals = _peak_errors(name, kind)
    assert reversals > 0  # the joints do reverse (pass through their dry friction)
    measured = _MEASURED[name, kind]
    assert position < 3.0 * measured[0] and angle < 3.0 * measured[1], (position, angle)
    assert position < 0.1 and angle < 0.05, (position, angle)  # the bound


#: Peak errors (mm, deg) of test_pose_feedback_holds_a_helix_with_the_urdf_friction. The adaptive law on the
#: xArm7 gave 0.14 mm / 0.26 deg with its viscous term at the sampled rate (wrist c h / m = 14). On Z1 and B1-Z1,
#: with the friction held but the estimate adapted on a wrist that dry friction held at rest (commanded to creep
#: at 1e-5 rad/s), 0.081 mm / 0.018 deg: that wrist's s drove the payload inertia estimate up x100 in 2 s, then
#: the wrist chattered (the sampled viscous term had hidden it by damping the wrist, c h / m = 1.3).
_MEASURED = {
    ("xarm7", "tracking"): (0.042, 0.016),
    ("z1", "tracking"): (0.0025, 0.0073),
    ("b1_z1", "tracking"): (0.0025, 0.0073),
    ("xarm7", "adaptive"): (0.017, 0.0035),
    ("z1", "adaptive"): (0.0022, 0.00072),
    ("b1_z1", "adaptive"): (0.0022, 0.00072),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["xarm7", "z1", "b1_z1"])
def test_the_stabilised_law_holds_a_helix_with_the_urdf_friction(name):
    position, _angle, _ = _peak_errors(name, "stabilized")
    # measured: xArm7 0.96 mm, Z1 0.054 mm (before: 67 mm and 4.7 mm); the xArm7 without any friction
    # gives 1.18 mm: what is left is the law's (no pose feedback), not the friction's
    assert position < 1.0, position


@pytest.mark.slow
@pytest.mark.parametrize("name", ["xarm7", "z1", "b1_z1"])
def test_the_geodesic_law_drifts_no_more_with_friction_than_without(name):
    # The geodesic law has no feedback: at a 1 kHz hold it drifts even without friction. With the friction
    # compensated for the held period, its drift stays that of the frictionless arm.
    robot = _arm(name)
    frictionless = robot.replace(coulomb=np.zeros(robot.n), viscous=np.zeros(robot.n))
    with_friction, _, _ = _peak_errors(name, "geodesic", robot, duration=2.0)
    without, _, _ = _peak_errors(name, "geodesic", frictionless, duration=2.0)
    # measured (2 s): xArm7 5.6 mm with friction, 6.6 mm without; the drift is the law's, not the friction's
    assert with_friction < 1.2 * without + 0.05, (with_friction, without)


@pytest.mark.parametrize("method", ["compiled", "numpy"])
def test_the_adaptive_law_compensates_the_friction_held_over_its_period(method):
    # The same state reached at t = 2 ms after calls at 0 and 1 ms (a sampled loop: h = 1 ms) and after calls
    # at 0 and 0.5 ms (irregular: h = 0, the friction at qd). gamma = 0 keeps the estimate, so the torques
    # differ by the held friction's correction alone, with the inertia of the law's model and payload
    # estimate, here from the mass matrix of the model carrying that payload (CRBA); none for a frictionless arm.
    robot = _arm("xarm7")
    q0 = np.array(STARTS["xarm7"])
    path = _helix(robot, q0)
    payload = (0.4, [0.0, 0.01, 0.03], np.diag([2e-3, 3e-3, 1e-3]))
    rng = np.random.default_rng(32)
    q, qd = q0 + rng.normal(scale=0.02, size=robot.n), rng.normal(scale=0.3, size=robot.n)
    for model in (robot, robot.replace(coulomb=np.zeros(robot.n), viscous=np.zeros(robot.n))):
        torques = []
        for times in ((0.0, 1e-3), (0.0, 5e-4)):
            law = AdaptiveScrewTrackingController(
                model, path, kp=100.0, kv=20.0, gamma=0.0, payload_estimate=payload, method=method
            )
            for t in times:
                law.torque(t, q0, np.zeros(robot.n))
            torques.append(law.torque(2e-3, q, qd))
        s, a = law._terms_numpy(2e-3, q, qd)[:2]  # s = qd - q_r and the commanded acceleration a = qd_r - k s
        assert np.abs(s).max() > 0.1  # off the reference: a is not the path's
        m = np.diag(dynamics.mass_matrix(chasles.models.with_payload(model, law.estimate), q))
        held = dynamics.held_friction_torque(model, q, qd, a, 1e-3, joint_inertia=m)
        expected = held - dynamics.friction_torque(model, qd)
        np.testing.assert_allclose(torques[0] - torques[1], expected, rtol=0.0, atol=1e-9)
        if model is robot:
            assert abs(expected[-1]) > 1e-3  # measured 0.014 N m on the wrist (1e7 times the tolerance)
        else:
            assert np.all(expected == 0.0)


@pytest.mark.parametrize("method", ["compiled", "numpy"])
def test_a_joint_held_at_rest_by_dry_friction_does_not_adapt_the_estimate(method):
    # Z1, off the path, its wrist at rest (qd = 0, ideal dry friction): the estimate's step over 1 ms is
    # -dt Gamma Yp' s with the wrist's s counted as 0 (Yp the payload regressor of chasles.dynamics).
    robot = _arm("z1")
    q0 = np.array(STARTS["z1"])
    path = _helix(robot, q0)
    rng = np.random.default_rng(5)
    q, qd = q0 + rng.normal(scale=0.02, size=robot.n), rng.normal(scale=0.3, size=robot.n)
    qd[-1] = 0.0
    start = (0.3, [0.0, 0.0, 0.02], np.diag([1e-3, 1e-3, 1e-3]))
    law = AdaptiveScrewTrackingController(robot, path, kp=100.0, kv=20.0, payload_estimate=start, method=method)
    theta0 = law.theta.copy()
    s, a, qr = law._terms_numpy(0.0, q, qd)[:3]
    law.torque(0.0, q, qd)
    law.torque(1e-3, q, qd)
    assert law.projected_steps == law.rate_limited_steps == 0
    Yp = dynamics.slotine_li_regressor(robot, q, qd, qr, a, payload=True, method="numpy")
    counted = np.where(np.arange(robot.n) == robot.n - 1, 0.0, s)
    expected = -1e-3 * law._Gamma @ (Yp.T @ counted)
    np.testing.assert_allclose(law.theta - theta0, expected, rtol=0.0, atol=1e-14)
    assert abs(s[-1]) > 0.01 and np.abs(1e-3 * law._Gamma @ (Yp.T @ s) - expected).max() > 1e-4  # it matters


def test_held_friction_takes_a_given_joint_inertia_and_refuses_a_negative_one():
    wheel = _wheel(coulomb=0.0, viscous=1.0)
    given = dynamics.held_friction_torque(wheel, [0.0], [0.4], [-3.0], 1e-3, joint_inertia=[INERTIA])
    assert given[0] == pytest.approx(dynamics.held_friction_torque(wheel, [0.0], [0.4], [-3.0], 1e-3)[0], rel=1e-12)
    # m = 0: the joint is all friction, the held torque f(v) with v = qd + h qdd
    assert dynamics.held_friction_torque(wheel, [0.0], [0.4], [-3.0], 1e-3, joint_inertia=[0.0])[0] == pytest.approx(
        0.4 - 3e-3, rel=1e-12
    )
    with pytest.raises(chasles.ChaslesError, match=r"joint_inertia must be >= 0 kg m\^2 \(kg\), got \[-0\.1\]"):
        dynamics.held_friction_torque(wheel, [0.0], [0.4], [-3.0], 1e-3, joint_inertia=[-0.1])


# ---------------------------------------------------------------- the regularised limit as the oracle


@pytest.mark.slow
def test_stick_slip_plant_is_the_limit_of_a_steep_regularised_friction():
    # Independent integrator: scipy's Radau (implicit, adaptive) on coulomb tanh(qd / 1e-4 rad/s), the
    # regularised friction that tends to stick-slip as its width goes to 0. Open loop on Z1: gravity held
    # plus pushes of 1.5-3 times each joint's friction, signs random, 50 ms each: joints slide, reverse
    # through rest, slide again. measured: 4e-5 rad apart (10 steps a ms), 1e-5 (100 steps a ms).
    # (MuJoCo's frictionloss, a soft constraint, differs from both by 1.4e-2 rad here.)
    robot = _arm("z1")
    q0 = np.array(STARTS["z1"])
    rng = np.random.default_rng(27)
    hold = dynamics.gravity_torque(robot, q0)
    pushes = rng.choice([-1.0, 1.0], size=(4, robot.n)) * rng.uniform(1.5, 3.0, size=(4, robot.n)) * robot.coulomb
    smooth = robot.replace(coulomb_velocity=np.full(robot.n, 1e-4))
    ours, reference = RigidBodyPlant(robot), RigidBodyPlant(smooth, integrator="Radau", rtol=1e-8, atol=1e-10)
    for plant in (ours, reference):
        plant.reset(q0, np.zeros(robot.n))
        for push in pushes:
            for _ in range(50):
                plant.advance(hold + push, 1e-3)
    q_ours, q_reference = ours.state()[0], reference.state()[0]
    assert np.abs(q_ours - q0).max() > 0.05  # the pushes did move the arm
    np.testing.assert_allclose(q_ours, q_reference, rtol=0.0, atol=2e-4)


def test_dry_friction_step_is_exact_for_a_robot_without_dry_friction_at_rest():
    # Nothing moves a wheel without friction under no torque: the step keeps it (and has no dry friction).
    wheel = _wheel(coulomb=0.0)
    assert not has_dry_friction(wheel)
    q, qd = dry_friction_step(wheel, np.zeros(1), np.zeros(1), np.zeros(1), 1e-3, 10)
    assert q[0] == 0.0 and qd[0] == 0.0
