"""chasles.simulate_batch: N compiled closed loops equal simulate() run by run."""

from __future__ import annotations

import numpy as np
import pytest

import chasles
from chasles import control, metrics, models, paths, simulate
from chasles.errors import ArgumentError, ArgumentTypeError
from chasles.plants import RigidBodyPlant
from chasles.sim import verdict
from chasles.sim.batch import batchable, simulate_batch


def helix(robot, q0, rate=1.0):
    g0 = robot.fk(q0)
    return paths.helix(g0, axis=[1.0, 0.0, 0.0], point=g0[:3, 3] + [0.0, 0.0, -0.1], pitch=0.02, rate=rate)


def payloads(robot, rng, count, mass_error=0.1):
    out = []
    for _ in range(count):
        scale = 1.0 + rng.uniform(-mass_error, mass_error, robot.n)
        true = robot.replace(inertias=robot.inertias * scale[:, None, None])
        out.append(models.with_payload(true, rng.uniform(0.0, 2.0), rng.uniform(-0.03, 0.03, 3)))
    return out


def assert_runs_match(batch, plants, controllers, q0s, qd0s, duration, path, **options):
    """Every run of ``batch`` against simulate() of the same plant, controller and start."""
    worst = 0.0
    for i, plant in enumerate(plants):
        ctrl = controllers[i] if isinstance(controllers, list) else controllers
        ref = simulate(RigidBodyPlant(plant), ctrl, q0s[i], qd0s[i], duration, **options)
        run = batch.result(i)
        assert run.status == ref.status, (i, run.message, ref.message)
        assert run.message == ref.message
        assert len(run.t) == len(ref.t) and run.t[-1] == pytest.approx(ref.t[-1], abs=1e-12)
        worst = max(worst, np.abs(run.q - ref.q).max(), np.abs(run.qd - ref.qd).max())
        np.testing.assert_allclose(run.tau, ref.tau, rtol=1e-12, atol=1e-11)  # NaN where simulate's is NaN
        np.testing.assert_array_equal(run.saturated, ref.saturated)
        expected = metrics.summary(ref, path)
        got = batch.summary(i)
        for key, value in got.items():
            if key == "status":
                assert value == expected[key]
            else:
                np.testing.assert_allclose(value, expected[key], rtol=1e-12, atol=1e-14, err_msg=key)
        judged = verdict.judge(ref, expected, plant)
        assert batch.verdicts()[i] == judged.status, (i, judged.message)
    assert worst < 1e-14  # issue 16 asks 1e-10; the batch is simulate's arithmetic (0 here, 1e-15 for a PlantStack)
    return worst


# ------------------------------------------------------------ input checks (fast, no compiled loop)
def test_refuses_bad_input_before_work():
    robot = models.puma560()
    q0 = robot.configurations["qn"]
    path = helix(robot, q0)
    ctrl = control.ScrewTrackingController(robot, path, kp=100.0, kv=20.0)
    with pytest.raises(ArgumentError, match="keep must be one of"):
        simulate_batch(robot, ctrl, q0, None, 0.1, keep="all")
    with pytest.raises(ArgumentError, match=r"q0 must have shape \(6,\) or \(N, 6\)"):
        simulate_batch(robot, ctrl, np.zeros(5), None, 0.1)
    with pytest.raises(ArgumentError, match="number of runs must agree"):
        simulate_batch([robot, robot], ctrl, np.tile(q0, (3, 1)), None, 0.1)
    with pytest.raises(ArgumentError, match="integrates by 'rk4' only"):
        simulate_batch(RigidBodyPlant(robot, integrator="DOP853"), ctrl, q0, None, 0.1)
    with pytest.raises(ArgumentError, match="max_samples"):
        simulate_batch([robot] * 4, ctrl, q0, None, 1.0, keep="trajectories", max_samples=1000)
    with pytest.raises(ArgumentError, match="duration must be positive"):
        simulate_batch(robot, ctrl, q0, None, -1.0)
    with pytest.raises(ArgumentError, match=r"q0\[0\] .* outside the joint limits"):
        simulate_batch(robot, ctrl, robot.upper + 0.1, None, 0.1)
    with pytest.raises(ArgumentError, match="torque_limits must be positive"):
        simulate_batch(robot, ctrl, q0, None, 0.1, torque_limits=-1.0)
    with pytest.raises(ArgumentError, match="threads must be a positive integer"):
        simulate_batch(robot, ctrl, q0, None, 0.1, threads=0)
    with pytest.raises(ArgumentError, match="has 7 joints"):
        simulate_batch(models.panda(), ctrl, q0, None, 0.1)
    # the caps are checked as simulate's, and a wrong type is also a TypeError
    with pytest.raises(ArgumentError, match="max_steps must be a positive integer"):
        simulate_batch(robot, ctrl, q0, None, 0.1, max_steps=0)
    with pytest.raises(ArgumentError, match="each run needs 100 control steps"):
        simulate_batch(robot, ctrl, q0, None, 0.1, max_steps=99)
    with pytest.raises(ArgumentTypeError, match="stop_at_joint_limits must be True or False"):
        simulate_batch(robot, ctrl, q0, None, 0.1, stop_at_joint_limits=1)
    with pytest.raises(ArgumentTypeError, match=r"plants\[0\] must be a chasles\.plants\.RigidBodyPlant"):
        simulate_batch(object(), ctrl, q0, None, 0.1)
    with pytest.raises(ArgumentTypeError, match="path must have pose"):
        simulate_batch(robot, ctrl, q0, None, 0.1, path=object())


def test_refuses_a_law_that_needs_python_naming_it():
    robot = models.puma560()
    q0 = robot.configurations["qn"]
    ctrl = control.ScrewTrackingController(robot, helix(robot, q0), kp=100.0, kv=20.0, task="position")
    assert "ScrewTrackingController" in batchable(ctrl)
    with pytest.raises(ArgumentError, match=r"controller\[0\]: ScrewTrackingController .* needs Python on every step"):
        simulate_batch(robot, ctrl, q0, None, 0.1)
    baseline = control.InverseDynamicsController(robot, helix(robot, q0), kp=100.0, kv=20.0)
    with pytest.raises(ArgumentError, match="InverseDynamicsController is not a twist law"):
        simulate_batch(robot, baseline, q0, None, 0.1)
    assert batchable(control.ScrewTrackingController(robot, helix(robot, q0), kp=100.0, kv=20.0)) is None


def test_exported_lazily():
    assert chasles.simulate_batch is simulate_batch


# ------------------------------------------------------------ equality with simulate
@pytest.mark.slow
def test_puma_tracking_with_payloads_torque_limits_and_a_joint_limit():
    rng = np.random.default_rng(160)
    robot = models.puma560()
    q0 = robot.configurations["qn"]
    path = helix(robot, q0)
    ctrl = control.ScrewTrackingController(robot, path, kp=100.0, kv=20.0)
    plants = payloads(robot, rng, 3)
    # run 3 meets a joint limit of its plant robot soon after the start
    upper = robot.upper.copy()
    upper[5] = q0[5] + 0.1  # the path turns joint 5 by about 0.33 rad in 0.3 s
    plants.append(robot.replace(upper=upper))
    q0s = [q0 + rng.normal(0.0, 0.01, 6) for _ in plants]
    qd0s = [rng.normal(0.0, 0.05, 6) for _ in plants]
    limits = np.array([60.0, 60.0, 20.0, 5.0, 5.0, 5.0])  # saturates the wrist joints at the start
    duration = 0.3
    batch = simulate_batch(plants, ctrl, q0s, qd0s, duration, torque_limits=limits, keep="trajectories")
    assert batch.status.tolist()[3] == "joint_limit"
    assert batch.saturated_fraction[:3].max() > 0
    assert_runs_match(batch, plants, ctrl, q0s, qd0s, duration, path, torque_limits=limits)


@pytest.mark.slow
def test_puma_stabilised_and_accelerating_laws_per_run_controllers():
    rng = np.random.default_rng(161)
    robot = models.puma560()
    q0 = robot.configurations["qn"]
    path = helix(robot, q0)
    controllers = [
        control.StabilizedGeodesicController(robot, path.screw, gain=10.0),
        control.AcceleratingGeodesicController(robot, path.screw, acceleration=0.5, gain=5.0),
        control.StabilizedGeodesicController(payloads(robot, rng, 1)[0], path.screw, gain=20.0),
    ]
    plants = payloads(robot, rng, 3)
    duration = 0.25
    batch = simulate_batch(plants, controllers, q0, None, duration, path=path, keep="trajectories")
    counts = [c.diagnostics.counts.copy() for c in controllers]
    assert [int(c[0]) for c in counts] == batch.samples.tolist()
    assert_runs_match(batch, plants, controllers, [q0] * 3, [None] * 3, duration, path)
    for c, before in zip(controllers, counts, strict=True):  # simulate() leaves the same diagnostics
        np.testing.assert_allclose(c.diagnostics.counts, before, rtol=1e-12)


@pytest.mark.slow
def test_ur5_and_a_velocity_limit():
    rng = np.random.default_rng(162)
    robot = models.ur5()
    q0 = np.array([0.3, -1.2, 1.4, -1.6, -1.5, 0.2])
    path = helix(robot, q0, rate=1.5)
    ctrl = control.ScrewTrackingController(robot, path, kp=100.0, kv=20.0)
    plants = payloads(robot, rng, 2)
    plants.append(robot.replace(velocity_limits=np.full(6, 0.5)))  # the path needs more: stops early
    duration = 0.3
    qd0 = ctrl.joint_velocity(q0, path.twist(0.0))
    batch = simulate_batch(plants, ctrl, q0, np.clip(qd0, -0.45, 0.45), duration, keep="trajectories")
    assert batch.status[2] == "velocity_limit"
    assert_runs_match(batch, plants, ctrl, [q0] * 3, [np.clip(qd0, -0.45, 0.45)] * 3, duration, path)


@pytest.mark.slow
def test_panda_posture_null_space():
    rng = np.random.default_rng(163)
    robot = models.panda()
    q0 = robot.configurations["qr"]
    path = helix(robot, q0)
    ctrl = control.ScrewTrackingController(robot, path, kp=100.0, kv=20.0)
    assert ctrl.redundancy == 1
    plants = payloads(robot, rng, 2)
    q0s = [q0 + rng.normal(0.0, 0.02, 7) for _ in plants]
    duration = 0.25
    batch = simulate_batch(plants, ctrl, q0s, None, duration, keep="trajectories")
    assert_runs_match(batch, plants, ctrl, q0s, [None] * 2, duration, path)


@pytest.mark.slow
def test_singular_status_and_message():
    robot = models.puma560()
    q0 = robot.configurations["qn"]
    path = helix(robot, q0)
    ctrl = control.ScrewTrackingController(robot, path, kp=100.0, kv=20.0, threshold=0.5)  # sigma_min is ~0.18
    batch = simulate_batch([robot], ctrl, q0, None, 0.1, keep="trajectories")
    assert batch.status[0] == "singular" and batch.samples[0] == 1
    assert_runs_match(batch, [robot], ctrl, [q0], [None], 0.1, path)


@pytest.mark.slow
def test_summary_only_equals_trajectories_and_threads():
    rng = np.random.default_rng(164)
    robot = models.puma560()
    q0 = robot.configurations["qn"]
    path = helix(robot, q0)
    ctrl = control.ScrewTrackingController(robot, path, kp=100.0, kv=20.0)
    plants = payloads(robot, rng, 6)
    full = simulate_batch(plants, ctrl, q0, None, 0.2, keep="trajectories", settle=0.05, threads=2)
    summary = simulate_batch(plants, ctrl, q0, None, 0.2, settle=0.05, threads=1)
    assert summary.q is None
    for name in ("position_peak_mm", "position_rms_mm", "orientation_peak_deg", "torque_rms", "sigma_min"):
        np.testing.assert_array_equal(getattr(summary, name), getattr(full, name))
    np.testing.assert_array_equal(summary.q_last, full.q[:, -1])
    ref = metrics.summary(full.result(0), path, settle=0.05)
    assert summary.position_peak_mm[0] == pytest.approx(ref["position_peak_mm"], rel=1e-12)
    with pytest.raises(ArgumentError, match="kept only summaries"):
        summary.result(0)


def test_plant_stack_packs_the_robots_with_payload_would_build():
    from chasles._compiled import api as fast
    from chasles.sim.batch import PlantStack

    rng = np.random.default_rng(165)
    robot = models.puma560()
    mass, com, scale = rng.uniform(0, 2, 4), rng.uniform(-0.03, 0.03, (4, 3)), 1 + rng.uniform(-0.1, 0.1, (4, 6))
    mass[1] = 0.0
    stack = PlantStack(robot, payload_mass=mass, payload_com=com, mass_scale=scale)
    assert len(stack) == 4
    for i in range(4):
        true = models.with_payload(robot.replace(inertias=robot.inertias * scale[i][:, None, None]), mass[i], com[i])
        np.testing.assert_allclose(stack.links[i], fast._packed(true).links, rtol=1e-13, atol=1e-15)
        assert fast._packed(stack.true_robot(i)).links.tolist() == fast._packed(true).links.tolist()
    with pytest.raises(ArgumentError, match="payload_mass must be N finite masses >= 0"):
        PlantStack(robot, payload_mass=[-1.0])
    with pytest.raises(ArgumentTypeError, match="robot must be a SerialRobot with inertias"):
        PlantStack("puma")
    with pytest.raises(ArgumentError, match="substeps must be a positive integer or 'auto'"):
        PlantStack(robot, substeps=0)
    with pytest.raises(ArgumentError, match="the number of runs must agree"):
        PlantStack(robot, payload_mass=[1.0, 2.0], mass_scale=np.ones((3, 6)))


@pytest.mark.slow
def test_plant_stack_runs_equal_simulate():
    from chasles.sim.batch import PlantStack

    rng = np.random.default_rng(166)
    robot = models.puma560()
    q0 = robot.configurations["qn"]
    path = helix(robot, q0)
    ctrl = control.ScrewTrackingController(robot, path, kp=100.0, kv=20.0)
    stack = PlantStack(
        robot, payload_mass=rng.uniform(0, 2, 3), payload_com=rng.uniform(-0.03, 0.03, (3, 3)),
        mass_scale=1 + rng.uniform(-0.1, 0.1, (3, 6)),
    )  # fmt: skip
    qd0 = ctrl.joint_velocity(q0, path.twist(0.0))
    batch = simulate_batch(stack, ctrl, q0, qd0, 0.3, keep="trajectories")
    plants = [stack.true_robot(i) for i in range(3)]
    assert_runs_match(batch, plants, ctrl, [q0] * 3, [qd0] * 3, 0.3, path)


@pytest.mark.slow
def test_equals_the_readable_numpy_law():
    """The batch (compiled law) against simulate() with the law's "numpy" method (numpy dynamics)."""
    rng = np.random.default_rng(167)
    robot = models.puma560()
    q0 = robot.configurations["qn"]
    path = helix(robot, q0)
    plants = payloads(robot, rng, 2)
    batch = simulate_batch(
        plants, control.ScrewTrackingController(robot, path, kp=100.0, kv=20.0), q0, None, 0.25, keep="trajectories"
    )
    readable = control.ScrewTrackingController(robot, path, kp=100.0, kv=20.0, method="numpy")
    for i, plant in enumerate(plants):
        ref = simulate(RigidBodyPlant(plant), readable, q0, None, 0.25)
        run = batch.result(i)
        assert run.status == ref.status == "ok"
        assert np.abs(run.q - ref.q).max() < 1e-15  # 1e-16 rad seen
        assert np.abs(run.qd - ref.qd).max() < 5e-15  # 4e-16 rad/s seen
        np.testing.assert_allclose(run.tau, ref.tau, rtol=0, atol=5e-12)  # 6e-13 N m seen


@pytest.mark.slow
def test_the_integral_law_runs_in_a_batch_with_its_clamp_and_freeze():
    rng = np.random.default_rng(11)
    robot = models.puma560()
    q0 = robot.configurations["qn"]
    path = helix(robot, q0)
    plants = payloads(robot, rng, 3)
    limits = np.array([60.0, 60.0, 30.0, 8.0, 8.0, 8.0])
    ctrl = control.IntegralScrewTrackingController(
        robot, path, 100.0, 20.0, ki=200.0, integral_limit=0.5, torque_limits=limits
    )
    q0s, qd0s = [q0] * 3, [np.zeros(6)] * 3
    batch = simulate_batch(plants, ctrl, q0s, qd0s, 0.4, keep="trajectories")
    assert_runs_match(batch, plants, ctrl, q0s, qd0s, 0.4, path)
    assert ctrl.windup_steps > 0  # simulate's last run clamped or froze the integral
