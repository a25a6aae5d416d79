"""Geodesic geometry: Christoffel symbols, geodesic acceleration, screw motions of the tool.

The central claim (paper, section 2): integrating ``qdd = geodesic_acceleration(q, qd)``
from ``J(q0) qd0 = s`` moves the tool along ``exp(t s) fk(q0)``.
"""

from __future__ import annotations

import modern_robotics as mr
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from chasles import SingularConfigurationError, se3
from chasles.geometry import (
    christoffel,
    deviation_spectrum,
    geodesic_acceleration,
    pullback_metric,
)

SIX_JOINT_KINDS = ["RRRRRR", "RPHRHR", "HRRPRH", "PRHRRR"]
H = 1e-5  # central-difference step; error ~ h^2 |d^3| / 6 + eps / h ~ 1e-10


def well_conditioned(robot, rng, sigma=0.05, scale=1.5):
    """A random configuration at which J's smallest singular value exceeds ``sigma``."""
    for _ in range(100):
        q = rng.uniform(-scale, scale, robot.n)
        if robot.smallest_singular_value(q) > sigma:
            return q
    raise AssertionError("no well-conditioned configuration found")


def integrate_geodesic(robot, q0, qd0, T, n_eval=31):
    """Integrate qdd = geodesic_acceleration(q, qd) with DOP853; returns (times, q, qd)."""

    def rhs(_t, x):
        n = robot.n
        return np.concatenate([x[n:], geodesic_acceleration(robot, x[:n], x[n:])])

    ts = np.linspace(0.0, T, n_eval)
    sol = solve_ivp(rhs, (0.0, T), np.concatenate([q0, qd0]), method="DOP853", rtol=1e-12, atol=1e-12, t_eval=ts)
    assert sol.success, sol.message
    return sol.t, sol.y[: robot.n].T, sol.y[robot.n :].T


# ------------------------------------------------------------------ Christoffel symbols
@pytest.mark.parametrize("kinds", SIX_JOINT_KINDS)
def test_christoffel_gives_the_finite_difference_geodesic_acceleration(kinds, rng, random_robot):
    # The geodesic keeps V = J(q) qd constant: J qdd + (dJ/dt) qd = 0, so
    # qdd = -J^-1 (dJ/dt) qd must equal -Gamma[qd, qd]. dJ/dt along qd by a
    # central difference of the Jacobian, without any bracket or Gamma.
    # (Replaces a check of the symmetry that christoffel() builds in.)
    robot = random_robot(rng, kinds)
    q = well_conditioned(robot, rng)
    G = christoffel(robot, q)
    assert G.shape == (6, 6, 6)
    for _ in range(3):
        qd = rng.uniform(-1, 1, 6)
        J = robot.jacobian(q, method="numpy")
        dJ = (robot.jacobian(q + H * qd, method="numpy") - robot.jacobian(q - H * qd, method="numpy")) / (2 * H)
        expected = -np.linalg.solve(J, dJ @ qd)
        np.testing.assert_allclose(
            -np.einsum("ijk,j,k->i", G, qd, qd), expected, atol=1e-9 * max(1, np.max(np.abs(expected)))
        )  # achieved ~1e-10
        assert np.max(np.abs(expected)) > 1e-2  # not trivially zero


@pytest.mark.parametrize("kinds", SIX_JOINT_KINDS)
def test_christoffel_is_half_the_derivative_of_later_screws(kinds, rng, random_robot):
    # For j < k, ds_k/dq_j = [s_j, s_k], so 2 Gamma[:, j, k] = J^-1 ds_k/dq_j: checked
    # here with central differences of joint_screws, without any bracket.
    robot = random_robot(rng, kinds)
    q = well_conditioned(robot, rng)
    G = christoffel(robot, q)
    J = robot.joint_screws(q)
    for j in range(6):
        e = np.eye(6)[j]
        dJ = (robot.joint_screws(q + H * e) - robot.joint_screws(q - H * e)) / (2 * H)
        for k in range(j + 1, 6):
            np.testing.assert_allclose(2 * G[:, j, k], np.linalg.solve(J, dJ[:, k]), atol=1e-7)
        # Earlier screws do not depend on later joints.
        np.testing.assert_allclose(dJ[:, : j + 1], 0.0, atol=1e-9)


@pytest.mark.parametrize("kinds", SIX_JOINT_KINDS)
def test_geodesic_acceleration_is_minus_gamma_qd_qd(kinds, rng, random_robot):
    robot = random_robot(rng, kinds)
    for _ in range(3):
        q = well_conditioned(robot, rng)
        qd = rng.uniform(-1, 1, 6)
        G = christoffel(robot, q)
        qdd = geodesic_acceleration(robot, q, qd)
        assert qdd.shape == (6,)
        scale = 1.0 + np.max(np.abs(qdd))
        np.testing.assert_allclose(np.einsum("ijk,j,k->i", G, qd, qd), -qdd, atol=1e-12 * scale)
        # and the fast way solves J qdd = -Jdot qd
        np.testing.assert_allclose(robot.jacobian(q) @ qdd, -robot.jacobian_rate(q, qd) @ qd, atol=1e-12 * scale)


def test_puma_christoffel_and_geodesic_acceleration(puma_like, puma_q0, rng):
    qd = rng.uniform(-1, 1, 6)
    G = christoffel(puma_like, puma_q0)
    np.testing.assert_array_equal(G, np.swapaxes(G, 1, 2))
    np.testing.assert_allclose(
        np.einsum("ijk,j,k->i", G, qd, qd), -geodesic_acceleration(puma_like, puma_q0, qd), atol=1e-12
    )
    # Joint 1's screw is fixed and commutes with nothing else here, so it only appears through brackets.
    assert np.any(G[:, 0, 1:] != 0.0)


@pytest.mark.parametrize("kinds", ["RRRRRR", "RPHRHR"])
def test_tool_acceleration_is_J_times_qdd_plus_gamma(kinds, rng, random_robot):
    # Along any smooth trajectory, dV/dt = J (qdd + Gamma[qd, qd]); with J invertible,
    # dV/dt = 0 if and only if qdd + Gamma[qd, qd] = 0. dV/dt by central differences.
    robot = random_robot(rng, kinds)
    q0 = well_conditioned(robot, rng, sigma=0.1)
    a, b, c = rng.uniform(-0.5, 0.5, (3, 6))

    def q_of(t):
        return q0 + a * t + b * t**2 / 2 + c * t**3 / 6

    def V(t):
        qd = a + b * t + c * t**2 / 2
        return robot.tool_twist(q_of(t), qd)

    for t in (0.0, 0.05, 0.1):
        qd, qdd = a + b * t + c * t**2 / 2, b + c * t
        dV = (V(t + H) - V(t - H)) / (2 * H)
        G = christoffel(robot, q_of(t))
        np.testing.assert_allclose(dV, robot.jacobian(q_of(t)) @ (qdd + np.einsum("ijk,j,k->i", G, qd, qd)), atol=1e-8)


@pytest.mark.parametrize("kinds", ["RRRRRR", "HRRPRH"])
def test_tool_twist_is_constant_along_integrated_geodesics(kinds, rng, random_robot):
    robot = random_robot(rng, kinds)
    q0 = well_conditioned(robot, rng, sigma=0.1)
    qd0 = 0.3 * rng.uniform(-1, 1, 6)
    _, qs, qds = integrate_geodesic(robot, q0, qd0, 0.5, n_eval=6)
    V0 = robot.tool_twist(q0, qd0)
    for q, qd in zip(qs, qds, strict=True):
        np.testing.assert_allclose(robot.tool_twist(q, qd), V0, atol=1e-9)

    # Finite differences of V(t) = J(q(t)) qd(t) on the integrated solution.
    def rhs(_t, x):
        return np.concatenate([x[6:], geodesic_acceleration(robot, x[:6], x[6:])])

    sol = solve_ivp(rhs, (0, 0.5), np.r_[q0, qd0], method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    h = 1e-4  # larger step: the dense output is accurate to ~1e-12, not to round-off
    for t in (0.1, 0.25, 0.4):
        Vp = robot.tool_twist(sol.sol(t + h)[:6], sol.sol(t + h)[6:])
        Vm = robot.tool_twist(sol.sol(t - h)[:6], sol.sol(t - h)[6:])
        np.testing.assert_allclose((Vp - Vm) / (2 * h), 0.0, atol=1e-7)
        # while the joint velocities themselves do change
        assert np.max(np.abs(sol.sol(t)[6:] - qd0)) > 1e-4


# ------------------------------------------------------------------ the central claim
def _follow(robot, q0, s, T):
    """Drive the tool by the geodesic equations from J(q0) qd0 = s; return the achieved poses."""
    J0 = robot.jacobian(q0)
    qd0 = np.linalg.solve(J0, s)
    ts, qs, qds = integrate_geodesic(robot, q0, qd0, T)
    g0 = robot.fk(q0)
    poses = robot.fk(qs)
    ideal = np.stack([se3.exp(t * s) @ g0 for t in ts])
    err = np.max(np.abs(poses - ideal))
    sigma = robot.smallest_singular_value(qs)
    twist_err = np.max(np.abs(robot.tool_twist(qs, qds) - s))
    return ts, poses, err, sigma, twist_err


def test_geodesic_equations_move_the_tool_along_a_line(puma_like, puma_q0):
    v = 0.15 * np.array([0.3, -1.0, 0.4]) / np.linalg.norm([0.3, -1.0, 0.4])  # m/s
    s = np.concatenate([np.zeros(3), v])
    ts, poses, err, sigma, twist_err = _follow(puma_like, puma_q0, s, T=3.0)
    assert err < 1e-8, f"pose error {err:.3g}"
    assert twist_err < 1e-8
    assert np.min(sigma) > 0.05
    # A straight line at constant orientation, 45 cm long.
    g0 = puma_like.fk(puma_q0)
    np.testing.assert_allclose(poses[:, :3, :3], np.broadcast_to(g0[:3, :3], poses[:, :3, :3].shape), atol=1e-8)
    np.testing.assert_allclose(poses[:, :3, 3], g0[:3, 3] + ts[:, None] * v, atol=1e-8)


def test_geodesic_equations_move_the_tool_along_a_circle(puma_like, puma_q0):
    g0 = puma_like.fk(puma_q0)
    axis = np.array([0.9, 0.09, -0.74]) / np.linalg.norm([0.9, 0.09, -0.74])
    perp = np.cross(axis, [0.0, 0.0, 1.0])
    point = g0[:3, 3] + 0.12 * perp / np.linalg.norm(perp)  # a circle of radius 12 cm
    rate = 0.4  # rad/s, 1.2 rad in 3 s
    s = rate * se3.screw(axis, point, 0.0)
    ts, poses, err, sigma, twist_err = _follow(puma_like, puma_q0, s, T=3.0)
    assert err < 1e-8, f"pose error {err:.3g}"
    assert twist_err < 1e-8
    assert np.min(sigma) > 0.05
    # The tool origin stays at one distance from the axis and at one height along it.
    rel = poses[:, :3, 3] - point
    along = rel @ axis
    radius = np.linalg.norm(rel - along[:, None] * axis, axis=1)
    np.testing.assert_allclose(along, along[0], atol=1e-8)
    np.testing.assert_allclose(radius, radius[0], atol=1e-8)
    np.testing.assert_allclose(radius[0], 0.12, atol=1e-12)
    # and the tool frame turns by rate * t about the axis.
    dR = poses[:, :3, :3] @ g0[:3, :3].T
    angle = np.arccos(np.clip((np.trace(dR, axis1=1, axis2=2) - 1) / 2, -1, 1))
    np.testing.assert_allclose(angle, rate * ts, atol=1e-7)


def test_geodesic_equations_move_the_tool_along_a_helix(puma_like, puma_q0):
    g0 = puma_like.fk(puma_q0)
    axis = np.array([-0.65, -0.13, 0.78]) / np.linalg.norm([-0.65, -0.13, 0.78])
    point = g0[:3, 3] + [0.15, -0.13, 0.15]
    p, rate = 0.1, 0.4  # m/rad, rad/s
    s = rate * se3.screw(axis, point, p)
    ts, poses, err, sigma, twist_err = _follow(puma_like, puma_q0, s, T=3.0)
    assert err < 1e-8, f"pose error {err:.3g}"
    assert twist_err < 1e-8
    assert np.min(sigma) > 0.05
    # Advance along the axis is pitch * angle; the distance from the axis is constant.
    rel = poses[:, :3, 3] - point
    along = rel @ axis
    radius = np.linalg.norm(rel - along[:, None] * axis, axis=1)
    np.testing.assert_allclose(along - along[0], p * rate * ts, atol=1e-8)
    np.testing.assert_allclose(radius, radius[0], atol=1e-8)


# ------------------------------------------------------------------ deviation spectrum
def _random_screws(rng):
    yield 0.7 * se3.screw(rng.normal(size=3), rng.uniform(-1, 1, 3), 0.0)  # pitch 0
    yield 1.3 * se3.screw(rng.normal(size=3), rng.uniform(-1, 1, 3), 0.25)  # finite pitch
    yield rng.normal(size=6)  # generic
    yield se3.translation(rng.normal(size=3)) * 2.0  # infinite pitch


def test_deviation_spectrum_is_the_spectrum_of_ad_squared(rng):
    for s in _random_screws(rng):
        A2 = se3.ad(s) @ se3.ad(s)
        eig = deviation_spectrum(s).eigenvalues
        assert eig.shape == (6,)
        w2 = s[:3] @ s[:3]
        np.testing.assert_allclose(np.sort(eig), np.sort([-w2] * 4 + [0.0] * 2), atol=1e-15)
        scale = max(1.0, np.linalg.norm(A2, 2))
        # Each eigenvalue is a root of the characteristic polynomial det(ad^2 - lambda I) ...
        for lam in eig:
            assert abs(np.linalg.det(A2 - lam * np.eye(6))) <= 1e-12 * scale**6
        # ... with the right multiplicities: the power sums tr(A^k) = sum lambda^k (Newton's identities).
        for k in range(1, 7):
            np.testing.assert_allclose(np.trace(np.linalg.matrix_power(A2, k)), np.sum(eig**k), atol=1e-11 * scale**k)
        # Compared with numpy's characteristic polynomial coefficients too.
        np.testing.assert_allclose(np.poly(A2), np.poly(eig), atol=1e-6 * scale**6)


def test_commuting_screws(rng):
    for s in _random_screws(rng):
        Z = deviation_spectrum(s).commuting
        translation = not np.any(s[:3])
        assert Z.shape == (6, 4 if translation else 2)
        np.testing.assert_allclose(Z.T @ Z, np.eye(Z.shape[1]), atol=1e-12)
        for z in Z.T:
            np.testing.assert_allclose(se3.bracket(s, z), 0.0, atol=1e-12)
        # s commutes with itself, so it lies in the span.
        u = s / np.linalg.norm(s)
        np.testing.assert_allclose(Z @ (Z.T @ u), u, atol=1e-12)
        if translation:
            d = s[3:] / np.linalg.norm(s[3:])
            rot = np.concatenate([d, np.zeros(3)])  # rotation about the direction, through the origin
            np.testing.assert_allclose(Z @ (Z.T @ rot), rot, atol=1e-12)
        else:
            pure = np.concatenate([np.zeros(3), s[:3]])  # translation along the axis
            pure /= np.linalg.norm(pure)
            np.testing.assert_allclose(Z @ (Z.T @ pure), pure, atol=1e-12)


def test_deviation_spectrum_bad_input():
    with pytest.raises(ValueError, match="s must be a non-zero screw"):
        deviation_spectrum(np.zeros(6))
    with pytest.raises(ValueError, match=r"s must have shape \(6,\), got \(2, 6\)"):
        deviation_spectrum(np.ones((2, 6)))
    with pytest.raises(ValueError, match="s must be finite"):
        deviation_spectrum([np.nan, 0, 0, 0, 0, 1])


# ------------------------------------------------------------------ pulled-back metrics
@pytest.mark.parametrize("kinds", ["RPHRHR", "RRR", "HPRRH"])
def test_pullback_metric_is_J_transpose_Qp_J(kinds, rng, random_robot):
    robot = random_robot(rng, kinds)
    q = rng.uniform(-1.5, 1.5, robot.n)
    J = mr.JacobianSpace(robot.screws.T, q)  # independent Jacobian
    for p in (0.0, 0.2, -1.0, np.inf):
        G = pullback_metric(robot, q, p)
        assert G.shape == (robot.n, robot.n)
        np.testing.assert_allclose(G, G.T, rtol=0, atol=1e-15 * (1 + np.abs(G).max()))
        Qp = se3.QINF if np.isinf(p) else np.block([[-2 * p * np.eye(3), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])
        np.testing.assert_allclose(G, J.T @ Qp @ J, atol=1e-12)
    stack = rng.uniform(-1, 1, (4, robot.n))
    Gs = pullback_metric(robot, stack, 0.3)
    assert Gs.shape == (4, robot.n, robot.n)
    np.testing.assert_allclose(Gs[2], pullback_metric(robot, stack[2], 0.3), atol=1e-15)


@pytest.mark.parametrize("p", [0.0, 0.05, -0.3, np.inf])
def test_pitch_p_motions_are_null_for_the_pitch_p_metric(p, rng, random_robot):
    robot = random_robot(rng, "RHRPRR")
    for _ in range(3):
        q = well_conditioned(robot, rng)
        V = 0.8 * se3.screw(rng.normal(size=3), rng.uniform(-1, 1, 3), p)
        qd = np.linalg.solve(robot.jacobian(q), V)
        np.testing.assert_allclose(robot.tool_twist(q, qd), V, atol=1e-12)
        G = pullback_metric(robot, q, p)
        assert abs(qd @ G @ qd) <= 1e-11 * (1 + qd @ qd) * (1 + np.abs(G).max())
        # For another pitch p', the squared length is 2 |w|^2 (p - p'), whatever q is (bi-invariance).
        if np.isfinite(p):
            np.testing.assert_allclose(qd @ pullback_metric(robot, q, 0.5) @ qd, 2 * 0.64 * (p - 0.5), atol=1e-9)


# ------------------------------------------------------------------ fewer than six joints, singularity, bad input
def test_fewer_than_six_joints(rng, random_robot):
    robot = random_robot(rng, "RPHRR")
    q, qd = rng.uniform(-1, 1, (2, 5))
    with pytest.raises(ValueError, match=r"has 5 joints.*only for 6 joints"):
        christoffel(robot, q)
    with pytest.raises(ValueError, match="has 5 joints"):
        geodesic_acceleration(robot, q, qd)
    # What does not need J^-1 still works.
    assert robot.jacobian(q).shape == (6, 5)
    assert pullback_metric(robot, q, 0.1).shape == (5, 5)
    np.testing.assert_allclose(robot.tool_twist(q, qd), robot.jacobian(q) @ qd, atol=1e-15)


def test_seven_joints_are_refused_too(rng, random_robot):
    robot = random_robot(rng, "RRRRRRR")
    with pytest.raises(ValueError, match="has 7 joints"):
        christoffel(robot, np.zeros(7))


def test_singular_configuration_raises_with_sigma_min(puma_like, puma_q0):
    q = puma_q0.copy()
    q[4] = 0.0  # wrist singularity: joints 4 and 6 aligned
    sigma = puma_like.smallest_singular_value(q)
    assert sigma < 1e-14
    for call in (lambda: christoffel(puma_like, q), lambda: geodesic_acceleration(puma_like, q, np.ones(6))):
        with pytest.raises(
            SingularConfigurationError, match=r"singular at q = \[0\.3, -0\.4, 1\.1, 0\.5, 0\.0, -0\.3\]"
        ) as info:
            call()
        assert isinstance(info.value, ValueError)
        assert info.value.sigma_min == pytest.approx(sigma, abs=1e-15)
        assert info.value.q == tuple(q)
    # Near, but not at, the singularity it works; a stricter tolerance refuses it.
    q[4] = 1e-3
    sigma = puma_like.smallest_singular_value(q)
    assert np.all(np.isfinite(christoffel(puma_like, q)))
    with pytest.raises(SingularConfigurationError, match="smallest singular value") as info:
        christoffel(puma_like, q, tol=10 * sigma)
    assert info.value.sigma_min == pytest.approx(sigma, rel=1e-9)


def test_geometry_bad_inputs(puma_like):
    with pytest.raises(ValueError, match=r"q must have shape \(6,\), got \(2, 6\)"):
        christoffel(puma_like, np.zeros((2, 6)))
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 6\) for this 6-joint robot, got shape \(3,\)"):
        geodesic_acceleration(puma_like, np.zeros(3), np.zeros(6))
    with pytest.raises(ValueError, match=r"qd must be finite.*nan"):
        geodesic_acceleration(puma_like, np.zeros(6), [0, np.nan, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="q must be finite"):
        pullback_metric(puma_like, [np.inf, 0, 0, 0, 0, 0], 0.0)
    with pytest.raises(ValueError, match="p must be a pitch"):
        pullback_metric(puma_like, np.zeros(6), np.nan)


def test_overflowing_inputs_are_refused_without_warnings():
    import warnings

    from chasles.errors import NonfiniteResultError
    from chasles.models import ur5

    robot = ur5()
    q = np.full(6, 0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        with pytest.raises(NonfiniteResultError, match=r"qd is too large, got qd = \[1e\+300"):
            geodesic_acceleration(robot, q, np.full(6, 1e300))
        with pytest.raises(NonfiniteResultError, match=r"deviation spectrum of s = \[1e\+300"):
            deviation_spectrum([1e300, 0, 0, 0, 0, 0])


def test_inverse_kinematics_of_a_target_far_beyond_reach_does_not_converge():
    import warnings

    from chasles.algorithms.ik import InverseKinematicsError, inverse_kinematics
    from chasles.models import ur5

    robot = ur5()
    for distance in (1e30, 1e100):  # 1e30 made numpy raise LinAlgError('Singular matrix')
        target = np.eye(4)
        target[0, 3] = distance
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)
            with pytest.raises(InverseKinematicsError, match="did not converge"):
                inverse_kinematics(robot, target, np.full(6, 0.3))
