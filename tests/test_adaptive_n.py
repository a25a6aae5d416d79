"""Adaptive screw tracking on arms that are not six-joint: the Panda (7 joints) and the SO-100 (5).

Oracles: finite differences (``qd_r = d q_r/dt``), the path's own twist (the
reference rates reproduce it on the path), screw tracking's independent
computation of the commanded task rows (equal torques where the laws must
agree), the Lyapunov function from the simulated plant's true state and
parameters, and MuJoCo as the plant for the tracking figures.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from chasles import control, dynamics, ik, models, paths, simulate
from chasles.control import Posture
from chasles.control.adaptive import AdaptiveScrewTrackingController
from chasles.errors import SingularConfigurationError
from chasles.model.inertia import SpatialInertia, parameters_from_inertia
from chasles.plants import RigidBodyPlant
from chasles.scenario import parse_scenario, run_scenario
from chasles.urdf import load_urdf

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
COM = np.array([0.0, 0.0, 0.05])  # payload centre of mass, tool frame, m
PAYLOAD_INERTIA = np.diag([0.004, 0.005, 0.003])  # kg m^2
Q_SO100 = np.array([-1.114, 1.556, -0.844, -1.053, 1.571])  # examples/so100_helix.toml


def panda():
    return models.panda()


def panda_q0():
    return np.array(models.panda().configurations["qr"])


def so100():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return load_urdf(EXAMPLES / "urdf" / "so100.urdf").locked({"gripper": 0.0})


def helix(robot, q0, radius=0.05, rate=0.3, pitch=0.005):
    g0 = robot.fk(q0)
    return paths.helix(g0, point=g0[:3, 3] + [radius, 0.0, 0.0], axis=[0.0, 0.0, 1.0], pitch=pitch, rate=rate)


def payload_theta(mass, com=COM, inertia=None):
    return parameters_from_inertia(SpatialInertia.from_mass_com_inertia(mass, com, inertia).matrix)


def tracking_errors(result, path, after=2.0):
    """Largest position (mm) and orientation (deg) error after ``after`` seconds."""
    keep = result.t > after
    gd, g = path.poses(result.t[keep]), result.poses[keep]
    dp = np.linalg.norm(gd[:, :3, 3] - g[:, :3, 3], axis=1)
    R = np.einsum("nji,njk->nik", gd[:, :3, :3], g[:, :3, :3])
    angle = np.arccos(np.clip((np.trace(R, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))
    return 1e3 * float(dp.max()), float(np.degrees(angle.max()))


CASES = [
    ("panda", "full"),
    ("panda", "position"),
    ("panda", "position+axis"),
    ("panda", ("omega_y", "v_z")),
    ("panda", ("omega_x", "omega_y", "omega_z", "v_x")),
    ("so100", "position+axis"),
    ("so100", "position"),
]


#: A payload each arm carries comfortably along its helix, kg (the SO-100 is a 0.5 kg-class desk arm).
MASS = {"panda": 2.0, "so100": 0.1}
#: Adaptation gains, kg^2/J, for the Lyapunov runs at 1 kHz: the explicit Euler step of the estimate adds
#: ``dt^2 |Ya' s|^2_Gamma / 2`` to W per step, which on the light SO-100 (mass matrix ~1e-3 kg m^2) at
#: gamma = 10 outweighs the decrease (measured: W rises on 138 of 600 steps, 53 % energy mismatch).
GAMMA = {"panda": 10.0, "so100": 1.0}


def case(arm):
    return (panda(), panda_q0()) if arm == "panda" else (so100(), Q_SO100)


# --------------------------------------------------- the reference rates
@pytest.mark.slow
@pytest.mark.parametrize("method", ["numpy", "compiled"])
@pytest.mark.parametrize(("arm", "task"), CASES)
def test_reference_acceleration_is_the_derivative_of_the_reference_rate(arm, task, method):
    robot, q0 = case(arm)
    path = helix(robot, q0)
    posture = Posture(q_rest=q0 + 0.1, limit_gain=5.0, limit_margin=0.5)  # the joint-limit push acts too
    ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, task=task, null_space=posture, method=method)
    terms = ctrl._terms_compiled if method == "compiled" else ctrl._terms_numpy
    rng = np.random.default_rng(11)
    for _ in range(3):
        q = q0 + rng.normal(size=robot.n) * 0.05
        qd, t, h = rng.normal(size=robot.n) * 0.3, rng.uniform(0.0, 3.0), 1e-5
        s, a, qr, *_ = terms(t, q, qd)
        qdr = a + ctrl.k * s
        fd = (terms(t + h, q + h * qd, qd)[2] - terms(t - h, q - h * qd, qd)[2]) / (2 * h)
        # central differences at h = 1e-5: truncation ~1e-10 of |qd_r| here (measured 1e-10 - 1e-9)
        np.testing.assert_allclose(qdr, fd, rtol=0, atol=5e-9 * max(1.0, np.abs(qdr).max()))
        np.testing.assert_allclose(s, qd - qr, rtol=0, atol=1e-15)


@pytest.mark.parametrize(("arm", "task"), CASES)
def test_compiled_terms_equal_numpy(arm, task):
    robot, q0 = case(arm)
    path = helix(robot, q0)
    kw = {"task": task, "q_rest": q0 + 0.1}
    fast = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, method="compiled", **kw)
    slow = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, method="numpy", **kw)
    rng = np.random.default_rng(5)
    for _ in range(4):
        q, qd, t = q0 + rng.normal(size=robot.n) * 0.1, rng.normal(size=robot.n) * 0.5, rng.uniform(0, 3)
        for x, y in zip(fast._terms_compiled(t, q, qd), slow._terms_numpy(t, q, qd), strict=True):
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-12 * max(1.0, np.abs(y).max()))


@pytest.mark.slow
@pytest.mark.parametrize("arm", ["panda", "so100"])
def test_compiled_step_equals_numpy_along_a_run(arm):
    robot, q0 = case(arm)
    path = helix(robot, q0)
    plant = RigidBodyPlant(models.with_payload(robot, MASS[arm], COM))
    for adapt in ("payload", "all"):
        runs = {}
        for method in ("numpy", "compiled"):
            ctrl = AdaptiveScrewTrackingController(
                robot, path, 100.0, 20.0, adapt=adapt, gamma=10.0, method=method, adapt_friction=True
            )
            qd0 = ctrl.joint_velocity(q0, path.twist(0.0))
            res = simulate(plant, ctrl, q0 - 0.005, qd0, duration=0.05, control_period=1e-3)
            assert res.ok, res.message
            runs[method] = (res.tau, ctrl.theta)
        (tau_n, th_n), (tau_f, th_f) = runs["numpy"], runs["compiled"]
        np.testing.assert_allclose(tau_f, tau_n, rtol=0, atol=1e-10 * np.abs(tau_n).max())
        np.testing.assert_allclose(th_f, th_n, rtol=0, atol=1e-10 * max(1.0, np.abs(th_n).max()))


# --------------------------------------------------------- perfect estimate
def _on_path_states(robot, path, q0, rows, times):
    """``(t, q)`` with the tool exactly on the path (``e = 0``), by inverse kinematics."""
    q = q0
    for t in times:
        q = ik.joint_state(robot, path, t, q, task=rows, q_rest=q0 if robot.n > len(rows) else None)[0]
        yield t, q


@pytest.mark.slow
@pytest.mark.parametrize("inverse", ["pseudo", "dynamic"])
@pytest.mark.parametrize("task", ["full", "position+axis"])
def test_panda_perfect_estimate_on_the_path_is_screw_tracking_with_its_null_space_acceleration(task, inverse):
    """On the path (``e = 0``) with ``s = 0`` and a perfect estimate (no payload in model or plant).

    The controlled rows: the reference rates give the tool the path's twist, and screw tracking's own
    commanded task rows, ``B qdd* = T (dV*/dt - Jdot qd)``, are the adaptive law's, so the torques are
    equal once screw tracking is given the adaptive law's ``qd_r`` as its null-space acceleration
    (whatever its inverse: ``qdd* = qd_r + J# (c - B qd_r) = qd_r``). With its own posture spring the two
    torques differ, but only by a torque that gives no acceleration in the controlled rows.
    """
    robot, q0 = panda(), panda_q0()
    path = helix(robot, q0)
    adaptive = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, task=task, gamma=5.0, q_rest=q0)
    qdr = lambda t, q, qd: (lambda s, a, *_: a + adaptive.k * s)(*adaptive._terms_numpy(t, q, qd))  # noqa: E731
    given = control.ScrewTrackingController(robot, path, 100.0, 20.0, task=task, inverse=inverse, null_space=qdr)
    posture = control.ScrewTrackingController(robot, path, 100.0, 20.0, task=task, inverse=inverse, q_rest=q0)
    theta0 = adaptive.theta.copy()
    differs = 0.0
    # irregular call times: no held friction period (the twist laws would add its inertia correction)
    for t, q in _on_path_states(robot, path, q0, adaptive.task_rows, np.array([0.0, 0.3, 0.7, 0.8, 1.5, 2.0])):
        qd = adaptive._terms_numpy(t, q, np.zeros(robot.n))[2]  # s = 0: qd = q_r(t, q)
        T = adaptive.task_map(robot.fk(q))
        np.testing.assert_allclose(T @ robot.jacobian(q) @ qd, T @ path.twist(t), rtol=0, atol=1e-12)
        np.testing.assert_allclose(adaptive.sliding_variable(t, q, qd), 0.0, atol=1e-13)  # round-off
        tau_a, tau_g, tau_p = adaptive.torque(t, q, qd), given.torque(t, q, qd), posture.torque(t, q, qd)
        np.testing.assert_allclose(tau_a, tau_g, rtol=0, atol=1e-10 * np.abs(tau_g).max())
        A = dynamics.mass_matrix(robot, q)
        B = T @ robot.jacobian(q)
        np.testing.assert_allclose(B @ np.linalg.solve(A, tau_a - tau_p), 0.0, atol=1e-10)
        differs = max(differs, float(np.abs(tau_a - tau_p).max()))
    assert differs > 1e-6  # the null-space accelerations do differ: the equality above is not vacuous
    np.testing.assert_allclose(adaptive.theta, theta0, rtol=0, atol=1e-12)  # s = 0: nothing adapted


@pytest.mark.parametrize("arm", ["so100", "panda-locked"])
def test_no_joint_left_over_perfect_estimate_on_the_path_is_screw_tracking(arm):
    """Five joints with five rows (SO-100), and the Panda locked to six joints: equal torques on the path."""
    if arm == "so100":
        robot, q0, task = so100(), Q_SO100, "position+axis"
    else:
        q0 = panda_q0()
        robot, task = panda().locked({2: q0[2]}), "full"
        q0 = np.delete(q0, 2)
    path = helix(robot, q0, radius=0.02, rate=0.5, pitch=0.003)
    adaptive = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, task=task, gamma=5.0)
    tracking = control.ScrewTrackingController(robot, path, 100.0, 20.0, task=task)
    # irregular call times: no held friction period (the twist laws would add its inertia correction)
    for t, q in _on_path_states(robot, path, q0, adaptive.task_rows, np.array([0.0, 0.3, 0.7, 0.8, 1.5, 2.0])):
        qd = tracking.joint_velocity(q, path.twist(t))  # the controlled rows on the path's twist
        np.testing.assert_allclose(adaptive.sliding_variable(t, q, qd), 0.0, atol=1e-10)  # to the IK's 1e-12
        tau_a, tau_s = adaptive.torque(t, q, qd), tracking.torque(t, q, qd)
        np.testing.assert_allclose(tau_a, tau_s, rtol=0, atol=1e-10 * np.abs(tau_s).max())


# ------------------------------------------------------------------ Lyapunov
def lyapunov_run(robot, q0, dq0, dt, mass, gamma, duration=0.6, task=None):
    path = helix(robot, q0)
    truth = models.with_payload(robot, mass, COM, mass / 2.0 * PAYLOAD_INERTIA)
    start = (mass / 4.0, [0.01, -0.01, 0.02], mass / 2.0 * np.diag([0.0005, 0.0005, 0.0005]))
    ctrl = AdaptiveScrewTrackingController(
        robot, path, 100.0, 20.0, gamma=gamma, payload_estimate=start, record=True, task=task
    )
    qd0 = ctrl.joint_velocity(q0, path.twist(0.0))
    res = simulate(RigidBodyPlant(truth), ctrl, q0 + dq0, qd0, duration=duration, control_period=dt)
    assert res.ok, res.message
    true_theta = payload_theta(mass, COM, mass / 2.0 * PAYLOAD_INERTIA)
    W = np.array(
        [
            ctrl.lyapunov(t, q, qd, truth, true_theta, theta=theta)
            for (t, theta), q, qd in zip(ctrl.history, res.q, res.qd, strict=True)
        ]
    )
    s = np.array([ctrl.sliding_variable(t, q, qd) for t, q, qd in zip(res.t, res.q, res.qd, strict=True)])
    A = dynamics.mass_matrix(truth, res.q)
    dissipation = ctrl.k * np.einsum("ni,nij,nj->n", s, A, s)  # k s' A s, W/s
    return ctrl, W, dissipation


@pytest.mark.slow
@pytest.mark.parametrize("arm", ["panda", "so100"])
def test_lyapunov_function_does_not_increase_along_a_run_with_an_unknown_payload(arm):
    """``W`` along sampled runs (chasles' RK4 plant) from off the path, the payload unknown.

    Under sampled control with the estimate stepped by explicit Euler, ``W`` follows ``dW/dt = -k s'As``
    to a per-step error of higher order in the control period: on the Panda it decreases at every step;
    on the light SO-100 it rises on a few steps where ``s`` is small, by at most 3e-5 of ``W(0)`` at 1 kHz
    and by 100x less at 4 kHz (measured), i.e. integration error.
    """
    robot, q0 = case(arm)
    dq0 = np.resize([0.02, 0.02, -0.03, 0.0, 0.02, -0.01, 0.015], robot.n) * (1.0 if arm == "panda" else 0.3)
    mismatches, rises = {}, {}
    for dt in (1e-3, 2.5e-4):
        ctrl, W, D = lyapunov_run(robot, q0, dq0, dt, MASS[arm], GAMMA[arm])  # started off the path
        assert ctrl.rate_limited_steps == 0
        rises[dt] = max(float(np.max(np.diff(W))), 0.0) / W[0]
        assert W[-1] < 0.1 * W[0]
        # dW/dt = -k s' A s: W(t) + int_0^t k s'As = W(0), to the sampled loop's error
        integral = np.concatenate([[0.0], np.cumsum(0.5 * (D[1:] + D[:-1]) * dt)])
        mismatches[dt] = np.max(np.abs(W + integral - W[0])) / W[0]
    if arm == "panda":
        assert rises[1e-3] == rises[2.5e-4] == 0.0, rises  # at every control step
    else:
        assert rises[1e-3] < 1e-4 and rises[2.5e-4] < rises[1e-3] / 16, rises  # at least second order
    assert mismatches[1e-3] < 0.05, mismatches
    assert mismatches[2.5e-4] < 0.5 * mismatches[1e-3], mismatches  # shrinks with the step


# ------------------------------------------------------- the sliding surface
@pytest.mark.slow
@pytest.mark.parametrize(("arm", "task"), [("panda", "full"), ("panda", "position"), ("so100", "position+axis")])
def test_on_the_sliding_surface_the_task_error_decays_as_exp_minus_lam_t(arm, task):
    """Started off the path on ``s = 0`` (``qd = q_r``), exact model: ``e(t) = e(0) exp(-lam t)``.

    The closed loop is ``A ds/dt + C s + k A s = 0``, so ``s`` stays zero and the controlled rows follow
    their reference: the pose error ``log(g_d g^-1)`` (full task) or the tool point's error (reduced)
    decays as ``exp(-lam t)``, judged from the plant's poses. Under 1 kHz sampled control, to 0.16 % of
    ``|e(0)|`` (measured), and 4x closer at 4 kHz.
    """
    from chasles import se3

    robot, q0 = case(arm)
    path = helix(robot, q0)
    ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, gamma=0.0, task=task)
    q1 = q0 + np.resize([0.01, -0.01, 0.015, 0.005, -0.01, 0.005, 0.01], robot.n)
    qd1 = ctrl._terms_numpy(0.0, q1, np.zeros(robot.n))[2]  # q_r(0, q1): s(0) = 0
    errors = {}
    for dt in (1e-3, 2.5e-4):
        ctrl.reset()
        res = simulate(RigidBodyPlant(robot), ctrl, q1, qd1, duration=0.4, control_period=dt)
        assert res.ok, res.message
        if task == "full":
            e = np.array([se3.log(path.pose(t) @ se3.inverse(g)) for t, g in zip(res.t, res.poses, strict=True)])
        else:
            e = np.array([path.pose(t)[:3, 3] - g[:3, 3] for t, g in zip(res.t, res.poses, strict=True)])
        assert np.abs(e[0]).max() > 1e-3  # off the path
        predicted = e[0] * np.exp(-ctrl.lam * res.t)[:, None]
        errors[dt] = np.abs(e - predicted).max() / np.abs(e[0]).max()
    assert errors[1e-3] < 5e-3, errors
    assert errors[2.5e-4] < 0.35 * errors[1e-3], errors  # first order in the control period


# ------------------------------------------------------------ closed loop
@pytest.mark.slow
def test_panda_on_mujoco_unknown_payload_offset_removed():
    """Panda, 2 kg the model does not know, helix of examples/panda_helix.toml, 6 s at 1 kHz on MuJoCo."""
    pytest.importorskip("mujoco")
    from chasles.sim.plants import mujoco as mujoco_plants

    robot, q0, mass = panda(), panda_q0(), 2.0
    path = helix(robot, q0)
    plant = mujoco_plants.MujocoPlant(models.with_payload(robot, mass, COM), timestep=1e-3, substeps=4)
    laws = {
        "tracking": control.ScrewTrackingController(robot, path, kp=100.0, kv=20.0),
        "adaptive": AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, gamma=20.0),
    }
    errors = {}
    for label, ctrl in laws.items():
        res = simulate(plant, ctrl, q0, ctrl.joint_velocity(q0, path.twist(0.0)), duration=6.0, control_period=1e-3)
        assert res.ok, res.message
        errors[label] = tracking_errors(res, path)
    # the offset of the wrong model: kp e ~ the payload's weight through the arm; 23 mm per kg measured
    assert 10.0 <= errors["tracking"][0] / mass <= 40.0, errors
    assert errors["adaptive"][0] < 0.5 and errors["adaptive"][1] < 0.1, errors  # measured 0.002 mm, 4e-5 deg
    assert abs(laws["adaptive"].estimate.mass - mass) < 0.05 * mass, laws["adaptive"].estimate.mass


@pytest.mark.slow
def test_so100_reduced_task_unknown_payload_identified_and_the_controlled_directions_held():
    """SO-100, point and approach axis controlled, 0.1 kg unknown, 4 s at 1 kHz on chasles' plant.

    (Screw tracking with the same gains does not survive even 50 g here: the free roll runs away and the
    arm reaches a singularity or a joint limit within 0.3 s; the adaptive law holds the controlled
    directions to micrometres, measured 0.006 mm and 2e-5 deg.)
    """
    from chasles import metrics

    robot, q0, mass = so100(), Q_SO100, 0.1
    path = helix(robot, q0, radius=0.02, rate=0.5, pitch=0.003)
    plant = RigidBodyPlant(models.with_payload(robot, mass, [0.0, 0.0, 0.02]))
    ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, gamma=1.0, max_payload=1.0)
    assert ctrl.task == "position+axis"
    # While the estimate is still zero the wrist flex dips at up to 1.04 rad/s, past the URDF's 1 rad/s: the run
    # is about the estimator, so it is not stopped there, and the peak is bounded below.
    qd0 = ctrl.joint_velocity(q0, path.twist(0.0))
    res = simulate(plant, ctrl, q0, qd0, duration=4.0, control_period=1e-3, stop_at_velocity_limits=False)
    assert res.ok, res.message
    assert np.abs(res.qd).max() < 1.2  # rad/s; measured 1.04
    e = metrics.task_error(res, path, ctrl)
    keep = res.t > 2.0
    assert np.max(e.position_controlled[keep]) < 0.05, np.max(e.position_controlled[keep])  # mm
    assert np.max(e.angle_controlled[keep]) < 1e-3, np.max(e.angle_controlled[keep])  # deg
    assert abs(ctrl.estimate.mass - mass) < 0.01 * mass, ctrl.estimate.mass


# --------------------------------------------------------------- scenario
@pytest.mark.slow
def test_scenario_with_the_adaptive_law_on_the_panda():
    text = (EXAMPLES / "panda_helix.toml").read_text()
    head = text[: text.index("[[controller]]")]
    tail = text[text.index("[simulation]") :].replace("duration = 3.0", "duration = 1.0")
    text = head + '[[controller]]\nlaw = "adaptive"\n\n[[controller]]\nlaw = "tracking"\n\n'
    text += "[[plant]]\npayload_mass = 1.0\n\n" + tail
    runs = run_scenario(parse_scenario(text, base_dir=EXAMPLES))
    by_law = {run.result.controller: run for run in runs}
    adaptive, tracking = by_law["AdaptiveScrewTrackingController"], by_law["ScrewTrackingController"]
    assert adaptive.status == "ok", adaptive.message
    assert adaptive.summary["position_peak_mm"] < tracking.summary["position_peak_mm"]


def test_scenario_accepts_the_adaptive_law_for_any_joint_count():
    text = (EXAMPLES / "so100_helix.toml").read_text()
    head = text[: text.index("[[controller]]")]
    scenario = parse_scenario(head + '[[controller]]\nlaw = "adaptive"\ntask = "position"\n', base_dir=EXAMPLES)
    assert scenario.controllers[0].law == "adaptive"
    assert dict(scenario.controllers[0].kwargs)["task"] == "position"


# ------------------------------------------------------------- input checks
def test_bad_input_raises_naming_it():
    robot, q0 = panda(), panda_q0()
    path = helix(robot, q0)
    with pytest.raises(ValueError, match="inverse must be 'pseudo' for the adaptive law, got 'dynamic'"):
        AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, inverse="dynamic")
    with pytest.raises(ValueError, match=r"null_space must be 'posture', 'none'.*got 'spring'"):
        AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, null_space="spring")
    with pytest.raises(ValueError, match=r"needs kd > 0, got kd = 0.0"):
        AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, null_space=Posture(kd=0.0))
    with pytest.raises(ValueError, match="q_rest applies to null_space='posture' only"):
        AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, null_space="none", q_rest=q0)
    with pytest.raises(ValueError, match=r"q_rest must have shape \(7,\)"):
        AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, q_rest=np.zeros(6))
    with pytest.raises(ValueError, match=r"controls 6 directions .* only 5 joints"):
        AdaptiveScrewTrackingController(so100(), helix(so100(), Q_SO100), 100.0, 20.0, task="full")
    bad = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, null_space=lambda t, q, qd: np.zeros(7))
    with pytest.raises(ValueError, match=r"null-space reference must return \(z, dz/dt\)"):
        bad.torque(0.0, q0, np.zeros(7))
    nan = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, null_space=lambda t, q, qd: (q * np.nan, q))
    with pytest.raises(ValueError, match="7 finite joint rates each"):
        nan.torque(0.0, q0, np.zeros(7))
    ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0)
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 7\)"):
        ctrl.torque(0.0, np.zeros(6), np.zeros(6))


def test_null_space_none_gives_the_smallest_reference_rate():
    robot, q0 = panda(), panda_q0()
    path = helix(robot, q0)
    ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, null_space="none")
    rng = np.random.default_rng(2)
    q = q0 + rng.normal(size=7) * 0.05
    qr = ctrl._terms_numpy(0.7, q, np.zeros(7))[2]
    J = robot.jacobian(q)
    # the minimum-norm solution of J q_r = V_r: orthogonal to the null space of J
    null = np.linalg.svd(J)[2][-1]
    assert abs(null @ qr) < 1e-12 * np.linalg.norm(qr)


def test_panda_singular_jacobian_raises_or_damps():
    robot = panda()
    q = np.zeros(7)  # the Panda stretched upright: J loses rank
    path = helix(robot, panda_q0())
    for method in ("compiled", "numpy"):
        ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, method=method)
        with pytest.raises(SingularConfigurationError, match="near-singular"):
            ctrl.torque(0.0, q, np.zeros(7))
        damped = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, method=method, singularity="damped")
        assert np.all(np.isfinite(damped.torque(0.0, q, np.zeros(7))))
        assert damped.diagnostics.damped_steps == 1
