"""Controllers on the Puma 560: every law against its closed-loop equation.

Oracles independent of the controllers: the plant's forward dynamics
(``RigidBodyPlant.acceleration``, the compiled fast path, not the numpy
inverse dynamics the controllers use), ``Jdot qd`` by central differences of
``J``, ``scipy.linalg.expm`` / ``logm`` for the exponential and logarithm of
SE(3), ``scipy.spatial.transform.Rotation`` for the rotation-vector chart, and
the closed-form solutions of the linear closed loops (``dV/dt = 0``,
``dV/dt = gain (s - V)``, ...).

All runs start at ``Q0`` (smallest singular value of ``J`` about 0.13, all
joints well inside their limits) and the tests check that the runs stay far
from the singularity threshold.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.spatial.transform import Rotation

from chasles import dynamics, metrics, paths, se3
from chasles.control import (
    SINGULAR_THRESHOLD,
    AcceleratingGeodesicController,
    ComputedTorqueController,
    GeodesicController,
    InverseDynamicsController,
    ScrewTrackingController,
    StabilizedGeodesicController,
    TaskSpaceInverseDynamicsController,
)
from chasles.errors import SingularConfigurationError
from chasles.models import puma560
from chasles.plants import RigidBodyPlant
from chasles.sim.closed_loop import simulate

#: Start configuration: sigma_min(J) ~ 0.13, far from the wrist (q5 = 0) and
#: elbow (q3 = -pi/2) singularities and from every joint limit.
Q0 = np.array([0.2, 0.7, -2.5, 0.3, 0.9, 0.2])
#: Lowest sigma_min(J) we accept along a run meant to be regular.
REGULAR_SIGMA = 0.05
#: Sampling of the continuous-control runs, s.
SAMPLE = 0.01


@pytest.fixture(scope="module")
def robot():
    return puma560()


@pytest.fixture(scope="module")
def plant(robot):
    return RigidBodyPlant(robot)


# ------------------------------------------------------------------ oracles
def hat(s):
    """4x4 matrix of a screw, written out here (not se3.hat)."""
    w, v = s[:3], s[3:]
    return np.array([[0, -w[2], w[1], v[0]], [w[2], 0, -w[0], v[1]], [-w[1], w[0], 0, v[2]], [0, 0, 0, 0.0]])


def vee(S):
    return np.array([S[2, 1], S[0, 2], S[1, 0], S[0, 3], S[1, 3], S[2, 3]])


def expm_pose(s, g0):
    """``exp(s) g0`` by scipy's matrix exponential."""
    return scipy.linalg.expm(hat(s)) @ g0


def logm_screw(g):
    """``log(g)`` as a screw by scipy's matrix logarithm (rotation angle < pi)."""
    return vee(np.real(scipy.linalg.logm(g)))


def jdot_qd(robot, q, qd, h=1e-6):
    """``Jdot qd = d/dt J(q(t)) qd`` by central differences of J along qd."""
    return (robot.jacobian(q + h * qd) - robot.jacobian(q - h * qd)) @ qd / (2 * h)


def closed_loop_twist_rate(plant, ctrl, t, q, qd):
    """``dV/dt = J qdd + Jdot qd`` with ``qdd`` from the plant's forward dynamics."""
    tau = ctrl.torque(t, q, qd)
    qdd = plant.acceleration(q, qd, tau)
    return plant.robot.jacobian(q) @ qdd + jdot_qd(plant.robot, q, qd)


def start_pose(robot):
    return robot.fk(Q0)


def demo_paths(robot):
    """A line, a circle and a helix from the tool pose at Q0 (speeds ~0.1 m/s)."""
    g0 = start_pose(robot)
    p0 = g0[:3, 3]
    return {
        "line": paths.line(g0, direction=[0.3, -1.0, 0.5], speed=0.1),
        "circle": paths.circle(g0, centre=p0 + [-0.1, 0.05, 0.0], axis=[0.0, 0.0, 1.0], rate=0.5),
        "helix": paths.helix(g0, point=p0 + [-0.1, 0.05, 0.0], axis=[0.0, 0.0, 1.0], pitch=0.05, rate=0.5),
    }


def qd_for(robot, q, twist):
    return np.linalg.solve(robot.jacobian(q), twist)


def random_states(robot, rng, count, spread=0.3, speed=0.8):
    """Regular states near Q0: (q, qd) with sigma_min(J) > REGULAR_SIGMA."""
    out = []
    while len(out) < count:
        q = Q0 + rng.uniform(-spread, spread, 6)
        if robot.smallest_singular_value(q) > REGULAR_SIGMA and robot.within_limits(q):
            out.append((q, rng.normal(scale=speed, size=6)))
    return out


def assert_regular_run(res):
    assert res.status == "ok", res.message
    assert res.sigma_min.min() > REGULAR_SIGMA


# ------------------------------------------------------ the geodesic laws
@pytest.mark.slow
@pytest.mark.parametrize("kind", ["line", "circle", "helix"])
def test_geodesic_law_keeps_initial_twist_and_moves_on_its_screw(robot, kind):
    path = demo_paths(robot)[kind]
    s = path.screw
    g0 = start_pose(robot)
    res = simulate(
        robot, GeodesicController(robot), Q0, qd_for(robot, Q0, s), 1.5, control_period=None, sample_period=SAMPLE
    )
    assert_regular_run(res)
    assert len(res.t) == 151
    np.testing.assert_allclose(res.twists, np.broadcast_to(s, res.twists.shape), rtol=0, atol=1e-8)
    expected = np.array([expm_pose(t * s, g0) for t in res.t])
    np.testing.assert_allclose(res.poses, expected, rtol=0, atol=1e-8)


def test_stabilized_law_twist_error_decays_at_the_gain(robot):
    s = demo_paths(robot)["helix"].screw
    rng = np.random.default_rng(41)
    delta = rng.normal(size=6)
    delta *= 0.2 * np.linalg.norm(s) / np.linalg.norm(delta)
    gain = 4.0
    ctrl = StabilizedGeodesicController(robot, s, gain)
    res = simulate(robot, ctrl, Q0, qd_for(robot, Q0, s + delta), 1.5, control_period=None, sample_period=SAMPLE)
    assert_regular_run(res)
    err = np.linalg.norm(res.twists - s, axis=1)
    assert err[-1] / err[0] < np.exp(-5.9)  # six time constants
    slope = np.polyfit(res.t, np.log(err), 1)[0]
    assert slope == pytest.approx(-gain, rel=0.01)
    # The linear closed loop solved in closed form: V - s = exp(-gain t) delta.
    np.testing.assert_allclose(res.twists - s, np.exp(-gain * res.t)[:, None] * delta, rtol=0, atol=1e-9)


@pytest.mark.slow
def test_accelerating_law_from_rest_speeds_up_uniformly(robot):
    s = demo_paths(robot)["helix"].screw
    a, gain = 0.8, 3.0
    ctrl = AcceleratingGeodesicController(robot, s, acceleration=a, gain=gain)
    res = simulate(robot, ctrl, Q0, np.zeros(6), 1.5, control_period=None, sample_period=SAMPLE)
    assert_regular_run(res)
    expected = a * res.t[:, None] * s
    moving = res.t > 0
    rel = np.linalg.norm(res.twists - expected, axis=1)[moving] / np.linalg.norm(expected[moving], axis=1)
    assert rel.max() < 1e-8
    g0 = start_pose(robot)
    poses = np.array([expm_pose(0.5 * a * t * t * s, g0) for t in res.t])
    np.testing.assert_allclose(res.poses, poses, rtol=0, atol=1e-8)
    # The path object for this motion agrees with the run.
    path = paths.accelerating(g0, s, a)
    assert metrics.position_error(res, path).max() < 1e-5  # mm
    assert metrics.twist_error(res, path).max() < 1e-8


# ----------------------------------------------------------------- friction
def test_friction_in_plant_and_model_is_cancelled_exactly(robot, plant):
    """puma560() has viscous and Coulomb friction; the law cancels the model's."""
    assert np.all(robot.viscous > 0) and np.all(robot.coulomb > 0)
    rng = np.random.default_rng(3)
    s = demo_paths(robot)["helix"].screw
    for q, qd in random_states(robot, rng, 6):
        for friction in (True, False):
            ctrl = StabilizedGeodesicController(robot, s, 5.0, friction=friction)
            dV = closed_loop_twist_rate(plant, ctrl, 0.0, q, qd)
            law = 5.0 * (s - robot.jacobian(q) @ qd)
            # Not cancelled: the closed loop is off by exactly -J A^-1 F(qd).
            missing = (
                0.0
                if friction
                else robot.jacobian(q)
                @ np.linalg.solve(dynamics.mass_matrix(robot, q), dynamics.friction_torque(robot, qd))
            )
            np.testing.assert_allclose(dV, law - missing, rtol=0, atol=1e-8 * (1 + np.abs(law).max()))
            if not friction:
                assert np.linalg.norm(missing) > 0.1  # the friction is not a negligible effect


def test_viscous_friction_in_plant_only_gives_predicted_twist_offset(robot):
    """Model without friction, plant with viscous friction mu qd.

    The closed loop is ``dV/dt = gain (s - V) - J A^-1 mu qd``, so after a few
    time constants the twist error settles at the quasi-static offset
    ``-J A^-1 mu qd / gain``; it lags that offset by ``1 / gain`` while the
    arm moves, a relative difference of about ``|d offset/dt| / (gain |offset|)``,
    under 1 % here (measured 0.95 %), so 3 % is asserted.
    """
    plant_robot = robot.replace(coulomb=np.zeros(6))
    model = robot.replace(viscous=np.zeros(6), coulomb=np.zeros(6))
    path = demo_paths(robot)["helix"]
    s, gain = path.screw, 20.0
    ctrl = StabilizedGeodesicController(model, s, gain)
    res = simulate(plant_robot, ctrl, Q0, qd_for(robot, Q0, s), 1.0, control_period=None, sample_period=SAMPLE)
    assert_regular_run(res)
    offset = np.array(
        [
            -robot.jacobian(q) @ np.linalg.solve(dynamics.mass_matrix(plant_robot, q), plant_robot.viscous * qd) / gain
            for q, qd in zip(res.q, res.qd, strict=True)
        ]
    )
    settled = res.t >= 0.3
    err = res.twists - s
    size = np.linalg.norm(err[settled], axis=1)
    rel = np.linalg.norm(err[settled] - offset[settled], axis=1) / np.linalg.norm(offset[settled], axis=1)
    print(
        f"\nviscous friction in the plant only (gain {gain}): settled twist error {size.min():.4g}..{size.max():.4g}"
        f" (|s| = {np.linalg.norm(s):.3g}); quasi-static prediction matches to {rel.max():.2%}"
    )
    assert size.min() > 0.02  # a real effect: ~10 % of |s|
    assert rel.max() < 0.03


def test_coulomb_friction_in_plant_only_sticks_joints(robot):
    """Model without friction, plant with the Puma's Coulomb friction (1 kHz hold).

    Joint 1's Coulomb torque (26 N m) needs a twist error of about
    ``coulomb / (gain A_11) ~ 0.3`` before the law pushes through it, far more
    than the commanded joint speeds (<= 0.3 rad/s): joints stall (stick-slip at a
    few mrad/s) and the twist error stays of the order of the commanded twist
    itself (measured 0.41 for |s| = 0.6). Measured, reported.
    """
    model = robot.replace(viscous=np.zeros(6), coulomb=np.zeros(6))
    path = demo_paths(robot)["helix"]
    s, gain = path.screw, 20.0
    qd0 = qd_for(robot, Q0, s)
    res = simulate(robot, StabilizedGeodesicController(model, s, gain), Q0, qd0, 1.0, control_period=1e-3)
    assert res.status == "ok", res.message
    err = np.linalg.norm(res.twists - s, axis=1)
    settled = res.t >= 0.3
    # Stalled: crawling (stick-slip at the 1 kHz hold) at under 10 % of the commanded speed.
    stuck = np.abs(res.qd[settled]).mean(axis=0) < 0.1 * np.abs(qd0)
    print(
        f"\nCoulomb + viscous friction in the plant only (gain {gain}): settled twist error "
        f"{err[settled].mean():.3g} (|s| = {np.linalg.norm(s):.3g}); stalled joints {np.flatnonzero(stuck).tolist()}"
    )
    assert stuck[0] and stuck[2]  # waist and elbow stall although commanded to move
    assert abs(qd0[0]) > 0.03 and abs(qd0[2]) > 0.1
    assert err[settled].min() > 0.3 * np.linalg.norm(s)


# ------------------------------------------------------------ screw tracking
def pose_errors(res, path):
    return np.array(
        [np.linalg.norm(logm_screw(path.pose(t) @ np.linalg.inv(g))) for t, g in zip(res.t, res.poses, strict=True)]
    )


@pytest.mark.slow
def test_screw_tracking_converges_to_the_path_from_a_displaced_start(robot):
    """Pose displaced, twist matched; kv = 50, kp = 400: roots -10 and -40 of
    ``r^2 + kv r + kp`` (the linearised error, ``ad(V_d)`` being small at
    |omega_d| = 0.5 rad/s), slowest time constant tau = 0.1 s. From zero twist
    error ``e(t) = e0 (4/3 exp(-10 t) - 1/3 exp(-40 t))``: after 10 tau the
    error is 6e-5 e0, 5e-7 for the e0 ~ 8e-3 here.
    """
    path = demo_paths(robot)["helix"]
    kv, kp, tau = 50.0, 400.0, 0.1
    ctrl = ScrewTrackingController(robot, path, kp=kp, kv=kv)
    q_start = Q0 + 0.003 * np.array([1, -1, 1, -1, 1, -1])
    qd_start = qd_for(robot, q_start, path.twist(0.0))
    res = simulate(robot, ctrl, q_start, qd_start, 1.2, control_period=None, sample_period=SAMPLE)
    assert_regular_run(res)
    err = pose_errors(res, path)
    assert err[0] > 5e-3
    late = res.t >= 10 * tau - 1e-9
    assert err[late].max() < 1e-6
    slope = np.polyfit(res.t[res.t >= 3 * tau], np.log(err[res.t >= 3 * tau]), 1)[0]
    assert slope == pytest.approx(-10.0, rel=0.1)
    # The displaced start does not end on a parallel helix: the twist error goes too.
    assert metrics.twist_error(res, path)[late].max() < 1e-5


@pytest.mark.slow
def test_stabilized_law_after_a_displacement_settles_on_a_parallel_helix(robot):
    """What ScrewTracking fixes: twist feedback alone leaves the pose error."""
    path = demo_paths(robot)["helix"]
    q_start = Q0 + 0.004 * np.array([1, -1, 1, -1, 1, -1])
    ctrl = StabilizedGeodesicController(robot, path.screw, 15.0)
    res = simulate(robot, ctrl, q_start, None, 1.0, control_period=None, sample_period=SAMPLE)
    assert_regular_run(res)
    assert metrics.twist_error(res, path)[-1] < 1e-5
    assert pose_errors(res, path)[-1] > 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("timing", paths.TIMINGS)
def test_tracked_pose_to_pose_ends_at_the_goal_at_rest(robot, timing):
    g0 = start_pose(robot)
    g1 = expm_pose(np.array([0.3, -0.2, 0.4, 0.05, 0.08, -0.06]), g0)
    path = paths.pose_to_pose(g0, g1, 1.0, timing=timing)
    ctrl = ScrewTrackingController(robot, path, kp=225.0, kv=30.0)
    res = simulate(robot, ctrl, Q0, None, 1.2, control_period=None, sample_period=SAMPLE)
    assert_regular_run(res)
    end = res.t >= 1.0 - 1e-9
    np.testing.assert_allclose(res.poses[end], np.broadcast_to(g1, res.poses[end].shape), rtol=0, atol=1e-8)
    np.testing.assert_allclose(res.twists[end], 0.0, atol=1e-8)
    np.testing.assert_allclose(res.qd[-1], 0.0, atol=1e-7)


def test_screw_tracking_with_kp_zero_is_the_stabilized_law(robot):
    rng = np.random.default_rng(5)
    path = demo_paths(robot)["helix"]
    kv = 7.0
    track = ScrewTrackingController(robot, path, kp=0.0, kv=kv)
    stab = StabilizedGeodesicController(robot, path.screw, kv)
    for q, qd in random_states(robot, rng, 8):
        t = rng.uniform(0, 3)
        tau = stab.torque(t, q, qd)
        np.testing.assert_allclose(track.torque(t, q, qd), tau, rtol=0, atol=1e-12 * (1 + np.abs(tau).max()))


# ---------------------------------------------------- tensor vs fast method
def twist_laws(robot):
    """(name, factory(method=...)) for every law that accepts ``method``."""
    hx = demo_paths(robot)["helix"]
    p2p = paths.pose_to_pose(hx.start_pose, hx.pose(1.0), 2.0)
    s = hx.screw
    return {
        "geodesic": lambda **o: GeodesicController(robot, **o),
        "stabilized": lambda **o: StabilizedGeodesicController(robot, s, 4.0, **o),
        "accelerating": lambda **o: AcceleratingGeodesicController(robot, s, 0.7, 3.0, **o),
        "tracking": lambda **o: ScrewTrackingController(robot, p2p, 100.0, 20.0, **o),
        "task_space": lambda **o: TaskSpaceInverseDynamicsController(robot, p2p, 100.0, 20.0, **o),
    }


@pytest.mark.parametrize("law", ["geodesic", "stabilized", "accelerating", "tracking", "task_space"])
def test_tensor_method_agrees_with_fast_path(robot, law):
    make = twist_laws(robot)[law]
    fast, tensor = make(method="compiled"), make(method="tensor")
    rng = np.random.default_rng(11)
    worst = 0.0
    for q, qd in random_states(robot, rng, 10):
        t = rng.uniform(0, 2)
        a, b = fast.torque(t, q, qd), tensor.torque(t, q, qd)
        worst = max(worst, np.abs(a - b).max() / max(1.0, np.abs(a).max()))
    assert worst < 1e-10


# -------------------------------------------------- closed-loop equations
@pytest.mark.parametrize("law", ["geodesic", "stabilized", "accelerating", "tracking"])
def test_closed_loop_equation_of_each_twist_law(robot, plant, law):
    """dV/dt from the plant's forward dynamics equals the law's closed loop."""
    hx = demo_paths(robot)["helix"]
    p2p = paths.pose_to_pose(hx.start_pose, hx.pose(1.0), 2.0, timing="quintic")
    s = hx.screw
    lam, a, kp, kv = 4.0, 0.7, 100.0, 20.0

    def expected(t, q, qd):
        V, g = robot.jacobian(q) @ qd, robot.fk(q)
        if law == "geodesic":
            return np.zeros(6)
        if law == "stabilized":
            return lam * (s - V)
        if law == "accelerating":
            return a * s + lam * (a * t * s - V)
        # dV_d/dt by central differences of the path's twist; log by scipy.
        h = 1e-6
        dVd = (p2p.twist(t + h) - p2p.twist(t - h)) / (2 * h)
        return dVd + kv * (p2p.twist(t) - V) + kp * logm_screw(p2p.pose(t) @ np.linalg.inv(g))

    ctrl = {
        "geodesic": GeodesicController(robot),
        "stabilized": StabilizedGeodesicController(robot, s, lam),
        "accelerating": AcceleratingGeodesicController(robot, s, a, lam),
        "tracking": ScrewTrackingController(robot, p2p, kp, kv),
    }[law]
    rng = np.random.default_rng(17)
    for q, qd in random_states(robot, rng, 8):
        t = rng.uniform(0.1, 1.9)
        want = expected(t, q, qd)
        got = closed_loop_twist_rate(plant, ctrl, t, q, qd)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-7 * (1 + np.abs(want).max()))


def chart(g, R0):
    """(p, phi): tool origin and rotation vector of R R0' (scipy)."""
    return np.concatenate([g[:3, 3], Rotation.from_matrix(g[:3, :3] @ R0.T).as_rotvec()])


def test_closed_loop_equation_of_task_space_inverse_dynamics(robot, plant):
    """xdd = xdd_d + kv (xd_d - xd) + kp (x_d - x) in the chart x = (p, phi).

    Chart derivatives by central differences along q(tau) = q + tau qd + tau^2/2 qdd
    (exact to second order at tau = 0) and along the path in time; step 2e-4:
    truncation ~ h^2 |x''''| ~ 1e-7, rounding ~ eps/h^2 ~ 1e-8.
    """
    hx = demo_paths(robot)["helix"]
    path = paths.pose_to_pose(hx.start_pose, hx.pose(1.0), 2.0, timing="quintic")
    kp, kv = 100.0, 20.0
    ctrl = TaskSpaceInverseDynamicsController(robot, path, kp, kv)
    R0 = path.pose(0.0)[:3, :3]
    h = 2e-4
    rng = np.random.default_rng(19)
    for q, qd in random_states(robot, rng, 6, spread=0.15):
        t = rng.uniform(0.2, 1.8)
        qdd = plant.acceleration(q, qd, ctrl.torque(t, q, qd))
        xs = [chart(robot.fk(q + u * qd + 0.5 * u * u * qdd), R0) for u in (-h, 0.0, h)]
        xd, xdd = (xs[2] - xs[0]) / (2 * h), (xs[2] - 2 * xs[1] + xs[0]) / h**2
        ds = [chart(path.pose(t + u), R0) for u in (-h, 0.0, h)]
        xd_d, xdd_d = (ds[2] - ds[0]) / (2 * h), (ds[2] - 2 * ds[1] + ds[0]) / h**2
        want = xdd_d + kv * (xd_d - xd) + kp * (ds[1] - xs[1])
        np.testing.assert_allclose(xdd, want, rtol=0, atol=1e-5 * (1 + np.abs(want).max()))


def on_path_state(robot, path, q_star):
    """The joint state realising ``path`` at t = 0 when ``path`` starts at fk(q_star)."""
    qd = np.linalg.solve(robot.jacobian(q_star), path.twist(0.0))
    qdd = np.linalg.solve(robot.jacobian(q_star), path.twist_rate(0.0) - jdot_qd(robot, q_star, qd))
    return qd, qdd


@pytest.mark.parametrize("kind", ["helix", "accelerating"])
def test_closed_loop_equations_of_joint_space_baselines(robot, plant, kind):
    """ComputedTorque: on the path, dV/dt = dV_d/dt. InverseDynamics:
    qdd = qdd_d + kv (qd_d - qd) + kp (q_d - q) near the path."""
    rng = np.random.default_rng(23)
    kp, kv = 100.0, 20.0
    for q_star, _ in random_states(robot, rng, 4):
        g = robot.fk(q_star)
        s = se3.screw(rng.normal(size=3), g[:3, 3] + rng.normal(scale=0.1, size=3), 0.03) * 0.5
        path = (
            paths.helix(g, point=g[:3, 3] - 0.1, axis=[0, 0, 1], pitch=0.04, rate=0.5)
            if kind == "helix"
            else paths.accelerating(g, s, 0.9)
        )
        qd_d, qdd_d = on_path_state(robot, path, q_star)
        # Computed torque, on the path.
        ct = ComputedTorqueController(robot, path, q_guess=q_star)
        dV = closed_loop_twist_rate(plant, ct, 0.0, q_star, qd_d)
        np.testing.assert_allclose(dV, path.twist_rate(0.0), rtol=0, atol=1e-7)
        # Inverse dynamics with PD, off the path.
        q = q_star + rng.normal(scale=0.01, size=6)
        qd = qd_d + rng.normal(scale=0.1, size=6)
        idc = InverseDynamicsController(robot, path, kp=kp, kv=kv, q_guess=q_star)
        qdd = plant.acceleration(q, qd, idc.torque(0.0, q, qd))
        want = qdd_d + kv * (qd_d - qd) + kp * (q_star - q)
        np.testing.assert_allclose(qdd, want, rtol=0, atol=1e-7 * (1 + np.abs(want).max()))


# --------------------------------------------------------------- singularity
WRIST_LAWS = ["geodesic", "stabilized", "accelerating", "tracking", "task_space"]


def wrist_singular(q5):
    q = Q0.copy()
    q[4] = q5
    return q


@pytest.mark.parametrize("law", WRIST_LAWS)
def test_twist_laws_raise_near_the_wrist_singularity(robot, law):
    make = twist_laws(robot)[law]
    q = wrist_singular(1e-4)
    sigma = np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1]
    assert sigma < SINGULAR_THRESHOLD
    with pytest.raises(SingularConfigurationError, match="near-singular") as info:
        make().torque(0.5, q, np.full(6, 0.1))
    assert info.value.sigma_min == pytest.approx(sigma, rel=1e-9)
    assert info.value.sigma_min < SINGULAR_THRESHOLD
    # Exactly singular (q5 = 0) too.
    with pytest.raises(SingularConfigurationError):
        make().torque(0.5, wrist_singular(0.0), np.full(6, 0.1))


@pytest.mark.parametrize("law", WRIST_LAWS)
def test_damped_mode_gives_finite_torques_and_counts_damped_steps(robot, law):
    make = twist_laws(robot)[law]
    ctrl = make(singularity="damped")
    tensor = make(singularity="damped", method="tensor")
    qd = np.full(6, 0.1)
    singular = [wrist_singular(x) for x in (1e-4, 0.0, -3e-4)]
    for q in [*singular, Q0, Q0 + 0.05]:
        tau = ctrl.torque(0.5, q, qd)
        assert np.all(np.isfinite(tau))
        np.testing.assert_allclose(tensor.torque(0.5, q, qd), tau, rtol=0, atol=1e-9 * (1 + np.abs(tau).max()))
    assert ctrl.diagnostics.steps == 5
    assert ctrl.diagnostics.damped_steps == 3
    assert ctrl.diagnostics.lowest_sigma_min < 1e-12  # q5 = 0 exactly
    assert ctrl.diagnostics.sigma_min == pytest.approx(robot.smallest_singular_value(Q0 + 0.05))
    ctrl.reset()
    assert ctrl.diagnostics.steps == 0 and ctrl.diagnostics.damped_steps == 0


def test_damped_geodesic_run_crosses_the_wrist_singularity(robot):
    """A pure joint-5 motion through q5 = 0: raise mode stops, damped mode goes on."""
    q, qd = wrist_singular(0.1), np.zeros(6)
    qd[4] = -1.0
    res = simulate(robot, GeodesicController(robot), q, qd, 0.3, control_period=1e-3)
    assert res.status == "singular" and "near-singular" in res.message
    assert 0.09 < res.t[-1] < 0.1
    ctrl = GeodesicController(robot, singularity="damped")
    res = simulate(robot, ctrl, q, qd, 0.3, control_period=1e-3)
    assert res.status == "ok", res.message
    assert np.all(np.isfinite(res.tau))
    assert ctrl.diagnostics.damped_steps > 0
    assert res.q[-1, 4] < -0.1  # went through


# ------------------------------------------------------------------ baselines
@pytest.mark.slow
@pytest.mark.parametrize(
    "make",
    [
        lambda r, p: ComputedTorqueController(r, p),
        lambda r, p: InverseDynamicsController(r, p, kp=100.0, kv=20.0),
        lambda r, p: TaskSpaceInverseDynamicsController(r, p, kp=100.0, kv=20.0),
    ],
    ids=["computed_torque", "inverse_dynamics", "task_space"],
)
def test_baselines_track_a_helix_with_a_perfect_model(robot, make):
    """Continuous control, perfect model, start on the path.

    In exact arithmetic every baseline reproduces the path exactly: the only
    errors are the inverse kinematics (tolerance 1e-12 on |log|) and the
    integrator (rtol = atol = 1e-12). The computed torque is open loop, and
    the geodesic flow it reproduces is only marginally stable, so those
    errors may grow, but over 1.5 s at most by a modest factor: 1e-8 m / rad
    (measured: 5e-10 m open loop, 5e-11 m with feedback) is asserted.
    """
    path = demo_paths(robot)["helix"]
    res = simulate(
        robot, make(robot, path), Q0, qd_for(robot, Q0, path.screw), 1.5, control_period=None, sample_period=0.02
    )
    assert_regular_run(res)
    pos, ori = metrics.pose_error(res, path)
    assert pos.max() < 1e-5  # mm, i.e. 1e-8 m
    assert np.radians(ori.max()) < 1e-8
    assert metrics.twist_error(res, path).max() < 1e-8


def test_unreachable_path_ends_the_run_with_ik_failed(robot):
    """A line outwards at 1 m/s leaves the workspace after about 0.1 s."""
    path = paths.line(start_pose(robot), direction=[1.0, 0.0, 0.0], speed=1.0)
    for ctrl in (ComputedTorqueController(robot, path), InverseDynamicsController(robot, path, 100.0, 20.0)):
        res = simulate(robot, ctrl, Q0, qd_for(robot, Q0, path.screw), 1.0, control_period=1e-3)
        assert res.status == "ik_failed"
        assert "inverse kinematics" in res.message and "did not converge" in res.message
        assert 0.05 < res.t[-1] < 0.5
    # A path that starts out of reach fails on the first tick.
    far = np.eye(4)
    far[:3, 3] = [5.0, 0.0, 0.0]
    res = simulate(
        robot, ComputedTorqueController(robot, paths.line(far, direction=[1, 0, 0], speed=0.1)), Q0, None, 0.1
    )
    assert res.status == "ik_failed" and res.message.startswith("t = 0.0000 s")
    assert len(res.t) == 1 and np.all(np.isnan(res.tau[0]))  # the start state is kept, no torque from it


# -------------------------------------------------------------- bad arguments
def test_bad_controller_arguments_raise(robot):
    s = demo_paths(robot)["helix"].screw
    path = demo_paths(robot)["helix"]
    with pytest.raises(ValueError, match="gain must be a finite positive"):
        StabilizedGeodesicController(robot, s, 0.0)
    with pytest.raises(ValueError, match="gain must be a finite positive"):
        StabilizedGeodesicController(robot, s, np.nan)
    with pytest.raises(ValueError, match="twist must have shape"):
        StabilizedGeodesicController(robot, s[:3], 1.0)
    with pytest.raises(ValueError, match="acceleration must be finite"):
        AcceleratingGeodesicController(robot, s, np.inf, 1.0)
    with pytest.raises(ValueError, match="method must be one of"):
        GeodesicController(robot, method="rk")
    with pytest.raises(ValueError, match="singularity must be one of"):
        GeodesicController(robot, singularity="ignore")
    with pytest.raises(ValueError, match="threshold must be a finite positive"):
        GeodesicController(robot, threshold=-1.0)
    with pytest.raises(ValueError, match="kp must be a finite non-negative"):
        ScrewTrackingController(robot, path, kp=-1.0, kv=1.0)
    with pytest.raises(ValueError, match="kv must be a finite positive"):
        ScrewTrackingController(robot, path, kp=1.0, kv=0.0)
    with pytest.raises(ValueError, match="path must have pose"):
        ScrewTrackingController(robot, object(), kp=1.0, kv=1.0)
    with pytest.raises(ValueError, match="path must have pose"):
        ComputedTorqueController(robot, s)
    with pytest.raises(ValueError, match="model must be a SerialRobot"):
        GeodesicController("puma")
    with pytest.raises(ValueError, match="no link inertias"):
        GeodesicController(robot.replace(inertias=None))
    with pytest.raises(ValueError, match=r"q and qd must have shape \(6,\)"):
        GeodesicController(robot).torque(0.0, np.zeros((2, 6)), np.zeros((2, 6)))
    with pytest.raises(ValueError, match="qd must be finite"):
        GeodesicController(robot).torque(0.0, Q0, np.full(6, np.nan))
