"""Stiff joint friction: the rate it damps a motion at, and plants whose RK4 step stays stable for it.

The xArm 7's URDF puts ``<dynamics damping="2">`` on a last link of 1.4e-4 kg m^2: friction alone damps
that joint at about 1.5e4 /s, and one RK4 step of 1 ms (``h lambda`` = 15, beyond RK4's 2.785) grows
the mode every step. Oracles: Pinocchio's CRBA with scipy's generalised eigensolver for the rate, the
RK4 polynomial for its stability limit, and scipy's Radau (implicit, its own step control) for the
integration.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

import chasles
from chasles import dynamics, models, paths
from chasles.control import ScrewTrackingController
from chasles.errors import ArgumentError
from chasles.plants import RigidBodyPlant
from chasles.sim.batch import PlantStack, simulate_batch
from chasles.sim.plants.rigid_body import AUTO_STEP_RATE, RK4_STABILITY, rk4_substeps

from .conftest import robots_dir

Q_XARM = np.array([0.727, 0.557, -0.073, 0.849, -0.692, 1.663, 0.889])


def _xarm7_urdf() -> Path:
    return robots_dir() / "xarm_description" / "urdf" / "xarm7.urdf"


def xarm7(coulomb: bool = False):
    """The xArm 7 as its URDF describes it; ``coulomb=False`` drops its ideal ``friction="1"``.

    Ideal Coulomb friction is set-valued at rest: it is not what this file is about.
    """
    robot = chasles.load_urdf(_xarm7_urdf())
    return robot if coulomb else robot.replace(coulomb=np.zeros(robot.n))


def test_rk4_stability_limit_is_the_root_of_its_amplification():
    z = -RK4_STABILITY
    amplification = 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
    assert amplification == pytest.approx(1.0, abs=1e-12)
    inside, outside = -RK4_STABILITY + 1e-6, -RK4_STABILITY - 1e-6
    for z, stable in ((inside, True), (outside, False)):
        assert (abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) < 1) == stable


def test_friction_rate_of_one_free_joint_is_damping_over_inertia():
    # One revolute joint about z carrying a rod: A = I_zz + armature, so the rate is (b + c / v) / A.
    rod = chasles.SpatialInertia.from_mass_com_inertia(2.0, [0.1, 0.0, 0.0], np.diag([1e-3, 4e-3, 5e-3]))
    robot = chasles.SerialRobot.from_screws(
        [[0, 0, 1, 0, 0, 0]],
        np.eye(4),
        inertias=[rod],
        viscous=[0.3],
        coulomb=[0.2],
        coulomb_velocity=[0.01],
        armature=[0.01],
    )
    inertia = 5e-3 + 2.0 * 0.1**2 + 0.01
    assert dynamics.friction_slope(robot) == pytest.approx([0.3 + 0.2 / 0.01], rel=1e-15)
    assert float(dynamics.friction_rate(robot, [0.4])) == pytest.approx((0.3 + 20.0) / inertia, rel=1e-12)


def test_friction_rate_equals_pinocchio_crba_with_scipy_generalised_eigenvalues():
    pin = pytest.importorskip("pinocchio")
    robot = xarm7(coulomb=True)  # ideal Coulomb: no slope, the rate is the viscous one
    model = pin.buildModelFromUrdf(str(_xarm7_urdf()))
    data = model.createData()
    damping = np.array([10.0, 10.0, 5.0, 5.0, 5.0, 2.0, 2.0])  # the URDF's <dynamics damping=...>
    np.testing.assert_array_equal(dynamics.friction_slope(robot), damping)
    rng = np.random.default_rng(7)
    qs = rng.uniform(-2.0, 2.0, (8, 7)).clip(robot.lower, robot.upper)
    ours = dynamics.friction_rate(robot, qs)
    assert ours.shape == (8,)
    for q, rate in zip(qs, ours, strict=True):
        A = pin.crba(model, data, q)
        A = np.triu(A) + np.triu(A, 1).T
        oracle = scipy.linalg.eigh(np.diag(damping), A, eigvals_only=True).max()
        assert rate == pytest.approx(oracle, rel=1e-9)
    assert 5e3 < ours.min() and ours.max() < 5e4  # the wrist's 2 N m s/rad on ~1e-4 kg m^2


def test_friction_rate_is_zero_without_friction_and_checks_its_input():
    assert float(dynamics.friction_rate(models.ur5(), np.zeros(6))) == 0.0
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 6\)"):
        dynamics.friction_rate(models.puma560(), np.zeros(5))


def _open_loop(plant, q0, taus, period):
    plant.reset(q0, np.zeros(len(q0)))
    for tau in taus:
        plant.advance(tau, period)
    return plant.state()


@pytest.mark.slow  # Radau through the numpy dynamics: 15 s
def test_auto_substeps_integrate_a_stiff_wrist_as_radau_does():
    robot = xarm7()
    rng = np.random.default_rng(3)
    # 0.1 s of torques held 1 ms each: gravity plus steps of 0.3 N m, which excite the damped wrist
    taus = dynamics.gravity_torque(robot, Q_XARM) + rng.normal(0.0, 0.3, (100, 7))
    auto = RigidBodyPlant(robot)
    q_auto, qd_auto = _open_loop(auto, Q_XARM, taus, 1e-3)
    rate = float(dynamics.friction_rate(robot, Q_XARM))
    assert auto.steps_for(1e-3) == rk4_substeps(rate, 1e-3) == int(np.ceil(1e-3 * rate / AUTO_STEP_RATE))
    assert auto.steps_for(1e-3) > 5
    radau = RigidBodyPlant(robot, integrator="Radau", rtol=1e-11, atol=1e-13)
    q_ref, qd_ref = _open_loop(radau, Q_XARM, taus, 1e-3)
    # h lambda = 1.33: measured 1.7e-9 rad and 3.9e-7 rad/s after 0.1 s (about 1 nm at the tool)
    assert np.max(np.abs(q_auto - q_ref)) < 1e-8
    assert np.max(np.abs(qd_auto - qd_ref)) < 1.5e-6
    # and RK4 converges on Radau's solution: 200 steps per period agree to round-off (measured 4e-14, 7.3e-13)
    q_fine, qd_fine = _open_loop(RigidBodyPlant(robot, substeps=200), Q_XARM, taus, 1e-3)
    assert np.max(np.abs(q_fine - q_ref)) < 1e-12 and np.max(np.abs(qd_fine - qd_ref)) < 5e-12


def test_one_step_of_1_ms_is_refused_for_a_stiff_wrist():
    # it was the default, and it diverges: h lambda = 15
    robot = xarm7()
    with pytest.raises(ArgumentError, match=r"RK4 step of 1 ms is unstable .* needs at least 6 substeps"):
        _open_loop(RigidBodyPlant(robot, substeps=1), Q_XARM, [np.zeros(7)], 1e-3)


def test_arms_with_mild_friction_keep_one_step_at_1_khz():
    for robot, q in (
        (models.puma560(), models.puma560().configurations["qn"]),
        (models.fr3(armature=0.195), models.fr3().configurations["qr"]),
        (models.ur5(), np.zeros(6)),
    ):
        plant = RigidBodyPlant(robot)
        plant.reset(q, np.zeros(robot.n))
        assert plant.steps_for(1e-3) == 1, robot.name


def test_simulate_refuses_an_unstable_step_before_the_law_runs():
    robot = xarm7()
    g0 = robot.fk(Q_XARM)
    path = paths.helix(g0, point=g0[:3, 3] + [0, 0.05, 0], axis=[0, 0, 1], pitch=0.02, rate=0.5)
    ctrl = ScrewTrackingController(robot, path, kp=100.0, kv=20.0)
    calls = []
    torque = ctrl.torque
    ctrl.torque = lambda t, q, qd: (calls.append(t), torque(t, q, qd))[1]
    with pytest.raises(ArgumentError, match=r"unstable for 'UF_ROBOT'.* at least 3 substeps, substeps='auto' takes 6"):
        chasles.simulate(RigidBodyPlant(robot, substeps=2), ctrl, Q_XARM, None, duration=0.1, control_period=5e-4)
    assert calls == []
    # a robot as the plant takes the automatic steps and runs
    res = chasles.simulate(robot, ctrl, Q_XARM, ctrl.joint_velocity(Q_XARM, path.twist(0.0)), duration=0.2)
    assert res.status == "ok", res.message


@pytest.mark.slow
def test_simulate_batch_takes_the_steps_simulate_takes():
    robot = xarm7()
    g0 = robot.fk(Q_XARM)
    path = paths.helix(g0, point=g0[:3, 3] + [0, 0.05, 0], axis=[0, 0, 1], pitch=0.02, rate=0.5)
    ctrl = ScrewTrackingController(robot, path, kp=100.0, kv=20.0)
    qd0 = ctrl.joint_velocity(Q_XARM, path.twist(0.0))
    stack = PlantStack(robot, payload_mass=[0.0, 0.3])
    runs = simulate_batch(stack, ctrl, Q_XARM, qd0, duration=0.3, keep="trajectories")
    for i in range(2):
        alone = chasles.simulate(stack.true_robot(i), ctrl, Q_XARM, qd0, duration=0.3)
        assert alone.status == runs.status[i] == "ok"
        # the same steps: one more or fewer changes q by about 1e-9 rad (the stiff mode's RK4 error)
        np.testing.assert_allclose(runs.result(i).q, alone.q, rtol=0, atol=1e-13)
    with pytest.raises(ArgumentError, match=r"unstable for run 0 \('UF_ROBOT'\)"):
        simulate_batch(PlantStack(robot, payload_mass=[0.0, 0.3], substeps=1), ctrl, Q_XARM, qd0, duration=0.3)
    with pytest.raises(ArgumentError, match=r"substeps must be a positive integer or 'auto', got 'fast'"):
        PlantStack(robot, substeps="fast")
    with pytest.raises(ArgumentError, match=r"substeps must be a positive integer or 'auto', got 0"):
        RigidBodyPlant(robot, substeps=0)


def test_mujoco_rk4_refuses_a_step_beyond_its_stability_and_scenarios_shorten_it():
    pytest.importorskip("mujoco")
    from chasles.plants import MujocoPlant

    robot = xarm7()
    with pytest.raises(
        ArgumentError,
        match=r"RK4 step of 1 ms is unstable for 'UF_ROBOT' in MuJoCo .*implicitfast.* at least 6 substeps",
    ):
        MujocoPlant(robot, timestep=1e-3, substeps=1).reset(Q_XARM, np.zeros(7))
    MujocoPlant(robot, timestep=1e-3, integrator="implicitfast").reset(Q_XARM, np.zeros(7))  # damping implicit

    from chasles.scenario import PlantSpec
    from chasles.scenario.build import build_plant

    rate = float(dynamics.friction_rate(robot, Q_XARM))
    for engine in ("chasles", "mujoco"):
        plant, description = build_plant(PlantSpec(engine=engine), robot, 1e-3, q0=Q_XARM)
        assert plant.substeps == rk4_substeps(rate, 1e-3) > 4, description
        assert f"{plant.substeps} steps of" in description
        plant.reset(Q_XARM, np.zeros(7))


def test_friction_rate_needs_inertias():
    bare = chasles.SerialRobot.from_screws([[0, 0, 1, 0, 0, 0]], np.eye(4))
    with pytest.raises(ValueError, match="has no link inertias"):
        dynamics.friction_rate(bare, [0.0])


def test_a_joint_with_friction_and_no_inertia_is_refused_by_name():
    # a point mass on the joint's axis: A = 0, so friction stops the joint at once and no explicit step can follow
    point = chasles.SpatialInertia.from_mass_com_inertia(1.0, [0.0, 0.0, 0.2])
    robot = chasles.SerialRobot.from_screws([[0, 0, 1, 0, 0, 0]], np.eye(4), inertias=[point], viscous=[0.1])
    assert float(dynamics.friction_rate(robot, [0.0])) == np.inf
    with pytest.raises(ArgumentError, match=r"friction rate is inf /s: a joint with friction moves no inertia"):
        chasles.simulate(robot, _Hold(), [0.0], None, duration=0.01)


class _Hold:
    def torque(self, t, q, qd):
        return np.zeros(1)
