"""Screw-motion paths: pose, twist and twist rate agree by finite differences.

Oracles: central differences of ``pose(t)`` (``V = dg/dt g^-1``) and of
``twist(t)``, ``scipy.linalg.expm``/``logm``, and plain geometry of helices.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from chasles import paths

H = 1e-6
# Central differences with step 1e-6 on poses of O(1): truncation h^2 |g'''| / 6
# ~ 1e-12, rounding eps / h ~ 1e-10.
FD_ATOL = 1e-8


def hat(s):
    w, v = s[:3], s[3:]
    return np.array([[0, -w[2], w[1], v[0]], [w[2], 0, -w[0], v[1]], [-w[1], w[0], 0, v[2]], [0, 0, 0, 0.0]])


def vee(S):
    return np.array([S[2, 1], S[0, 2], S[1, 0], S[0, 3], S[1, 3], S[2, 3]])


def a_pose(seed=0):
    rng = np.random.default_rng(seed)
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    g = np.eye(4)
    g[:3, :3] = Q
    g[:3, 3] = rng.uniform(-0.8, 0.8, 3)
    return g


G0 = a_pose(0)
G1 = a_pose(1)


def all_paths():
    p0 = G0[:3, 3]
    return {
        "line": paths.line(G0, direction=[1.0, 2.0, -0.5], speed=0.3),
        "circle": paths.circle(G0, centre=p0 + [0.2, -0.1, 0.0], axis=[0.0, 1.0, 1.0], rate=0.7),
        "helix": paths.helix(G0, point=p0 + [0.1, 0.1, 0.0], axis=[0.0, 0.0, 1.0], pitch=0.04, rate=1.3),
        "screw": paths.screw_motion(G0, [0.2, -0.4, 0.5, 0.1, 0.3, -0.2]),
        "accelerating": paths.accelerating(G0, [0.2, -0.4, 0.5, 0.1, 0.3, -0.2], 0.6),
        "quintic": paths.pose_to_pose(G0, G1, 2.0, "quintic"),
        "cubic": paths.pose_to_pose(G0, G1, 2.0, "cubic"),
        "trapezoid": paths.pose_to_pose(G0, G1, 2.0, "trapezoid"),
    }


# Times away from the trapezoid's breaks (0.5 and 1.5 s) and the ends.
TIMES = [0.13, 0.77, 1.21, 1.83]


@pytest.mark.parametrize("kind", list(all_paths()))
def test_twist_and_twist_rate_are_derivatives_of_the_pose(kind):
    path = all_paths()[kind]
    for t in TIMES:
        g = path.pose(t)
        assert g.shape == (4, 4)
        np.testing.assert_allclose(g[:3, :3] @ g[:3, :3].T, np.eye(3), atol=1e-12)
        dg = (path.pose(t + H) - path.pose(t - H)) / (2 * H)
        np.testing.assert_allclose(path.twist(t), vee(dg @ np.linalg.inv(g)), atol=FD_ATOL)
        dV = (path.twist(t + H) - path.twist(t - H)) / (2 * H)
        np.testing.assert_allclose(path.twist_rate(t), dV, atol=FD_ATOL)


@pytest.mark.slow
@pytest.mark.parametrize("kind", list(all_paths()))
def test_pose_is_the_exponential_of_the_screw(kind):
    path = all_paths()[kind]
    np.testing.assert_allclose(path.pose(0.0), G0, atol=1e-14)
    for t in TIMES:
        sigma = path.progress(t)[0]
        np.testing.assert_allclose(path.pose(t), scipy.linalg.expm(sigma * hat(path.screw)) @ G0, atol=1e-12)
    np.testing.assert_allclose(path.poses(TIMES), np.array([path.pose(t) for t in TIMES]), atol=1e-14)


@pytest.mark.parametrize("kind", ["line", "circle", "helix", "screw"])
def test_constant_twist_paths(kind):
    path = all_paths()[kind]
    assert path.is_constant_twist
    for t in TIMES:
        np.testing.assert_allclose(path.twist(t), path.screw, atol=0)
        np.testing.assert_allclose(path.twist_rate(t), 0.0, atol=0)


def test_line_circle_helix_geometry():
    p0 = G0[:3, 3]
    line = paths.line(G0, direction=[0.0, 3.0, 4.0], speed=0.5)
    np.testing.assert_allclose(line.pose(2.0)[:3, 3], p0 + 1.0 * np.array([0, 0.6, 0.8]), atol=1e-14)
    np.testing.assert_allclose(line.pose(2.0)[:3, :3], G0[:3, :3], atol=1e-14)
    assert line.pitch == np.inf
    # Circle: radius and height constant, quarter turn at t = pi / (2 rate), right-handed about z.
    centre = p0 + [0.3, 0.0, 0.0]
    circle = paths.circle(G0, centre=centre, axis=[0.0, 0.0, 2.0], rate=0.5)
    assert circle.pitch == pytest.approx(0.0, abs=1e-15)
    for t in np.linspace(0, 10, 7):
        r = circle.pose(t)[:3, 3] - centre
        assert np.hypot(r[0], r[1]) == pytest.approx(0.3, abs=1e-13)
        assert r[2] == pytest.approx(0.0, abs=1e-13)
    np.testing.assert_allclose(circle.pose(np.pi)[:3, 3] - centre, [0.0, -0.3, 0.0], atol=1e-13)
    # Helix: pitch in m per radian.
    point, pitch, rate = p0 + [0.1, -0.2, 0.0], 0.05, 2.0
    hx = paths.helix(G0, point=point, axis=[0.0, 0.0, 1.0], pitch=pitch, rate=rate)
    assert hx.pitch == pytest.approx(pitch, abs=1e-15)
    for angle in (0.3, np.pi, 2 * np.pi, 7.0):
        g = hx.pose(angle / rate)
        assert g[2, 3] - p0[2] == pytest.approx(pitch * angle, abs=1e-13)
        assert np.linalg.norm((g[:3, 3] - point)[:2]) == pytest.approx(np.linalg.norm((p0 - point)[:2]), abs=1e-13)
    # After one full turn: same orientation, 2 pi pitch higher.
    g = hx.pose(2 * np.pi / rate)
    np.testing.assert_allclose(g[:3, :3], G0[:3, :3], atol=1e-12)
    np.testing.assert_allclose(g[:3, 3], p0 + [0, 0, 2 * np.pi * pitch], atol=1e-12)


def test_helix_docstring_example():
    h = paths.helix(np.eye(4), point=[0.5, 0, 0], axis=[0, 0, 1], pitch=0.02, rate=1.0)
    np.testing.assert_allclose(h.pose(2 * np.pi)[:3, 3], [0.0, 0.0, 0.02 * 2 * np.pi], atol=1e-12)


def test_accelerating_path_from_rest():
    s = np.array([0.0, 0.0, 1.0, 0.0, 0.1, 0.0])
    path = paths.accelerating(G0, s, 0.5)
    np.testing.assert_allclose(path.twist(0.0), 0.0, atol=0)
    for t in TIMES:
        np.testing.assert_allclose(path.twist(t), 0.5 * t * s, atol=1e-15)
        np.testing.assert_allclose(path.twist_rate(t), 0.5 * s, atol=1e-15)
        np.testing.assert_allclose(path.pose(t), scipy.linalg.expm(0.25 * t * t * hat(s)) @ G0, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("timing", paths.TIMINGS)
def test_pose_to_pose_reaches_the_goal_at_rest(timing):
    T = 1.7
    path = paths.pose_to_pose(G0, G1, T, timing)
    np.testing.assert_allclose(path.pose(0.0), G0, atol=1e-14)
    np.testing.assert_allclose(path.pose(T), G1, atol=1e-12)
    for t in (0.0, T, T + 0.5, -0.2):
        np.testing.assert_allclose(path.twist(t), 0.0, atol=0)
    np.testing.assert_allclose(path.pose(T + 3.0), G1, atol=1e-12)
    np.testing.assert_allclose(path.pose(-1.0), G0, atol=1e-14)
    # Velocity -> 0 continuously at both ends (one-sided differences).
    for t in (1e-7, T - 1e-7):
        assert np.linalg.norm(path.twist(t)) < 1e-5
    # The single screw of Chasles: exp(s) g0 = g1, s from scipy's logm.
    s = vee(np.real(scipy.linalg.logm(G1 @ np.linalg.inv(G0))))
    np.testing.assert_allclose(path.screw, s, atol=1e-10)
    # Progress is monotone from 0 to 1.
    sig = np.array([path.progress(t)[0] for t in np.linspace(0, T, 101)])
    assert sig[0] == 0.0 and sig[-1] == pytest.approx(1.0, abs=1e-14)
    assert np.all(np.diff(sig) >= 0)
    if timing == "quintic":
        for t in (0.0, T):
            np.testing.assert_allclose(path.twist_rate(t), 0.0, atol=0)


def test_trapezoid_timing_is_accelerate_cruise_decelerate():
    T = 2.0
    path = paths.pose_to_pose(G0, G1, T, "trapezoid")
    peak = 4.0 / (3.0 * T)
    assert path.progress(1.0)[1] == pytest.approx(peak)
    assert path.progress(0.6)[1] == pytest.approx(peak)
    acc = peak / (T / 4)
    assert path.progress(0.2)[2] == pytest.approx(acc)
    assert path.progress(1.8)[2] == pytest.approx(-acc)
    assert path.progress(1.0)[2] == 0.0
    # Continuous position and velocity at the breaks.
    for tb in (0.5, 1.5):
        a, b = path.progress(tb - 1e-9), path.progress(tb + 1e-9)
        assert a[0] == pytest.approx(b[0], abs=1e-8)
        assert a[1] == pytest.approx(b[1], abs=1e-8)


def test_bad_path_arguments_raise():
    with pytest.raises(ValueError, match="speed must be finite and non-zero"):
        paths.line(G0, direction=[1, 0, 0], speed=0.0)
    with pytest.raises(ValueError, match="speed must be finite and non-zero"):
        paths.line(G0, direction=[1, 0, 0], speed=np.nan)
    with pytest.raises(ValueError, match="rate must be finite and non-zero"):
        paths.circle(G0, centre=[0, 0, 0], axis=[0, 0, 1], rate=0.0)
    with pytest.raises(ValueError, match="pitch must be finite"):
        paths.helix(G0, point=[0, 0, 0], axis=[0, 0, 1], pitch=np.inf, rate=1.0)
    with pytest.raises(ValueError, match="rate must be finite and non-zero"):
        paths.helix(G0, point=[0, 0, 0], axis=[0, 0, 1], pitch=0.1, rate=np.inf)
    with pytest.raises(ValueError, match="twist must be a non-zero"):
        paths.screw_motion(G0, np.zeros(6))
    with pytest.raises(ValueError, match="acceleration must be finite and non-zero"):
        paths.accelerating(G0, [0, 0, 1, 0, 0, 0], 0.0)
    with pytest.raises(ValueError, match="duration must be positive and finite"):
        paths.pose_to_pose(G0, G1, 0.0)
    with pytest.raises(ValueError, match="duration must be positive and finite"):
        paths.pose_to_pose(G0, G1, np.inf)
    with pytest.raises(ValueError, match="timing must be one of"):
        paths.pose_to_pose(G0, G1, 1.0, timing="linear")
    with pytest.raises(ValueError, match="start_pose"):
        paths.line(np.eye(3), direction=[1, 0, 0], speed=0.1)
    bad = G0.copy()
    bad[:3, :3] *= 1.1  # not a rotation
    with pytest.raises(ValueError, match="start_pose"):
        paths.circle(bad, centre=[0, 0, 0], axis=[0, 0, 1], rate=1.0)
    with pytest.raises(ValueError, match="g1"):
        paths.pose_to_pose(G0, np.zeros((4, 4)), 1.0)
    with pytest.raises(ValueError, match="t must be a finite time"):
        paths.line(G0, direction=[1, 0, 0], speed=0.1).pose(np.nan)
    with pytest.raises(ValueError):
        paths.line(G0, direction=[0, 0, 0], speed=0.1)


def _refused_without_warnings(build, error, match):
    """``build()`` raises ``error`` matching ``match`` and lets no numpy RuntimeWarning out."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        with pytest.raises(error, match=match):
            build()


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: paths.screw_motion(G0, [0, 0, 1e300, 0, 0, 0]), r"twist turns at 1e\+300 rad/s"),
        (lambda: paths.helix(G0, axis=[0, 0, 1], point=[0, 0, 0], pitch=1e300, rate=0.1), "the helix .* beyond"),
        (lambda: paths.circle(G0, axis=[0, 0, 1], centre=[1e300, 0, 0], rate=0.1), "the circle .* beyond"),
        (
            lambda: paths.sequence([paths.Line(by=[0.1, 0, 0], speed=1e300)], start_pose=G0),
            r"segment 0: moves at 1e\+300",
        ),
        (lambda: paths.sequence([paths.Line(by=[0.1, 0, 0], duration=1e-300)], start_pose=G0), "PATH_MAX_SPEED"),
        (lambda: paths.sequence([paths.Line(to=[1e300, 0, 0], speed=0.1)], start_pose=G0), "the motion is too large"),
        (
            lambda: paths.sequence([paths.Screw(twist=[0, 0, 1e300, 0, 0, 0], duration=1.0)], start_pose=G0),
            "segment 0: the motion is too large",
        ),
    ],
)
def test_overflowing_inputs_are_refused_with_their_bound(build, match):
    from chasles.errors import ArgumentError

    _refused_without_warnings(build, ArgumentError, match)
