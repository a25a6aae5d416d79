"""Numba-compiled kernel of the Slotine-Li joint-torque regressor (private).

The same pass as :func:`chasles.dynamics._regressor_blocks`, the readable
reference, written out with loops: one recursion over the links with the
velocity products polarised in ``(qd, qr)``; each link's force regressor in
its own frame (the base frame at ``q = 0`` carried by the link); joint screws
projected into that frame. Call it through :func:`chasles.dynamics.regressor`
(``method="fast"``) or :func:`regressor_stack`; importing this module imports
numba.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from . import jit_cache as _jit_cache
from . import se3_kernels as _se3_kernels
from .se3_kernels import log_one


def _anchor():
    """Locates this module's numba cache (see :func:`chasles._jit_cache.drop_if_dependencies_changed`)."""


_jit_cache.drop_if_dependencies_changed(_anchor, (_se3_kernels,))

_OPTS: dict[str, Any] = {"cache": True, "nogil": True, "fastmath": False}


@njit(**_OPTS)
def _cr(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(**_OPTS)
def _exp_into(s, t, out):
    # exp(t s) for a unit-omega (revolute/helical) or omega = 0 (prismatic) screw.
    w0, w1, w2 = s[0], s[1], s[2]
    v0, v1, v2 = s[3], s[4], s[5]
    nw = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    for i in range(4):
        for j in range(4):
            out[i, j] = 1.0 if i == j else 0.0
    if nw == 0.0:
        out[0, 3], out[1, 3], out[2, 3] = v0 * t, v1 * t, v2 * t
        return
    th = t * nw
    k0, k1, k2 = w0 / nw, w1 / nw, w2 / nw
    v0, v1, v2 = v0 / nw, v1 / nw, v2 / nw  # per unit angle
    c, sn = math.cos(th), math.sin(th)
    C = 1.0 - c
    out[0, 0] = c + k0 * k0 * C
    out[0, 1] = k0 * k1 * C - k2 * sn
    out[0, 2] = k0 * k2 * C + k1 * sn
    out[1, 0] = k1 * k0 * C + k2 * sn
    out[1, 1] = c + k1 * k1 * C
    out[1, 2] = k1 * k2 * C - k0 * sn
    out[2, 0] = k2 * k0 * C - k1 * sn
    out[2, 1] = k2 * k1 * C + k0 * sn
    out[2, 2] = c + k2 * k2 * C
    # p = (th I + (1 - cos) K + (th - sin) K^2) v, K = skew(k)
    kv0 = k1 * v2 - k2 * v1
    kv1 = k2 * v0 - k0 * v2
    kv2 = k0 * v1 - k1 * v0
    kkv0 = k1 * kv2 - k2 * kv1
    kkv1 = k2 * kv0 - k0 * kv2
    kkv2 = k0 * kv1 - k1 * kv0
    out[0, 3] = th * v0 + C * kv0 + (th - sn) * kkv0
    out[1, 3] = th * v1 + C * kv1 + (th - sn) * kkv1
    out[2, 3] = th * v2 + C * kv2 + (th - sn) * kkv2


@njit(**_OPTS)
def _matmul4(a, b, out):
    for i in range(4):
        for j in range(4):
            acc = 0.0
            for k in range(4):
                acc += a[i, k] * b[k, j]
            out[i, j] = acc


@njit(**_OPTS)
def _to_frame(P, V, out):
    # Ad(P)^-1 V: w' = R' w, v' = R' (v - p x w).
    w0, w1, w2 = V[0], V[1], V[2]
    p0, p1, p2 = P[0, 3], P[1, 3], P[2, 3]
    u0 = V[3] - (p1 * w2 - p2 * w1)
    u1 = V[4] - (p2 * w0 - p0 * w2)
    u2 = V[5] - (p0 * w1 - p1 * w0)
    for i in range(3):
        out[i] = P[0, i] * w0 + P[1, i] * w1 + P[2, i] * w2
        out[3 + i] = P[0, i] * u0 + P[1, i] * u1 + P[2, i] * u2


@njit(**_OPTS)
def _bracket_add(a, b, scale, out):
    # out += scale [a, b],  [a, b] = (wa x wb, wa x vb + va x wb)
    out[0] += scale * (a[1] * b[2] - a[2] * b[1])
    out[1] += scale * (a[2] * b[0] - a[0] * b[2])
    out[2] += scale * (a[0] * b[1] - a[1] * b[0])
    out[3] += scale * (a[1] * b[5] - a[2] * b[4] + a[4] * b[2] - a[5] * b[1])
    out[4] += scale * (a[2] * b[3] - a[0] * b[5] + a[5] * b[0] - a[3] * b[2])
    out[5] += scale * (a[0] * b[4] - a[1] * b[3] + a[3] * b[1] - a[4] * b[0])


@njit(**_OPTS)
def _momentum(V, K):
    # K(V) with N V = K(V) theta, theta = (m, h, Ixx, Ixy, Iyy, Ixz, Iyz, Izz).
    for i in range(6):
        for j in range(10):
            K[i, j] = 0.0
    w0, w1, w2, v0, v1, v2 = V[0], V[1], V[2], V[3], V[4], V[5]
    K[3, 0], K[4, 0], K[5, 0] = v0, v1, v2
    # h x v = -skew(v) h ; w x h = skew(w) h
    K[0, 2], K[0, 3] = v2, -v1
    K[1, 1], K[1, 3] = -v2, v0
    K[2, 1], K[2, 2] = v1, -v0
    K[3, 2], K[3, 3] = -w2, w1
    K[4, 1], K[4, 3] = w2, -w0
    K[5, 1], K[5, 2] = -w1, w0
    K[0, 4] = w0
    K[0, 5], K[1, 5] = w1, w0
    K[1, 6] = w1
    K[0, 7], K[2, 7] = w2, w0
    K[1, 8], K[2, 8] = w2, w1
    K[2, 9] = w2


@njit(**_OPTS)
def _ad_T_sub(x, K, c, scale, F):
    # F[:, c] -= scale ad(x)' K[:, c];  ad(x)' h = (-w x ha - v x hl, -w x hl)
    w0, w1, w2, v0, v1, v2 = x[0], x[1], x[2], x[3], x[4], x[5]
    a0, a1, a2, l0, l1, l2 = K[0, c], K[1, c], K[2, c], K[3, c], K[4, c], K[5, c]
    F[0, c] += scale * ((w1 * a2 - w2 * a1) + (v1 * l2 - v2 * l1))
    F[1, c] += scale * ((w2 * a0 - w0 * a2) + (v2 * l0 - v0 * l2))
    F[2, c] += scale * ((w0 * a1 - w1 * a0) + (v0 * l1 - v1 * l0))
    F[3, c] += scale * (w1 * l2 - w2 * l1)
    F[4, c] += scale * (w2 * l0 - w0 * l2)
    F[5, c] += scale * (w0 * l1 - w1 * l0)


@njit(**_OPTS)
def _force_regressor(x, y, a, Kx, Ky, F):
    # F = K(a) - (ad(x)' K(y) + ad(y)' K(x)) / 2
    _momentum(a, F)
    _momentum(x, Kx)
    _momentum(y, Ky)
    for c in range(10):
        _ad_T_sub(x, Ky, c, 0.5, F)
        _ad_T_sub(y, Kx, c, 0.5, F)


@njit(inline="always", **_OPTS)
def _twist_step(s, qd_i, qr_i, qdr_i, Vx, Vy, dV):
    """Add joint ``i`` (screw ``s``) to the twists ``Vx`` (at ``qd``), ``Vy`` (at ``qr``) and the acceleration ``dV``."""
    for k in range(6):
        dV[k] += s[k] * qdr_i
    _bracket_add(Vx, s, 0.5 * qr_i, dV)
    _bracket_add(Vy, s, 0.5 * qd_i, dV)
    for k in range(6):
        Vx[k] += s[k] * qd_i
        Vy[k] += s[k] * qr_i


@njit(**_OPTS)
def regressor_one(screws, home, q, qd, qr, qdr, gravity, Y, Yp):
    """Fill ``Y`` (n, 10 n) and ``Yp`` (n, 10) at one state; returns 0."""
    n = q.shape[0]
    P = np.eye(4)
    step = np.empty((4, 4))
    nxt = np.empty((4, 4))
    S = np.empty((n, 6))
    Vx = np.zeros(6)
    Vy = np.zeros(6)
    dV = np.zeros(6)
    dV[3], dV[4], dV[5] = -gravity[0], -gravity[1], -gravity[2]
    x = np.empty(6)
    y = np.empty(6)
    a = np.empty(6)
    sl = np.empty(6)
    Kx = np.empty((6, 10))
    Ky = np.empty((6, 10))
    F = np.empty((6, 10))
    for j in range(n):
        for c in range(10 * n):
            Y[j, c] = 0.0
    for i in range(n):
        # s_i(q) = Ad(P_{i-1}) s_i(0)
        s0 = screws[i]
        w0 = P[0, 0] * s0[0] + P[0, 1] * s0[1] + P[0, 2] * s0[2]
        w1 = P[1, 0] * s0[0] + P[1, 1] * s0[1] + P[1, 2] * s0[2]
        w2 = P[2, 0] * s0[0] + P[2, 1] * s0[1] + P[2, 2] * s0[2]
        r0 = P[0, 0] * s0[3] + P[0, 1] * s0[4] + P[0, 2] * s0[5]
        r1 = P[1, 0] * s0[3] + P[1, 1] * s0[4] + P[1, 2] * s0[5]
        r2 = P[2, 0] * s0[3] + P[2, 1] * s0[4] + P[2, 2] * s0[5]
        p0, p1, p2 = P[0, 3], P[1, 3], P[2, 3]
        S[i, 0], S[i, 1], S[i, 2] = w0, w1, w2
        S[i, 3] = p1 * w2 - p2 * w1 + r0
        S[i, 4] = p2 * w0 - p0 * w2 + r1
        S[i, 5] = p0 * w1 - p1 * w0 + r2
        s = S[i]
        _exp_into(s0, q[i], step)
        _matmul4(P, step, nxt)
        P[:, :] = nxt
        _twist_step(s, qd[i], qr[i], qdr[i], Vx, Vy, dV)
        _to_frame(P, Vx, x)
        _to_frame(P, Vy, y)
        _to_frame(P, dV, a)
        _force_regressor(x, y, a, Kx, Ky, F)
        for j in range(i + 1):
            _to_frame(P, S[j], sl)
            for c in range(10):
                acc = 0.0
                for k in range(6):
                    acc += sl[k] * F[k, c]
                Y[j, 10 * i + c] = acc
    _matmul4(P, home, nxt)  # the tool frame
    _to_frame(nxt, Vx, x)
    _to_frame(nxt, Vy, y)
    _to_frame(nxt, dV, a)
    _force_regressor(x, y, a, Kx, Ky, F)
    for j in range(n):
        _to_frame(nxt, S[j], sl)
        for c in range(10):
            acc = 0.0
            for k in range(6):
                acc += sl[k] * F[k, c]
            Yp[j, c] = acc
    return 0


@njit(**_OPTS)
def regressor_batch(screws, home, q, qd, qr, qdr, gravity, Y, Yp):
    """:func:`regressor_one` over a stack: ``q`` etc. (m, n), ``Y`` (m, n, 10 n), ``Yp`` (m, n, 10)."""
    for k in range(q.shape[0]):
        regressor_one(screws, home, q[k], qd[k], qr[k], qdr[k], gravity, Y[k], Yp[k])
    return 0


def regressor_stack(robot, q, qd, qr, qdr, gravity):
    """``(Y, Yp)`` for a stack of checked states of shape (m, n); see :func:`regressor_one`."""
    m, n = q.shape
    Y = np.empty((m, n, 10 * n))
    Yp = np.empty((m, n, 10))
    c = np.ascontiguousarray
    regressor_batch(
        c(robot.screws, dtype=float),
        c(robot.home_pose, dtype=float),
        c(q, dtype=float),
        c(qd, dtype=float),
        c(qr, dtype=float),
        c(qdr, dtype=float),
        c(gravity, dtype=float),
        Y,
        Yp,
    )
    return Y, Yp


# ------------------------------------------------- the adaptive law's step
_SERIES_ANGLE = 0.1  # as chasles.control.adaptive


@njit(**_OPTS)
def _mm3(A, B):
    # 3x3 product by loops: numba's @ calls BLAS, slow at this size.
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
    return C


@njit(**_OPTS)
def _mv3(A, x):
    return np.array(
        [
            A[0, 0] * x[0] + A[0, 1] * x[1] + A[0, 2] * x[2],
            A[1, 0] * x[0] + A[1, 1] * x[1] + A[1, 2] * x[2],
            A[2, 0] * x[0] + A[2, 1] * x[1] + A[2, 2] * x[2],
        ]
    )


@njit(**_OPTS)
def _left_jacobian_solve(e, r, out):
    """``out = Jl(e)^-1 r`` (chasles.control.adaptive.se3_left_jacobian), by cross products."""
    w0, w1, w2, p0, p1, p2 = e[0], e[1], e[2], e[3], e[4], e[5]
    th2 = w0 * w0 + w1 * w1 + w2 * w2
    th = math.sqrt(th2)
    if th < _SERIES_ANGLE:
        b = 1.0 / 6.0 - th2 / 120.0 + th2 * th2 / 5040.0 - th2**3 / 362880.0
        c = 1.0 / 24.0 - th2 / 720.0 + th2 * th2 / 40320.0 - th2**3 / 3628800.0
        d = -1.0 / 120.0 + th2 / 5040.0 - th2 * th2 / 362880.0 + th2**3 / 39916800.0
        dinv = 1.0 / 12.0 + th2 / 720.0 + th2 * th2 / 30240.0 + th2**3 / 1209600.0
    else:
        sn, co = math.sin(th), math.cos(th)
        b = (th - sn) / th**3
        c = (0.5 * th2 + co - 1.0) / th2**2
        d = (th - sn - th**3 / 6.0) / th**5
        dinv = (1.0 - th * sn / (2.0 * (1.0 - co))) / th2
    d = 0.5 * (c + 3.0 * d)
    # Jw^-1 u = u - w x u / 2 + dinv w x (w x u)
    u0, u1, u2 = r[0], r[1], r[2]
    k0, k1, k2 = _cr(w0, w1, w2, u0, u1, u2)
    kk0, kk1, kk2 = _cr(w0, w1, w2, k0, k1, k2)
    e0, e1, e2 = u0 - 0.5 * k0 + dinv * kk0, u1 - 0.5 * k1 + dinv * kk1, u2 - 0.5 * k2 + dinv * kk2
    # Q u, W = skew(w), P = skew(rho): 0.5 P + b (WP + PW + WPW) + c (WWP + PWW - 3 WPW) + d (WPWW + WWPW)
    Pu = _cr(p0, p1, p2, e0, e1, e2)
    Wu = _cr(w0, w1, w2, e0, e1, e2)
    WPu = _cr(w0, w1, w2, *Pu)
    PWu = _cr(p0, p1, p2, *Wu)
    WPWu = _cr(w0, w1, w2, *PWu)
    WWPu = _cr(w0, w1, w2, *WPu)
    WWu = _cr(w0, w1, w2, *Wu)
    PWWu = _cr(p0, p1, p2, *WWu)
    WPWWu = _cr(w0, w1, w2, *_cr(p0, p1, p2, *WWu))
    WWPWu = _cr(w0, w1, w2, *WPWu)
    v0 = r[3] - (
        0.5 * Pu[0]
        + b * (WPu[0] + PWu[0] + WPWu[0])
        + c * (WWPu[0] + PWWu[0] - 3.0 * WPWu[0])
        + d * (WPWWu[0] + WWPWu[0])
    )
    v1 = r[4] - (
        0.5 * Pu[1]
        + b * (WPu[1] + PWu[1] + WPWu[1])
        + c * (WWPu[1] + PWWu[1] - 3.0 * WPWu[1])
        + d * (WPWWu[1] + WWPWu[1])
    )
    v2 = r[5] - (
        0.5 * Pu[2]
        + b * (WPu[2] + PWu[2] + WPWu[2])
        + c * (WWPu[2] + PWWu[2] - 3.0 * WPWu[2])
        + d * (WPWWu[2] + WWPWu[2])
    )
    q = _cr(w0, w1, w2, v0, v1, v2)
    qq = _cr(w0, w1, w2, *q)
    out[0], out[1], out[2] = e0, e1, e2
    out[3] = v0 - 0.5 * q[0] + dinv * qq[0]
    out[4] = v1 - 0.5 * q[1] + dinv * qq[1]
    out[5] = v2 - 0.5 * q[2] + dinv * qq[2]


@njit(**_OPTS)
def _Ad_apply(R, p, V, out):
    # Ad(g) V = (R w, p x R w + R v)
    w = _mv3(R, V[:3])
    v = _mv3(R, V[3:])
    out[0], out[1], out[2] = w[0], w[1], w[2]
    out[3] = p[1] * w[2] - p[2] * w[1] + v[0]
    out[4] = p[2] * w[0] - p[0] * w[2] + v[1]
    out[5] = p[0] * w[1] - p[1] * w[0] + v[2]


@njit(**_OPTS)
def _chain(screws, home, q, qd):
    """The tool pose ``g`` (4, 4), the spatial Jacobian ``J`` (6, n), its columns ``[V_{i-1}, s_i]`` and the
    tool twist ``V`` (allocated)."""
    n = q.shape[0]
    P = np.eye(4)
    step = np.empty((4, 4))
    g = np.empty((4, 4))
    J = np.empty((6, n))
    Jd = np.zeros((6, n))  # column i: [V_{i-1}, s_i]
    V = np.zeros(6)
    for i in range(n):
        s0 = screws[i]
        _Ad_apply(P[:3, :3], P[:3, 3], s0, J[:, i])
        _bracket_add(V, J[:, i], 1.0, Jd[:, i])
        for c in range(6):
            V[c] += J[c, i] * qd[i]
        _exp_into(s0, q[i], step)
        _matmul4(P, step, g)
        P[:, :] = g
    _matmul4(P, home, g)  # tool pose
    return g, J, Jd, V


@njit(**_OPTS)
def _se3_reference(gd, g, V, Vd, dVd, lam):
    """The SE(3) law's reference twist ``V_r = Ad(E^-1) V_d + lam e`` and its rate (allocated), ``E = g_d g^-1``."""
    RE = _mm3(gd[:3, :3], g[:3, :3].T)
    pE = gd[:3, 3] - _mv3(RE, g[:3, 3])
    E = np.eye(4)
    E[:3, :3] = RE
    E[:3, 3] = pE
    e = np.empty(6)
    log_one(E, e)
    # back = Ad(E^-1): R', -R' p
    RT = np.ascontiguousarray(RE.T)
    pinv = -_mv3(RT, pE)
    Wd = np.empty(6)
    _Ad_apply(RT, pinv, Vd, Wd)
    AdV = np.empty(6)
    _Ad_apply(RE, pE, V, AdV)
    edot = np.empty(6)
    _left_jacobian_solve(e, Vd - AdV, edot)
    Vr = np.empty(6)
    dVr = np.empty(6)
    _Ad_apply(RT, pinv, dVd, dVr)
    for c in range(6):
        dVr[c] += lam * edot[c]
        Vr[c] = Wd[c] + lam * e[c]
    _bracket_add(V, Wd, 1.0, dVr)
    return Vr, dVr


@njit(**_OPTS)
def _sigma_min_gram(B):
    """Smallest singular value of ``B`` (k, n), ``k <= n``, from the eigenvalues of ``B B'``."""
    m, n = B.shape
    G = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            acc = 0.0
            for c in range(n):
                acc += B[i, c] * B[j, c]
            G[i, j] = acc
    return math.sqrt(max(np.linalg.eigvalsh(G)[0], 0.0)), G


@njit(inline="always", **_OPTS)
def _sliding_terms(screws, home, q, qd, qr, qdr, k, gravity, s, a, Y, Yp):
    """``s = qd - qr``, ``a = qdr - k s`` and the regressors ``Y``, ``Yp`` at ``(qr, a)``."""
    for i in range(q.shape[0]):
        s[i] = qd[i] - qr[i]
        a[i] = qdr[i] - k * s[i]
    regressor_one(screws, home, q, qd, qr, a, gravity, Y, Yp)


@njit(**_OPTS)
def adaptive_terms_one(screws, home, q, qd, gd, Vd, dVd, lam, k, gravity, threshold, s, a, qr, Y, Yp):
    """The adaptive law's step (see chasles.control.adaptive): fills s, a, qr, Y, Yp; returns sigma_min.

    Below ``threshold`` it returns sigma_min at once, filling nothing (the caller raises or damps).
    """
    n = q.shape[0]
    g, J, _, V = _chain(screws, home, q, qd)
    Vr, dVr = _se3_reference(gd, g, V, Vd, dVd, lam)
    sigma, _ = _sigma_min_gram(J)
    if sigma < threshold:
        return sigma
    qr[:] = np.linalg.solve(J, Vr)
    # Jdot(qd) qr = sum_i qr_i [V_{i-1}, s_i], V_{i-1} the twist of link i - 1
    Vb = np.zeros(6)
    for i in range(n):
        _bracket_add(Vb, J[:, i], -qr[i], dVr)
        for c in range(6):
            Vb[c] += J[c, i] * qd[i]
    qdr = np.linalg.solve(J, dVr)
    _sliding_terms(screws, home, q, qd, qr, qdr, k, gravity, s, a, Y, Yp)
    return sigma


@njit(**_OPTS)
def _cross_into(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(**_OPTS)
def _cross3(a, b):
    out = np.empty(3)
    _cross_into(a, b, out)
    return out


@njit(**_OPTS)
def _tool_rows(R, w, wr, dwr, out, dout):
    # out = R' wr, dout = R' (dwr - w x wr): a base-frame vector in tool axes and its rate (tuples in, rows out).
    c0, c1, c2 = _cr(w[0], w[1], w[2], wr[0], wr[1], wr[2])
    c0, c1, c2 = dwr[0] - c0, dwr[1] - c1, dwr[2] - c2
    for i in range(3):
        out[i] = R[0, i] * wr[0] + R[1, i] * wr[1] + R[2, i] * wr[2]
        dout[i] = R[0, i] * c0 + R[1, i] * c1 + R[2, i] * c2


@njit(**_OPTS)
def adaptive_terms_task_one(
    screws, home, q, qd, gd, Vd, dVd, lam, k, gravity, threshold, rows, angular_mode, free_axis, z, dz, s, a, qr, Y, Yp
):
    """:func:`adaptive_terms_one` for any joint count and task; returns sigma_min of ``B = T J``.

    ``rows``: the controlled tool-frame rows (all six: the spatial twist, ``T = I``); ``angular_mode``
    0 (no angular row), 1 (the SE(3) law's rotation rows), 2 (the approach axis ``free_axis``); ``z``,
    ``dz``: the null-space reference rate and its derivative. ``q_r = z + B' mu``, ``(B B') mu = y_r - B z``
    and ``qd_r = x + B' (B B')^-1 (dy_r - dB q_r - B x)``, ``x = dz + dB' mu`` (chasles.control.adaptive).
    Below ``threshold`` it returns sigma_min at once, filling nothing (the caller raises or damps).
    """
    n = q.shape[0]
    m = rows.shape[0]
    g, J, Jd, V = _chain(screws, home, q, qd)
    if m == 6 or angular_mode == 1:
        Vr, dVr = _se3_reference(gd, g, V, Vd, dVd, lam)
    else:
        Vr, dVr = np.zeros(6), np.zeros(6)
    B = np.empty((m, n))
    dB = np.empty((m, n))
    y = np.empty(m)
    dy = np.empty(m)
    if m == 6:  # the full task: the spatial twist, as the six-joint law
        for r in range(6):
            y[r] = Vr[r]
            dy[r] = dVr[r]
            for i in range(n):
                B[r, i] = J[r, i]
                dB[r, i] = Jd[r, i]
    else:
        yf, dyf = _tool_targets(g, V, gd, Vd, dVd, Vr, dVr, lam, angular_mode, free_axis)
        _tool_task(g, J, Jd, V, rows, B, dB)
        for r in range(m):
            y[r] = yf[rows[r]]
            dy[r] = dyf[rows[r]]
    sigma, G = _sigma_min_gram(B)
    if sigma < threshold:
        return sigma
    qdr = _reference_rates(B, dB, G, y, dy, z, dz, qr)
    _sliding_terms(screws, home, q, qd, qr, qdr, k, gravity, s, a, Y, Yp)
    return sigma


@njit(**_OPTS)
def _tool_targets(g, V, gd, Vd, dVd, Vr, dVr, lam, angular_mode, free_axis):
    """The reduced task's reference rows (angular 0:3, linear 3:6) and their rates in the tool frame (allocated)."""
    R = np.ascontiguousarray(g[:3, :3])
    pt = g[:3, 3].copy()
    w = V[:3].copy()
    yf = np.zeros(6)
    dyf = np.zeros(6)
    # the tool point: u = pd_d + lam (p_d - p), rows R' u
    wd, vd, dwd, dvd = Vd[:3].copy(), Vd[3:].copy(), dVd[:3].copy(), dVd[3:].copy()
    pd = gd[:3, 3].copy()
    dp = V[3:] + _cross3(w, pt)
    dpd = vd + _cross3(wd, pd)
    ddpd = dvd + _cross3(dwd, pd) + _cross3(wd, dpd)
    u = dpd + lam * (pd - pt)
    du = ddpd + lam * (dpd - dp)
    _tool_rows(R, w, u, du, yf[3:], dyf[3:])
    if angular_mode == 2:  # the approach axis a = R e_k: omega_r = a x (ad_d + lam (a_d - a))
        ax = R[:, free_axis].copy()
        axd = gd[:3, free_axis].copy()
        da = _cross3(w, ax)
        dad = _cross3(wd, axd)
        ddad = _cross3(dwd, axd) + _cross3(wd, dad)
        ar = dad + lam * (axd - ax)
        dar = ddad + lam * (dad - da)
        _tool_rows(R, w, _cross3(ax, ar), _cross3(da, ar) + _cross3(ax, dar), yf[:3], dyf[:3])
    elif angular_mode == 1:  # the rotation rows of the SE(3) law
        _tool_rows(R, w, Vr[:3].copy(), dVr[:3].copy(), yf[:3], dyf[:3])
    return yf, dyf


@njit(**_OPTS)
def _tool_task(g, J, Jd, V, rows, B, dB):
    """``B`` = rows of ``Ad(g^-1) J``, ``dB`` = rows of ``Ad(g^-1) (Jdot - ad(V) J)``."""
    n = J.shape[1]
    col = np.empty(6)
    dcol = np.empty(6)
    tmp = np.empty(6)
    for i in range(n):
        _to_frame(g, J[:, i], col)
        for c in range(6):
            tmp[c] = Jd[c, i]
        _bracket_add(V, J[:, i], -1.0, tmp)
        _to_frame(g, tmp, dcol)
        for r in range(rows.shape[0]):
            B[r, i] = col[rows[r]]
            dB[r, i] = dcol[rows[r]]


@njit(inline="always", **_OPTS)
def _rate_rhs(dy, B, dB, qr, x, m, n, out):
    """``out[:m] = dy - dB qr - B x`` over the first ``m`` rows and ``n`` columns of ``B``, ``dB``."""
    for r in range(m):
        acc = dy[r]
        for c in range(n):
            acc -= dB[r, c] * qr[c] + B[r, c] * x[c]
        out[r] = acc


@njit(**_OPTS)
def _reference_rates(B, dB, G, y, dy, z, dz, qr):
    """``q_r = z + B' mu`` (into ``qr``) and ``qd_r`` (returned), ``G = B B'``; see :func:`adaptive_terms_task_one`."""
    m, n = B.shape
    rhs = y.copy()
    for r in range(m):
        for c in range(n):
            rhs[r] -= B[r, c] * z[c]
    mu = np.linalg.solve(G, rhs)
    x = dz.copy()
    for c in range(n):
        acc = z[c]
        for r in range(m):
            acc += B[r, c] * mu[r]
            x[c] += dB[r, c] * mu[r]
        qr[c] = acc
    _rate_rhs(dy, B, dB, qr, x, m, n, rhs)
    nu = np.linalg.solve(G, rhs)
    qdr = np.empty(n)
    for c in range(n):
        acc = x[c]
        for r in range(m):
            acc += B[r, c] * nu[r]
        qdr[c] = acc
    return qdr


@njit(**_OPTS)
def _pseudo_inertia_into(theta, start, length, J):
    """Write the scaled pseudo-inertia (4x4) of the body ``theta[start:start+10]`` into ``J``.

    Lengths in units of ``length``: ``J[:3, :3] = (tr(I) / 2 - I) / length^2``,
    ``J[:3, 3] = h / length``, ``J[3, 3] = m``; the inverse is
    :func:`_theta_from_pseudo_inertia`.
    """
    m = theta[start]
    h0, h1, h2 = theta[start + 1], theta[start + 2], theta[start + 3]
    ixx, ixy, iyy, ixz, iyz, izz = theta[start + 4 : start + 10]
    half = 0.5 * (ixx + iyy + izz)
    l2 = length * length
    J[0, 0], J[1, 1], J[2, 2] = (half - ixx) / l2, (half - iyy) / l2, (half - izz) / l2
    J[0, 1] = J[1, 0] = -ixy / l2
    J[0, 2] = J[2, 0] = -ixz / l2
    J[1, 2] = J[2, 1] = -iyz / l2
    J[0, 3] = J[3, 0] = h0 / length
    J[1, 3] = J[3, 1] = h1 / length
    J[2, 3] = J[3, 2] = h2 / length
    J[3, 3] = m


@njit(**_OPTS)
def _theta_from_pseudo_inertia(J, l2, length, theta, start):
    """Write the 10 parameters of the body at ``theta[start:]`` from its scaled pseudo-inertia ``J`` (4x4).

    The inverse of the scaling the projections apply: lengths in units of
    ``length`` (``l2 = length^2``); mass ``J[3, 3]``, first moments
    ``J[:3, 3] length``, rotational inertia ``tr(S) I - S`` with ``S = J[:3, :3] l2``.
    """
    S00, S11, S22 = J[0, 0] * l2, J[1, 1] * l2, J[2, 2] * l2
    tr = S00 + S11 + S22
    theta[start] = J[3, 3]
    theta[start + 1] = J[0, 3] * length
    theta[start + 2] = J[1, 3] * length
    theta[start + 3] = J[2, 3] * length
    theta[start + 4] = tr - S00
    theta[start + 5] = -J[0, 1] * l2
    theta[start + 6] = tr - S11
    theta[start + 7] = -J[0, 2] * l2
    theta[start + 8] = -J[1, 2] * l2
    theta[start + 9] = tr - S22


@njit(inline="always", **_OPTS)
def _theta_from_eigen(U, lam, J, l2, length, theta, start):
    """The body ``theta[start:start+10]`` from the pseudo-inertia ``J = U diag(lam) U'`` (``J`` (4, 4) filled)."""
    for i in range(4):
        for j in range(4):
            acc = 0.0
            for c in range(4):
                acc += U[i, c] * lam[c] * U[j, c]
            J[i, j] = acc
    _theta_from_pseudo_inertia(J, l2, length, theta, start)


@njit(**_OPTS)
def project_body(theta, start, length, low, total):
    """Project the body ``theta[start:start+10]`` onto ``{J_l >= low, tr J_l <= total}`` in place.

    ``J_l`` is the scaled pseudo-inertia of chasles.control.adaptive; returns
    whether the parameters moved.
    """
    l2 = length * length
    J = np.empty((4, 4))
    _pseudo_inertia_into(theta, start, length, J)
    lam, U = np.linalg.eigh(J)
    if lam[0] >= low and lam.sum() <= total:
        return False
    x = np.maximum(lam, low)
    if x.sum() > total:
        u = np.sort(lam)[::-1]
        nu = 0.0
        for k in range(1, 5):
            nu = (u[:k].sum() + (4 - k) * low - total) / k
            if k == 4 or u[k] - nu <= low:
                break
        x = np.maximum(lam - nu, low)
    _theta_from_eigen(U, x, J, l2, length, theta, start)
    return True
