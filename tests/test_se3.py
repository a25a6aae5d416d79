"""Screw algebra: identities by property tests, exp/log against scipy's expm and edge cases."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from chasles import se3

# Bounded, finite components keep every identity well inside double precision.
_component = st.floats(min_value=-2.0, max_value=2.0, allow_nan=False, allow_infinity=False)
screws = arrays(np.float64, (6,), elements=_component)
vectors3 = arrays(np.float64, (3,), elements=_component)
# Rotation angles kept below pi so exp is injective there (log(exp(s)) = s).
angles = st.floats(min_value=0.0, max_value=np.pi - 1e-6, allow_nan=False)

SETTINGS = settings(deadline=None, max_examples=60)
ATOL = 1e-12


def unit(v):
    n = np.linalg.norm(v)
    return v / n if n > 1e-3 else np.array([0.0, 0.0, 1.0])


@st.composite
def poses(draw):
    """A pose exp(s) with rotation angle in [0, pi) and translation of a few metres."""
    axis = unit(draw(vectors3))
    theta = draw(angles)
    v = draw(vectors3)
    return se3.exp(np.concatenate([theta * axis, v]))


@st.composite
def principal_screws(draw):
    """Screws with |omega| < pi: the domain on which log inverts exp."""
    axis = unit(draw(vectors3))
    return np.concatenate([draw(angles) * axis, draw(vectors3)])


# ------------------------------------------------------------------ algebra
@SETTINGS
@given(screws, screws, screws)
def test_bracket_satisfies_the_jacobi_identity(a, b, c):
    br = se3.bracket
    total = br(a, br(b, c)) + br(b, br(c, a)) + br(c, br(a, b))
    np.testing.assert_allclose(total, 0.0, atol=ATOL)


@SETTINGS
@given(screws, screws)
def test_bracket_is_antisymmetric_and_equals_ad_and_the_matrix_commutator(a, b):
    np.testing.assert_allclose(se3.bracket(a, b), -se3.bracket(b, a), atol=ATOL)
    np.testing.assert_allclose(se3.bracket(a, b), se3.ad(a) @ b, atol=ATOL)
    A, B = se3.hat(a), se3.hat(b)
    np.testing.assert_allclose(se3.hat(se3.bracket(a, b)), A @ B - B @ A, atol=ATOL)


@SETTINGS
@given(poses(), poses())
def test_Ad_is_a_homomorphism(g, h):
    np.testing.assert_allclose(se3.Ad(g @ h), se3.Ad(g) @ se3.Ad(h), atol=1e-11)


@pytest.mark.slow
@SETTINGS
@given(poses(), screws)
def test_Ad_conjugates_ad(g, s):
    lhs = se3.Ad(g) @ se3.ad(s) @ se3.Ad_inv(g)
    np.testing.assert_allclose(lhs, se3.ad(se3.Ad(g) @ s), atol=1e-10)


@pytest.mark.slow
@SETTINGS
@given(poses(), screws)
def test_Ad_moves_screws_by_conjugation(g, s):
    # exp(Ad(g) s) = g exp(s) g^-1, with scipy's expm as the independent exponential.
    lhs = scipy.linalg.expm(se3.hat(se3.Ad(g) @ s))
    rhs = g @ scipy.linalg.expm(se3.hat(s)) @ np.linalg.inv(g)
    np.testing.assert_allclose(lhs, rhs, atol=1e-9)
    # and the matrix form: hat(Ad(g) s) = g hat(s) g^-1
    np.testing.assert_allclose(se3.hat(se3.Ad(g) @ s), g @ se3.hat(s) @ np.linalg.inv(g), atol=1e-11)


@pytest.mark.slow
@SETTINGS
@given(poses())
def test_Ad_inv_is_the_inverse_of_Ad(g):
    np.testing.assert_allclose(se3.Ad_inv(g) @ se3.Ad(g), np.eye(6), atol=1e-12)
    np.testing.assert_allclose(se3.Ad_inv(g), se3.Ad(np.linalg.inv(g)), atol=1e-12)
    np.testing.assert_allclose(se3.Ad_inv_T(g), np.linalg.inv(se3.Ad(g)).T, atol=1e-11)
    np.testing.assert_allclose(se3.inverse(g), np.linalg.inv(g), atol=1e-12)


@pytest.mark.slow
@SETTINGS
@given(poses(), screws, screws)
def test_Q0_and_QINF_are_Ad_invariant(g, s1, s2):
    # Invariance as bilinear forms, (Ad s1)' Q (Ad s2) = s1' Q s2, which for
    # all s1, s2 is the matrix statement Ad' Q Ad = Q. Both hold for Q0 and QINF.
    A = se3.Ad(g)
    for Q in (se3.Q0, se3.QINF, se3.Qp(0.37)):
        np.testing.assert_allclose((A @ s1) @ Q @ (A @ s2), s1 @ Q @ s2, atol=1e-10)
        np.testing.assert_allclose(A.T @ Q @ A, Q, atol=1e-12)


@pytest.mark.slow
@SETTINGS
@given(screws, screws, screws)
def test_forms_are_ad_invariant_and_QINF_is_the_Killing_form(s, a, b):
    # Infinitesimal invariance: [s, a]' Q b + a' Q [s, b] = 0.
    for Q in (se3.Q0, se3.QINF):
        lhs = se3.bracket(s, a) @ Q @ b + a @ Q @ se3.bracket(s, b)
        np.testing.assert_allclose(lhs, 0.0, atol=1e-11)
    # Killing form tr(ad a ad b) = -4 a' QINF b on se(3).
    np.testing.assert_allclose(np.trace(se3.ad(a) @ se3.ad(b)), -4.0 * a @ se3.QINF @ b, atol=1e-11)


def test_forms_have_the_documented_blocks():
    I, Z = np.eye(3), np.zeros((3, 3))
    np.testing.assert_array_equal(se3.Q0, np.block([[Z, I], [I, Z]]))
    np.testing.assert_array_equal(se3.QINF, np.block([[I, Z], [Z, Z]]))
    # Qp = alpha Q0 + beta QINF with p = -beta / (2 alpha); alpha = 1.
    np.testing.assert_array_equal(se3.Qp(0.25), np.block([[-0.5 * I, I], [I, Z]]))
    np.testing.assert_array_equal(se3.Qp(np.inf), se3.QINF)
    with pytest.raises(ValueError, match="read-only"):
        se3.Q0[0, 0] = 1.0


# ------------------------------------------------------------------ exp / log
@pytest.mark.slow
@SETTINGS
@given(screws)
def test_exp_matches_scipy_expm(s):
    np.testing.assert_allclose(se3.exp(s), scipy.linalg.expm(se3.hat(s)), atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("theta", [0.0, 1e-12, 1e-9, 1e-5, 5e-4, 1e-3, 2e-3, 0.5, 3.0, np.pi - 1e-9, np.pi])
def test_exp_matches_expm_across_the_series_switch(theta, rng):
    for _ in range(5):
        s = np.concatenate([theta * unit(rng.normal(size=3)), rng.uniform(-2, 2, 3)])
        np.testing.assert_allclose(se3.exp(s), scipy.linalg.expm(se3.hat(s)), atol=1e-14 + 1e-13 * theta)


def test_exp_of_a_pure_translation_is_exact():
    v = np.array([0.1, -2.5, 1e-7])
    g = se3.exp(np.concatenate([np.zeros(3), v]))
    expected = np.eye(4)
    expected[:3, 3] = v
    np.testing.assert_array_equal(g, expected)


@pytest.mark.slow
@SETTINGS
@given(poses())
def test_exp_of_log_is_the_identity_on_poses(g):
    s = se3.log(g)
    assert np.linalg.norm(s[:3]) <= np.pi + 1e-12
    np.testing.assert_allclose(se3.exp(s), g, atol=1e-12)


@pytest.mark.slow
@SETTINGS
@given(principal_screws())
def test_log_of_exp_is_the_identity_for_angles_below_pi(s):
    np.testing.assert_allclose(se3.log(se3.exp(s)), s, atol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("theta", [0.0, 1e-12, 1e-9, 1e-5, 1e-3, 1.0, 2.5, 3.0, np.pi - 1e-6, np.pi - 1e-9, np.pi])
def test_exp_log_near_zero_and_near_pi(theta, rng):
    for _ in range(20):
        axis = unit(rng.normal(size=3))
        v = rng.uniform(-2, 2, 3)
        # The pose is built by expm, independently of se3.exp.
        g = scipy.linalg.expm(se3.hat(np.concatenate([theta * axis, v])))
        s = se3.log(g)
        np.testing.assert_allclose(np.linalg.norm(s[:3]), theta, atol=1e-9)
        np.testing.assert_allclose(se3.exp(s), g, atol=1e-12)
        if theta < np.pi - 1e-7:
            # The log is unique below pi: it must be the screw we started from.
            np.testing.assert_allclose(s, np.concatenate([theta * axis, v]), atol=1e-8)
        else:
            # Near pi the rotation axis is still recovered, up to sign at pi.
            assert abs(abs(unit(s[:3]) @ axis) - 1.0) < 1e-9


def test_log_at_pi_about_coordinate_axes():
    for k in range(3):
        axis = np.eye(3)[k]
        g = np.eye(4)
        g[:3, :3] = 2.0 * np.outer(axis, axis) - np.eye(3)  # rotation by pi about axis
        g[:3, 3] = [0.3, -0.2, 0.5]
        s = se3.log(g)
        np.testing.assert_allclose(np.abs(s[:3]), np.pi * axis, atol=1e-15)
        np.testing.assert_allclose(se3.exp(s), g, atol=1e-14)


def test_log_at_pi_warns_nothing():
    # A valid pose must not trigger floating-point warnings (which -W error turns into failures).
    g = np.diag([1.0, -1.0, -1.0, 1.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = se3.log(g)
        se3.log(np.stack([g, np.eye(4)]))
    np.testing.assert_allclose(np.abs(s[:3]), [np.pi, 0, 0], atol=1e-15)


@pytest.mark.slow
@SETTINGS
@given(screws)
def test_hat_vee_round_trip(s):
    S = se3.hat(s)
    assert S.shape == (4, 4)
    np.testing.assert_array_equal(S[3], 0.0)
    np.testing.assert_array_equal(se3.vee(S), s)
    np.testing.assert_allclose(S[:3, :3] @ [1.0, 2.0, 3.0], np.cross(s[:3], [1.0, 2.0, 3.0]), atol=1e-14)


# ------------------------------------------------------------------ pitch and builders
pitches = st.floats(min_value=-5.0, max_value=5.0, allow_nan=False)


@pytest.mark.slow
@SETTINGS
@given(vectors3, vectors3, pitches)
def test_pitch_of_a_built_screw_is_its_pitch(w, r, p):
    s = se3.screw(unit(w), r, p)
    np.testing.assert_allclose(np.linalg.norm(s[:3]), 1.0, rtol=1e-15)
    np.testing.assert_allclose(se3.pitch(s), p, atol=1e-12)
    # The paper's ratio of forms gives the same pitch.
    np.testing.assert_allclose(s @ se3.Q0 @ s / (2.0 * s @ se3.QINF @ s), p, atol=1e-12)
    # The axis passes through r: the screw's velocity at r is p * omega (along the axis).
    v_at_r = s[3:] + np.cross(s[:3], r)
    np.testing.assert_allclose(v_at_r, p * s[:3], atol=1e-12)


@pytest.mark.slow
@SETTINGS
@given(vectors3, vectors3, pitches, st.floats(min_value=0.1, max_value=10.0))
def test_a_pitch_p_screw_is_null_for_Qp(w, r, p, speed):
    s = speed * se3.screw(unit(w), r, p)
    np.testing.assert_allclose(s @ se3.Qp(p) @ s, 0.0, atol=1e-10 * speed**2 * (1 + abs(p)))


def test_pitch_of_translations_and_stacks():
    assert se3.pitch(se3.translation([1.0, 2.0, 3.0])) == np.inf
    assert se3.pitch([0, 0, 0, 0, 0, 1.0]) == np.inf
    t = se3.translation([0.0, 3.0, 4.0])
    np.testing.assert_array_equal(t, [0, 0, 0, 0, 0.6, 0.8])
    np.testing.assert_array_equal(se3.screw([0, 0, 2.0], [1, 1, 1], np.inf), se3.translation([0, 0, 1]))
    stack = np.array([se3.screw([1, 0, 0], [0, 1, 0], 0.2), se3.translation([1, 0, 0])])
    np.testing.assert_allclose(se3.pitch(stack), [0.2, np.inf])
    assert se3.translation([1, 0, 0]) @ se3.Qp(np.inf) @ se3.translation([1, 0, 0]) == 0.0


# ------------------------------------------------------------------ batching
def test_batched_exp_Ad_ad_bracket_equal_single_calls(rng):
    s = rng.uniform(-2, 2, (4, 3, 6))
    s[0, 0, :3] = 0.0  # a pure translation in the stack
    s[0, 1, :3] *= 1e-6  # a small angle in the stack
    G = se3.exp(s)
    assert G.shape == (4, 3, 4, 4)
    A = se3.Ad(G)
    assert A.shape == (4, 3, 6, 6)
    b = rng.uniform(-2, 2, 6)
    B = se3.bracket(s, b)  # broadcast of (4, 3, 6) with (6,)
    assert B.shape == (4, 3, 6)
    adS = se3.ad(s)
    L = se3.log(G)
    for i in range(4):
        for j in range(3):
            np.testing.assert_array_equal(G[i, j], se3.exp(s[i, j]))
            np.testing.assert_array_equal(A[i, j], se3.Ad(G[i, j]))
            np.testing.assert_array_equal(se3.Ad_inv(G)[i, j], se3.Ad_inv(G[i, j]))
            np.testing.assert_array_equal(B[i, j], se3.bracket(s[i, j], b))
            np.testing.assert_array_equal(adS[i, j], se3.ad(s[i, j]))
            np.testing.assert_allclose(L[i, j], se3.log(G[i, j]), atol=1e-15)
            np.testing.assert_array_equal(se3.hat(s)[i, j], se3.hat(s[i, j]))


def test_batched_log_handles_mixed_angles():
    thetas = np.array([0.0, 1e-9, 1e-4, 1.0, np.pi - 1e-9, np.pi])
    axis = unit(np.array([0.3, -0.5, 0.8]))
    s = np.concatenate([thetas[:, None] * axis, np.tile([0.1, 0.2, 0.3], (6, 1))], axis=1)
    G = np.stack([scipy.linalg.expm(se3.hat(x)) for x in s])
    L = se3.log(G)
    for g, ell in zip(G, L, strict=True):
        np.testing.assert_allclose(se3.exp(ell), g, atol=1e-12)
        np.testing.assert_allclose(ell, se3.log(g), atol=1e-15)


# ------------------------------------------------------------------ bad inputs
def test_bad_screws_raise_naming_the_argument():
    with pytest.raises(ValueError, match=r"s must have shape \(\.\.\., 6\).*got shape \(5,\)"):
        se3.exp(np.zeros(5))
    with pytest.raises(ValueError, match=r"s must be finite.*nan"):
        se3.exp([0, 0, np.nan, 0, 0, 0])
    with pytest.raises(ValueError, match=r"a must be finite.*inf"):
        se3.bracket([np.inf, 0, 0, 0, 0, 0], np.zeros(6))
    with pytest.raises(ValueError, match=r"b must have shape \(\.\.\., 6\)"):
        se3.bracket(np.zeros(6), np.zeros(3))
    with pytest.raises(ValueError, match="s must be an array of numbers"):
        se3.ad("not a screw")
    with pytest.raises(ValueError, match="pitch of the zero screw is undefined"):
        se3.pitch(np.zeros(6))
    with pytest.raises(ValueError, match=r"axis must be a non-zero vector, got \[0.0, 0.0, 0.0\]"):
        se3.screw([0, 0, 0], [1, 2, 3])
    with pytest.raises(ValueError, match=r"point must be finite.*nan"):
        se3.screw([0, 0, 1], [np.nan, 0, 0])
    with pytest.raises(ValueError, match="pitch must be a number or inf, got nan"):
        se3.screw([0, 0, 1], [0, 0, 0], np.nan)
    with pytest.raises(ValueError, match="direction must be a non-zero vector"):
        se3.translation([0, 0, 0])
    with pytest.raises(ValueError, match=r"p must be a pitch.*nan"):
        se3.Qp(np.nan)


def test_bad_poses_raise_naming_the_argument():
    with pytest.raises(ValueError, match=r"g must have shape \(\.\.\., 4, 4\), got shape \(3, 3\)"):
        se3.log(np.eye(3))
    bad = np.eye(4)
    bad[0, 3] = np.nan
    with pytest.raises(ValueError, match=r"g must be finite.*nan"):
        se3.Ad(bad)
    scaled = np.diag([2.0, 1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=r"g\[:3, :3\] must be a rotation matrix.*\|R'R - I\| = 3"):
        se3.log(scaled)
    reflection = np.diag([-1.0, 1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="must be a rotation matrix"):
        se3.Ad_inv(reflection)
    last_row = np.eye(4)
    last_row[3, 0] = 0.5
    with pytest.raises(ValueError, match=r"g must have last row \(0, 0, 0, 1\), got \[1?\.?0?.*0.5"):
        se3.Ad(last_row)
    with pytest.raises(ValueError, match=r"S must be .*W antisymmetric"):
        se3.vee(np.eye(4))


def test_overflowing_screws_are_refused_without_warnings():
    from chasles.errors import ArgumentError, ArgumentTypeError, NonfiniteResultError

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        with pytest.raises(NonfiniteResultError, match=r"the pitch of s = \[1e\+300.* overflows"):
            se3.pitch([1e300, 0, 0, 1e300, 0, 0])
        assert se3.pitch([1e-155, 0, 0, 1e155, 0, 0]) == np.inf  # beyond 1e308 m/rad
        with pytest.raises(NonfiniteResultError, match="exp overflows"):
            se3.exp([0, 0, 1e308, 0, 0, 0])
    with pytest.raises(ArgumentTypeError, match="s must be real"):
        se3.check_screw([1j, 0, 0, 0, 0, 0])
    with pytest.raises(ArgumentError, match=r"s must have shape \(\.\.\., 6\)"):
        se3.check_screw([1.0, 2.0])
