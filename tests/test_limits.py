"""Limits inside the twist laws (issue 25): joint position, velocity and torque bounds in the control step.

Oracles: the limits themselves (every sample of the run checked against them), MuJoCo as the plant,
Pinocchio's forward dynamics (``aba``) for what the torque does, and the unconstrained law (its
torques, bit for bit, when the limits are inactive).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from chasles import load_urdf, metrics, paths, se3, simulate
from chasles._compiled import api as fast
from chasles.control import Limits, ScrewTrackingController, StabilizedGeodesicController
from chasles.control.limits import POSITION_MARGIN
from chasles.errors import ArgumentError, ArgumentTypeError
from chasles.model.library import panda
from chasles.sim.plants import MujocoPlant

from .conftest import PANDA_HELIX_SCENARIO, robots_dir

QR = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
HALF = POSITION_MARGIN / 2


def _near_limit(robot, joint=2, inside_deg=8.0, rest_deg=3.0):
    """A Panda start with ``joint`` 8 deg inside its upper limit, a rest posture 3 deg inside it."""
    q0 = QR.copy()
    q0[joint] = robot.upper[joint] - np.radians(inside_deg)
    q_rest = q0.copy()
    q_rest[joint] = robot.upper[joint] - np.radians(rest_deg)
    return q0, q_rest


def _helix(robot, q0, rate=0.3):
    g0 = robot.fk(q0)
    return paths.helix(g0, axis=[0, 0, 1], point=g0[:3, 3] + [0.05, 0, 0], pitch=0.02, rate=rate)


def test_limits_checked_on_construction():
    with pytest.raises(ArgumentError, match="velocity must be > 0"):
        Limits(velocity=-1.0)
    with pytest.raises(ArgumentError, match="relax must name each of"):
        Limits(relax=("roll", "yaw"))
    with pytest.raises(ArgumentError, match="relax weights must be 6 finite numbers > 0"):
        Limits(relax=(1.0, 2.0))
    with pytest.raises(ArgumentError, match="damper_rate must be a finite number > 0"):
        Limits(damper_rate=0.0)
    with pytest.raises(ArgumentError, match="acceleration='robot'"):
        Limits(acceleration="robot")
    with pytest.raises(
        ArgumentTypeError, match=r"an obstacle must be a chasles\.algorithms\.obstacles Plane or Sphere"
    ):
        Limits(obstacles=[object()])
    with pytest.raises(ArgumentTypeError, match=r"obstacles must be a Plane, a Sphere or a sequence of them, got bool"):
        Limits(obstacles=True)  # was a bare TypeError from tuple(True)
    robot = panda()
    with pytest.raises(ArgumentError, match="position_margin must be a number, 7 numbers"):
        Limits(position_margin=[0.1, 0.1]).bind(robot)
    with pytest.raises(ArgumentError, match=r"position_margin 2 leaves joint 1 no room inside \[-1.7628, 1.7628\]"):
        Limits(position_margin=2.0).bind(robot)
    with pytest.raises(ArgumentError, match=r"limits must be None, 'robot' or a chasles\.control\.Limits"):
        ScrewTrackingController(robot, _helix(robot, QR), 100.0, 20.0, limits="tight")
    with pytest.raises(ArgumentError, match="limits need method='compiled'"):
        ScrewTrackingController(robot, _helix(robot, QR), 100.0, 20.0, limits="robot", method="numpy")
    bound = Limits.robot().bind(robot)
    np.testing.assert_allclose(bound.upper, robot.upper - POSITION_MARGIN)
    np.testing.assert_allclose(bound.tau_max, 0.95 * robot.effort_limits)


def test_inactive_limits_leave_the_torque_unchanged():
    """Far from every limit, the limited law's torques are the unconstrained law's, bit for bit."""
    robot = panda()
    path = _helix(robot, QR)
    rng = np.random.default_rng(7)
    for make in (
        lambda **kw: ScrewTrackingController(robot, path, 100.0, 20.0, **kw),
        lambda **kw: StabilizedGeodesicController(robot, path.screw, gain=5.0, **kw),
    ):
        free, limited = make(), make(limits="robot")
        for k in range(20):
            q = QR + 0.05 * rng.standard_normal(7)
            qd = 0.1 * rng.standard_normal(7)
            t = 1e-3 * k
            np.testing.assert_array_equal(limited.torque(t, q, qd), free.torque(t, q, qd))
        assert limited.limits_log.steps == 20 and limited.limits_log.active_steps == 0


def _pin_panda():
    pin = pytest.importorskip("pinocchio")
    path = str(robots_dir() / "panda_description/urdf/panda.urdf")
    full = pin.buildModelFromUrdf(path)
    ids = [full.getJointId(n) for n in ("panda_finger_joint1", "panda_finger_joint2")]
    model = pin.buildReducedModel(full, ids, pin.neutral(full))
    return pin, model, model.createData()


def test_active_limit_holds_the_task_rows_exactly():
    """A joint at its bound: Pinocchio's acceleration of the torque keeps the task rows of the law's own
    acceleration to round-off, and the joint's row at the damper's bound; the posture gives way."""
    pin, pmodel, pdata = _pin_panda()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        robot = load_urdf(robots_dir() / "panda_description/urdf/panda.urdf", tip_link="panda_link8")
    q0, q_rest = _near_limit(robot)
    path = _helix(robot, q0)
    free = ScrewTrackingController(robot, path, 100.0, 20.0, q_rest=q_rest, friction=False)
    limited = ScrewTrackingController(
        robot, path, 100.0, 20.0, q_rest=q_rest, friction=False, limits=Limits(position_margin=0.2, period=1e-3)
    )
    q = q0.copy()
    qd = free.joint_velocity(q, path.twist(0.0))
    qd[2] += 0.3  # toward the upper limit of joint 2: the damper's bound is below the law's acceleration
    tau_free, tau = free.torque(0.0, q, qd), limited.torque(0.0, q, qd)
    assert limited.limits_log.active_steps == 1
    qdd_free = pin.aba(pmodel, pdata, q, qd, tau_free)
    qdd = pin.aba(pmodel, pdata, q, qd, tau)
    T = se3.Ad(se3.inverse(fast.fk(robot, q))) @ fast.jacobian(robot, q)
    np.testing.assert_allclose(T @ qdd, T @ qdd_free, rtol=0, atol=1e-9 * np.abs(T @ qdd_free).max())
    rate, h, top = 10.0, 1e-3, robot.upper[2] - 0.2
    bound = (rate * (top - q[2]) - (1 + rate * h) * qd[2]) / (h * (1 + rate * h / 2))
    assert qdd_free[2] > bound + 1.0  # the law alone would break it
    assert qdd[2] == pytest.approx(bound, abs=1e-6 * abs(bound))
    assert np.abs(qdd - qdd_free).max() > 1.0  # the posture gave way


def _mujoco(robot):
    return MujocoPlant(robot, timestep=1e-3, integrator="RK4", substeps=4, joint_limits=False)


#: Gains for a Panda at 1 kHz: kv = 2 sqrt(kp), a 50 rad/s (8 Hz) critically damped loop, kp h^2 = 0.0025.
KP_1KHZ, KV_1KHZ = 2500.0, 100.0


@pytest.mark.slow
def test_panda_in_mujoco_keeps_its_limits_and_the_path():
    """10 s of a helix, rest posture 3 deg inside joint 2's limit: joint_limit without limits; with them
    no joint within half the margin of its limit at any sample, the tool within 0.001 mm / 0.001 deg of the
    path (the law's sampled-loop error at kp = 2500: test_tool_error_is_the_sampled_loop)."""
    robot = panda()
    q0, q_rest = _near_limit(robot)
    path = _helix(robot, q0, rate=0.1)
    runs = {}
    for limits in (None, "robot"):
        law = ScrewTrackingController(robot, path, KP_1KHZ, KV_1KHZ, q_rest=q_rest, limits=limits)
        qd0 = law.joint_velocity(q0, path.twist(0.0))
        runs[limits] = (simulate(_mujoco(robot), law, q0, qd0, duration=10.0, control_period=1e-3), law)
    free, _ = runs[None]
    assert free.status == "joint_limit"
    result, law = runs["robot"]
    assert result.status == "ok" and result.t[-1] == pytest.approx(10.0)
    assert np.all(result.q <= robot.upper - HALF) and np.all(result.q >= robot.lower + HALF)
    assert law.limits_log.active_steps > 1000 and law.limits_log.relaxed_steps == 0
    pos, ori = metrics.pose_error(result, path)
    pos_free, ori_free = metrics.pose_error(free, path)
    # the law's own sampled-loop error (the free run before it left its limits), not more
    assert pos.max() <= 1.5 * pos_free.max() and ori.max() <= 1.5 * ori_free.max()
    assert pos.max() < 0.001 and ori.max() < 0.001  # mm, deg: the bound
    assert pos.max() < 2e-4 and ori.max() < 1e-4  # measured 1.08e-4 mm, 4.9e-5 deg


@pytest.mark.slow
def test_tool_error_is_the_sampled_loop():
    """Why the tool leaves the path by micrometres: the torque held over each 1 ms period. MuJoCo's plant
    gives the RigidBodyPlant's error to 1e-6 (the models agree: no armature or damping mismatch), the law
    evaluated inside the integrator (no sampling) errs 1e-10 mm, and the sampled error falls as 1/kp
    (measured 2.666e-3 mm at kp = 100, 1.066e-4 mm at kp = 2500)."""
    robot = panda()
    q0, q_rest = _near_limit(robot)
    path = _helix(robot, q0, rate=0.1)

    def peak(kp, kv, plant, period=1e-3):
        law = ScrewTrackingController(robot, path, kp, kv, q_rest=q_rest)
        result = simulate(plant, law, q0, law.joint_velocity(q0, path.twist(0.0)), duration=2.0, control_period=period)
        assert result.status == "ok"
        pos, ori = metrics.pose_error(result, path)
        return pos.max(), ori.max()

    slow, fast_gains = peak(100.0, 20.0, robot), peak(KP_1KHZ, KV_1KHZ, robot)
    np.testing.assert_allclose(peak(100.0, 20.0, _mujoco(robot)), slow, rtol=1e-6)
    np.testing.assert_allclose(peak(KP_1KHZ, KV_1KHZ, _mujoco(robot)), fast_gains, rtol=1e-6)
    assert max(peak(100.0, 20.0, robot, period=None)) < 1e-8  # mm, deg: continuous control
    np.testing.assert_allclose(np.array(slow) / np.array(fast_gains), 25.0, rtol=0.02)  # 1/kp


def _six_joint():
    return panda().locked({"panda_joint3": 0.0})


def test_infeasible_six_joint_path_is_relaxed_and_said():
    """A six-joint arm whose path runs into the elbow's limit: no limit crossed, the task relaxed, the log
    and the verdict say when and how much."""
    from chasles.sim.verdict import judge

    robot = _six_joint()
    q0 = np.delete(QR, 2)
    q0[2] = robot.upper[2] - np.radians(8)  # the elbow
    path = _helix(robot, q0, rate=-0.3)
    law = ScrewTrackingController(robot, path, 100.0, 20.0, limits="robot")
    qd0 = law.joint_velocity(q0, path.twist(0.0))
    result = simulate(robot, law, q0, qd0, duration=2.0, control_period=1e-3)
    assert result.status == "ok"
    assert np.all(result.q <= robot.upper - HALF) and np.all(result.q >= robot.lower + HALF)
    log = law.limits_log
    assert log.relaxed_steps > 100 and 0.0 < log.first_relaxed < 2.0
    assert set(log.relaxed) <= {"roll", "orientation", "position"} and log.relaxed
    message = log.message()
    assert "the task was relaxed" in message and "joint 2 position (upper)" in message
    summary = metrics.summary(result, path)
    # relaxing the orientation was enough: the position is held, the error is in the orientation only
    assert "position" not in log.relaxed and log.relaxed["orientation"] > 1.0
    assert summary["position_peak_mm"] < 0.05 and summary["orientation_peak_deg"] > 1.0
    summary["constrained"] = message
    verdict = judge(result, summary, robot)
    assert verdict.status == "constrained" and "relaxed" in verdict.message


def test_tight_velocity_and_torque_bounds_are_kept():
    """Bounds tighter than the path needs: kept at every sample, the loss of tracking reported, no NaN."""
    robot = panda()
    path = paths.helix(robot.fk(QR), axis=[0, 0, 1], point=robot.fk(QR)[:3, 3] + [0.1, 0, 0], pitch=0.05, rate=2.0)
    tight = Limits(velocity=0.15, torque=[40.0, 40.0, 40.0, 40.0, 8.0, 8.0, 8.0])
    law = ScrewTrackingController(robot, path, 100.0, 20.0, limits=tight)
    result = simulate(robot, law, QR, np.zeros(7), duration=1.0, control_period=1e-3)
    assert result.status == "ok" and np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.tau))
    # the bound is on the held acceleration; the held torque's acceleration drifts by O(h^2): 4.4e-4 measured
    assert np.abs(result.qd).max() <= 0.15 * (1 + 1e-3)
    bound = np.array([40.0] * 4 + [8.0] * 3)
    assert np.all(np.abs(result.tau) <= bound * (1 + 1e-9))
    assert law.limits_log.relaxed_steps > 0 and "relaxed" in law.limits_log.message()
    assert metrics.summary(result, path)["position_peak_mm"] > 1.0  # the path is not kept, and it says so


SCENARIO = PANDA_HELIX_SCENARIO.replace("{controller}", 'law = "tracking"\n{limits}')


@pytest.mark.slow
def test_scenario_limits_key_and_precheck():
    """``limits = "robot"`` in a controller table; the precheck says the task needs them (and refuses
    the same path without them); the run keeps them."""
    from chasles.scenario import ScenarioError, parse_scenario, run_scenario
    from chasles.scenario.precheck import precheck_runs

    robot = panda()
    start = np.round(_near_limit(robot)[0], 4).tolist()
    plain = parse_scenario(SCENARIO.format(start=start, limits=""))
    with pytest.raises(Exception, match=r"joint 2 \('panda_joint3'\) at [0-9.]+ is outside its limits"):
        precheck_runs(plain.runs())
    with pytest.raises(ScenarioError, match="limits"):
        parse_scenario(SCENARIO.format(start=start, limits='limits = "tight"'))
    table = parse_scenario(SCENARIO.format(start=start, limits="limits = {velocity = 1.0, position_margin = 0.1}"))
    assert table.runs()[0].controller.kwargs["limits"] == Limits(velocity=1.0, position_margin=0.1)
    scenario = parse_scenario(SCENARIO.format(start=start, limits='limits = "robot"'))
    (note,) = precheck_runs(scenario.runs())
    assert "needs the limits to hold the task" in note
    (run,) = run_scenario(scenario, precheck=False)
    assert run.summary["status"] == "ok", run.message
    assert np.all(run.result.q <= robot.upper - HALF)
    assert "joint 2 position (upper)" in run.summary["constrained"]


def _slsqp(H, f, E, e, C, d, x0):
    from scipy.optimize import minimize

    return minimize(
        lambda x: 0.5 * x @ H @ x + f @ x,
        x0,
        jac=lambda x: H @ x + f,
        constraints=[
            {"type": "eq", "fun": lambda x: E @ x - e, "jac": lambda x: E},
            {"type": "ineq", "fun": lambda x: d - C @ x, "jac": lambda x: -C},
        ],
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 500},
    )


def test_qp_matches_scipy():
    """The compiled QP against scipy's SLSQP on seeded random problems (equalities and active inequalities)."""
    from chasles.algorithms.qp import solve_qp

    rng = np.random.default_rng(3)
    for _ in range(10):
        n, k, m = 7, 3, 12
        L = rng.standard_normal((n, n))
        H = L @ L.T + n * np.eye(n)
        f = rng.standard_normal(n)
        E, e = rng.standard_normal((k, n)), rng.standard_normal(k)
        C = rng.standard_normal((m, n))
        x0 = np.linalg.lstsq(E, e, rcond=None)[0]
        d = C @ x0 + rng.uniform(0.01, 0.5, m)  # x0 strictly feasible: a feasible problem
        res = solve_qp(H, f, E, e, C, d)
        ref = _slsqp(H, f, E, e, C, d, x0)
        assert res.feasible and ref.success
        np.testing.assert_allclose(res.x, ref.x, atol=1e-6)
        np.testing.assert_allclose(E @ res.x, e, atol=1e-12)
        assert np.all(C @ res.x <= d + 1e-9)
    # infeasible: x_0 <= -1 and x_0 >= 1
    bad = solve_qp(np.eye(2), np.zeros(2), np.zeros((0, 2)), np.zeros(0), np.array([[1.0, 0], [-1.0, 0]]), -np.ones(2))
    assert not bad.feasible and bad.violation > 0.5


@pytest.mark.slow
def test_plane_above_the_elbow_is_not_crossed_and_the_task_held():
    """A plane 6 mm above the Panda's elbow link, which the unconstrained run crosses (by 6 mm): with the
    plane in the limits no sample's link crosses it (clearances by the obstacles module's numpy
    reference), the task held as by the law alone."""
    from chasles.algorithms.obstacles import Plane, clearances

    robot = panda()
    path = _helix(robot, QR)
    plane = Plane([0.0, 0.0, 0.703], [0.0, 0.0, -1.0], ["panda_joint4"])
    runs = {}
    for limits in (None, Limits(obstacles=[plane])):
        law = ScrewTrackingController(robot, path, KP_1KHZ, KV_1KHZ, limits=limits)
        qd0 = law.joint_velocity(QR, path.twist(0.0))
        runs[limits is None] = (simulate(robot, law, QR, qd0, duration=3.0, control_period=1e-3), law)
    free, limited = runs[True][0], runs[False][0]
    gap_free = np.array([clearances(robot, q, [plane]) for q in free.q]).min()
    gap = np.array([clearances(robot, q, [plane]) for q in limited.q]).min()
    assert gap_free < -0.005  # the law alone crosses it
    assert gap >= -1e-7 and limited.status == "ok"  # m: the held torque's O(h^2) drift, not a crossing
    log = runs[False][1].limits_log
    assert log.active_steps > 100 and log.relaxed_steps == 0
    assert any("obstacle 0 clearance" in k for k in log.constraints)
    pos, ori = metrics.pose_error(limited, path)
    pos_free, ori_free = metrics.pose_error(free, path)
    # the task rows are exact for the held acceleration; the held torque's drift from it grows with the
    # jerk of the self-motion the plane forces: 8.7e-5 mm / 6.3e-5 deg against the law's own 3.0e-5 mm /
    # 2.6e-5 deg (measured; at kp = 100: 0.0018 mm / 0.0013 deg against 0.0007 mm / 0.0006 deg)
    assert pos.max() <= 3.0 * pos_free.max() and ori.max() <= 3.0 * ori_free.max()
    assert pos.max() < 0.001 and ori.max() < 0.001  # mm, deg
    assert pos.max() < 2e-4 and ori.max() < 1.5e-4  # measured 8.7e-5 mm, 6.3e-5 deg


def test_scenario_obstacles_reach_the_limits():
    """A ``[[obstacle]]`` table reaches a law with ``limits``, not one without."""
    from chasles.scenario import parse_scenario
    from chasles.scenario.build import build_controller, build_robot

    text = SCENARIO.format(start=QR.tolist(), limits='limits = "robot"')
    text += (
        '[[obstacle]]\nkind = "plane"\npoint = [0.0, 0.0, 0.703]\nnormal = [0.0, 0.0, -1.0]\nlinks = ["panda_joint4"]\n'
    )
    (spec,) = parse_scenario(text).runs()
    model = build_robot(spec.robot)
    path = _helix(model, QR)
    law = build_controller(spec.controller, model, path, obstacles=spec.obstacles)
    assert law.limits.limits.obstacles == spec.obstacles and law.limits.limits.velocity == "robot"
    assert build_controller(spec.controller, model, path).limits.limits.obstacles == ()


def test_relaxation_by_weights():
    """``relax`` as six weights: all task rows soft at once, the position (weighted 1e3 x) held closer."""
    robot = _six_joint()
    q0 = np.delete(QR, 2)
    q0[2] = robot.upper[2] - np.radians(8)
    path = _helix(robot, q0, rate=-0.3)
    limits = Limits(position_margin="robot", relax=(1.0, 1.0, 1.0, 1e3, 1e3, 1e3))
    law = ScrewTrackingController(robot, path, 100.0, 20.0, limits=limits)
    result = simulate(robot, law, q0, law.joint_velocity(q0, path.twist(0.0)), duration=2.0, control_period=1e-3)
    assert result.status == "ok" and np.all(result.q <= robot.upper - HALF)
    log = law.limits_log
    assert log.relaxed_steps > 100 and log.relaxed["orientation"] > 100 * log.relaxed["position"]
    summary = metrics.summary(result, path)
    assert summary["position_peak_mm"] < 0.1 and summary["orientation_peak_deg"] > 1.0
