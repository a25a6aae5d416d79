"""Numba-compiled evaluation of a program (a :class:`chasles.paths.SequencePath`) inside the law step.

Private: :func:`chasles._compiled.law_kernels.law_step` calls :func:`desired_program` for a law of kind
``PROGRAM``, whose packed array carries the program after its own slots: the header of
:mod:`chasles._compiled.program_layout`, the segments' start times (one each, contiguous, for the
lookup), then the segment table, one row a segment. The evaluation is that of
``SequencePath.state`` (the segment whose span holds ``t``, found from the previous one or by
bisection; its timing ``sigma(t)`` with smooth or constant ramps; the screw motion ``exp(sigma s)`` or
the circular translation; inside a blend window the blend of the two segments' cruises), written in
scalar code; its tests compare the two at many times.
"""

from __future__ import annotations

import math
from typing import Any

from numba import njit

from . import program_layout as _pl
from .kernels import _compose34
from .se3_kernels import _exp_into

_OPTS: dict[str, Any] = {"cache": True, "error_model": "numpy"}

_T0, _RATE, _UP, _DOWN = _pl.T0, _pl.RATE, _pl.RAMP_UP, _pl.RAMP_DOWN
_MOTION, _THETA, _ADVANCE, _BLEND = _pl.MOTION, _pl.THETA, _pl.ADVANCE, _pl.BLEND
_SCREW, _START, _AXIS, _RADIAL, _BINORMAL = _pl.SCREW, _pl.START, _pl.AXIS, _pl.RADIAL, _pl.BINORMAL
_W = _pl.ROW_WIDTH
_CIRCULAR = _pl.CIRCULAR_TRANSLATION
_CONSTANT = _pl.RAMP_CODES["constant"]
#: Rows of scratch :func:`desired_program` takes (each at least 6 wide).
SCRATCH_ROWS = 19


@njit(inline="always", **_OPTS)
def _up(c, tau, Tr, constant):
    """``(sigma, dsigma, ddsigma)`` of a ramp from rest of duration ``Tr`` to the rate ``c``, ``tau`` into it."""
    if constant:
        a = c / Tr
        return 0.5 * a * tau * tau, a * tau, a
    x = tau / Tr
    return c * Tr * (x**3 - 0.5 * x**4), c * (3 * x * x - 2 * x**3), c / Tr * (6 * x - 6 * x * x)


@njit(**_OPTS)
def _timing(law, r, tau, constant):
    """The timing of the segment whose row starts at ``law[r]``, ``tau`` seconds after its start."""
    c, Ta, Td = law[r + _RATE], law[r + _UP], law[r + _DOWN]
    Tc = max(0.0, (1.0 - 0.5 * c * (Ta + Td)) / c)
    T = Ta + Tc + Td
    if Ta > 0.0 and tau <= Ta:
        if tau <= 0.0:
            return 0.0, 0.0, 0.0
        return _up(c, tau, Ta, constant)
    if Td > 0.0 and tau >= Ta + Tc:
        rest = T - tau
        if rest <= 0.0:
            return 1.0, 0.0, 0.0
        s, ds, dds = _up(c, rest, Td, constant)
        return 1.0 - s, ds, -dds
    base = 0.5 * c * Ta if Ta > 0.0 else 0.0
    return base + c * (tau - Ta), c, 0.0


@njit(**_OPTS)
def _motion(law, r, sigma, D, W, dW, s):
    """``D = D(sigma)`` (3, 4), ``W = dD/dsigma D^-1`` and its sigma-derivative ``dW`` of row ``law[r]``.

    ``s`` (6,) is scratch.
    """
    if law[r + _MOTION] == _CIRCULAR:
        theta, adv = law[r + _THETA], law[r + _ADVANCE]
        phi = sigma * theta
        c, sn = math.cos(phi), math.sin(phi)
        for i in range(3):
            for j in range(3):
                D[i, j] = 1.0 if i == j else 0.0
            q, b, a = law[r + _RADIAL + i], law[r + _BINORMAL + i], law[r + _AXIS + i]
            rr = c * q + sn * b
            D[i, 3] = rr - q + sigma * adv * a
            W[i] = 0.0
            W[3 + i] = theta * (c * b - sn * q) + adv * a
            dW[i] = 0.0
            dW[3 + i] = -(theta**2) * rr
        return
    for c in range(6):
        sc = law[r + _SCREW + c]
        s[c] = sigma * sc
        W[c] = sc
        dW[c] = 0.0
    if sigma == 0.0:
        for i in range(3):
            for j in range(4):
                D[i, j] = 1.0 if i == j else 0.0
    else:
        _exp_into(s, D)


@njit(inline="always", **_OPTS)
def _ad_apply(E, x, out):
    """``out = Ad(E) x`` for a pose ``E`` (3, 4) and a twist ``x`` (6,)."""
    w0 = E[0, 0] * x[0] + E[0, 1] * x[1] + E[0, 2] * x[2]
    w1 = E[1, 0] * x[0] + E[1, 1] * x[1] + E[1, 2] * x[2]
    w2 = E[2, 0] * x[0] + E[2, 1] * x[1] + E[2, 2] * x[2]
    p0, p1, p2 = E[0, 3], E[1, 3], E[2, 3]
    out[0], out[1], out[2] = w0, w1, w2
    out[3] = p1 * w2 - p2 * w1 + E[0, 0] * x[3] + E[0, 1] * x[4] + E[0, 2] * x[5]
    out[4] = p2 * w0 - p0 * w2 + E[1, 0] * x[3] + E[1, 1] * x[4] + E[1, 2] * x[5]
    out[5] = p0 * w1 - p1 * w0 + E[2, 0] * x[3] + E[2, 1] * x[4] + E[2, 2] * x[5]


@njit(inline="always", **_OPTS)
def _start(law, r, out):
    """``out`` (3, 4) = the start pose of the row at ``law[r]``."""
    for i in range(3):
        for j in range(4):
            out[i, j] = law[r + _START + 4 * i + j]


@njit(inline="always", **_OPTS)
def _compose_to_law(A, B, law, gd):
    """``law[gd : gd + 12] = A B`` (rows 0..2 of the 4 x 4), ``A`` and ``B`` 3 x 4 blocks."""
    for i in range(3):
        for j in range(4):
            x = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
            if j == 3:
                x += A[i, 3]
            law[gd + 4 * i + j] = x


@njit(**_OPTS)
def _lookup(law, base, t, count):
    """Index of the segment whose span holds ``t`` (the last ``k`` with ``t0[k] <= t``), from the hint.

    The start times are read from their own contiguous copy after the header (a bisection there stays in
    the cache; the same column of the rows is one cache line a row).
    """
    starts = base + _pl.HEAD_WIDTH
    k = int(law[base + _pl.HINT])
    if k < 0 or k >= count:
        k = 0
    if law[starts + k] <= t and (k + 1 >= count or t < law[starts + k + 1]):
        return k
    if k + 1 < count and law[starts + k + 1] <= t:  # the next one: a loop stepping forward
        k += 1
        if k + 1 >= count or t < law[starts + k + 1]:
            return k
    lo, hi = 0, count  # the last k with t0[k] <= t: t0[lo] <= t < t0[hi]
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if law[starts + mid] <= t:
            lo = mid
        else:
            hi = mid
    return lo


@njit(**_OPTS)
def desired_program(law, base, t, P, gd, vd, dvd):
    """``g_d(t)``, ``V_d``, ``dV_d`` of the program packed at ``law[base:]`` into ``law[gd]``, ``law[vd]``, ``law[dvd]``.

    ``P`` is scratch of at least (:data:`SCRATCH_ROWS`, 6): three poses (3, 4) and seven twists (6,).
    """
    count = int(law[base + _pl.COUNT])
    rows = base + _pl.HEAD_WIDTH + count  # after the header and the start times
    duration = law[base + _pl.DURATION]
    if not (0.0 < t < duration):
        at = rows + _START if t <= 0.0 else base + _pl.END
        for c in range(12):
            law[gd + c] = law[at + c]
        for c in range(6):
            law[vd + c] = 0.0
            law[dvd + c] = 0.0
        return
    constant = int(law[base + _pl.RAMP]) == _CONSTANT
    k = _lookup(law, base, t, count)
    law[base + _pl.HINT] = k
    for j in (k, k + 1):
        if 0 < j < count:
            h = law[rows + j * _W + _BLEND]
            tj = law[rows + j * _W + _T0]
            if h > 0.0 and abs(t - tj) < h:
                _blend(law, rows + (j - 1) * _W, rows + j * _W, t - tj, h, P, gd, vd, dvd)
                return
    r = rows + k * _W
    s, ds, dds = _timing(law, r, t - law[r + _T0], constant)
    D, W, dW, S = P[0:3, 0:4], P[6], P[7], P[13:16, 0:4]
    _motion(law, r, s, D, W, dW, P[10])
    _start(law, r, S)
    _compose_to_law(D, S, law, gd)
    for c in range(6):
        law[vd + c] = ds * W[c]
        law[dvd + c] = dds * W[c] + ds * ds * dW[c]


@njit(**_OPTS)
def _blend(law, rl, rr, u, h, P, gd, vd, dvd):
    """The blend of the rows at ``law[rl]`` (left) and ``law[rr]`` (right), ``u`` s from the join, half-width ``h``."""
    x = (u + h) / (2.0 * h)
    b0 = x**3 * (10 - 15 * x + 6 * x * x)
    b1 = 30 * x * x * (1 - x) ** 2
    b2 = 60 * x * (1 - x) * (1 - 2 * x)
    b1, b2 = b1 / (2.0 * h), b2 / (4.0 * h * h)
    A, dA, ddA = u * b0, b0 + u * b1, 2.0 * b1 + u * b2
    B, dB, ddB = u * (1.0 - b0), (1.0 - b0) - u * b1, -2.0 * b1 - u * b2
    cl, cr = law[rl + _RATE], law[rr + _RATE]
    Dl, E, S, G = P[0:3, 0:4], P[3:6, 0:4], P[13:16, 0:4], P[16:19, 0:4]
    Wl, dWl, Wr, dWr, tmp, X, Y = P[6], P[7], P[8], P[9], P[10], P[11], P[12]
    _motion(law, rr, cr * A, E, Wr, dWr, tmp)
    _motion(law, rl, 1.0 + cl * B, Dl, Wl, dWl, tmp)
    _start(law, rl, S)
    _compose34(Dl, S, G)
    _compose_to_law(E, G, law, gd)  # g = E (D_l g_l)
    for c in range(6):
        tmp[c] = dB * (cl * Wl[c])
    _ad_apply(E, tmp, X)
    for c in range(6):
        tmp[c] = ddB * (cl * Wl[c]) + dB * dB * (cl * cl * dWl[c])
    _ad_apply(E, tmp, Y)
    u0, u1, u2, u3, u4, u5 = cr * Wr[0], cr * Wr[1], cr * Wr[2], cr * Wr[3], cr * Wr[4], cr * Wr[5]
    # [Ur, X] = (ur_w x x_w, ur_w x x_v + ur_v x x_w)
    k0 = u1 * X[2] - u2 * X[1]
    k1 = u2 * X[0] - u0 * X[2]
    k2 = u0 * X[1] - u1 * X[0]
    k3 = u1 * X[5] - u2 * X[4] + u4 * X[2] - u5 * X[1]
    k4 = u2 * X[3] - u0 * X[5] + u5 * X[0] - u3 * X[2]
    k5 = u0 * X[4] - u1 * X[3] + u3 * X[1] - u4 * X[0]
    brk = (k0, k1, k2, k3, k4, k5)
    Ur = (u0, u1, u2, u3, u4, u5)
    for c in range(6):
        law[vd + c] = dA * Ur[c] + X[c]
        law[dvd + c] = ddA * Ur[c] + dA * dA * (cr * cr * dWr[c]) + dA * brk[c] + Y[c]
