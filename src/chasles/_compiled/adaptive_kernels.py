"""Numba-compiled control step of the adaptive screw tracking law: one call per ``torque`` (private).

:class:`chasles.control.adaptive.AdaptiveScrewTrackingController` packs its
law once into a flat ``law`` array (declared in
:mod:`chasles._compiled.adaptive_layout`) and calls :func:`adaptive_law_one` on every ``torque``. The
call does what the law's ``"numpy"`` method does in Python, in order:

1. refuses a ``t`` before the previous call's (:data:`NOT_MONOTONIC`);
2. advances the estimate by the previous call's gradient (explicit Euler with
   ``Gamma``, scaled down to ``max_rate``, projected onto each body's
   consistent set and the friction box), counting the limited and projected
   steps;
3. evaluates ``g_d(t)``, ``V_d``, ``dV_d`` of a :class:`~chasles.paths.ScrewPath`
   (:func:`chasles._law_kernels._desired_pose`; other paths are written into
   the same slots by Python), and the posture's null-space reference;
4. the law: ``q_r``, ``qd_r``, ``s``, ``a = qd_r - k s`` (six joints: ``J^-1``;
   otherwise the pseudo-inverse of ``B = T J``), then ``tau = Ya theta_hat``
   and the gradient ``Ya' s`` by one recursion over the bodies, without
   forming ``Ya`` (each body's force regressor contracted with its parameters
   for ``tau`` and with the accumulated sliding twist for the gradient);
5. the torque limits, the deadzone and "no adaptation while saturated", and
   the diagnostics (``Diagnostics.counts``).

Below the singular-value threshold it returns :data:`SINGULAR` after step 2
(the caller then raises or damps with the numpy law). The numbers are those
of the numpy reference to round-off (tests/test_adaptive.py).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import float64, int64, njit

from . import adaptive_layout as _layout
from . import jit_cache as _jit_cache
from . import kernels as _kernels
from . import law_kernels as _law_kernels
from . import law_kernels as lk
from . import law_layout as _law_layout
from . import layout as _layout_module
from . import regressor_kernels as _regressor_kernels
from . import se3_kernels as _se3_kernels
from . import warmup as _warmup
from .adaptive_layout import (
    A_ADAPT,
    A_ALL,
    A_ANGULAR,
    A_DEADZONE,
    A_FBOUND,
    A_FMODE,
    A_FREE,
    A_GAMMA_F,
    A_GRAVITY,
    A_K,
    A_LAM,
    A_LIMITS,
    A_M,
    A_MAX_RATE,
    A_N,
    A_NB,
    A_NI,
    A_NROWS,
    A_NULL,
    A_PATH,
    A_PKD,
    A_PKP,
    A_PLG,
    A_ROWS,
    A_SQUARE,
    A_THRESHOLD,
    B_GAMMA,
    B_L,
    B_LAST,
    B_LENGTH,
    B_LOW,
    B_START,
    B_TOTAL,
    BODY_WIDTH,
    LAW_SECONDS,
    NULL_POSTURE,
    NULL_ZERO,
    O_ARMATURE,
    O_BODIES,
    O_COULOMB,
    O_CVEL,
    O_DZ,
    O_GRAD,
    O_HOME,
    O_LIMITS,
    O_LINKS,
    O_POSTURE_HIGH,
    O_POSTURE_LOW,
    O_REST,
    O_SCREWS,
    O_SMOOTH,
    O_STEP,
    O_THETA,
    O_VISCOUS,
    O_Z,
    P_NOT_MONOTONIC,
    P_SINGULAR,
    S_HAS_PREV,
    S_HOLD_DT,
    S_PENDING,
    S_PROJ,
    S_RATE,
    S_REST_SET,
    S_SAT,
    S_T_PREV,
)
from .kernels import (
    _all_finite,
    _at,
    _cholesky_apply,
    _cholesky_factor,
    _compose34,
    _gram_into,
    _jacobi_sigma_min6,
    _jacobi_sigma_min_rows,
    _lu_solve,
    _smallest_eigenvalue_spd,
    clip_torque,
)
from .layout import Layout
from .regressor_kernels import (
    _bracket_add,
    _cr,
    _exp_into,
    _left_jacobian_solve,
    _pseudo_inertia_into,
    _rate_rhs,
    _theta_from_eigen,
    _to_frame,
    _tool_rows,
    _twist_step,
)
from .se3_kernels import _log_into


def _anchor():
    """Locates this module's numba cache (see :func:`chasles._jit_cache.drop_if_dependencies_changed`)."""


_jit_cache.drop_if_dependencies_changed(
    _anchor, (_kernels, _law_kernels, _regressor_kernels, _se3_kernels, _layout, _law_layout, _layout_module)
)

_OPTS: dict[str, Any] = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}

# ------------------------------------------------------------ law layout
# The layout (pure Python, so that the law packs without numba) is chasles._compiled.adaptive_layout's, its
# path slots chasles._compiled.law_layout's (which _law_kernels reads).
SINGULAR = P_SINGULAR
NOT_MONOTONIC = P_NOT_MONOTONIC
OVERFLOW = _law_layout.OVERFLOW


# ------------------------------------------------------------ small helpers
@njit(**_OPTS)
def _ad_apply(P, V, out):
    # Ad(P) V for P a (3, 4) [R | p]: (R w, p x R w + R v)
    w0 = P[0, 0] * V[0] + P[0, 1] * V[1] + P[0, 2] * V[2]
    w1 = P[1, 0] * V[0] + P[1, 1] * V[1] + P[1, 2] * V[2]
    w2 = P[2, 0] * V[0] + P[2, 1] * V[1] + P[2, 2] * V[2]
    c0, c1, c2 = _cr(P[0, 3], P[1, 3], P[2, 3], w0, w1, w2)
    out[3] = P[0, 0] * V[3] + P[0, 1] * V[4] + P[0, 2] * V[5] + c0
    out[4] = P[1, 0] * V[3] + P[1, 1] * V[4] + P[1, 2] * V[5] + c1
    out[5] = P[2, 0] * V[3] + P[2, 1] * V[4] + P[2, 2] * V[5] + c2
    out[0], out[1], out[2] = w0, w1, w2


@njit(**_OPTS)
def _inertia_apply(th, o, V, out):
    # N(theta) V = (Io w + h x v, m v + w x h), theta = law[o:o+10] = (m, h, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)
    m, h0, h1, h2 = th[o], th[o + 1], th[o + 2], th[o + 3]
    ixx, ixy, iyy, ixz, iyz, izz = th[o + 4], th[o + 5], th[o + 6], th[o + 7], th[o + 8], th[o + 9]
    w0, w1, w2, v0, v1, v2 = V[0], V[1], V[2], V[3], V[4], V[5]
    a0, a1, a2 = _cr(h0, h1, h2, v0, v1, v2)
    b0, b1, b2 = _cr(w0, w1, w2, h0, h1, h2)
    out[0] = ixx * w0 + ixy * w1 + ixz * w2 + a0
    out[1] = ixy * w0 + iyy * w1 + iyz * w2 + a1
    out[2] = ixz * w0 + iyz * w1 + izz * w2 + a2
    out[3] = m * v0 + b0
    out[4] = m * v1 + b1
    out[5] = m * v2 + b2


@njit(**_OPTS)
def _ad_T_add(x, h, scale, out):
    # out -= scale ad(x)' h,  ad(x)' h = (-w x ha - v x hl, -w x hl)
    w0, w1, w2, v0, v1, v2 = x[0], x[1], x[2], x[3], x[4], x[5]
    a0, a1, a2, l0, l1, l2 = h[0], h[1], h[2], h[3], h[4], h[5]
    out[0] += scale * ((w1 * a2 - w2 * a1) + (v1 * l2 - v2 * l1))
    out[1] += scale * ((w2 * a0 - w0 * a2) + (v2 * l0 - v0 * l2))
    out[2] += scale * ((w0 * a1 - w1 * a0) + (v0 * l1 - v1 * l0))
    out[3] += scale * (w1 * l2 - w2 * l1)
    out[4] += scale * (w2 * l0 - w0 * l2)
    out[5] += scale * (w0 * l1 - w1 * l0)


@njit(**_OPTS)
def _momentum_T_add(V, u, scale, out, o):
    # out[o:o+10] += scale K(V)' u, with N(theta) V = K(V) theta
    w0, w1, w2, v0, v1, v2 = V[0], V[1], V[2], V[3], V[4], V[5]
    a0, a1, a2, l0, l1, l2 = u[0], u[1], u[2], u[3], u[4], u[5]
    out[o] += scale * (l0 * v0 + l1 * v1 + l2 * v2)
    out[o + 1] += scale * (-a1 * v2 + a2 * v1 + l1 * w2 - l2 * w1)
    out[o + 2] += scale * (a0 * v2 - a2 * v0 - l0 * w2 + l2 * w0)
    out[o + 3] += scale * (-a0 * v1 + a1 * v0 + l0 * w1 - l1 * w0)
    out[o + 4] += scale * (a0 * w0)
    out[o + 5] += scale * (a0 * w1 + a1 * w0)
    out[o + 6] += scale * (a1 * w1)
    out[o + 7] += scale * (a0 * w2 + a2 * w0)
    out[o + 8] += scale * (a1 * w2 + a2 * w1)
    out[o + 9] += scale * (a2 * w2)


@njit(**_OPTS)
def _body_terms(P, Vx, Vy, dV, W, th, o, tmp, F, grad, go, with_grad):
    """One body at frame ``P`` (3, 4): its wrench ``Y_b theta`` in the base frame into ``F``; ``grad[go:] = Y_b' s``.

    ``Y_b`` is its Slotine-Li force regressor ``K(a) - (ad(x)' K(y) + ad(y)' K(x)) / 2`` in its own frame
    (``x, y, a`` the body-frame ``Vx, Vy, dV``), ``W`` the accumulated ``sum_j s_j S_j`` of its joints.
    """
    x = tmp[0]
    y = tmp[1]
    a = tmp[2]
    f = tmp[3]
    h = tmp[4]
    _to_frame(P, Vx, x)
    _to_frame(P, Vy, y)
    _to_frame(P, dV, a)
    _inertia_apply(th, o, a, f)
    _inertia_apply(th, o, y, h)
    _ad_T_add(x, h, 0.5, f)
    _inertia_apply(th, o, x, h)
    _ad_T_add(y, h, 0.5, f)
    # to the base frame: (R m + p x R f, R f)
    for i in range(3):
        F[3 + i] = P[i, 0] * f[3] + P[i, 1] * f[4] + P[i, 2] * f[5]
        F[i] = P[i, 0] * f[0] + P[i, 1] * f[1] + P[i, 2] * f[2]
    c0, c1, c2 = _cr(P[0, 3], P[1, 3], P[2, 3], F[3], F[4], F[5])
    F[0] += c0
    F[1] += c1
    F[2] += c2
    if with_grad:
        # Y_b' w = K(a)' w - K(y)' [x, w] / 2 - K(x)' [y, w] / 2,  w = W in the body frame
        w = tmp[3]
        _to_frame(P, W, w)
        for c in range(10):
            grad[go + c] = 0.0
        _momentum_T_add(a, w, 1.0, grad, go)
        for c in range(6):
            h[c] = 0.0
        _bracket_add(x, w, 1.0, h)
        _momentum_T_add(y, h, -0.5, grad, go)
        for c in range(6):
            h[c] = 0.0
        _bracket_add(y, w, 1.0, h)
        _momentum_T_add(x, h, -0.5, grad, go)


# ------------------------------------------------------------ the estimate
@njit(**_OPTS)
def _update_estimate(law, dt, o_theta, o_grad, o_bodies, m, ni, nb, step, work):
    """``theta -= dt Gamma grad``, rate-limited, projected (bodies, friction box); counts into law."""
    for b in range(nb):
        ob = o_bodies + BODY_WIDTH * b
        start = int(law[ob + B_START])
        G = ob + B_GAMMA
        for i in range(10):
            acc = 0.0
            for j in range(10):
                acc += law[G + 10 * i + j] * law[o_grad + start + j]
            step[start + i] = -dt * acc
    gf = law[A_GAMMA_F]
    for i in range(ni, m):
        step[i] = -dt * gf * law[o_grad + i]
    r2 = 0.0
    for b in range(nb):
        ob = o_bodies + BODY_WIDTH * b
        start = int(law[ob + B_START])
        L = ob + B_L
        for i in range(10):
            acc = 0.0
            for j in range(10):
                acc += law[L + 10 * i + j] * step[start + j]
            r2 += acc * acc
    rate = math.sqrt(r2) / dt
    scale = 1.0
    if rate > law[A_MAX_RATE]:
        scale = law[A_MAX_RATE] / rate
        law[S_RATE] += 1.0
    for i in range(m):
        law[o_theta + i] += scale * step[i]
    projected = False
    for b in range(nb):
        ob = o_bodies + BODY_WIDTH * b
        start, length = int(law[ob + B_START]), law[ob + B_LENGTH]
        low, total = law[ob + B_LOW], law[ob + B_TOTAL]
        if not _inside(law, o_theta + start, length, low, total):
            last = law[ob + B_LAST : ob + B_LAST + 17]
            projected |= _project_body(law, o_theta + start, length, low, total, work, last)
    bound = law[A_FBOUND]
    for i in range(ni, m):
        x = law[o_theta + i]
        if x < 0.0:
            law[o_theta + i] = 0.0
            projected = True
        elif x > bound:
            law[o_theta + i] = bound
            projected = True
    if projected:
        law[S_PROJ] += 1.0


@njit(**_OPTS)
def _inside(th, o, length, low, total):
    """Whether the body ``th[o:o+10]`` is clearly inside ``{J_l >= low, tr J_l <= total}`` (Cholesky of
    ``J_l - low I``); ``False`` sends it to :func:`_project_body`, which decides by the eigenvalues."""
    m = th[o]
    h0, h1, h2 = th[o + 1], th[o + 2], th[o + 3]
    ixx, ixy, iyy, ixz, iyz, izz = th[o + 4], th[o + 5], th[o + 6], th[o + 7], th[o + 8], th[o + 9]
    half = 0.5 * (ixx + iyy + izz)
    l2 = length * length
    a00, a11, a22 = (half - ixx) / l2, (half - iyy) / l2, (half - izz) / l2
    if a00 + a11 + a22 + m > total:
        return False
    a00 -= low
    a11 -= low
    a22 -= low
    a33 = m - low
    a10, a20, a21 = -ixy / l2, -ixz / l2, -iyz / l2
    a30, a31, a32 = h0 / length, h1 / length, h2 / length
    # Cholesky with a margin: every pivot clearly positive
    tol = 1e-12 * (abs(a00) + abs(a11) + abs(a22) + abs(a33) + 1e-300)
    if a00 <= tol:
        return False
    l00 = math.sqrt(a00)
    l10, l20, l30 = a10 / l00, a20 / l00, a30 / l00
    d1 = a11 - l10 * l10
    if d1 <= tol:
        return False
    l11 = math.sqrt(d1)
    l21 = (a21 - l20 * l10) / l11
    l31 = (a31 - l30 * l10) / l11
    d2 = a22 - l20 * l20 - l21 * l21
    if d2 <= tol:
        return False
    l22 = math.sqrt(d2)
    l32 = (a32 - l30 * l20 - l31 * l21) / l22
    d3 = a33 - l30 * l30 - l31 * l31 - l32 * l32
    return d3 > tol


@njit(**_OPTS)
def _eigh4(A, U):
    """Eigen-decomposition of a symmetric 4x4 ``A`` (overwritten: its diagonal becomes the eigenvalues) by
    cyclic Jacobi rotations, ``U`` the eigenvectors (columns); accurate to round-off, no allocation."""
    for i in range(4):
        for j in range(4):
            U[i, j] = 1.0 if i == j else 0.0
    norm2 = 0.0
    for p in range(4):
        for q in range(4):
            norm2 += A[p, q] * A[p, q]
    tiny = 1e-15 * math.sqrt(norm2)  # an entry at round-off of |A| is zero
    for _ in range(30):
        rotated = False
        for p in range(3):
            for q in range(p + 1, 4):
                apq = A[p, q]
                if abs(apq) <= tiny:
                    continue
                rotated = True
                theta = (A[q, q] - A[p, p]) / (2.0 * apq)
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                tau = s / (1.0 + c)
                # A <- R' A R, R the rotation in (p, q) that zeroes A[p, q] (Numerical Recipes' update)
                A[p, p] -= t * apq
                A[q, q] += t * apq
                A[p, q] = 0.0
                A[q, p] = 0.0
                for k in range(4):
                    if k != p and k != q:
                        g, h = A[k, p], A[k, q]
                        A[k, p] = A[p, k] = g - s * (h + g * tau)
                        A[k, q] = A[q, k] = h + s * (g - h * tau)
                    g, h = U[k, p], U[k, q]
                    U[k, p] = g - s * (h + g * tau)
                    U[k, q] = h + s * (g - h * tau)
        if not rotated:
            break


@njit(**_OPTS)
def _project_body(theta, start, length, low, total, work, last):
    """:func:`chasles._regressor_kernels.project_body` with the 4x4 eigen-decomposition by Jacobi rotations.

    ``work`` is (14, 4) scratch; ``last`` (17,) keeps the eigenvectors of the previous call (``last[16]``
    1.0 once set): the rotations start from them, so that a body that stays on the boundary of its set
    (a payload estimate near a point mass) needs one or two sweeps instead of five. The eigenvectors are
    re-orthonormalised (Gram-Schmidt) before they are kept.
    """
    l2 = length * length
    J = work[0:4]
    U = work[4:8]
    lam = work[8]
    u = work[9]
    _pseudo_inertia_into(theta, start, length, J)
    if last[16] != 0.0:
        _eigh4_from(J, last, work[10:14], U)
    else:
        _eigh4(J, U)
    _keep_orthonormal(U, last)
    lo = math.inf
    tot = 0.0
    for i in range(4):
        lam[i] = J[i, i]
        lo = min(lo, lam[i])
        tot += lam[i]
    if lo >= low and tot <= total:
        return False
    nu = _water_level(lam, u, low, total)
    for i in range(4):
        lam[i] = max(lam[i] - nu, low)
    _theta_from_eigen(U, lam, J, l2, length, theta, start)
    return True


@njit(inline="always", **_OPTS)
def _eigh4_from(J, last, B, U):
    """:func:`_eigh4` of ``J`` started from the eigenvectors ``V`` kept in ``last`` (``A = V' J V``, nearly
    diagonal when the body moved little); ``B`` (4, 4) scratch."""
    for i in range(4):
        for j in range(4):
            x = 0.0
            for k in range(4):
                x += J[i, k] * last[4 * k + j]
            B[i, j] = x
    for i in range(4):
        for j in range(4):
            x = 0.0
            for k in range(4):
                x += last[4 * k + i] * B[k, j]
            J[i, j] = x
    for i in range(4):
        for j in range(i):
            x = 0.5 * (J[i, j] + J[j, i])
            J[i, j] = x
            J[j, i] = x
    _eigh4(J, B)
    for i in range(4):
        for j in range(4):
            x = 0.0
            for k in range(4):
                x += last[4 * i + k] * B[k, j]
            U[i, j] = x


@njit(inline="always", **_OPTS)
def _keep_orthonormal(U, last):
    """Orthonormalise the columns of ``U`` (Gram-Schmidt) and keep them in ``last`` for the next call."""
    for j in range(4):
        for k in range(j):
            d = U[0, j] * U[0, k] + U[1, j] * U[1, k] + U[2, j] * U[2, k] + U[3, j] * U[3, k]
            for i in range(4):
                U[i, j] -= d * U[i, k]
        nrm = math.sqrt(U[0, j] * U[0, j] + U[1, j] * U[1, j] + U[2, j] * U[2, j] + U[3, j] * U[3, j])
        for i in range(4):
            U[i, j] /= nrm
            last[4 * i + j] = U[i, j]
    last[16] = 1.0


@njit(inline="always", **_OPTS)
def _water_level(lam, u, low, total):
    """The shift ``nu`` that brings ``sum max(lam_i - nu, low)`` down to ``total`` (0 if already within);
    ``u`` (4,) scratch."""
    tot = 0.0
    for i in range(4):
        tot += max(lam[i], low)
    nu = 0.0
    if tot > total:
        # water-filling on the values sorted in decreasing order
        for i in range(4):
            u[i] = lam[i]
        for i in range(1, 4):
            x = u[i]
            j = i - 1
            while j >= 0 and u[j] < x:
                u[j + 1] = u[j]
                j -= 1
            u[j + 1] = x
        for k in range(1, 5):
            head = 0.0
            for i in range(k):
                head += u[i]
            nu = (head + (4 - k) * low - total) / k
            if k == 4 or u[k] - nu <= low:
                break
    return nu


# ------------------------------------------------------------ the step
# rows of the step's scratch ``w`` (:func:`scratch_rows`; its columns: ``max(n, 12)``)
SCRATCH = Layout("adaptive scratch rows")
W_UPDATE = SCRATCH.field("W_UPDATE", 14)  # _update_estimate's work (14 x 4)
W_PATH = SCRATCH.field("W_PATH", 4)  # _desired_pose's scratch
W_V = SCRATCH.field("W_V")  # the tool twist V = J qd
W_E = SCRATCH.field("W_E")  # e = log(g_d g^-1)
W_WD = SCRATCH.field("W_WD")  # Ad(E^-1) V_d
W_ADV = SCRATCH.field("W_ADV")  # Ad(E) V
W_EDOT = SCRATCH.field("W_EDOT")  # de/dt
W_VR = SCRATCH.field("W_VR")  # the reference twist
W_DVR = SCRATCH.field("W_DVR")  # and its rate
W_R = SCRATCH.field("W_R")
W_QR = SCRATCH.field("W_QR")  # qd_r (n)
W_ACC = SCRATCH.field("W_ACC")  # qdd_r, then a = qdd_r - k s (n)
W_S = SCRATCH.field("W_S")  # s = qd - qd_r (n)
W_VX = SCRATCH.field("W_VX")  # the bodies' twists of qd, of qd_r, and the rate
W_VY = SCRATCH.field("W_VY")
W_DV = SCRATCH.field("W_DV")
W_WACC = SCRATCH.field("W_WACC")  # sum_j S_j s_j
W_FB = SCRATCH.field("W_FB")  # the payload's wrench
W_FSUM = SCRATCH.field("W_FSUM")
W_YF = SCRATCH.field("W_YF")  # the task's reference rows (6)
W_DYF = SCRATCH.field("W_DYF")
W_MU = SCRATCH.field("W_MU")
W_NU = SCRATCH.field("W_NU")
W_XV = SCRATCH.field("W_XV")  # (n)
W_TMP = SCRATCH.field("W_TMP", 5)  # _body_terms' scratch
W_V1 = SCRATCH.field("W_V1")
W_V2 = SCRATCH.field("W_V2")
W_P = SCRATCH.field("W_P", 4)  # P_i (4 x 4) along the chain
W_E4 = SCRATCH.field("W_E4", 4)  # exp(q_i s_i(0))
W_NEXT = SCRATCH.field("W_NEXT", 4)
W_ERR = SCRATCH.field("W_ERR", 3)  # E = g_d g^-1 (3 x 4)
W_EINV = SCRATCH.field("W_EINV", 3)  # E^-1 (3 x 4)
W_B = SCRATCH.field("W_B", 6)  # B = T J (the task), or J'J, J', J (six joints)
W_DB = SCRATCH.field("W_DB", 6)  # its rate
W_G = SCRATCH.field("W_G", 6)  # B B'
W_BC = SCRATCH.field("W_BC", 6)  # a copy of B for one-sided Jacobi
W_SPARE = SCRATCH.field("W_SPARE")
W_JOINT = SCRATCH.field("W_JOINT", n=1)  # S_i (columns 0:6) and Jd_i (6:12) of joint i
W_FRAMES = SCRATCH.field("W_FRAMES", 3, n=3)  # P_i (3 x 4) for i = 0..n-1, then g (the tool)
W_LINKF = SCRATCH.field("W_LINKF", n=1)  # each link's wrench, base frame
SCRATCH_ROWS = SCRATCH.close()
SCRATCH.check(globals())


@njit(inline="always", **_OPTS)
def _lin(offset, n, m, nb):
    """An offset of :data:`chasles._compiled.adaptive_layout.TAIL`, ``(a, b, c, d)``: ``a + b n + c m + d nb``."""
    return offset[0] + offset[1] * n + offset[2] * m + offset[3] * nb


@njit(inline="always", **_OPTS)  # one call site per step kernel: no level of its own to compile
def adaptive_law(law, t, q, qd, tau, diag, w, square_only):
    """One control step (see the module's docstring); ``w`` is scratch of :func:`scratch_rows`. Returns 0,
    :data:`SINGULAR` or :data:`NOT_MONOTONIC`. With the constant ``square_only`` True (six joints, the full
    task) numba's dead-branch pruning drops the branch to :func:`_task_reference` before typing, so the step
    does not compile the reduced task's reference."""
    n = q.shape[0]
    m = int(law[A_M])
    nb = int(law[A_NB])
    # 1. the clock
    if law[S_HAS_PREV] != 0.0 and t < law[S_T_PREV]:
        return NOT_MONOTONIC
    # 2. the estimate, by the previous call's gradient
    if law[S_PENDING] != 0.0 and law[S_HAS_PREV] != 0.0:
        dt = t - law[S_T_PREV]
        if dt != 0.0:
            o_step = _lin(O_STEP, n, m, nb)
            _update_estimate(
                law, dt, _lin(O_THETA, n, m, nb), _lin(O_GRAD, n, m, nb), _lin(O_BODIES, n, m, nb), m,
                int(law[A_NI]), nb, law[o_step : o_step + m], w[W_UPDATE : W_UPDATE + 14, 0:4],
            )  # fmt: skip
    # 3. the desired motion
    if law[A_PATH] != 0.0:
        lk._desired_pose(law, t, w[W_PATH : W_PATH + 4, 0:6])
    _chain(law, q, qd, w)
    frames = _at(W_FRAMES, n)
    g = w[frames + 3 * n : frames + 3 * n + 3, 0:4]
    qr = w[W_QR, 0:n]
    acc = w[W_ACC, 0:n]
    if square_only:
        _se3_reference(law, g, w)
        sigma = _square_reference(law, w, qr, acc)
    else:
        if int(law[A_NROWS]) == 6 or int(law[A_ANGULAR]) == 1:
            _se3_reference(law, g, w)
        if law[A_SQUARE] != 0.0:
            sigma = _square_reference(law, w, qr, acc)
        else:
            sigma = _task_reference(law, w, g, q, qd, qr, acc)
    if sigma < law[A_THRESHOLD]:
        diag[lk.D_LAST] = sigma
        return SINGULAR
    s = w[W_S, 0:n]
    k = law[A_K]
    for i in range(n):
        s[i] = qd[i] - qr[i]
        acc[i] = acc[i] - k * s[i]
    # 4. tau = Ya theta_hat (+ armature, friction), gradient Ya' s: one pass over the bodies
    _torque_and_gradient(law, qd, qr, acc, s, g, w, tau)
    _friction_terms(law, t, qd, acc, s, w, tau)
    # 5. limits, deadzone, diagnostics
    _finish(law, t, s, tau)
    lk._count_step(diag, sigma)
    return 0


@njit(**_OPTS)
def _chain(law, q, qd, w):
    """The kinematics: ``S_i = Ad(P_{i-1}) s_i(0)``, ``Jd_i = [V_{i-1}, S_i]``, ``P_i = P_{i-1} exp(q_i s_i(0))``
    into ``w`` (rows ``W_JOINT``, ``W_FRAMES``), the tool twist ``V`` and pose ``g = P_n home``."""
    n = q.shape[0]
    m = int(law[A_M])
    nb = int(law[A_NB])
    o_scr = _lin(O_SCREWS, n, m, nb)
    o_home = _lin(O_HOME, n, m, nb)
    joint = _at(W_JOINT, n)
    frames = _at(W_FRAMES, n)
    V = w[W_V, 0:6]
    P = w[W_P : W_P + 4, 0:4]
    E4 = w[W_E4 : W_E4 + 4, 0:4]
    nxt = w[W_NEXT : W_NEXT + 4, 0:4]
    for i in range(4):
        for j in range(4):
            P[i, j] = 1.0 if i == j else 0.0
    for c in range(6):
        V[c] = 0.0
    for i in range(n):
        s0 = law[o_scr + 6 * i : o_scr + 6 * i + 6]
        Si = w[joint + i, 0:6]
        Ji = w[joint + i, 6:12]
        _ad_apply(P, s0, Si)
        for c in range(6):
            Ji[c] = 0.0
        _bracket_add(V, Si, 1.0, Ji)
        for c in range(6):
            V[c] += Si[c] * qd[i]
        _exp_into(s0, q[i], E4)
        _compose34(P, E4, nxt)
        for a_ in range(3):
            for b_ in range(4):
                P[a_, b_] = nxt[a_, b_]
                w[frames + 3 * i + a_, b_] = nxt[a_, b_]
    # the tool pose g = P_n home
    g = w[frames + 3 * n : frames + 3 * n + 3, 0:4]
    for a_ in range(3):
        for b_ in range(4):
            x = P[a_, 0] * law[o_home + b_] + P[a_, 1] * law[o_home + 4 + b_] + P[a_, 2] * law[o_home + 8 + b_]
            if b_ == 3:
                x += P[a_, 3]
            g[a_, b_] = x


@njit(**_OPTS)
def _se3_reference(law, g, w):
    """The SE(3) law's reference twist ``V_r = Ad(E^-1) V_d + lam e`` and its rate, ``E = g_d g^-1``."""
    VD, DVD = lk.VD, lk.DVD
    lam = law[A_LAM]
    V = w[W_V, 0:6]
    e = w[W_E, 0:6]
    Wd = w[W_WD, 0:6]
    AdV = w[W_ADV, 0:6]
    edot = w[W_EDOT, 0:6]
    Vr = w[W_VR, 0:6]
    dVr = w[W_DVR, 0:6]
    r = w[W_R, 0:6]
    # E = g_d g^-1: R_E = R_d R', p_E = p_d - R_E p
    E = w[W_ERR : W_ERR + 3, 0:4]
    lk._pose_error(law, g, E)
    _log_into(E, e)
    # back = Ad(E^-1) = Ad([R_E' | -R_E' p_E])
    Einv = w[W_EINV : W_EINV + 3, 0:4]
    for a_ in range(3):
        for b_ in range(3):
            Einv[a_, b_] = E[b_, a_]
    for a_ in range(3):
        Einv[a_, 3] = -(E[0, a_] * E[0, 3] + E[1, a_] * E[1, 3] + E[2, a_] * E[2, 3])
    _ad_apply(Einv, law[VD : VD + 6], Wd)
    _ad_apply(E, V, AdV)
    for c in range(6):
        r[c] = law[VD + c] - AdV[c]
    _left_jacobian_solve(e, r, edot)
    _ad_apply(Einv, law[DVD : DVD + 6], dVr)
    for c in range(6):
        dVr[c] += lam * edot[c]
        Vr[c] = Wd[c] + lam * e[c]
    _bracket_add(V, Wd, 1.0, dVr)


@njit(**_OPTS)
def _square_reference(law, w, qr, qdr):
    """Six joints, the full task: ``qd_r = J^-1 V_r``, ``qdd_r = J^-1 (dV_r - Jd qd_r)``; returns sigma_min of
    ``J`` (as chasles._kernels._square_step), and solves nothing below the threshold."""
    joint = _at(W_JOINT, qr.shape[0])
    Vr = w[W_VR, 0:6]
    dVr = w[W_DVR, 0:6]
    G = w[W_B : W_B + 6, 0:6]
    for a_ in range(6):
        for b_ in range(a_ + 1):
            x = 0.0
            for i in range(6):
                x += w[joint + i, a_] * w[joint + i, b_]
            G[a_, b_] = x
            G[b_, a_] = x
    lmin, mean = _smallest_eigenvalue_spd(G, w[W_V1, 0:6], w[W_V2, 0:6])
    if lmin > 1e-3 * mean:
        sigma = math.sqrt(lmin)
    else:
        Bt = w[W_B : W_B + 6, 0:6]
        for i in range(6):
            for c in range(6):
                Bt[i, c] = w[joint + i, c]
        sigma, _ = _jacobi_sigma_min6(Bt, 1e-8)
    if sigma < law[A_THRESHOLD]:
        return sigma
    A = w[W_B : W_B + 6, 0:6]
    for i in range(6):
        for c in range(6):
            A[c, i] = w[joint + i, c]
    for c in range(6):
        qr[c] = Vr[c]
    _lu_solve(A, qr)
    for i in range(6):
        for c in range(6):
            dVr[c] -= qr[i] * w[joint + i, 6 + c]
    for i in range(6):
        for c in range(6):
            A[c, i] = w[joint + i, c]
    for c in range(6):
        qdr[c] = dVr[c]
    _lu_solve(A, qdr)
    return sigma


@njit(**_OPTS)
def _torque_and_gradient(law, qd, qr, acc, s, g, w, tau):
    """``tau = Ya theta_hat`` plus the armature, and the gradient ``Ya' s`` into ``law``: one pass over the
    bodies (their twists of ``qd`` and ``qd_r``, the rate of ``acc``).

    A joint that the model's ideal dry friction holds at rest (``qd_i = 0``, the model's friction
    compensated) counts ``s_i = 0`` in the gradient: its friction is then any torque that keeps it at rest,
    so its ``s_i`` (a commanded creep that the held torque cannot resolve against the period's change of the
    rigid-body terms) says nothing about ``theta~``, and adapting on it drifts the estimate (the Z1's wrist:
    its payload inertia x100 in 2 s, then chatter)."""
    n = qd.shape[0]
    m = int(law[A_M])
    nb = int(law[A_NB])
    o_theta = _lin(O_THETA, n, m, nb)
    o_grad = _lin(O_GRAD, n, m, nb)
    o_links = _lin(O_LINKS, n, m, nb)
    o_arm = _lin(O_ARMATURE, n, m, nb)
    joint = _at(W_JOINT, n)
    frames = _at(W_FRAMES, n)
    Vx = w[W_VX, 0:6]
    Vy = w[W_VY, 0:6]
    dV = w[W_DV, 0:6]
    Wacc = w[W_WACC, 0:6]
    Fb = w[W_FB]
    Fsum = w[W_FSUM, 0:6]
    # whole rows of w (C-contiguous, as the six-vectors above; a column slice would be a strided view): with
    # one layout, numba compiles one version of the helpers each body calls
    tmp = w[W_TMP : W_TMP + 5]
    all_links = law[A_ALL] != 0.0
    for c in range(6):
        Vx[c] = 0.0
        Vy[c] = 0.0
        dV[c] = 0.0
        Wacc[c] = 0.0
    dV[3], dV[4], dV[5] = -law[A_GRAVITY], -law[A_GRAVITY + 1], -law[A_GRAVITY + 2]
    linkf = _at(W_LINKF, n)
    Fl = w[linkf : linkf + n]  # each link's wrench, base frame (columns 0:6)
    dry = int(law[A_FMODE]) == 1
    o_coul = _lin(O_COULOMB, n, m, nb)
    o_smooth = _lin(O_SMOOTH, n, m, nb)
    for i in range(n):
        Si = w[joint + i, 0:6]
        _twist_step(Si, qd[i], qr[i], acc[i], Vx, Vy, dV)
        stuck = dry and qd[i] == 0.0 and law[o_coul + i] > 0.0 and law[o_smooth + i] == 0.0
        si = 0.0 if stuck else s[i]
        for c in range(6):
            Wacc[c] += Si[c] * si
        Pi = w[frames + 3 * i : frames + 3 * i + 3, 0:4]
        # the links' parameters are the estimate's (with a gradient) or the model's: a flag known at run time,
        # so that numba compiles one version of _body_terms, not one per constant
        o_body = o_theta + 10 * i if all_links else o_links + 10 * i
        _body_terms(Pi, Vx, Vy, dV, Wacc, law, o_body, tmp, Fl[i], law, o_grad + 10 * i, all_links)
    for c in range(6):
        Fsum[c] = 0.0
    if not all_links:  # the payload, at the tool frame: its parameters are the estimate
        _body_terms(g, Vx, Vy, dV, Wacc, law, o_theta, tmp, Fb, law, o_grad, not all_links)
        for c in range(6):
            Fsum[c] = Fb[c]
    for i in range(n - 1, -1, -1):
        x = law[o_arm + i] * acc[i]
        for c in range(6):
            Fsum[c] += Fl[i, c]
            x += w[joint + i, c] * Fsum[c]
        tau[i] = x


@njit(inline="always", **_OPTS)
def _friction_terms(law, t, qd, acc, s, w, tau):
    """Add the model's or the adapted friction to ``tau`` (the adapted one's gradient into ``law``).

    The model's friction is compensated for the period ``h`` the torque is held, as the twist laws do
    (:func:`chasles.dynamics.held_friction_torque`; ``h`` the time since the previous step once it equals
    the interval before, to ``law_kernels.HOLD_MATCH``, else 0). The plant, with the rigid-body terms
    frozen at the sample, obeys ``A (qdd - a) + C s = u - f(qd(t))`` over the period, ``a = qd_r - k s``
    the law's commanded acceleration and ``u`` the compensation. Joint ``j`` alone on its inertia
    ``m = A_jj(q)`` (the estimate's, :func:`_joint_inertia`), with ``f`` linearised at ``v = qd + h a``
    (slope ``c``: viscous plus the regularised Coulomb term's), reaches ``v`` at the end of the period,
    as the continuous law's ``qdd = a`` would, exactly when

    ``u = f(v) - m a (1 - psi(c h / m))``, ``psi(x) = x / (e^x - 1)``.

    For ``c h / m -> 0`` this is ``f(qd + h a / 2)``, the mean friction along the commanded ramp (the
    sampled ``f(qd)`` then errs by ``c h a / 2``); for a stiff joint (``c h / m >> 1``, the xArm 7's
    wrist: 14) ``f(v) - m a``. ``h = 0`` gives ``f(qd)``, the term of the continuous-time Lyapunov
    proof; a frictionless model adds nothing. The ideal dry friction is ``coulomb sign(v)``: a joint that
    dry friction holds at rest is pushed off the way it is commanded to move. The adapted friction keeps
    the sampled ``qd``: its held form is not linear in the parameters (``psi`` depends on ``c``).
    """
    fmode = int(law[A_FMODE])
    if fmode == 0:
        return
    dt = t - law[S_T_PREV] if law[S_HAS_PREV] != 0.0 and t > law[S_T_PREV] else 0.0
    last = law[S_HOLD_DT]
    h = dt if (dt > 0.0 and last > 0.0 and abs(dt - last) <= lk.HOLD_MATCH * last) else 0.0
    law[S_HOLD_DT] = dt
    n = qd.shape[0]
    m = int(law[A_M])
    nb = int(law[A_NB])
    ni = int(law[A_NI])
    o_theta = _lin(O_THETA, n, m, nb)
    o_grad = _lin(O_GRAD, n, m, nb)
    o_smooth = _lin(O_SMOOTH, n, m, nb)
    o_cvel = _lin(O_CVEL, n, m, nb)
    o_visc = _lin(O_VISCOUS, n, m, nb)
    o_coul = _lin(O_COULOMB, n, m, nb)
    for j in range(n):
        x = qd[j]
        if fmode == 1:  # the model's, held
            v = x + h * acc[j]
            coul = law[o_coul + j]
            c = law[o_visc + j]
            if law[o_smooth + j] != 0.0:
                z = v / law[o_cvel + j]
                f = c * v + coul * math.tanh(z)
                if abs(z) < 350.0:
                    c += coul / law[o_cvel + j] / math.cosh(z) ** 2
            else:  # ideal dry friction: the sign of the commanded end-of-period rate
                f = c * v + coul * (1.0 if v > 0 else (-1.0 if v < 0 else 0.0))
            if h > 0.0 and c > 0.0:
                mj = _joint_inertia(law, w, j)
                if mj > 0.0:
                    y = c * h / mj
                    psi = 1.0 - 0.5 * y if y <= 1e-6 else (y / math.expm1(y) if y < 700.0 else 0.0)
                    f -= mj * acc[j] * (1.0 - psi)
            tau[j] += f
        else:
            shape = math.tanh(x / law[o_cvel + j])
            tau[j] += law[o_theta + ni + j] * x + law[o_theta + ni + n + j] * shape
            law[o_grad + ni + j] = x * s[j]
            law[o_grad + ni + n + j] = shape * s[j]


@njit(**_OPTS)
def _joint_inertia(law, w, j):
    """``A_jj(q)`` by the estimate, kg m^2 (kg): ``sum_{i >= j} x_i' N_i x_i`` (``x_i`` joint ``j``'s screw in
    body ``i``'s frame, ``N_i`` its inertia: the links, or the model's links and the payload), plus the
    armature; after :func:`_chain` (rows ``W_JOINT``, ``W_FRAMES``), rows ``W_V1``, ``W_V2`` as scratch."""
    n = int(law[A_N])
    m = int(law[A_M])
    nb = int(law[A_NB])
    o_theta = _lin(O_THETA, n, m, nb)
    o_links = _lin(O_LINKS, n, m, nb)
    all_links = law[A_ALL] != 0.0
    joint = _at(W_JOINT, n)
    frames = _at(W_FRAMES, n)
    x = w[W_V1, 0:6]
    y = w[W_V2, 0:6]
    Sj = w[joint + j, 0:6]
    total = law[_lin(O_ARMATURE, n, m, nb) + j]
    for i in range(j, n + (0 if all_links else 1)):
        _to_frame(w[frames + 3 * i : frames + 3 * i + 3, 0:4], Sj, x)  # i = n: the tool, the payload's frame
        if i == n:
            o = o_theta
        else:
            o = o_theta + 10 * i if all_links else o_links + 10 * i
        _inertia_apply(law, o, x, y)
        for c in range(6):
            total += x[c] * y[c]
    return total


@njit(inline="always", **_OPTS)
def _finish(law, t, s, tau):
    """The torque limits, the deadzone and "no adaptation while saturated"; the clock."""
    n = s.shape[0]
    adapt = law[A_ADAPT] != 0.0
    dz = law[A_DEADZONE]
    if adapt and dz > 0.0:
        s2 = 0.0
        for i in range(n):
            s2 += s[i] * s[i]
        if math.sqrt(s2) < dz:
            adapt = False
    if law[A_LIMITS] != 0.0:
        o_lim = _lin(O_LIMITS, n, int(law[A_M]), int(law[A_NB]))
        if clip_torque(tau, law[o_lim : o_lim + n]):
            law[S_SAT] += 1.0
            adapt = False
    law[S_PENDING] = 1.0 if adapt else 0.0
    law[S_T_PREV] = t
    law[S_HAS_PREV] = 1.0


@njit(**_OPTS)
def _task_reference(law, w, g, q, qd, qr, qdr):
    """``q_r``, ``qd_r`` of any joint count and task (``B = T J``, the pseudo-inverse); returns sigma_min of ``B``
    (and solves nothing below the threshold)."""
    n = q.shape[0]
    nrows = int(law[A_NROWS])
    B = w[W_B : W_B + nrows, 0:n]
    dB = w[W_DB : W_DB + nrows, 0:n]
    G = w[W_G : W_G + nrows, 0:nrows]
    y = w[W_V1, 0:6]
    dy = w[W_V2, 0:6]
    mu = w[W_MU, 0:6]
    nu = w[W_NU, 0:6]
    joint = _at(W_JOINT, n)
    if nrows == 6:  # the full task: the spatial twist, as the six-joint law
        Vr = w[W_VR, 0:6]
        dVr = w[W_DVR, 0:6]
        for r in range(6):
            y[r] = Vr[r]
            dy[r] = dVr[r]
            for i in range(n):
                B[r, i] = w[joint + i, r]
                dB[r, i] = w[joint + i, 6 + r]
    else:
        yf = w[W_YF, 0:6]
        dyf = w[W_DYF, 0:6]
        _tool_targets(law, g, w, yf, dyf)
        _tool_task(law, g, w, B, dB)
        for r in range(nrows):
            row = int(law[A_ROWS + r])
            y[r] = yf[row]
            dy[r] = dyf[row]
    _gram_into(B, nrows, n, G)
    lmin, mean = _smallest_eigenvalue_spd(G, mu, nu)
    if lmin > 1e-3 * mean:
        sigma = math.sqrt(lmin)
    else:
        Bc = w[W_BC : W_BC + nrows, 0:n]
        for a_ in range(nrows):
            for c_ in range(n):
                Bc[a_, c_] = B[a_, c_]
        sigma = _jacobi_sigma_min_rows(Bc, 1e-8)
    if sigma < law[A_THRESHOLD]:
        return sigma
    m = int(law[A_M])
    nb = int(law[A_NB])
    o_z = _lin(O_Z, n, m, nb)
    o_dz = _lin(O_DZ, n, m, nb)
    z = law[o_z : o_z + n]
    dz = law[o_dz : o_dz + n]
    _null_reference(law, q, qd, z, dz)
    _reference_solve(B, dB, G, y, dy, z, dz, mu, nu, w[W_XV, 0:n], qr, qdr)
    return sigma


@njit(**_OPTS)
def _tool_targets(law, g, w, yf, dyf):
    """The reduced task's reference rows ``yf`` (angular 0:3, linear 3:6) and their rates, in the tool frame."""
    GD, VD, DVD = lk.GD, lk.VD, lk.DVD
    lam = law[A_LAM]
    angular = int(law[A_ANGULAR])
    V = w[W_V, 0:6]
    R = g[:, 0:3]
    wx, wy, wz = V[0], V[1], V[2]
    pt0, pt1, pt2 = g[0, 3], g[1, 3], g[2, 3]
    wd = (law[VD], law[VD + 1], law[VD + 2])
    vd = (law[VD + 3], law[VD + 4], law[VD + 5])
    dwd = (law[DVD], law[DVD + 1], law[DVD + 2])
    dvd = (law[DVD + 3], law[DVD + 4], law[DVD + 5])
    pd = (law[GD + 3], law[GD + 7], law[GD + 11])
    c = _cr(wx, wy, wz, pt0, pt1, pt2)
    dp = (V[3] + c[0], V[4] + c[1], V[5] + c[2])
    c = _cr(*wd, *pd)
    dpd = (vd[0] + c[0], vd[1] + c[1], vd[2] + c[2])
    c = _cr(*dwd, *pd)
    c2 = _cr(*wd, *dpd)
    ddpd = (dvd[0] + c[0] + c2[0], dvd[1] + c[1] + c2[1], dvd[2] + c[2] + c2[2])
    u = (dpd[0] + lam * (pd[0] - pt0), dpd[1] + lam * (pd[1] - pt1), dpd[2] + lam * (pd[2] - pt2))
    du = (ddpd[0] + lam * (dpd[0] - dp[0]), ddpd[1] + lam * (dpd[1] - dp[1]), ddpd[2] + lam * (dpd[2] - dp[2]))
    wv = (wx, wy, wz)
    _tool_rows(R, wv, u, du, yf[3:6], dyf[3:6])
    if angular == 2:  # the approach axis a = R e_k: omega_r = a x (ad_d + lam (a_d - a))
        kx = int(law[A_FREE])
        ax = (g[0, kx], g[1, kx], g[2, kx])
        axd = (law[GD + kx], law[GD + 4 + kx], law[GD + 8 + kx])
        da = _cr(*wv, *ax)
        dad = _cr(*wd, *axd)
        c = _cr(*dwd, *axd)
        c2 = _cr(*wd, *dad)
        ddad = (c[0] + c2[0], c[1] + c2[1], c[2] + c2[2])
        ar = (dad[0] + lam * (axd[0] - ax[0]), dad[1] + lam * (axd[1] - ax[1]), dad[2] + lam * (axd[2] - ax[2]))
        dar = (ddad[0] + lam * (dad[0] - da[0]), ddad[1] + lam * (dad[1] - da[1]), ddad[2] + lam * (dad[2] - da[2]))
        c = _cr(*da, *ar)
        c2 = _cr(*ax, *dar)
        _tool_rows(R, wv, _cr(*ax, *ar), (c[0] + c2[0], c[1] + c2[1], c[2] + c2[2]), yf[0:3], dyf[0:3])
    elif angular == 1:  # the rotation rows of the SE(3) law
        Vr = w[W_VR, 0:6]
        dVr = w[W_DVR, 0:6]
        _tool_rows(R, wv, (Vr[0], Vr[1], Vr[2]), (dVr[0], dVr[1], dVr[2]), yf[0:3], dyf[0:3])
    else:
        for r in range(3):
            yf[r] = 0.0
            dyf[r] = 0.0


@njit(**_OPTS)
def _tool_task(law, g, w, B, dB):
    """``B`` = the task rows of ``Ad(g^-1) J``, ``dB`` those of ``Ad(g^-1) (Jdot - ad(V) J)``."""
    n = B.shape[1]
    nrows = B.shape[0]
    joint = _at(W_JOINT, n)
    V = w[W_V, 0:6]
    col = w[W_MU, 0:6]
    dcol = w[W_NU, 0:6]
    spare = w[W_SPARE, 0:6]
    for i in range(n):
        _to_frame(g, w[joint + i, 0:6], col)
        for r in range(6):
            dcol[r] = w[joint + i, 6 + r]
        _bracket_add(V, w[joint + i, 0:6], -1.0, dcol)
        _to_frame(g, dcol, spare)
        for r in range(nrows):
            row = int(law[A_ROWS + r])
            B[r, i] = col[row]
            dB[r, i] = spare[row]


@njit(inline="always", **_OPTS)
def _null_reference(law, q, qd, z, dz):
    """The null-space reference rate ``z`` and ``dz/dt`` (zero, or the posture's; given: left as written)."""
    n = q.shape[0]
    null = int(law[A_NULL])
    if null == NULL_ZERO:
        for i in range(n):
            z[i] = 0.0
            dz[i] = 0.0
    elif null == NULL_POSTURE:
        m = int(law[A_M])
        nb = int(law[A_NB])
        o_rest = _lin(O_REST, n, m, nb)
        o_plo = _lin(O_POSTURE_LOW, n, m, nb)
        o_phi = _lin(O_POSTURE_HIGH, n, m, nb)
        if law[S_REST_SET] == 0.0:
            for i in range(n):
                law[o_rest + i] = q[i]
            law[S_REST_SET] = 1.0
        kp, kd, lg = law[A_PKP], law[A_PKD], law[A_PLG]
        for i in range(n):
            zi = kp * (law[o_rest + i] - q[i])
            dzi = -kp * qd[i]
            if lg != 0.0:
                lo, hi = law[o_plo + i], law[o_phi + i]
                zi += lg * (max(lo - q[i], 0.0) - max(q[i] - hi, 0.0))
                if q[i] < lo or q[i] > hi:
                    dzi -= lg * qd[i]
            z[i] = zi / kd
            dz[i] = dzi / kd


@njit(**_OPTS)
def _reference_solve(B, dB, G, y, dy, z, dz, mu, nu, xv, qr, qdr):
    """``q_r = z + B' mu``, ``(B B') mu = y - B z``; ``qd_r = x + B' (B B')^-1 (dy - dB q_r - B x)``,
    ``x = dz + dB' mu``."""
    nrows, n = B.shape
    _gram_into(B, nrows, n, G)
    _cholesky_factor(G)
    for r in range(nrows):
        x = y[r]
        for c_ in range(n):
            x -= B[r, c_] * z[c_]
        mu[r] = x
    mu_ = mu[0:nrows]
    _cholesky_apply(G, mu_)
    for c_ in range(n):
        a = z[c_]
        b = dz[c_]
        for r in range(nrows):
            a += B[r, c_] * mu[r]
            b += dB[r, c_] * mu[r]
        qr[c_] = a
        xv[c_] = b
    _rate_rhs(dy, B, dB, qr, xv, nrows, n, nu)
    nu_ = nu[0:nrows]
    _cholesky_apply(G, nu_)
    for c_ in range(n):
        a = xv[c_]
        for r in range(nrows):
            a += B[r, c_] * nu[r]
        qdr[c_] = a


@njit(**_OPTS)
def scratch_rows(n):
    """Rows of the step's scratch (its columns: ``max(n, 12)``)."""
    return _at(SCRATCH_ROWS, n)


_A1 = float64[::1]


def _wait_for_background() -> None:
    """A command may have started the step's compile in a background process (chasles._compiled.warmup):
    wait for it instead of compiling the same step here."""
    _warmup.wait(__name__)


# The compiled steps called from Python: each compiles (or loads from the disk cache) on its first call, said
# once per process when the cache is cold, after waiting for a background compile of it.
_step_kernel = _jit_cache.lazy_kernel(
    int64(_A1, float64, _A1, _A1, _A1, _A1), _OPTS, globals(), "the control step of the adaptive law",
    LAW_SECONDS, group="adaptive", before=_wait_for_background,
)  # fmt: skip


@njit(inline="always", **_OPTS)
def _step_one(law, t, q, qd, tau, diag, square_only):
    """:func:`adaptive_law_one` (``square_only`` False) or :func:`adaptive_law_square_one` (True)."""
    n = int(law[A_N])
    if square_only:
        if law[A_SQUARE] == 0.0:
            return -1
    bad = lk._check_call(n, t, q, qd, tau, diag)
    if bad:
        return bad
    w = np.empty((scratch_rows(n), max(n, 12)))
    code = adaptive_law(law, t, q, qd, tau, diag, w, square_only)
    if code == 0 and not _all_finite(tau):
        return OVERFLOW
    return code


@_step_kernel
def adaptive_law_one(law, t, q, qd, tau, diag):  # pragma: no cover - compiled
    """:func:`adaptive_law` with fresh scratch; 0, :data:`SINGULAR`, :data:`NOT_MONOTONIC`, ``OVERFLOW`` (a
    non-finite torque), the 1-based position of a ``q`` (1) or ``qd`` (2) out of bounds, or -1 on a wrong shape
    or a ``t`` out of bounds (:func:`chasles._compiled.law_kernels._check_call`)."""
    return _step_one(law, t, q, qd, tau, diag, False)


@_step_kernel
def adaptive_law_square_one(law, t, q, qd, tau, diag):  # pragma: no cover - compiled
    """:func:`adaptive_law_one` for a law of six joints and the full task (``law[A_SQUARE]`` set; -1 otherwise):
    it does not compile the reduced task's reference, so its cold compile is shorter."""
    return _step_one(law, t, q, qd, tau, diag, True)


#: The compiled step of a law by ``law[A_SQUARE]`` (six joints and the full task): its name in this module.
STEP_KERNEL = {True: "adaptive_law_square_one", False: "adaptive_law_one"}
