"""``limits=`` on the adaptive law (issue 25): an unknown payload learned near a joint limit.

Oracles: the limits themselves (every sample checked), an independent plant carrying the true payload
(``models.with_payload`` in a RigidBodyPlant), the model with the payload built by ``with_payload`` for
the estimated model, and the adaptive law without limits (its torques bit for bit while the limits are
inactive, its tracking error and estimate where it has not yet reached the limit).
"""

from __future__ import annotations

import numpy as np
import pytest

from chasles import metrics, models, paths, simulate
from chasles._compiled import api as fast
from chasles.control import AdaptiveScrewTrackingController, Limits
from chasles.control._adaptive_limits import EstimatedModel
from chasles.control.limits import POSITION_MARGIN
from chasles.errors import ArgumentError
from chasles.sim.plants import RigidBodyPlant

from .conftest import PANDA_HELIX_SCENARIO

QR = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
HALF = POSITION_MARGIN / 2
COM = [0.0, 0.0, 0.05]  # the payload's centre of mass, tool frame, m


def _near_limit(robot):
    """Joint 2 8 deg inside its upper limit, the rest posture 3 deg inside it, and a helix from there."""
    q0 = QR.copy()
    q0[2] = robot.upper[2] - np.radians(8.0)
    q_rest = q0.copy()
    q_rest[2] = robot.upper[2] - np.radians(3.0)
    g0 = robot.fk(q0)
    path = paths.helix(g0, axis=[0, 0, 1], point=g0[:3, 3] + [0.05, 0, 0], pitch=0.02, rate=0.3)
    return q0, q_rest, path


@pytest.mark.parametrize("adapt", ["payload", "all"])
def test_estimated_model_is_the_model_with_the_payload(adapt):
    """The estimate packed for the constrained step: the mass matrix and forward dynamics of ``with_payload``."""
    robot = models.panda()
    _, _, path = _near_limit(robot)
    com = [0.01, -0.02, 0.05]
    law = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, adapt=adapt, payload_estimate=(2.0, com))
    estimated = EstimatedModel(law)
    estimated.update(law)
    truth = models.with_payload(robot, 2.0, com)
    rng = np.random.default_rng(11)
    for _ in range(5):
        q = QR + 0.3 * rng.standard_normal(7)
        qd, tau = rng.standard_normal(7), 5.0 * rng.standard_normal(7)
        A = fast.mass_matrix(truth, q)
        assert np.abs(A - fast.mass_matrix(robot, q)).max() > 0.1  # the payload matters
        np.testing.assert_allclose(fast.mass_matrix(estimated.robot, q), A, rtol=0, atol=1e-13)
        qdd = fast.forward_dynamics(truth, q, qd, tau)
        np.testing.assert_allclose(fast.forward_dynamics(estimated.robot, q, qd, tau), qdd, rtol=0, atol=1e-10)


@pytest.mark.parametrize("task", ["full", "position"])
def test_task_rows_and_their_rate(task):
    """The reference's rows ``B`` and ``dB`` of the changed step: ``J``, ``jacobian_rate`` (numpy) for the
    full task, ``T J`` and ``T (Jdot - ad(V) J)`` for the tool-frame rows."""
    from chasles import se3
    from chasles.control._adaptive_limits import _task_map

    robot = models.panda()
    _, _, path = _near_limit(robot)
    law = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, task=task)
    rng = np.random.default_rng(2)
    q, qd = QR + 0.3 * rng.standard_normal(7), rng.standard_normal(7)
    B, dB = _task_map(law, q, qd)
    J, Jdot = robot.jacobian(q), robot.jacobian_rate(q, qd)
    T = np.eye(6) if task == "full" else se3.Ad(se3.inverse(robot.fk(q)))[3:]
    np.testing.assert_allclose(B, T @ J, rtol=0, atol=1e-14)
    expected = Jdot if task == "full" else T @ (Jdot - se3.ad(J @ qd) @ J)
    np.testing.assert_allclose(dB, expected, rtol=0, atol=1e-14)


def test_inactive_limits_leave_the_adaptive_torque_unchanged():
    """Far from every limit, the limited adaptive law's torques and estimate are the free law's, bit for bit."""
    robot = models.panda()
    g0 = robot.fk(QR)
    path = paths.helix(g0, axis=[0, 0, 1], point=g0[:3, 3] + [0.05, 0, 0], pitch=0.02, rate=0.3)
    free = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, gamma=10.0)
    limited = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, gamma=10.0, limits="robot")
    rng = np.random.default_rng(5)
    for k in range(20):
        q = QR + 0.05 * rng.standard_normal(7)
        qd = 0.1 * rng.standard_normal(7)
        t = 1e-3 * k
        np.testing.assert_array_equal(limited.torque(t, q, qd), free.torque(t, q, qd))
    np.testing.assert_array_equal(limited.theta, free.theta)
    assert limited.limits_log.steps == 20 and limited.limits_log.active_steps == 0
    assert free.limits_log is None
    with pytest.raises(ArgumentError, match="limits need method='compiled'"):
        AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, limits="robot", method="numpy")
    with pytest.raises(ArgumentError, match=r"limits must be None, 'robot' or a chasles\.control\.Limits"):
        AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, limits="tight")


def _run(robot, truth, limits, **kw):
    q0, q_rest, path = _near_limit(robot)
    law = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, q_rest=q_rest, limits=limits, **kw)
    qd0 = law.joint_velocity(q0, path.twist(0.0))
    result = simulate(RigidBodyPlant(truth), law, q0, qd0, duration=4.0, control_period=1e-3)
    pos, ori = metrics.pose_error(result, path)
    return result, law, pos, ori


def _window(result, values, start, stop):
    return values[(result.t >= start) & (result.t <= stop)].max()


@pytest.mark.slow
def test_adaptive_payload_learned_near_a_joint_limit():
    """An unknown 2 kg payload, the posture pulling joint 2 toward its limit: without limits joint_limit
    (at 2.02 s); with them no limit crossed at any sample, the payload learned as by the free law, and the
    tracking error falls as the free law's (measured: 0.0043 mm in the last second against the free law's
    0.0065 mm before it left its limits)."""
    robot = models.panda()
    truth = models.with_payload(robot, 2.0, COM)
    free, free_law, pos_free, ori_free = _run(robot, truth, None, gamma=10.0)
    assert free.status == "joint_limit" and 1.5 < free.t[-1] < 2.5
    result, law, pos, ori = _run(robot, truth, "robot", gamma=10.0)
    assert result.status == "ok" and result.t[-1] == pytest.approx(4.0)
    assert np.all(result.q <= robot.upper - HALF) and np.all(result.q >= robot.lower + HALF)
    log = law.limits_log
    assert log.active_steps > 2000 and log.relaxed_steps == 0 and "joint 2 position (upper)" in log.constraints
    # learned: the mass within 0.03 % (measured 1.99954 kg), the centre of mass within 0.5 mm (0.31 mm)
    assert law.estimate.mass == pytest.approx(2.0, abs=5e-4)
    assert np.abs(law.estimate.com - free_law.estimate.com).max() < 5e-5  # the free law's, at 2 s
    # the error falls from 8.7 mm to the free law's level and stays there while the limit is held
    assert _window(result, pos, 0.0, 0.5) > 5.0
    assert _window(result, pos, 2.0, 4.0) <= 1.0 * _window(free, pos_free, 1.5, 2.0)
    assert _window(result, ori, 2.0, 4.0) <= 0.5 * _window(free, ori_free, 1.5, 2.0)
    assert _window(result, pos, 3.0, 4.0) < 0.006  # mm


@pytest.mark.slow
def test_adaptive_limits_keep_the_task_of_the_free_law_with_the_exact_payload():
    """The exact payload, no adaptation (the closed-loop equation: the plant is the law's model): held at
    the limit the task error stays the free law's sampled-loop error (the Slotine-Li coupling of the
    null-space sliding variable taken out: 0.033 mm without that, measured)."""
    robot = models.panda()
    truth = models.with_payload(robot, 2.0, COM)
    kw = {"gamma": 0.0, "payload_estimate": (2.0, COM)}
    free, _, pos_free, ori_free = _run(robot, truth, None, **kw)
    result, law, pos, ori = _run(robot, truth, "robot", **kw)
    assert free.status == "joint_limit" and result.status == "ok"
    assert law.limits_log.active_steps > 2000
    assert np.all(result.q <= robot.upper - HALF)
    # measured: 0.0051 mm / 0.00046 deg held, against 0.0041 mm / 0.00071 deg of the free law
    assert pos.max() <= 1.5 * pos_free.max() and ori.max() <= 1.5 * ori_free.max()
    assert pos.max() < 0.006 and ori.max() < 0.001  # mm, deg


@pytest.mark.slow
def test_adaptive_infeasible_six_joint_path_is_relaxed_and_said():
    """A six-joint arm whose path runs into the elbow's limit, a 1 kg payload unknown: no limit crossed, the
    orientation relaxed, the verdict ``constrained``; the relaxed steps do not adapt (their ``s`` carries the
    refused task: adapting on it took the estimate to 0.80 kg and the position 15 mm off, measured)."""
    from chasles.sim.verdict import judge

    robot = models.panda().locked({"panda_joint3": 0.0})
    q0 = np.delete(QR, 2)
    q0[2] = robot.upper[2] - np.radians(8)  # the elbow
    g0 = robot.fk(q0)
    path = paths.helix(g0, axis=[0, 0, 1], point=g0[:3, 3] + [0.05, 0, 0], pitch=0.02, rate=-0.3)
    law = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, gamma=10.0, limits="robot")
    plant = RigidBodyPlant(models.with_payload(robot, 1.0, COM))
    result = simulate(plant, law, q0, law.joint_velocity(q0, path.twist(0.0)), duration=2.0, control_period=1e-3)
    assert result.status == "ok"
    assert np.all(result.q <= robot.upper - HALF) and np.all(result.q >= robot.lower + HALF)
    log = law.limits_log
    assert log.relaxed_steps > 1000 and 0.0 < log.first_relaxed < 1.0 and log.relaxed["orientation"] > 1.0
    pos, ori = metrics.pose_error(result, path)
    late = result.t >= 1.0
    # measured: 0.38 mm (the estimate as learned before the limit, 1.020 kg) and 4.8 deg relaxed
    assert pos[late].max() < 0.6 and ori[late].max() > 1.0
    assert law.estimate.mass == pytest.approx(1.0, abs=0.05)
    summary = metrics.summary(result, path)
    summary["constrained"] = log.message()
    verdict = judge(result, summary, robot)
    assert verdict.status == "constrained" and "relaxed" in verdict.message


SCENARIO = PANDA_HELIX_SCENARIO.replace("{controller}", 'law = "adaptive"\nkp = 100.0\nkv = 20.0\n{limits}')


@pytest.mark.slow
def test_scenario_limits_key_reaches_the_adaptive_law():
    """``[[controller]] law = "adaptive"`` with ``limits = "robot"``: the precheck says the task needs them (and
    refuses the same path without them), the law keeps them, the run says so."""
    from chasles.scenario import ScenarioError, parse_scenario, run_scenario
    from chasles.scenario.build import build_controller, build_robot
    from chasles.scenario.precheck import precheck_runs

    robot = models.panda()
    q0, _, _ = _near_limit(robot)
    start = np.round(q0, 4).tolist()
    with pytest.raises(ScenarioError, match="limits"):
        parse_scenario(SCENARIO.format(start=start, limits='limits = "tight"'))
    table = parse_scenario(SCENARIO.format(start=start, limits="limits = {velocity = 1.0, position_margin = 0.1}"))
    assert table.runs()[0].controller.kwargs["limits"] == Limits(velocity=1.0, position_margin=0.1)
    with pytest.raises(Exception, match=r"joint 2 \('panda_joint3'\) at [0-9.]+ is outside its limits"):
        precheck_runs(parse_scenario(SCENARIO.format(start=start, limits="")).runs())
    scenario = parse_scenario(SCENARIO.format(start=start, limits='limits = "robot"'))
    (note,) = precheck_runs(scenario.runs())
    assert "needs the limits to hold the task" in note
    (spec,) = scenario.runs()
    model = build_robot(spec.robot)
    _, _, path = _near_limit(model)
    law = build_controller(spec.controller, model, path)
    assert isinstance(law, AdaptiveScrewTrackingController) and law.limits.limits == Limits.robot()
    (run,) = run_scenario(scenario, precheck=False)
    assert run.summary["status"] == "ok", run.message
    assert np.all(run.result.q <= robot.upper - HALF)
    assert "joint 2 position (upper)" in run.summary["constrained"]
