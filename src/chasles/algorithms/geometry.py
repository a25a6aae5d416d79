"""The geometry of the paper's section 2: bi-invariant metrics pulled back to
joint space, their Christoffel symbols and the geodesic equations.

The geodesics of every bi-invariant metric on SE(3) are the screw motions
``g(t) = exp(t s) g(0)``: the tool's spatial twist ``V = J qd`` is constant.
Differentiating ``V = sum_i qd_i s_i(q)`` with ``d/dt s_i = sum_{j<i} qd_j [s_j, s_i]``::

    dV/dt = J qdd + Jdot qd = sum_i qdd_i s_i + sum_{j<k} qd_j qd_k [s_j, s_k]

so, with ``S^i`` the rows of ``J^-1``, the geodesic equations in joint space are
``qdd^i + Gamma^i_jk qd^j qd^k = 0`` with the symmetric (torsion-free)
Christoffel symbols ``Gamma^i_jk = Gamma^i_kj = 1/2 S^i[s_j, s_k]`` for
``j < k`` and zero on the diagonal.

Robots with other than 6 joints
-------------------------------
``pullback_metric`` is defined for any number of joints, and ``V = J qd``,
``dV/dt = J qdd + Jdot qd`` still hold. But ``J`` has no inverse, so the
Christoffel symbols above (which need ``J^-1``) are not defined:
:func:`christoffel` and :func:`geodesic_acceleration` require exactly 6
joints and raise a ``ValueError`` saying so otherwise. The control laws do
not need them: for a redundant arm they use a generalised inverse of ``J``
and keep ``dV/dt = dV*/dt`` exactly (the geodesic claim then holds for the
tool), and for fewer joints they hold chosen rows of the twist
(:mod:`chasles.control.task`).

Singular-value thresholds: see :data:`SINGULAR_THRESHOLD` (control and
inverse-kinematics rates, 1e-3) and :data:`SINGULAR_TOL` (the numerical-rank
floor of the functions here, 1e-8), both set in this module.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from ..errors import ArgumentError, NonfiniteResultError, SingularConfigurationError
from ..model.robot import SerialRobot

__all__ = [
    "SINGULAR_THRESHOLD",
    "SINGULAR_TOL",
    "DeviationSpectrum",
    "check_invertible",
    "christoffel",
    "deviation_spectrum",
    "geodesic_acceleration",
    "pullback_metric",
]

# Singular-value thresholds: the one place where they are set.
#
# Both compare the smallest singular value ``sigma_min`` of the Jacobian rows
# in use (the 6 x n spatial ``J`` for a full task, the controlled tool-frame
# rows for a reduced one; units of ``J``'s entries, 1 and m) with a constant:
#
# - SINGULAR_THRESHOLD (1e-3) is the *control* policy, used by every twist
#   law, the task-space baseline and the inverse kinematics' rates
#   (``J^-1 V``, ``J^-1 (dV/dt - Jdot qd)``): below it, ``J^-1`` (or ``J#``)
#   amplifies a commanded 1 m/s^2 into more than 1e3 rad/s^2, i.e. torques
#   no arm can give. Those callers raise SingularConfigurationError (or damp).
# - SINGULAR_TOL (1e-8) is the *numerical rank* floor of the pure geometry
#   functions (Christoffel symbols, geodesic acceleration), which are
#   mathematics and not a command: they refuse only where ``J^-1`` has lost
#   about half of the float64 digits (sqrt(eps) ~ 1.5e-8).
#
# SINGULAR_TOL < SINGULAR_THRESHOLD always: a configuration a controller
# accepts is one the geometry can differentiate.

#: Smallest singular value of ``J`` (units of J: 1 and m) below which the
#: controllers and the inverse kinematics' rates treat a configuration as
#: singular (raise, or damp).
SINGULAR_THRESHOLD = 1e-3
#: Numerical-rank floor of the geometry functions (Christoffel symbols,
#: geodesic acceleration): below it ``J^-1`` is not computed at all.
SINGULAR_TOL = 1e-8


def check_invertible(robot: SerialRobot, J: np.ndarray, q: np.ndarray, tol: float = SINGULAR_TOL) -> None:
    """Raise unless ``J`` is a square, well-conditioned 6x6 Jacobian.

    Parameters
    ----------
    robot : SerialRobot
        The robot ``J`` belongs to (named in the messages).
    J : numpy.ndarray, shape (6, n)
        The spatial Jacobian at ``q``.
    q : numpy.ndarray, shape (n,)
        Joint coordinates, rad or m (reported in the message).
    tol : float
        Threshold on the smallest singular value.

    Raises
    ------
    ValueError
        If the robot does not have 6 joints.
    SingularConfigurationError
        If the smallest singular value of ``J`` is below ``tol``.
    """
    if robot.n != 6:
        raise ArgumentError(
            f"{robot.name!r} has {robot.n} joints; the inverse Jacobian J^-1 that this needs "
            "exists only for 6 joints (see chasles.geometry, 'Robots with other than 6 joints')"
        )
    tol = se3.as_float(tol, "tol")
    if not 0.0 <= tol < np.inf:  # a negative or NaN tol let a singular J through to a NaN result
        raise ArgumentError(f"tol must be a finite number >= 0, got {tol!r}")
    J = se3.check_finite(J, "J")
    sigma = np.linalg.svd(J, compute_uv=False)
    if sigma[-1] < tol:
        raise SingularConfigurationError(
            f"the Jacobian of {robot.name!r} is singular at q = {np.round(q, 6).tolist()}: "
            f"smallest singular value {sigma[-1]:.3g} < {tol:.3g}",
            sigma_min=sigma[-1],
            q=q,
        )


def christoffel(robot: SerialRobot, q: ArrayLike, tol: float = SINGULAR_TOL) -> np.ndarray:
    """Christoffel symbols of the bi-invariant connection pulled back to joint space.

    Parameters
    ----------
    robot : SerialRobot
        A 6-joint robot.
    q : array_like, shape (6,)
        Configuration, rad or m.
    tol : float
        Threshold on the smallest singular value of ``J``.

    Returns
    -------
    numpy.ndarray, shape (6, 6, 6)
        ``Gamma[i, j, k] = 1/2 S^i [s_j, s_k]`` for ``j < k``, symmetric in
        ``j, k``, zero for ``j == k``; units 1/rad (or 1/m per joint unit).

    Raises
    ------
    ValueError
        If the robot does not have 6 joints or ``q`` has the wrong shape.
    SingularConfigurationError
        If ``J(q)`` is singular to ``tol``.
    """
    q = robot.check_configuration(q)
    if q.ndim != 1:
        raise ArgumentError(f"q must have shape ({robot.n},), got {q.shape}")
    J = robot.joint_screws(q)
    check_invertible(robot, J, q, tol)
    s = J.T  # (n, 6)
    n = robot.n
    upper = np.triu(np.ones((n, n), dtype=bool), 1)
    # [s_min(j,k), s_max(j,k)]: the bracket of the earlier joint with the later one.
    pair = se3._bracket(s[:, None, :], s[None, :, :])  # (n, n, 6), [s_j, s_k]
    pair = np.where(upper[..., None], pair, np.swapaxes(pair, 0, 1))
    pair[np.arange(n), np.arange(n)] = 0.0
    with np.errstate(all="ignore"):
        S = np.linalg.solve(J, pair.reshape(-1, 6).T)  # (n, n*n): rows S^i
    if not np.all(np.isfinite(S)):  # J passed a tiny tol but is singular to round-off: J^-1 does not exist
        sigma = float(np.linalg.svd(J, compute_uv=False)[-1])
        raise SingularConfigurationError(
            f"the Jacobian of {robot.name!r} is singular to round-off at q = {np.round(q, 6).tolist()} "
            f"(smallest singular value {sigma:.3g}; tol = {tol!r} let it through)",
            sigma_min=sigma,
            q=q,
        )
    return 0.5 * S.reshape(n, n, n)


def geodesic_acceleration(robot: SerialRobot, q: ArrayLike, qd: ArrayLike, tol: float = SINGULAR_TOL) -> np.ndarray:
    """Joint acceleration of the geodesic through ``(q, qd)``: ``qdd = -J^-1 Jdot qd``.

    Equal to ``-Gamma[qd, qd]`` (see :func:`christoffel`), computed without
    the n^3 tensor.

    Parameters
    ----------
    robot : SerialRobot
        A 6-joint robot.
    q, qd : array_like, shape (6,)
        Joint coordinates (rad or m) and rates (rad/s or m/s).
    tol : float
        Threshold on the smallest singular value of ``J``.

    Returns
    -------
    numpy.ndarray, shape (6,)
        rad/s^2 (m/s^2).

    Raises
    ------
    ValueError, SingularConfigurationError
        As :func:`christoffel`.
    """
    q = robot.check_configuration(q)
    qd = robot.check_configuration(qd, "qd")
    if q.ndim != 1 or qd.ndim != 1:
        raise ArgumentError(f"q and qd must have shape ({robot.n},), got {q.shape} and {qd.shape}")
    J = robot.joint_screws(q)
    check_invertible(robot, J, q, tol)
    with np.errstate(all="ignore"):  # an overflow is reported below, naming qd
        out = np.linalg.solve(J, -robot.jacobian_rate(q, qd) @ qd)
    if not np.all(np.isfinite(out)):
        raise NonfiniteResultError(f"the geodesic acceleration overflows: qd is too large, got qd = {qd.tolist()}")
    return out


def pullback_metric(robot: SerialRobot, q: ArrayLike, p: float) -> np.ndarray:
    """The pitch-``p`` bi-invariant form pulled back to joint space, ``J' Qp J``.

    Parameters
    ----------
    robot : SerialRobot
        Any number of joints.
    q : array_like, shape (..., n)
        Joint coordinates, rad or m.
    p : float
        Pitch of the form, m/rad; ``inf`` gives ``J' QINF J``.

    Returns
    -------
    numpy.ndarray, shape (..., n, n)
        Symmetric; indefinite for finite ``p``.
    """
    J = robot.joint_screws(q)
    return np.swapaxes(J, -1, -2) @ se3.Qp(p) @ J


class DeviationSpectrum(NamedTuple):
    """Spectrum of ``ad(s)^2``, which governs geodesic deviation.

    Attributes
    ----------
    eigenvalues : numpy.ndarray, shape (6,)
        ``-|omega|^2`` four times then ``0`` twice; all zero for a translation.
    commuting : numpy.ndarray, shape (6, k)
        Orthonormal basis (columns) of the screws that commute with ``s``:
        the screws on the same axis (k = 2), or for a translation the
        translations and the rotations about its direction (k = 4).
    """

    eigenvalues: np.ndarray
    commuting: np.ndarray


def deviation_spectrum(s: ArrayLike) -> DeviationSpectrum:
    """Eigenvalues of ``ad(s)^2`` and the screws that commute with ``s``.

    Geodesic deviation about ``exp(t s)`` obeys ``Z'' - ad(s)^2 Z / 4 = 0``
    (paper, section 3): the ``-|omega|^2`` directions oscillate, the null
    directions (the screws commuting with ``s``) drift.

    Parameters
    ----------
    s : array_like, shape (6,)
        A non-zero screw.

    Returns
    -------
    DeviationSpectrum

    Notes
    -----
    ``ad(s)`` is block-triangular with ``W`` twice on its diagonal, so its
    eigenvalues are those of ``W`` twice, ``{0, +i|w|, -i|w|}``, and those of
    ``ad(s)^2`` are ``{0, -|w|^2, -|w|^2}`` twice. They are given in this
    closed form because ``ad(s)^2`` is defective for a finite non-zero pitch
    and a numerical eigensolver would lose half the digits. The commuting
    screws, the null space of ``ad(s)``, are found by SVD.
    """
    s = se3.check_screw(s, "s")
    if s.shape != (6,):
        raise ArgumentError(f"s must have shape (6,), got {s.shape}")
    if not np.any(s):
        raise ArgumentError("s must be a non-zero screw, got the zero screw")
    with np.errstate(all="ignore"):  # an overflow is reported below
        ww = float(s[:3] @ s[:3])
    if not np.isfinite(ww):
        raise NonfiniteResultError(f"the deviation spectrum of s = {s.tolist()} overflows: |omega|^2 is too large")
    eig = np.array([-ww] * 4 + [0.0, 0.0])
    A = se3._ad(s)
    _, sigma, Vt = np.linalg.svd(A)
    rank = int(np.sum(sigma > 1e-12 * max(1.0, sigma[0])))
    return DeviationSpectrum(eigenvalues=eig, commuting=Vt[rank:].T)
