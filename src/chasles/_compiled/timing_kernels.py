"""The joint path of a screw motion and the check of a timing along it, compiled (private).

:func:`chasles.paths.time_optimal` needs, on its grid ``s_0 < ... < s_N`` of ``sigma``:

- :func:`grid_states`: the joint path of the geodesic ODE ``J(q) q' = S`` from ``q0`` (``q' = J^-1 S``
  for six joints, the least-norm ``J^T (J J^T)^-1 S`` for more), integrated by Dormand-Prince 5(4)
  between grid points (each interval in 1, 2, 4, ... equal steps, halved until the error estimate is
  within ``RTOL |q| + ATOL``), with ``q''`` (``d/dsigma`` of ``q'``), the smallest singular value of
  ``J`` and the torque coefficients ``a = M q'``, ``b = M q'' + C(q, q') q'``, ``c`` (gravity) by
  Newton-Euler at every grid point;
- :func:`check_timing`: the joint velocity, acceleration and torque of a timing (``sigma_ddot``
  constant on each interval) at ``samples + 1`` instants of each interval, equally spaced in time.
  At the interval's ends the state is the grid's; inside, ``q`` is the quintic Hermite interpolant
  of the grid's ``q, q', q''`` (error ``O(h^6)``), and ``q', q''`` and the torque are computed there
  exactly (Newton-Euler with gravity and, if asked, friction).

``links`` are the packed links of :mod:`chasles._compiled.kernels`. Status codes: ``OK``, ``SINGULAR``
(a solve met a singular Jacobian; the index of the grid point), ``STIFF`` (an interval needed more
than ``MAX_SPLIT`` steps).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import geodesic_kernels as _geodesic
from . import jit_cache as _jit_cache
from . import kernels as _kernels
from .geodesic_kernels import _solve6
from .kernels import (
    _OPTS,
    L_COUL,
    L_CVEL,
    L_VISC,
    WORK_WIDTH,
    _coulomb_shape,
    _kinematics,
    _rnea,
    _smallest_eigenvalue_spd,
)


def _anchor():
    """Locates this module's numba cache (see :func:`chasles._compiled.jit_cache.drop_if_dependencies_changed`)."""


_jit_cache.drop_if_dependencies_changed(_anchor, (_kernels, _geodesic))

OK = 0
SINGULAR = 1
STIFF = 2
#: The integrator's tolerances (those of the scipy DOP853 integration it replaces).
RTOL = 1e-9
ATOL = 1e-10
#: Most steps one grid interval may take.
MAX_SPLIT = 4096

# Dormand-Prince 5(4): nodes, stages, the 5th-order weights and the error weights (5th - 4th).
_C = (0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0)
_A2 = (0.2,)
_A3 = (3.0 / 40.0, 9.0 / 40.0)
_A4 = (44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0)
_A5 = (19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0)
_A6 = (9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0)
_B = (35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0)
_E = (71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0)


@njit(**_OPTS)
def _scratch(n):  # pragma: no cover - compiled
    """``work`` (n, WORK_WIDTH), ``pose`` (3, 4), ``J``, ``Jd`` (6, n) and ``W`` (6, 6) for the functions below."""
    return np.empty((n, WORK_WIDTH)), np.empty((3, 4)), np.empty((6, n)), np.empty((6, n)), np.empty((6, 6))


@njit(**_OPTS)
def _gram(J, W):  # pragma: no cover - compiled
    """``W = J J^T`` (6, 6)."""
    for r in range(6):
        for k in range(r + 1):
            t = 0.0
            for i in range(J.shape[1]):
                t += J[r, i] * J[k, i]
            W[r, k] = t
            W[k, r] = t


@njit(**_OPTS)
def _add_transposed(A, y, sign, out):  # pragma: no cover - compiled
    """``out += sign A^T y`` for ``A`` (6, n)."""
    for k in range(6):
        f = sign * y[k]
        for i in range(out.shape[0]):
            out[i] += A[k, i] * f


@njit(**_OPTS)
def _solve_rates(work, S, J, W, b, y, out):  # pragma: no cover - compiled
    """``out = q'`` from the joint screws in ``work``; ``J`` (6, n) filled, ``y = (J J^T)^-1 S`` beyond 6 joints.

    Returns 0, or 1 if the system is singular.
    """
    n = work.shape[0]
    for i in range(n):
        for k in range(6):
            J[k, i] = work[i, k]
    for k in range(6):
        b[k] = S[k]
    if n == 6:
        W[:, :] = J
        return _solve6(W, b, out)
    _gram(J, W)
    if _solve6(W, b, y):
        return 1
    out[:] = 0.0
    _add_transposed(J, y, 1.0, out)
    return 0


@njit(**_OPTS)
def _rates_at(links, q, S, work, pose, J, W, b, y, out):  # pragma: no cover - compiled
    _kinematics(links, q, work, False, pose)
    return _solve_rates(work, S, J, W, b, y, out)


@njit(**_OPTS)
def _curvature(work, qp, J, Jd, W, b, y, out):  # pragma: no cover - compiled
    """``out = q''``, ``d/dsigma`` of ``q'`` along ``q'`` (after :func:`_solve_rates`); 0, or 1 if singular.

    ``dJ/dsigma`` column i is ``[V_<i, s_i]``, ``V_<i`` the twist of the joints before i at rates ``q'``.
    """
    n = work.shape[0]
    V = np.zeros(6)
    for i in range(n):
        s = work[i]
        Jd[0, i] = V[1] * s[2] - V[2] * s[1]
        Jd[1, i] = V[2] * s[0] - V[0] * s[2]
        Jd[2, i] = V[0] * s[1] - V[1] * s[0]
        Jd[3, i] = V[1] * s[5] - V[2] * s[4] + V[4] * s[2] - V[5] * s[1]
        Jd[4, i] = V[2] * s[3] - V[0] * s[5] + V[5] * s[0] - V[3] * s[2]
        Jd[5, i] = V[0] * s[4] - V[1] * s[3] + V[3] * s[1] - V[4] * s[0]
        for k in range(6):
            V[k] += s[k] * qp[i]
    if n == 6:  # J q'' = -Jd q'
        for r in range(6):
            t = 0.0
            for i in range(6):
                t -= Jd[r, i] * qp[i]
            b[r] = t
        W[:, :] = J
        return _solve6(W, b, out)
    # q' = J^T y, (J J^T) y = S: q'' = Jd^T y - J^T dy, (J J^T) dy = Jd q' + J Jd^T y
    out[:] = 0.0
    _add_transposed(Jd, y, 1.0, out)  # Jd^T y for now
    for r in range(6):
        t = 0.0
        for i in range(n):
            t += Jd[r, i] * qp[i] + J[r, i] * out[i]
        b[r] = t
    _gram(J, W)
    dy = np.empty(6)
    if _solve6(W, b, dy):
        return 1
    _add_transposed(J, dy, -1.0, out)
    return 0


@njit(**_OPTS)
def _dp5_interval(links, S, q, k1, h, m, work, pose, J, W, b, y, K, z, out):  # pragma: no cover - compiled
    """``m`` Dormand-Prince steps of ``h / m`` from ``q`` (rates ``k1`` there) into ``out``.

    Returns ``(status, err)``: 0 and the largest error estimate over the tolerance, or 1 if singular.
    """
    n = q.shape[0]
    dt = h / m
    for j in range(n):
        out[j] = q[j]
    worst = 0.0
    for step in range(m):
        if step == 0:
            for j in range(n):
                K[0, j] = k1[j]
        elif _rates_at(links, out, S, work, pose, J, W, b, y, K[0]):
            return 1, 0.0
        for st in range(1, 7):
            for j in range(n):
                t = out[j]
                if st == 1:
                    t += dt * _A2[0] * K[0, j]
                elif st == 2:
                    t += dt * (_A3[0] * K[0, j] + _A3[1] * K[1, j])
                elif st == 3:
                    t += dt * (_A4[0] * K[0, j] + _A4[1] * K[1, j] + _A4[2] * K[2, j])
                elif st == 4:
                    t += dt * (_A5[0] * K[0, j] + _A5[1] * K[1, j] + _A5[2] * K[2, j] + _A5[3] * K[3, j])
                elif st == 5:
                    t += dt * (
                        _A6[0] * K[0, j] + _A6[1] * K[1, j] + _A6[2] * K[2, j] + _A6[3] * K[3, j] + _A6[4] * K[4, j]
                    )
                else:
                    t += dt * (_B[0] * K[0, j] + _B[2] * K[2, j] + _B[3] * K[3, j] + _B[4] * K[4, j] + _B[5] * K[5, j])
                z[j] = t
            if _rates_at(links, z, S, work, pose, J, W, b, y, K[st]):
                return 1, 0.0
        for j in range(n):
            e = dt * (
                _E[0] * K[0, j]
                + _E[2] * K[2, j]
                + _E[3] * K[3, j]
                + _E[4] * K[4, j]
                + _E[5] * K[5, j]
                + _E[6] * K[6, j]
            )
            scale = ATOL + RTOL * max(abs(out[j]), abs(z[j]))
            worst = max(worst, abs(e) / scale)
            out[j] = z[j]
    return 0, worst


@njit(**_OPTS)
def _hermite(qa, ka, ca, qb, kb, cb, h, w, out):  # pragma: no cover - compiled
    """The quintic Hermite interpolant of ``q, q', q''`` at both ends of a step ``h`` at fraction ``w``."""
    w2, w3 = w * w, w * w * w
    w4, w5 = w3 * w, w3 * w2
    h0 = 1.0 - 10.0 * w3 + 15.0 * w4 - 6.0 * w5
    h1 = (w - 6.0 * w3 + 8.0 * w4 - 3.0 * w5) * h
    h2 = 0.5 * (w2 - 3.0 * w3 + 3.0 * w4 - w5) * h * h
    h3 = 0.5 * (w3 - 2.0 * w4 + w5) * h * h
    h4 = (-4.0 * w3 + 7.0 * w4 - 3.0 * w5) * h
    h5 = 10.0 * w3 - 15.0 * w4 + 6.0 * w5
    for j in range(out.shape[0]):
        out[j] = h0 * qa[j] + h1 * ka[j] + h2 * ca[j] + h3 * cb[j] + h4 * kb[j] + h5 * qb[j]


@njit(**_OPTS)
def _hermite_rates(qa, ka, ca, qb, kb, cb, h, w, d1, d2):  # pragma: no cover - compiled
    """``d/dsigma`` and ``d2/dsigma2`` of :func:`_hermite`'s interpolant at fraction ``w``."""
    w2, w3, w4 = w * w, w * w * w, w * w * w * w
    g0 = (-30.0 * w2 + 60.0 * w3 - 30.0 * w4) / h
    g1 = 1.0 - 18.0 * w2 + 32.0 * w3 - 15.0 * w4
    g2 = 0.5 * (2.0 * w - 9.0 * w2 + 12.0 * w3 - 5.0 * w4) * h
    g3 = 0.5 * (3.0 * w2 - 8.0 * w3 + 5.0 * w4) * h
    g4 = -12.0 * w2 + 28.0 * w3 - 15.0 * w4
    e0 = (-60.0 * w + 180.0 * w2 - 120.0 * w3) / (h * h)
    e1 = (-36.0 * w + 96.0 * w2 - 60.0 * w3) / h
    e2 = 0.5 * (2.0 - 18.0 * w + 36.0 * w2 - 20.0 * w3)
    e3 = 0.5 * (6.0 * w - 24.0 * w2 + 20.0 * w3)
    e4 = (-24.0 * w + 84.0 * w2 - 60.0 * w3) / h
    for j in range(d1.shape[0]):
        dq = qb[j] - qa[j]
        d1[j] = -g0 * dq + g1 * ka[j] + g2 * ca[j] + g3 * cb[j] + g4 * kb[j]
        d2[j] = -e0 * dq + e1 * ka[j] + e2 * ca[j] + e3 * cb[j] + e4 * kb[j]


@njit(**_OPTS)
def integrate(links, S, q0, end, cap, steps):  # pragma: no cover - compiled
    """The joint path from ``sigma = 0`` to ``end`` by adaptive Dormand-Prince steps of at most ``cap``.

    Writes each step's end into a row of ``steps`` (M, 1 + 3n): ``sigma, q, q', q''`` (row 0 the start).
    Returns ``(status, rows)``: ``OK`` and the rows written, or ``SINGULAR`` / ``STIFF`` (steps too
    small, or more than M) and the rows reached.
    """
    n = links.shape[0]
    work, pose, J, Jd, W = _scratch(n)
    b = np.empty(6)
    y = np.empty(6)
    K = np.empty((7, n))
    z = np.empty(n)
    qb, cb = np.empty(n), np.empty(n)
    row = steps[0]
    row[0] = 0.0
    for j in range(n):
        row[1 + j] = q0[j]
    _kinematics(links, q0, work, False, pose)
    if _solve_rates(work, S, J, W, b, y, row[1 + n : 1 + 2 * n]):
        return SINGULAR, 0
    if _curvature(work, row[1 + n : 1 + 2 * n], J, Jd, W, b, y, row[1 + 2 * n :]):
        return SINGULAR, 0
    H = cap
    r = 0
    tiny = 1e-13 * end
    while steps[r, 0] < end:
        sa = steps[r, 0]
        last = end - sa <= H * (1.0 + 1e-12)
        step = end - sa if last else H
        if step < tiny or r + 1 >= steps.shape[0]:
            return STIFF, r + 1
        status, err = _dp5_interval(
            links, S, steps[r, 1 : 1 + n], steps[r, 1 + n : 1 + 2 * n], step, 1, work, pose, J, W, b, y, K, z, qb
        )
        if status:
            return SINGULAR, r + 1
        if err > 1.0:
            H = step * max(0.2, 0.9 * err**-0.2)
            continue
        if _curvature(work, K[6], J, Jd, W, b, y, cb):  # work, J, y hold the step's end (its last stage)
            return SINGULAR, r + 1
        r += 1
        steps[r, 0] = end if last else sa + step
        for j in range(n):
            steps[r, 1 + j] = qb[j]
            steps[r, 1 + n + j] = K[6, j]
            steps[r, 1 + 2 * n + j] = cb[j]
        H = min(cap, step * min(5.0, 0.9 * max(err, 1e-10) ** -0.2))
    return OK, r + 1


@njit(**_OPTS)
def interpolate(steps, rows, s, q):  # pragma: no cover - compiled
    """``q`` (m, n) at the rising ``s`` (m,) within the steps of :func:`integrate` (quintic Hermite)."""
    n = q.shape[1]
    r = 0
    for g in range(s.shape[0]):
        while r < rows - 2 and steps[r + 1, 0] < s[g]:
            r += 1
        h = steps[r + 1, 0] - steps[r, 0]
        w = min(max((s[g] - steps[r, 0]) / h, 0.0), 1.0)
        a, b = steps[r], steps[r + 1]
        _hermite(
            a[1 : 1 + n],
            a[1 + n : 1 + 2 * n],
            a[1 + 2 * n :],
            b[1 : 1 + n],
            b[1 + n : 1 + 2 * n],
            b[1 + 2 * n :],
            h,
            w,
            q[g],
        )


@njit(**_OPTS)
def _above(G, shift):  # pragma: no cover - compiled
    """True if ``G - shift I`` (6, 6, symmetric) has a Cholesky factor with pivots above 1e-9 of ``G``'s trace.

    Then every eigenvalue of ``G`` exceeds ``shift`` (the margin covers rounding); ``G`` is left as it was.
    """
    L = np.empty((6, 6))
    tol = 0.0
    for r in range(6):
        tol += G[r, r]
    tol *= 1e-9
    for j in range(6):
        d = G[j, j] - shift
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if d <= tol:
            return False
        L[j, j] = math.sqrt(d)
        for r in range(j + 1, 6):
            t = G[r, j]
            for k in range(j):
                t -= L[r, k] * L[j, k]
            L[r, j] = t / L[j, j]
    return True


@njit(**_OPTS)
def grid_states(links, S, q, gravity, torque, floor, qp, qpp, sigma_min, a, bc, c):  # pragma: no cover - compiled
    """At the joint path's points ``q`` (m, n): ``q', q''`` (m, n) and ``sigma_min`` (m,) of ``J``.

    ``sigma_min`` is the smallest singular value of ``J`` where it is below ``floor`` (or near it:
    within rounding), and ``inf`` where a Cholesky factorisation of ``J J^T - floor^2 I`` proves it
    above (the eigenvalue costs as much as the rest of a point). With ``torque``, also ``a, bc, c``
    (m, n): the coefficients of ``tau = a sigma_ddot + bc sigma_dot^2 + c`` (rigid body, no friction;
    ``c`` under ``gravity``). Returns ``(status, index)``: ``OK`` and -1, or ``SINGULAR`` and the point
    where a solve failed.
    """
    n = links.shape[0]
    work, pose, J, Jd, W = _scratch(n)
    G = np.empty((6, 6))
    b = np.empty(6)
    y = np.empty(6)
    v = np.empty(6)
    p = np.empty(6)
    zero = np.zeros(n)
    none = np.zeros(3)
    wrench = np.zeros(6)
    for i in range(q.shape[0]):
        _kinematics(links, q[i], work, torque, pose)
        if _solve_rates(work, S, J, W, b, y, qp[i]):
            return SINGULAR, i
        _gram(J, G)
        if _above(G, floor * floor):
            sigma_min[i] = math.inf
        else:
            lam, _ = _smallest_eigenvalue_spd(G, v, p)
            sigma_min[i] = math.sqrt(max(lam, 0.0))
        if _curvature(work, qp[i], J, Jd, W, b, y, qpp[i]):
            return SINGULAR, i
        if torque:
            _rnea(links, work, zero, qp[i], none, wrench, False, False, a[i])
            _rnea(links, work, qp[i], qpp[i], none, wrench, False, False, bc[i])
            _rnea(links, work, zero, zero, gravity, wrench, False, False, c[i])
    return OK, -1


@njit(**_OPTS)
def _ratios(n, qd, qdd, tau, inv_v, inv_a, inv_t, has_torque, worst, code):  # pragma: no cover - compiled
    """Fold one instant's ratios to the limits into ``worst[0]`` (with its ``code[0] = kind * n + joint``) and ``worst[1:4]``."""
    for j in range(n):
        rv = abs(qd[j]) * inv_v[j]
        ra = abs(qdd[j]) * inv_a[j]
        rt = abs(tau[j]) * inv_t[j] if has_torque else 0.0
        worst[1] = max(worst[1], rv)
        worst[2] = max(worst[2], ra)
        worst[3] = max(worst[3], rt)
        if rv > worst[0]:
            worst[0] = rv
            code[0] = j
        if ra > worst[0]:
            worst[0] = ra
            code[0] = n + j
        if rt > worst[0]:
            worst[0] = rt
            code[0] = 2 * n + j


@njit(**_OPTS)
def _at_grid(links, g, qp, qpp, a, bc, c, sd, u, friction, has_torque, qd, qdd, tau):  # pragma: no cover - compiled
    """``qd, qdd`` and (with ``has_torque``) ``tau`` at grid point ``g`` at rate ``sd`` and acceleration ``u``."""
    x = sd * sd
    for j in range(qd.shape[0]):
        qd[j] = qp[g, j] * sd
        qdd[j] = qp[g, j] * u + qpp[g, j] * x
        if has_torque:
            t = a[g, j] * u + bc[g, j] * x + c[g, j]
            if friction:
                t += links[j, L_VISC] * qd[j] + links[j, L_COUL] * _coulomb_shape(qd[j], links[j, L_CVEL])
            tau[j] = t


@njit(**_OPTS)
def check_timing(  # pragma: no cover - compiled
    links,
    s,
    q,
    qp,
    qpp,
    a,
    bc,
    c,
    rates,
    times,
    u,
    inv_v,
    inv_a,
    inv_t,
    gravity,
    friction,
    has_torque,
    samples,
    todo,
    worst,
    code,
    peaks,
):
    """The largest ratio to a limit on each interval of a timing, at ``samples + 1`` instants equally spaced in time.

    ``rates`` (N+1,) ``dsigma/dt`` at the grid points, ``times`` (N+1,) their times, ``u`` (N,) the
    intervals' ``d2sigma/dt2``; ``inv_v, inv_a, inv_t`` (n,) the inverse limits (0: free). Writes
    ``worst`` (N,), ``code`` (N,) ``kind * n + joint`` of the largest (kind 0 velocity, 1 acceleration,
    2 torque) and ``peaks`` (N, 3) the largest of each kind, on the intervals where ``todo`` (N,) is
    True (the others are left as they are).

    Inside an interval ``q, q', q''`` are the quintic Hermite interpolant of the grid's and its
    derivatives (no solve: within ``O(h^4)`` of the ODE's rates); the torque is Newton-Euler's there.
    """
    N = s.shape[0] - 1
    n = links.shape[0]
    work = np.empty((n, WORK_WIDTH))
    pose = np.empty((3, 4))
    qi = np.empty(n)
    p1 = np.empty(n)
    p2 = np.empty(n)
    qd = np.empty(n)
    qdd = np.empty(n)
    tau = np.empty(n)
    wrench = np.zeros(6)
    acc = np.zeros(4)
    one = np.zeros(1, np.int64)
    for i in range(N):
        if not todo[i]:
            continue
        h = s[i + 1] - s[i]
        dt = times[i + 1] - times[i]
        acc[:] = 0.0
        one[0] = 0
        for k in range(samples + 1):
            tk = dt * k / samples
            sd = rates[i] + u[i] * tk
            x = sd * sd
            if k == 0 or k == samples:
                _at_grid(links, i if k == 0 else i + 1, qp, qpp, a, bc, c, sd, u[i], friction, has_torque, qd, qdd, tau)
            else:
                sig = min(s[i] + rates[i] * tk + 0.5 * u[i] * tk * tk, s[i + 1])
                _hermite(q[i], qp[i], qpp[i], q[i + 1], qp[i + 1], qpp[i + 1], h, (sig - s[i]) / h, qi)
                _hermite_rates(q[i], qp[i], qpp[i], q[i + 1], qp[i + 1], qpp[i + 1], h, (sig - s[i]) / h, p1, p2)
                if has_torque:
                    _kinematics(links, qi, work, True, pose)
                for j in range(n):
                    qd[j] = p1[j] * sd
                    qdd[j] = p1[j] * u[i] + p2[j] * x
                if has_torque:
                    _rnea(links, work, qd, qdd, gravity, wrench, False, friction, tau)
            _ratios(n, qd, qdd, tau, inv_v, inv_a, inv_t, has_torque, acc, one)
        worst[i] = acc[0]
        code[i] = one[0]
        for k in range(3):
            peaks[i, k] = acc[k + 1]
