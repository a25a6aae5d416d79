"""Adaptive and integral screw tracking: the Lyapunov argument, consistency, and the payload offset removed.

Oracles: finite differences (the left Jacobian, ``qd_r = d q_r/dt``), the
series ``sum ad(e)^k / (k+1)!``, screw tracking (equal torques on the path
with a perfect estimate), the Lyapunov function evaluated from the simulated
plant's true state and true parameters, brute-force nearest points (the
projection), and MuJoCo as the plant for the tracking figures.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from chasles import control, dynamics, ik, models, paths, se3, simulate
from chasles.control._bodies import _Body, _pseudo_inertia, _pseudo_inertia_map
from chasles.control.adaptive import (
    AdaptiveScrewTrackingController,
    IntegralScrewTrackingController,
    se3_left_jacobian,
)
from chasles.model.inertia import SpatialInertia, parameters_from_inertia
from chasles.plants import RigidBodyPlant

from .conftest import robots_dir

COM = np.array([0.0, 0.0, 0.05])  # payload centre of mass, tool frame, m


def puma():
    return models.puma560().replace(coulomb=np.zeros(6))  # viscous friction only, as the robustness study


def ur5():
    path = robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf"
    from chasles.urdf import load_urdf

    return load_urdf(path, tip_link="tool0")


def helix_case(robot, q0, axis):
    g0 = robot.fk(q0)
    path = paths.helix(g0, point=g0[:3, 3] + [0.0, 0.0, -0.1], axis=axis, pitch=0.02, rate=0.5)
    return path, np.linalg.solve(robot.jacobian(q0), path.twist(0.0))


PUMA_Q0 = np.array(models.puma560().configurations["qn"])
UR5_Q0 = np.array([0.0, -1.9, 1.6, -1.3, -1.5708, 0.0])


def tracking_errors(result, path, after=2.0):
    """Largest position (mm) and orientation (deg) error after ``after`` seconds."""
    keep = result.t > after
    gd, g = path.poses(result.t[keep]), result.poses[keep]
    dp = np.linalg.norm(gd[:, :3, 3] - g[:, :3, 3], axis=1)
    R = np.einsum("nji,njk->nik", gd[:, :3, :3], g[:, :3, :3])
    angle = np.arccos(np.clip((np.trace(R, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))
    return 1e3 * float(dp.max()), float(np.degrees(angle.max()))


def payload_theta(mass, com=COM, inertia=None):
    return parameters_from_inertia(SpatialInertia.from_mass_com_inertia(mass, com, inertia).matrix)


# ------------------------------------------------------------- SE(3) calculus
@pytest.mark.parametrize("angle", [0.0, 1e-5, 0.05, 0.0999, 0.1001, 0.7, 2.0, 3.1])
def test_left_jacobian_is_the_series_and_the_derivative_of_exp(angle):
    rng = np.random.default_rng(int(angle * 1000))
    e = rng.normal(size=6)
    e[:3] *= angle / np.linalg.norm(e[:3])
    Jl = se3_left_jacobian(e)
    series = sum(np.linalg.matrix_power(se3.ad(e), k) / math.factorial(k + 1) for k in range(40))
    np.testing.assert_allclose(Jl, series, rtol=0, atol=2e-14)
    de, h = rng.normal(size=6), 1e-6
    fd = se3.log(se3.exp(e + h * de) @ se3.inverse(se3.exp(e - h * de))) / (2 * h)
    np.testing.assert_allclose(Jl @ de, fd, rtol=0, atol=2e-9)


@pytest.mark.slow
@pytest.mark.parametrize("adapt", ["payload", "all"])
@pytest.mark.parametrize("method", ["numpy", "compiled"])
def test_reference_acceleration_is_the_derivative_of_the_reference_rate(adapt, method):
    robot = puma()
    path, _ = helix_case(robot, PUMA_Q0, [1.0, 0.0, 0.0])
    ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, adapt=adapt, method=method)
    rng = np.random.default_rng(3)
    terms = ctrl._terms_compiled if method == "compiled" else ctrl._terms_numpy
    for _ in range(3):
        q = PUMA_Q0 + rng.normal(size=6) * 0.1
        qd, t, h = rng.normal(size=6) * 0.5, rng.uniform(0.0, 3.0), 1e-5
        s, a, qr, *_ = terms(t, q, qd)
        qdr = a + ctrl.k * s
        fd = (terms(t + h, q + h * qd, qd)[2] - terms(t - h, q - h * qd, qd)[2]) / (2 * h)
        np.testing.assert_allclose(qdr, fd, rtol=0, atol=1e-8 * max(1.0, np.abs(qdr).max()))
        np.testing.assert_allclose(s, qd - qr, rtol=0, atol=1e-15)


@pytest.mark.slow
def test_compiled_step_equals_numpy_along_a_run():
    robot = puma()
    path, qd0 = helix_case(robot, PUMA_Q0, [1.0, 0.0, 0.0])
    plant = RigidBodyPlant(models.with_payload(robot, 3.0, COM))
    runs = {}
    for method in ("numpy", "compiled"):
        for adapt in ("payload", "all"):
            ctrl = AdaptiveScrewTrackingController(
                robot, path, 100.0, 20.0, adapt=adapt, gamma=10.0, method=method, adapt_friction=True
            )
            res = simulate(plant, ctrl, PUMA_Q0 - 0.01, qd0, duration=0.05, control_period=1e-3)
            runs[method, adapt] = (res.tau, ctrl.theta)
    for adapt in ("payload", "all"):
        (tau_n, th_n), (tau_f, th_f) = runs["numpy", adapt], runs["compiled", adapt]
        np.testing.assert_allclose(tau_f, tau_n, rtol=0, atol=1e-9 * np.abs(tau_n).max())
        np.testing.assert_allclose(th_f, th_n, rtol=0, atol=1e-10 * max(1.0, np.abs(th_n).max()))


# --------------------------------------------------------- perfect estimate
@pytest.mark.parametrize("gamma", [0.0, 5.0])
def test_perfect_estimate_on_the_path_is_screw_tracking(gamma):
    robot = puma()
    path, _ = helix_case(robot, PUMA_Q0, [1.0, 0.0, 0.0])
    adaptive = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, adapt="all", gamma=gamma)
    tracking = control.ScrewTrackingController(robot, path, kp=100.0, kv=20.0)
    theta0 = adaptive.theta.copy()
    np.testing.assert_array_equal(theta0, robot.inertial_parameters())
    q = PUMA_Q0
    # irregular call times: no held period is recognised, so both compensate the friction at qd
    for t in (0.0, 0.2, 0.5, 0.6, 0.9, 1.3, 1.4, 1.8, 2.0):
        q, qd, _ = ik.joint_state(robot, path, t, q)
        tau_a, tau_s = adaptive.torque(t, q, qd), tracking.torque(t, q, qd)
        np.testing.assert_allclose(tau_a, tau_s, rtol=0, atol=1e-9 * np.abs(tau_s).max())
    # on the path s = 0 (to the inverse kinematics' 1e-12): nothing to adapt
    np.testing.assert_allclose(adaptive.theta, theta0, rtol=0, atol=5e-8)


@pytest.mark.parametrize("method", ["compiled", "numpy"])
def test_perfect_estimate_on_the_path_is_screw_tracking_under_a_sampled_hold(method):
    # Calls 1 ms apart: from the third on, both laws compensate the friction held over the period, the
    # PUMA's regularised Coulomb term with its steep slope included (its own inertia, the estimate's).
    robot = models.puma560()
    path, _ = helix_case(robot, PUMA_Q0, [1.0, 0.0, 0.0])
    adaptive = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, adapt="all", gamma=0.0, method=method)
    tracking = control.ScrewTrackingController(robot, path, kp=100.0, kv=20.0, method=method)
    q = PUMA_Q0
    corrections = []
    for k in range(6):
        t = 1.0 + 1e-3 * k
        q, qd, _ = ik.joint_state(robot, path, t, q)
        tau_a, tau_s = adaptive.torque(t, q, qd), tracking.torque(t, q, qd)
        np.testing.assert_allclose(tau_a, tau_s, rtol=0, atol=1e-9 * np.abs(tau_s).max())
        a = adaptive._terms_numpy(t, q, qd)[1]
        corrections.append(dynamics.held_friction_torque(robot, q, qd, a, 1e-3) - dynamics.friction_torque(robot, qd))
    assert np.abs(corrections).max() > 1e-4  # the held correction is in both torques, not negligible


def test_gains_are_the_screw_tracking_poles():
    robot = puma()
    path, _ = helix_case(robot, PUMA_Q0, [1.0, 0.0, 0.0])
    ctrl = AdaptiveScrewTrackingController(robot, path, kp=64.0, kv=20.0)
    assert (ctrl.lam, ctrl.k) == (4.0, 16.0)  # roots of x^2 - 20 x + 64
    ctrl = AdaptiveScrewTrackingController(robot, path, kp=100.0, kv=20.0)
    assert ctrl.lam == ctrl.k == 10.0


# ------------------------------------------------------------------ Lyapunov
PAYLOAD_INERTIA = np.diag([0.004, 0.005, 0.003])  # kg m^2: a body, not a point (inside the consistent set)


def lyapunov_run(dt, duration=0.6):
    robot = puma()
    path, qd0 = helix_case(robot, PUMA_Q0, [1.0, 0.0, 0.0])
    truth = models.with_payload(robot, 3.0, COM, PAYLOAD_INERTIA)
    start = (1.0, [0.01, -0.01, 0.02], np.diag([0.002, 0.002, 0.002]))
    ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, gamma=10.0, payload_estimate=start, record=True)
    q0 = PUMA_Q0 + np.array([0.02, 0.02, -0.03, 0.0, 0.02, -0.01])  # off the path: s(0), e(0) != 0
    res = simulate(RigidBodyPlant(truth), ctrl, q0, qd0, duration=duration, control_period=dt)
    assert res.ok
    true_theta = payload_theta(3.0, COM, PAYLOAD_INERTIA)
    W = np.array(
        [
            ctrl.lyapunov(t, q, qd, truth, true_theta, theta=theta)
            for (t, theta), q, qd in zip(ctrl.history, res.q, res.qd, strict=True)
        ]
    )
    s = np.array([ctrl.sliding_variable(t, q, qd) for t, q, qd in zip(res.t, res.q, res.qd, strict=True)])
    A = dynamics.mass_matrix(truth, res.q)
    dissipation = ctrl.k * np.einsum("ni,nij,nj->n", s, A, s)  # k s' A s, W/s
    return ctrl, res, W, dissipation


@pytest.mark.slow
def test_lyapunov_function_does_not_increase_along_a_run():
    mismatches = {}
    for dt in (1e-3, 2.5e-4):
        ctrl, _, W, D = lyapunov_run(dt)
        assert ctrl.rate_limited_steps == 0
        assert np.max(np.diff(W)) <= 0.0  # at every control step
        assert W[-1] < 0.05 * W[0]
        # dW/dt = -k s' A s: W(t) + int_0^t k s'As = W(0), to the sampled loop's error (the
        # projection, when active, only lowers W further)
        integral = np.concatenate([[0.0], np.cumsum(0.5 * (D[1:] + D[:-1]) * dt)])
        mismatches[dt] = np.max(np.abs(W + integral - W[0])) / W[0]
    assert mismatches[1e-3] < 0.02, mismatches
    assert mismatches[2.5e-4] < 0.5 * mismatches[1e-3], mismatches  # shrinks with the step


def test_estimates_stay_physically_consistent():
    ctrl, _, _, _ = lyapunov_run(1e-3, duration=0.5)
    for _, theta in ctrl.history:
        J = _pseudo_inertia(theta[:10], ctrl.payload_radius)
        lam = np.linalg.eigvalsh(J)
        assert lam[0] >= -1e-12 and lam.sum() <= 2 * ctrl.max_payload + 1e-9
        est_mass = theta[0]
        assert est_mass >= -1e-12


# ----------------------------------------------------------------- projection
@pytest.mark.slow
def test_projection_is_the_nearest_consistent_body():
    rng = np.random.default_rng(8)
    length = 0.3
    body = _Body(0, length, 0.0, 4.0, _pseudo_inertia_map(length), np.eye(10))
    for _ in range(20):
        theta = rng.normal(size=10) * [2, 0.3, 0.3, 0.3, 0.1, 0.05, 0.1, 0.05, 0.05, 0.1]
        projected, compiled = theta.copy(), theta.copy()
        body.project(projected)
        body.project(compiled, "compiled")
        np.testing.assert_allclose(compiled, projected, rtol=0, atol=1e-13)
        J, Jp = _pseudo_inertia(theta, length), _pseudo_inertia(projected, length)
        lam = np.linalg.eigvalsh(Jp)
        assert lam[0] >= -1e-12 and lam.sum() <= 4.0 + 1e-12
        # no feasible body (random samples) is nearer, in the Frobenius norm the gain metric uses
        for _ in range(200):
            B = rng.normal(size=(4, 4))
            F = B @ B.T
            F *= min(1.0, 4.0 / np.trace(F)) * rng.uniform(0.1, 1.0)
            assert np.linalg.norm(Jp - J) <= np.linalg.norm(F - J) + 1e-12
        x = body.L @ (projected - theta)
        np.testing.assert_allclose(x @ x, np.linalg.norm(Jp - J) ** 2, rtol=1e-10)


# ------------------------------------------------------------- input checks
def test_bad_input_raises_naming_it():
    robot = puma()
    path, qd0 = helix_case(robot, PUMA_Q0, [1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"kv\^2 >= 4 kp"):
        AdaptiveScrewTrackingController(robot, path, kp=200.0, kv=20.0)
    with pytest.raises(ValueError, match="adapt must be one of"):
        AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, adapt="links")
    with pytest.raises(ValueError, match="gamma must be a finite non-negative"):
        AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, gamma=-1.0)
    with pytest.raises(ValueError, match="payload_estimate must be"):
        AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, payload_estimate=[1.0, 2.0, 3.0, 4.0])
    with pytest.raises(ValueError, match="mass of payload_estimate must be positive"):
        AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, payload_estimate=(-1.0, [0, 0, 0]))
    ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0)
    with pytest.raises(ValueError, match="qd must be finite"):
        ctrl.torque(0.0, PUMA_Q0, np.full(6, np.nan))
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 6\)"):
        ctrl.torque(0.0, np.zeros(5), qd0)
    ctrl.torque(0.5, PUMA_Q0, qd0)
    with pytest.raises(ValueError, match="t must not decrease"):
        ctrl.torque(0.4, PUMA_Q0, qd0)
    ctrl.reset()
    ctrl.torque(0.0, PUMA_Q0, qd0)  # fine after reset
    with pytest.raises(ValueError, match="ki must be below kp kv"):
        IntegralScrewTrackingController(robot, path, 100.0, 20.0, ki=2000.0)
    with pytest.raises(ValueError, match="integral_limit must be positive"):
        IntegralScrewTrackingController(robot, path, 100.0, 20.0, integral_limit=0.0)


def test_reset_returns_to_the_initial_estimate_and_clears_the_integral():
    robot = puma()
    path, qd0 = helix_case(robot, PUMA_Q0, [1.0, 0.0, 0.0])
    plant = RigidBodyPlant(models.with_payload(robot, 2.0, COM))
    ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, payload_estimate=(0.5, [0, 0, 0.02]))
    initial = ctrl.theta.copy()
    np.testing.assert_allclose(initial, payload_theta(0.5, [0, 0, 0.02]), rtol=1e-15)
    simulate(plant, ctrl, PUMA_Q0, qd0, duration=0.2)
    assert ctrl.estimate.mass > 0.6
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.theta, initial)
    integral = IntegralScrewTrackingController(robot, path, 100.0, 20.0)
    simulate(plant, integral, PUMA_Q0, qd0, duration=0.2)
    assert np.any(integral.integral != 0)
    integral.reset()
    np.testing.assert_array_equal(integral.integral, np.zeros(6))


def test_integral_is_clamped_against_windup():
    robot = puma()
    path, qd0 = helix_case(robot, PUMA_Q0, [1.0, 0.0, 0.0])
    plant = RigidBodyPlant(models.with_payload(robot, 5.0, COM))
    ctrl = IntegralScrewTrackingController(robot, path, 100.0, 20.0, ki=400.0, integral_limit=0.5)
    simulate(plant, ctrl, PUMA_Q0, qd0, duration=1.0)
    assert ctrl.windup_steps > 0
    assert np.all(np.abs(ctrl.ki * ctrl.integral) <= 0.5 + 1e-12)


# ------------------------------------------------------------ on MuJoCo
@pytest.mark.parametrize(
    ("name", "mass"),
    [("puma560", 5.0), ("ur5", 2.0)],
)
@pytest.mark.slow
def test_mujoco_payload_offset_removed(name, mass):
    pytest.importorskip("mujoco")
    from chasles.sim.plants import mujoco as mujoco_plants

    if name == "puma560":
        robot, q0, axis = puma(), PUMA_Q0, [1.0, 0.0, 0.0]
    else:
        robot, q0, axis = ur5(), UR5_Q0, [0.0, 1.0, 0.0]
    path, qd0 = helix_case(robot, q0, axis)
    plant = mujoco_plants.MujocoPlant(models.with_payload(robot, mass, COM), timestep=1e-3, substeps=4)
    laws = {
        "tracking": control.ScrewTrackingController(robot, path, kp=100.0, kv=20.0),
        "adaptive": AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, gamma=20.0),
        "integral": IntegralScrewTrackingController(robot, path, 100.0, 20.0),
    }
    errors = {}
    for label, ctrl in laws.items():
        res = simulate(plant, ctrl, q0, qd0, duration=6.0, control_period=1e-3)
        assert res.ok, res.message
        errors[label] = tracking_errors(res, path)
    assert 14.0 <= errors["tracking"][0] / mass <= 35.0, errors  # the offset: largest error, mm per kg
    assert errors["adaptive"][0] < 0.5 and errors["adaptive"][1] < 0.1, errors
    assert errors["integral"][0] < errors["tracking"][0] / 3, errors
    mass_estimate = laws["adaptive"].estimate.mass
    assert abs(mass_estimate - mass) < 0.05 * mass, mass_estimate


# -------------------------------------------------------- identification
def test_rocking_path_twists_are_the_derivatives_of_its_poses():
    from chasles.motion import RockingPath

    g0 = se3.exp(np.array([0.1, -0.2, 0.3, 0.4, 0.1, 0.5]))
    path = RockingPath(g0, se3.screw([1, 0, 0], g0[:3, 3]), se3.screw([0, 1, 0], g0[:3, 3]), (0.8, 0.6), (0.3, 0.47))
    np.testing.assert_allclose(path.pose(0.0), g0, atol=1e-15)
    h = 1e-6
    for t in (0.0, 0.7, 2.3):
        dg = (path.pose(t + h) - path.pose(t - h)) / (2 * h)
        np.testing.assert_allclose(path.twist(t), se3.vee(dg @ se3.inverse(path.pose(t))), atol=1e-8)
        np.testing.assert_allclose(path.twist_rate(t), (path.twist(t + h) - path.twist(t - h)) / (2 * h), atol=1e-7)
    with pytest.raises(ValueError, match="frequency must be two positive numbers"):
        RockingPath(g0, np.zeros(6), np.zeros(6), (0.1, 0.1), (0.0, 1.0))


@pytest.mark.slow
def test_payload_identified_on_a_persistently_exciting_path():
    """UR5 on MuJoCo rocking +-0.7 rad about two horizontal axes through the tool (0.3 and 0.47 Hz), 2 kg.

    (+-0.8 rad drives wrist 1 past its 3.2 rad/s limit.)
    """
    pytest.importorskip("mujoco")
    from chasles.motion import RockingPath
    from chasles.sim.plants import mujoco as mujoco_plants

    robot = ur5()
    g0 = robot.fk(UR5_Q0)
    point = g0[:3, 3]
    path = RockingPath(g0, se3.screw([1, 0, 0], point), se3.screw([0, 1, 0], point), (0.7, 0.7), (0.3, 0.47))
    mass, com = 2.0, np.array([0.02, -0.01, 0.05])
    plant = mujoco_plants.MujocoPlant(models.with_payload(robot, mass, com), timestep=1e-3, substeps=4)
    ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, gamma=20.0)
    qd0 = np.linalg.solve(robot.jacobian(UR5_Q0), path.twist(0.0))
    res = simulate(plant, ctrl, UR5_Q0, qd0, duration=12.0, control_period=1e-3)
    assert res.ok, res.message
    est = ctrl.estimate
    assert abs(est.mass - mass) < 0.05 * mass, est.mass
    assert np.linalg.norm(est.com - com) < 5e-3, est.com - com
    assert tracking_errors(res, path)[0] < 0.5


@pytest.mark.slow
def test_friction_columns_reduce_the_error_of_unmodelled_coulomb_friction():
    """PUMA on MuJoCo with its published Coulomb friction in the plant only, 1 kg payload, helix."""
    pytest.importorskip("mujoco")
    from chasles.sim.plants import mujoco as mujoco_plants

    robot = puma()
    path, qd0 = helix_case(robot, PUMA_Q0, [1.0, 0.0, 0.0])
    truth = models.with_payload(robot, 1.0, COM).replace(coulomb=models.puma560().coulomb)
    plant = mujoco_plants.MujocoPlant(truth, timestep=1e-3, substeps=4)
    errors = {}
    for adapt_friction in (False, True):
        ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, gamma=10.0, adapt_friction=adapt_friction)
        res = simulate(plant, ctrl, PUMA_Q0, qd0, duration=4.0, control_period=1e-3)
        assert res.ok, res.message
        errors[adapt_friction] = tracking_errors(res, path)
        assert np.all(ctrl.theta[10:] >= 0.0)  # friction estimates stay non-negative
    assert errors[True][0] < 0.3 * errors[False][0], errors


@pytest.mark.slow
@pytest.mark.parametrize("limited", [False, True])
def test_adaptation_stays_bounded_under_noise_torque_limits_and_250_hz(limited):
    """UR5 on the rigid-body plant, rocking, 2 kg, 250 Hz, sensor noise, 20 s; with torque limits that bite.

    The limits are the UR5's on joints 1, 4-6 and 24 and 28 N m on joints 2 and 3, just below the peaks
    (25 and 29 N m) that this motion asks for: the law clips to them and does not adapt on a clipped step.
    """
    robot = ur5()
    g0 = robot.fk(UR5_Q0)
    from chasles.motion import RockingPath

    path = RockingPath(g0, se3.screw([1, 0, 0], g0[:3, 3]), se3.screw([0, 1, 0], g0[:3, 3]), (0.8, 0.8), (0.3, 0.47))
    qd0 = np.linalg.solve(robot.jacobian(UR5_Q0), path.twist(0.0))
    limits = [150.0, 24.0, 28.0, 28.0, 28.0, 28.0] if limited else None
    ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, gamma=20.0, torque_limits=limits, record=True)
    plant = RigidBodyPlant(models.with_payload(robot, 2.0, COM))
    # This motion takes wrist 1 to 3.23 rad/s against its 3.2 rad/s limit: the test is of the estimator
    # under noise, clipping and a slow rate, so the run is not stopped at the velocity limit.
    res = simulate(
        plant,
        ctrl,
        UR5_Q0,
        qd0,
        duration=20.0,
        control_period=4e-3,
        noise=(1e-4, 1e-3),
        rng=1,
        stop_at_velocity_limits=False,
    )
    assert res.ok, res.message
    masses = np.array([theta[0] for t, theta in ctrl.history if t > 2.0])
    coms = np.array([theta[1:4] / theta[0] for t, theta in ctrl.history if t > 2.0])
    if limited:  # saturation perturbs the estimate, but it stays bounded and near the truth
        assert ctrl.saturated_steps > 10
        assert np.max(np.abs(masses - 2.0)) < 0.4
        assert np.max(np.linalg.norm(coms - COM, axis=1)) < 0.05
    else:
        assert np.max(np.abs(masses - 2.0)) < 0.1  # 5 %
        assert np.max(np.linalg.norm(coms - COM, axis=1)) < 0.02
        assert tracking_errors(res, path)[0] < 1.0  # mm


@pytest.mark.slow
def test_adapting_every_link_also_removes_the_offset():
    """adapt="all" (60 parameters), PUMA on MuJoCo, helix, 2 kg unknown: the offset goes, estimates stay consistent.

    Along the helix the payload's effect is shared among the links' parameters (the last link's change is not
    the payload): tracking, not identification.
    """
    pytest.importorskip("mujoco")
    from chasles.sim.plants import mujoco as mujoco_plants

    robot = puma()
    path, qd0 = helix_case(robot, PUMA_Q0, [1.0, 0.0, 0.0])
    plant = mujoco_plants.MujocoPlant(models.with_payload(robot, 2.0, COM), timestep=1e-3, substeps=4)
    ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, adapt="all", gamma=20.0)
    res = simulate(plant, ctrl, PUMA_Q0, qd0, duration=6.0, control_period=1e-3)
    assert res.ok, res.message
    position, orientation = tracking_errors(res, path)
    assert position < 0.2 and orientation < 0.02, (position, orientation)
    for body in ctrl._bodies:
        lam = np.linalg.eigvalsh(_pseudo_inertia(ctrl.theta[body.start : body.start + 10], body.length))
        assert lam[0] >= body.low * (1 - 1e-9) and lam.sum() <= body.total * (1 + 1e-12)


def test_singular_jacobian_raises_or_damps():
    from chasles.errors import SingularConfigurationError

    robot = puma()
    path, _ = helix_case(robot, PUMA_Q0, [1.0, 0.0, 0.0])
    q = np.array(PUMA_Q0)
    q[4] = 0.0  # the wrist singularity: joints 4 and 6 aligned
    for method in ("compiled", "numpy"):
        ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, method=method)
        with pytest.raises(SingularConfigurationError, match="near-singular"):
            ctrl.torque(0.0, q, np.zeros(6))
        damped = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, method=method, singularity="damped")
        assert np.all(np.isfinite(damped.torque(0.0, q, np.zeros(6))))
        assert damped.diagnostics.damped_steps == 1


def test_continuous_control_is_refused_with_a_clear_error():
    robot = puma()
    path, qd0 = helix_case(robot, PUMA_Q0, [1.0, 0.0, 0.0])
    ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0)
    with pytest.raises(ValueError, match="t must not decrease"):
        simulate(RigidBodyPlant(robot), ctrl, PUMA_Q0, qd0, duration=0.05, control_period=None)


# ------------------------------------- the compiled step with every rule active
GUARDED_LIMITS = [12.4, 56.0, 18.5, 5.0, 5.0, 5.0]  # N m: joints 1-3 saturate on some steps of the run below


def guarded_run(method, adapt, friction, duration=0.25):
    """A closed loop with a 3 kg payload error, saturating torque limits, the deadzone, max_rate and projection."""
    robot = puma()
    path, qd0 = helix_case(robot, PUMA_Q0, [1.0, 0.0, 0.0])
    plant = RigidBodyPlant(models.with_payload(robot, 3.0, COM))
    ctrl = AdaptiveScrewTrackingController(
        robot, path, 100.0, 20.0, adapt=adapt, gamma=30.0, method=method, max_rate=8.0, deadzone=0.38,
        torque_limits=GUARDED_LIMITS, adapt_friction=friction, record=True,
    )  # fmt: skip
    q0 = PUMA_Q0 + np.array([0.03, -0.02, 0.02, 0.0, 0.02, 0.0])  # off the path: |s| ~ 0.3-0.45 rad/s
    res = simulate(plant, ctrl, q0, qd0, duration=duration, control_period=1e-3)
    assert res.ok
    return ctrl, res


@pytest.mark.slow
@pytest.mark.parametrize(("adapt", "friction"), [("payload", False), ("all", True)])
def test_compiled_step_equals_numpy_with_limits_deadzone_rate_limit_and_projection(adapt, friction):
    (slow, res_n), (fast, res_f) = (guarded_run(method, adapt, friction) for method in ("numpy", "compiled"))
    np.testing.assert_allclose(res_f.tau, res_n.tau, rtol=0, atol=1e-10 * np.abs(res_n.tau).max())
    assert len(fast.history) == len(slow.history) == slow.diagnostics.steps
    for (tf, th_f), (tn, th_n) in zip(fast.history, slow.history, strict=True):
        assert tf == tn
        np.testing.assert_allclose(th_f, th_n, rtol=0, atol=1e-10 * max(1.0, np.abs(th_n).max()))
    # every rule acted on some steps, and not on all
    steps = slow.diagnostics.steps
    assert 0 < slow.saturated_steps < steps
    assert 0 < slow.rate_limited_steps < steps
    assert 0 < slow.projected_steps < steps
    held = sum(np.array_equal(a, b) for (_, a), (_, b) in zip(slow.history[:-1], slow.history[1:], strict=True))
    assert held > slow.saturated_steps  # the deadzone held the estimate on further steps
    assert np.all(np.abs(res_f.tau) <= np.array(GUARDED_LIMITS))


@pytest.mark.slow
@pytest.mark.parametrize(("adapt", "friction"), [("payload", False), ("all", True)])
def test_compiled_step_counts_as_numpy(adapt, friction):
    (slow, res_n), (fast, res_f) = (
        guarded_run(method, adapt, friction, duration=0.15) for method in ("numpy", "compiled")
    )
    np.testing.assert_allclose(res_f.tau, res_n.tau, rtol=0, atol=1e-10 * np.abs(res_n.tau).max())
    np.testing.assert_allclose(fast.theta, slow.theta, rtol=0, atol=1e-10 * max(1.0, np.abs(slow.theta).max()))
    assert slow.saturated_steps > 0 and slow.rate_limited_steps > 0 and slow.projected_steps > 0
    for name in ("saturated_steps", "rate_limited_steps", "projected_steps"):
        assert getattr(fast, name) == getattr(slow, name), name
        assert isinstance(getattr(fast, name), int)
    d_f, d_n = fast.diagnostics, slow.diagnostics
    assert (d_f.steps, d_f.damped_steps) == (d_n.steps, d_n.damped_steps)
    np.testing.assert_allclose([d_f.sigma_min, d_f.lowest_sigma_min], [d_n.sigma_min, d_n.lowest_sigma_min], rtol=1e-9)
    assert fast._t_prev == slow._t_prev
    fast.reset()
    assert (fast.saturated_steps, fast.rate_limited_steps, fast.projected_steps, fast.diagnostics.steps) == (0, 0, 0, 0)
    np.testing.assert_array_equal(fast.theta, fast._theta0)


@pytest.mark.slow
def test_compiled_step_with_a_path_written_from_python_and_a_posture_from_the_first_q():
    from chasles.motion import RockingPath

    robot = models.panda()
    q0 = np.array(robot.configurations["qr"])
    g0 = robot.fk(q0)
    path = RockingPath(g0, se3.screw([1, 0, 0], g0[:3, 3]), se3.screw([0, 1, 0], g0[:3, 3]), (0.3, 0.3), (0.3, 0.47))
    plant = RigidBodyPlant(models.with_payload(robot, 1.5, COM))
    runs = {}
    for method in ("numpy", "compiled"):
        ctrl = AdaptiveScrewTrackingController(
            robot, path, 100.0, 20.0, gamma=30.0, method=method, deadzone=0.05, torque_limits=40.0, record=True
        )
        res = simulate(plant, ctrl, q0 + 0.01, np.zeros(7), duration=0.1, control_period=1e-3)
        assert res.ok
        runs[method] = (res.tau, np.array([th for _, th in ctrl.history]), ctrl)
    (tau_n, th_n, c_n), (tau_f, th_f, c_f) = runs["numpy"], runs["compiled"]
    np.testing.assert_allclose(tau_f, tau_n, rtol=0, atol=1e-10 * np.abs(tau_n).max())
    np.testing.assert_allclose(th_f, th_n, rtol=0, atol=1e-10 * max(1.0, np.abs(th_n).max()))
    np.testing.assert_array_equal(c_f.null_space.posture.q_rest, q0 + 0.01)  # taken from the first q, as numpy
    np.testing.assert_array_equal(c_n.null_space.posture.q_rest, q0 + 0.01)
    assert c_f.saturated_steps == c_n.saturated_steps


def test_compiled_step_refuses_bad_input_after_a_good_call():
    robot = puma()
    path, qd0 = helix_case(robot, PUMA_Q0, [1.0, 0.0, 0.0])
    ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0)
    ctrl.torque(0.1, PUMA_Q0, qd0)
    with pytest.raises(ValueError, match="t must be finite"):
        ctrl.torque(np.nan, PUMA_Q0, qd0)
    with pytest.raises(ValueError, match="q must be finite"):
        ctrl.torque(0.2, np.full(6, np.inf), qd0)
    with pytest.raises(ValueError, match="t must not decrease"):
        ctrl.torque(0.05, PUMA_Q0, qd0)
    assert ctrl.diagnostics.steps == 1 and ctrl._t_prev == 0.1
    twin = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0)
    twin.torque(0.1, PUMA_Q0, qd0)
    tau = ctrl.torque(0.2, list(PUMA_Q0), tuple(qd0))  # sequences are converted
    np.testing.assert_array_equal(tau, twin.torque(0.2, PUMA_Q0, qd0))
    np.testing.assert_array_equal(ctrl.theta, twin.theta)


@pytest.mark.slow
def test_compiled_step_projection_equals_the_reference_also_warm_started():
    from chasles._compiled import adaptive_kernels as ak
    from chasles._compiled import regressor_kernels as rk

    rng = np.random.default_rng(11)
    last, work = np.zeros(17), np.empty((14, 4))
    # unrelated bodies one after another (a poor warm start), then one drifting along its boundary (a good one)
    drift = payload_theta(2.0, COM)
    bodies = [rng.normal(size=10) * rng.choice([0.01, 1.0, 5.0]) for _ in range(300)]
    bodies += [drift + 1e-3 * k * rng.normal(size=10) for k in range(100)]
    for theta in bodies:
        length, low, total = 0.3, 0.0, 8.0
        ref, got = theta.copy(), theta.copy()
        moved = rk.project_body(ref, 0, length, low, total)
        if ak._project_body(got, 0, length, low, total, work, last) != moved:  # on the boundary to round-off
            np.testing.assert_allclose(got, theta, rtol=0, atol=1e-13 * max(1.0, np.abs(theta).max()))
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-13 * max(1.0, np.abs(ref).max()))
