"""MuJoCo as an independent plant and an independent oracle of chasles' dynamics.

- MuJoCo's mass matrix (``mj_fullM``), bias force (``qfrc_bias``), passive
  force and forward dynamics (``qacc``) against :mod:`chasles.dynamics`, on
  random revolute/prismatic robots and random states;
- MuJoCo's tool site against ``robot.fk``; MuJoCo's own URDF compiler against
  ``chasles.load_urdf`` + :func:`~chasles.sim.plants.mjcf.mjcf_from_robot`;
- open loop: one torque sequence, zero-order held, gives the same motion in
  :class:`~chasles.plants.RigidBodyPlant` (DOP853, tight tolerances) and
  :class:`~chasles.plants.MujocoPlant` (RK4, 0.1 ms steps);
- the documented differences (dry friction, soft joint limits) and bad input.
"""

from __future__ import annotations

import pickle
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from chasles import SerialRobot, SpatialInertia, dynamics, models, se3, urdf
from chasles.errors import ArgumentError, MissingExtraError
from chasles.plants import RigidBodyPlant
from chasles.sim.plants.mjcf import INTEGRATORS, mjcf_from_robot

mujoco = pytest.importorskip("mujoco")
from chasles.plants import MujocoPlant  # noqa: E402

RTOL = 1e-9

UR5_URDF = next(
    (
        p
        for root in map(Path, sys.path)
        for p in [root / "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"]
        if p.is_file()
    ),
    None,
)


def _with_joint_dynamics(robot: SerialRobot, rng) -> SerialRobot:
    """The robot with random armature and viscous friction (no Coulomb friction)."""
    return robot.replace(armature=rng.uniform(0.0, 0.1, robot.n), viscous=rng.uniform(0.0, 0.5, robot.n))


def _relative(a, b) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def _one_link(**kwargs) -> SerialRobot:
    link = SpatialInertia.from_mass_com_inertia(1.0, [0.5, 0.0, 0.0], np.diag([0.01, 0.02, 0.02]))
    return SerialRobot.from_screws([se3.screw([0, 0, 1], [0, 0, 0])], np.eye(4), inertias=[link], **kwargs)


# ------------------------------------------------------- MuJoCo as an oracle
@pytest.mark.parametrize("kinds", ["RPRRPR", "PRRPRR", "RRRRRR", "PPR"])
def test_mass_matrix_bias_and_forward_dynamics_match_chasles(random_robot, kinds):
    rng = np.random.default_rng(sum(map(ord, kinds)))
    robot = _with_joint_dynamics(random_robot(rng, kinds), rng)
    gravity = rng.normal(size=3) * 5.0  # not the default, to check that it is written
    plant = MujocoPlant(robot, gravity=gravity)
    n = robot.n
    for _ in range(5):
        q, qd, tau = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n), rng.uniform(-5, 5, n)
        plant.reset(q, qd)
        assert _relative(plant.mass_matrix(), dynamics.mass_matrix(robot, q)) < RTOL
        bias = dynamics.inverse_dynamics(robot, q, qd, np.zeros(n), gravity=gravity, friction=False)
        assert _relative(plant.bias_torque(), bias) < RTOL
        np.testing.assert_allclose(plant.passive_torque(), -robot.viscous * qd, rtol=RTOL, atol=0)
        plant.data.qfrc_applied[:] = tau
        mujoco.mj_forward(plant.model, plant.data)
        qdd = dynamics.forward_dynamics(robot, q, qd, tau, gravity=gravity)
        assert _relative(plant.data.qacc, qdd) < RTOL


def test_tool_site_is_the_forward_kinematics(random_robot):
    rng = np.random.default_rng(7)
    robot = random_robot(rng, "RPRRRP")
    plant = MujocoPlant(robot)
    for _ in range(5):
        q = rng.uniform(-3, 3, robot.n)
        plant.reset(q, np.zeros(robot.n))
        g = robot.fk(q)
        np.testing.assert_allclose(plant.data.site("tool").xpos, g[:3, 3], atol=1e-12)
        np.testing.assert_allclose(plant.data.site("tool").xmat.reshape(3, 3), g[:3, :3], atol=1e-12)


def test_point_mass_links_compile_with_a_negligible_inertia():
    # MuJoCo rejects moving bodies without rotational inertia; the writer gives
    # them min_inertia = 1e-12 kg m^2 about each axis through the centre of mass,
    # so MuJoCo simulates exactly the robot with that inertia added.
    masses, coms = [2.0, 1.0], [[0.5, 0, 0], [1.0, 0, 0.2]]
    screws = [se3.screw([0, 0, 1], [0, 0, 0]), se3.screw([0, 1, 0], [0.5, 0, 0])]
    point = SerialRobot.from_screws(
        screws,
        np.eye(4),
        inertias=[SpatialInertia.from_mass_com_inertia(m, c) for m, c in zip(masses, coms, strict=True)],
    )
    floored = point.replace(
        inertias=[
            SpatialInertia.from_mass_com_inertia(m, c, 1e-12 * np.eye(3)) for m, c in zip(masses, coms, strict=True)
        ]
    )
    plant = MujocoPlant(point)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, qd = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
        plant.reset(q, qd)
        assert _relative(plant.mass_matrix(), dynamics.mass_matrix(floored, q)) < RTOL
        assert (
            _relative(plant.bias_torque(), dynamics.inverse_dynamics(floored, q, qd, np.zeros(2), friction=False))
            < RTOL
        )


def test_every_built_in_model_matches_chasles():
    rng = np.random.default_rng(9)
    for name in models.MODELS:
        robot = models.by_name(name)
        plant = MujocoPlant(robot)
        for _ in range(3):
            q, qd = rng.uniform(-2, 2, robot.n), rng.uniform(-2, 2, robot.n)
            plant.reset(q, qd)
            assert _relative(plant.mass_matrix(), dynamics.mass_matrix(robot, q)) < RTOL, name
            bias = dynamics.inverse_dynamics(robot, q, qd, np.zeros(robot.n), friction=False)
            assert _relative(plant.bias_torque(), bias) < RTOL, name
            np.testing.assert_allclose(plant.passive_torque(), -robot.viscous * qd, rtol=RTOL, atol=0)


@pytest.mark.skipif(UR5_URDF is None, reason="example-robot-data's UR5 URDF is not installed")
def test_mujoco_urdf_compiler_agrees_with_load_urdf():
    """MuJoCo reading the UR5 URDF itself gives the dynamics of ``MujocoPlant.from_urdf``."""
    plant = MujocoPlant.from_urdf(UR5_URDF, tip_link="tool0")
    text = UR5_URDF.read_text()
    text = re.sub(r"<(visual|collision)>.*?</\1>", "", text, flags=re.S)  # meshes are not needed
    text = text.replace("</robot>", '<mujoco><compiler fusestatic="true" balanceinertia="false"/></mujoco></robot>')
    model = mujoco.MjModel.from_xml_string(text)
    data = mujoco.MjData(model)
    assert [model.joint(i).name for i in range(model.njnt)] == list(plant.robot.joint_names)
    rng = np.random.default_rng(5)
    M = np.zeros((6, 6))
    for _ in range(5):
        q, qd = rng.uniform(-3, 3, 6), rng.uniform(-2, 2, 6)
        data.qpos[:], data.qvel[:] = q, qd
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, M)
        plant.reset(q, qd)
        assert _relative(plant.mass_matrix(), M) < RTOL
        assert _relative(plant.bias_torque(), data.qfrc_bias) < RTOL


# ---------------------------------------------------------------- open loop
def _open_loop_gap(robot: SerialRobot, rng, duration=1.0, hold=1e-3, gravity=dynamics.GRAVITY):
    """Largest differences in q and qd between the two plants, and the range of motion.

    The torque is the gravity torque at the start plus a sinusoid per joint
    (about 2 to 8 rad/s^2 of acceleration), held for ``hold`` seconds.
    """
    n = robot.n
    q0 = rng.uniform(-1, 1, n)
    amp = np.diag(dynamics.mass_matrix(robot, q0)) * rng.uniform(2, 8, n)
    freq, phase = rng.uniform(0.5, 3, n), rng.uniform(0, 2 * np.pi, n)
    offset = dynamics.gravity_torque(robot, q0, gravity=gravity)
    taus = [offset + amp * np.sin(2 * np.pi * freq * k * hold + phase) for k in range(round(duration / hold))]
    substeps = round(hold / 1e-4)
    plants = [
        RigidBodyPlant(robot, gravity=gravity, integrator="DOP853", rtol=1e-10, atol=1e-12),
        MujocoPlant(robot, timestep=hold, integrator="RK4", substeps=substeps, gravity=gravity, joint_limits=False),
    ]
    runs = []
    for plant in plants:
        plant.reset(q0, np.zeros(n))
        states = []
        for tau in taus:
            plant.advance(tau, hold)
            states.append(np.concatenate(plant.state()))
        runs.append(np.array(states))
    gap = np.abs(runs[0] - runs[1])
    return gap[:, :n].max(), gap[:, n:].max(), np.abs(runs[0][:, :n] - q0).max()


@pytest.mark.slow
def test_open_loop_random_robot_agrees_with_rigid_body_plant(random_robot):
    rng = np.random.default_rng(11)
    robot = _with_joint_dynamics(random_robot(rng, "RPRRPR"), rng)
    dq, dqd, motion = _open_loop_gap(robot, rng)
    assert motion > 0.2  # the arm really moves
    assert dq < 1e-9 and dqd < 1e-8, (dq, dqd)


@pytest.mark.slow
def test_open_loop_puma560_agrees_with_rigid_body_plant():
    robot = models.puma560()
    # MuJoCo's dry friction is a constraint, not coulomb * sign(qd): compare without it.
    robot = robot.replace(coulomb=np.zeros(robot.n))
    dq, dqd, motion = _open_loop_gap(robot, np.random.default_rng(560))
    assert motion > 0.2
    assert dq < 1e-9 and dqd < 1e-8, (dq, dqd)


@pytest.mark.slow
@pytest.mark.skipif(UR5_URDF is None, reason="example-robot-data's UR5 URDF is not installed")
def test_open_loop_ur5_urdf_agrees_with_rigid_body_plant():
    robot = urdf.load_urdf(UR5_URDF, tip_link="tool0")
    dq, dqd, motion = _open_loop_gap(robot, np.random.default_rng(5))
    assert motion > 0.2
    assert dq < 1e-9 and dqd < 1e-8, (dq, dqd)


def test_advance_in_pieces_is_advance_at_once(random_robot):
    rng = np.random.default_rng(2)
    robot = random_robot(rng, "RRP")
    tau = rng.uniform(-1, 1, 3)
    whole, pieces = MujocoPlant(robot, timestep=1e-3, substeps=10), MujocoPlant(robot, timestep=1e-3, substeps=10)
    for plant in (whole, pieces):
        plant.reset([0.1, -0.2, 0.05], [0.3, 0.0, -0.1])
    whole.advance(tau, 5e-3)
    for _ in range(5):
        pieces.advance(tau, 1e-3)
    np.testing.assert_array_equal(whole.state()[0], pieces.state()[0])
    np.testing.assert_array_equal(whole.state()[1], pieces.state()[1])
    assert whole.time == pytest.approx(5e-3, abs=1e-15)
    assert pieces.steps_in(1e-3) == 10


class _GravityPD:
    """``tau = G(q) + Kp (q_d - q) - Kd qd``, from chasles' model of the robot."""

    def __init__(self, robot, q_d):
        self.robot, self.q_d = robot, np.asarray(q_d, dtype=float)

    def torque(self, t, q, qd):
        A = np.diag(dynamics.mass_matrix(self.robot, q))
        return dynamics.gravity_torque(self.robot, q) + A * (100.0 * (self.q_d - q) - 20.0 * qd)


@pytest.mark.slow
def test_simulate_drives_it_like_the_rigid_body_plant():
    from chasles.sim.closed_loop import simulate

    robot = models.puma560().replace(coulomb=np.zeros(6))
    q0, q_d = robot.configurations["qn"], robot.configurations["qn"] + 0.2
    runs = [
        simulate(plant, _GravityPD(robot, q_d), q0, duration=0.5, control_period=1e-3)
        for plant in (
            MujocoPlant(robot, timestep=1e-3, substeps=10),
            RigidBodyPlant(robot, integrator="DOP853", rtol=1e-10, atol=1e-12),
        )
    ]
    assert [run.status for run in runs] == ["ok", "ok"]
    assert np.abs(runs[0].q[-1] - q_d).max() < 0.02  # it did converge towards q_d
    np.testing.assert_allclose(runs[0].q, runs[1].q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(runs[0].tau, runs[1].tau, rtol=1e-9, atol=1e-9)


def test_state_is_a_copy():
    plant = MujocoPlant(_one_link())
    plant.reset([0.2], [0.1])
    q, qd = plant.state()
    q[0] = qd[0] = 99.0
    assert plant.state()[0][0] == 0.2 and plant.state()[1][0] == 0.1


@pytest.mark.parametrize("integrator", [*INTEGRATORS, "rk4", "implicitFast"])
def test_every_integrator_is_written(integrator):
    plant = MujocoPlant(_one_link(), timestep=2e-3, integrator=integrator, substeps=4)
    expected = {"rk4": "mjINT_RK4", "implicit": "mjINT_IMPLICIT", "implicitfast": "mjINT_IMPLICITFAST"}
    name = expected.get(integrator.lower(), "mjINT_EULER")
    assert plant.model.opt.integrator == getattr(mujoco.mjtIntegrator, name)
    assert plant.model.opt.timestep == 5e-4


def test_plant_pickles_with_its_state(random_robot):
    rng = np.random.default_rng(4)
    robot = random_robot(rng, "RPR")
    plant = MujocoPlant(robot, timestep=1e-3, substeps=2)
    plant.reset([0.1, 0.2, 0.3], [0.0, -0.1, 0.2])
    plant.advance(np.ones(3), 2e-3)
    copy = pickle.loads(pickle.dumps(plant))
    np.testing.assert_array_equal(copy.state()[0], plant.state()[0])
    for p in (plant, copy):
        p.advance(np.ones(3), 1e-3)
    np.testing.assert_array_equal(copy.state()[1], plant.state()[1])


# ------------------------------------------- documented differences from chasles
@pytest.mark.slow
def test_frictionloss_slips_like_coulomb_and_sticks_at_rest():
    robot = _one_link(coulomb=[1.0])  # inertia about the axis 0.27 kg m^2
    plant = MujocoPlant(robot, timestep=1e-3, substeps=10, gravity=[0, 0, 0])
    # Sliding: the friction constraint saturates at coulomb, as in chasles.
    ref = RigidBodyPlant(robot, gravity=[0, 0, 0], integrator="rk4", substeps=10)
    ref.reset([0.0], [0.1])  # chasles' sign(0) = 0: start it sliding
    plant.reset([0.0], [0.1])
    for _ in range(500):
        plant.advance([2.0], 1e-3)
        ref.advance([2.0], 1e-3)
    np.testing.assert_allclose(plant.state()[1], ref.state()[1], rtol=1e-6)
    # At rest under less than the friction: MuJoCo holds the joint (up to the
    # slow creep of its soft constraint); chasles' coulomb * sign(0) = 0 does not.
    plant.reset([0.0], [0.0])
    for _ in range(500):
        plant.advance([0.5], 1e-3)
    assert abs(plant.state()[1][0]) < 1e-2  # frictionless: 0.5 / 0.27 * 0.5 = 0.93 rad/s


def test_frictionloss_slides_at_coulomb_on_a_light_joint_too():
    # A light wrist: 7.6e-4 kg m^2 about the axis, 1 N m of dry friction and 1 N m s/rad of damping (the
    # Unitree Z1's last joint). Under 1.5 N m it slides to (1.5 - 1) / 1 = 0.5 rad/s. With MuJoCo's default
    # friction impedance it reached 0.872 rad/s (friction 0.63 N m); FRICTION_SOLIMP makes it hard.
    rod = SpatialInertia.from_mass_com_inertia(0.05, [0.0, 0.0, 0.02], np.diag([4e-4, 4e-4, 7.6e-4]))
    robot = SerialRobot.from_screws(
        [se3.screw([0, 0, 1], [0, 0, 0])], np.eye(4), inertias=[rod], viscous=[1.0], coulomb=[1.0]
    )
    assert 'solimpfriction="0.9999 0.9999 0.001 0.5 2"' in MujocoPlant(robot).xml
    plant = MujocoPlant(robot, timestep=1e-3, substeps=4, gravity=[0, 0, 0])
    ref = RigidBodyPlant(robot, gravity=[0, 0, 0])
    plant.reset([0.0], [0.0])
    ref.reset([0.0], [1e-9])  # sign(0) = 0: start it sliding
    for _ in range(300):  # 0.3 s, 400 time constants of the damping (I / b = 0.76 ms)
        plant.advance([1.5], 1e-3)
        ref.advance([1.5], 1e-3)
    assert ref.state()[1][0] == pytest.approx(0.5, rel=1e-9)
    assert plant.state()[1][0] == pytest.approx(0.5, rel=1e-6)
    # and at rest under less than the friction it holds
    plant.reset([0.0], [0.0])
    for _ in range(300):
        plant.advance([0.8], 1e-3)
    # frictionless it would slide at 0.8 rad/s; the constraint creeps at 1.05e-3 rad/s (its reference
    # time constant, solref's 0.02 s, not the impedance: 0.99999 gives the same)
    assert abs(plant.state()[1][0]) < 3e-3


@pytest.mark.slow
def test_joint_limits_are_soft_constraints_and_can_be_switched_off():
    robot = _one_link(lower=[-0.1], upper=[0.1])
    limited = MujocoPlant(robot, timestep=1e-3, substeps=10, gravity=[0, 0, 0])
    free = MujocoPlant(robot, timestep=1e-3, substeps=10, gravity=[0, 0, 0], joint_limits=False)
    np.testing.assert_array_equal(limited.model.jnt_range[0], [-0.1, 0.1])
    assert limited.model.jnt_limited[0] and not free.model.jnt_limited[0]
    for plant in (limited, free):
        plant.reset([0.0], [0.0])
        for _ in range(1000):
            plant.advance([1.0], 1e-3)
    assert 0.1 < limited.state()[0][0] < 0.101  # a soft limit: sub-milliradian penetration
    assert free.state()[0][0] > 1.0


# --------------------------------------------------------------- bad input
def test_helical_joint_is_refused(random_robot):
    robot = random_robot(np.random.default_rng(0), "RHR")
    with pytest.raises(ArgumentError, match=r"joint 1 .* helical joints are not available in MuJoCo"):
        mjcf_from_robot(robot, timestep=1e-3)
    with pytest.raises(ArgumentError, match="helical joints are not available in MuJoCo"):
        MujocoPlant(robot)


def test_bad_torque_and_duration_are_refused():
    plant = MujocoPlant(_one_link(), timestep=1e-3, substeps=10)
    with pytest.raises(ValueError, match=r"tau must have shape \(\.\.\., 1\)"):
        plant.advance([1.0, 2.0], 1e-3)
    with pytest.raises(ArgumentError, match=r"tau must have shape \(1,\)"):
        plant.advance([[1.0]], 1e-3)
    for duration in (0.0, -1e-3, float("nan")):
        with pytest.raises(ArgumentError, match="duration must be positive"):
            plant.advance([1.0], duration)
    with pytest.raises(ArgumentError, match=r"not a whole number of MuJoCo steps h .* 0\.0001"):
        plant.advance([1.0], 1.5e-4)


def test_bad_construction_is_refused():
    with pytest.raises(ArgumentError, match="integrator must be one of"):
        MujocoPlant(_one_link(), integrator="DOP853")
    with pytest.raises(ArgumentError, match="substeps must be a positive integer, got 0"):
        MujocoPlant(_one_link(), substeps=0)
    with pytest.raises(ArgumentError, match="timestep must be a positive number"):
        MujocoPlant(_one_link(), timestep=-1e-3)
    kinematic = SerialRobot.from_screws([se3.screw([0, 0, 1], [0, 0, 0])], np.eye(4))
    with pytest.raises(ArgumentError, match="needs link inertias"):
        MujocoPlant(kinematic)


def test_missing_mujoco_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` now raises ImportError
    with pytest.raises(MissingExtraError, match=r"pip install chasles\[mujoco\]"):
        MujocoPlant(_one_link())
