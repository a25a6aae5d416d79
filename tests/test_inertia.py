"""SpatialInertia against point-mass sums, Pinocchio, and its consistency checks."""

from __future__ import annotations

import numpy as np
import pytest

from chasles import SpatialInertia, se3


def point_cloud(rng, k=7):
    """Random point masses (kg) and positions (m)."""
    return rng.uniform(0.1, 2.0, k), rng.uniform(-1, 1, (k, 3))


def cloud_inertia(m, r):
    """Mass, centre of mass and rotational inertia about it of point masses."""
    M = m.sum()
    c = (m[:, None] * r).sum(0) / M
    d = r - c
    Ic = sum(mi * (di @ di * np.eye(3) - np.outer(di, di)) for mi, di in zip(m, d, strict=True))
    return M, c, Ic


def test_momentum_and_kinetic_energy_of_point_masses(rng):
    for _ in range(5):
        m, r = point_cloud(rng)
        N = SpatialInertia.from_mass_com_inertia(*cloud_inertia(m, r)).matrix
        V = rng.normal(size=6)
        w, v = V[:3], V[3:]
        vel = v + np.cross(w, r)  # spatial twist: velocity of the point at r
        linear = (m[:, None] * vel).sum(0)
        angular = (m[:, None] * np.cross(r, vel)).sum(0)  # about the origin
        np.testing.assert_allclose(N @ V, np.concatenate([angular, linear]), atol=1e-12)
        np.testing.assert_allclose(0.5 * V @ N @ V, 0.5 * (m * (vel * vel).sum(1)).sum(), atol=1e-12)
        assert np.all(np.linalg.eigvalsh(N) > 0)


def test_accessors_round_trip(rng):
    m, r = point_cloud(rng)
    mass, c, Ic = cloud_inertia(m, r)
    body = SpatialInertia.from_mass_com_inertia(mass, c, Ic)
    assert body.mass == pytest.approx(mass, rel=1e-15)
    np.testing.assert_allclose(body.com, c, atol=1e-15)
    np.testing.assert_allclose(body.rotational_inertia, Ic, atol=1e-14)
    np.testing.assert_array_equal(SpatialInertia.from_matrix(body.matrix).matrix, body.matrix)
    with pytest.raises(ValueError, match="read-only"):
        body.matrix[0, 0] = 1.0
    assert repr(SpatialInertia.from_mass_com_inertia(2.0, [0.5, 0, 0])) == "SpatialInertia(mass=2, com=[0.5, 0.0, 0.0])"


def test_matches_pinocchio(rng):
    pin = pytest.importorskip("pinocchio")
    m, r = point_cloud(rng)
    mass, c, Ic = cloud_inertia(m, r)
    ours = SpatialInertia.from_mass_com_inertia(mass, c, Ic).matrix
    theirs = pin.Inertia(mass, c, Ic).matrix()  # (linear, angular) order
    perm = [3, 4, 5, 0, 1, 2]
    np.testing.assert_allclose(ours, theirs[np.ix_(perm, perm)], atol=1e-12)


def test_transformed_is_the_moved_body_and_sums_join_bodies(rng):
    m, r = point_cloud(rng)
    g = se3.exp(rng.normal(size=6))
    body = SpatialInertia.from_mass_com_inertia(*cloud_inertia(m, r))
    moved = r @ g[:3, :3].T + g[:3, 3]
    expected = SpatialInertia.from_mass_com_inertia(*cloud_inertia(m, moved))
    np.testing.assert_allclose(body.transformed(g).matrix, expected.matrix, atol=1e-12)
    m2, r2 = point_cloud(rng)
    other = SpatialInertia.from_mass_com_inertia(*cloud_inertia(m2, r2))
    joined = SpatialInertia.from_mass_com_inertia(*cloud_inertia(np.r_[m, m2], np.r_[r, r2]))
    np.testing.assert_allclose((body + other).matrix, joined.matrix, atol=1e-12)


def test_bad_inertias_raise_naming_the_link():
    with pytest.raises(ValueError, match="mass of forearm must be positive and finite, got -2"):
        SpatialInertia.from_mass_com_inertia(-2.0, [0, 0, 0], name="forearm")
    with pytest.raises(ValueError, match="mass of forearm must be positive and finite, got nan"):
        SpatialInertia.from_mass_com_inertia(np.nan, [0, 0, 0], name="forearm")
    with pytest.raises(ValueError, match=r"rotational inertia of wrist breaks the triangle inequality I1 \+ I2 >= I3"):
        SpatialInertia.from_mass_com_inertia(1.0, [0, 0, 0], np.diag([0.1, 0.1, 0.3]), name="wrist")
    with pytest.raises(ValueError, match=r"rotational inertia of wrist must be symmetric, got \[\[0.1, 0.05"):
        SpatialInertia.from_mass_com_inertia(1.0, [0, 0, 0], [[0.1, 0.05, 0], [0, 0.1, 0], [0, 0, 0.1]], name="wrist")
    with pytest.raises(ValueError, match="rotational inertia of wrist must be positive semi-definite"):
        SpatialInertia.from_mass_com_inertia(1.0, [0, 0, 0], np.diag([-0.1, 0.1, 0.1]), name="wrist")
    with pytest.raises(ValueError, match=r"com of hand must have shape \(\.\.\., 3\)"):
        SpatialInertia.from_mass_com_inertia(1.0, [0, 0], name="hand")
    with pytest.raises(ValueError, match="com of hand must be finite"):
        SpatialInertia.from_mass_com_inertia(1.0, [0, np.nan, 0], name="hand")
    good = SpatialInertia.from_mass_com_inertia(1.0, [0.1, 0, 0], np.eye(3) * 0.01).matrix
    with pytest.raises(ValueError, match=r"spatial inertia of link 3 must be a finite 6x6 matrix, got shape \(5, 5\)"):
        SpatialInertia.from_matrix(good[:5, :5], name="link 3")
    bad_block = good.copy()
    bad_block[:3, 3:] = np.eye(3)  # symmetric, not antisymmetric, and N stays symmetric
    bad_block[3:, :3] = np.eye(3)
    with pytest.raises(ValueError, match="spatial inertia of link 3 has a non-antisymmetric mC block"):
        SpatialInertia.from_matrix(bad_block, name="link 3")


def test_overflowing_bodies_are_refused_naming_them():
    import warnings

    from chasles.errors import NonfiniteResultError

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        with pytest.raises(NonfiniteResultError, match=r"spatial inertia of link 'l' overflows: .*com \[1e\+300"):
            SpatialInertia.from_mass_com_inertia(1.0, [1e300, 0, 0], name="link 'l'")
        far = np.eye(4)
        far[0, 3] = 1e300
        with pytest.raises(NonfiniteResultError, match="overflows: the translation is too large"):
            SpatialInertia.from_mass_com_inertia(1.0, [0.1, 0, 0]).transformed(far)
