"""Numba-compiled exp and log of SE(3) for one screw or pose (see :mod:`chasles.se3`).

Private: :func:`chasles.fast.exp` and :func:`chasles.fast.log` call them.
The formulas and the switch-over angles are those of :mod:`chasles.se3`,
whose tests are the reference.
"""

from __future__ import annotations

import math
from typing import Any

from numba import float64, int64, types, void

from . import jit_cache as _jit_cache

_SMALL = 1e-3
_LOG_SERIES = 0.1  # see chasles.se3._LOG_SERIES_ANGLE
_NEAR_PI = 2.5
_POSE_TOL = 1e-6  # as chasles.se3.check_pose's atol
_OPTS: dict[str, Any] = {"cache": True, "error_model": "numpy"}
# The cores' one signature (jit_cache.one_signature; any layout, inputs read-only, to which writable arrays
# convert): called from other kernels with views and arrays of both layouts, they would compile once per layout.
_IN1, _IN2 = (types.Array(float64, ndim, "A", readonly=True) for ndim in (1, 2))


@_jit_cache.one_signature(void(_IN1, float64[:, :]), _OPTS)  # (3, 4) views and (4, 4) arrays
def _exp_into(s, out):  # pragma: no cover - compiled
    """``out = exp(s)``, no checks: the core of :func:`exp_one` (``out`` may be (3, 4) or (4, 4))."""
    w0, w1, w2, v0, v1, v2 = s[0], s[1], s[2], s[3], s[4], s[5]
    th2 = w0 * w0 + w1 * w1 + w2 * w2
    if th2 < _SMALL * _SMALL:
        a = 1.0 - th2 / 6.0 + th2 * th2 / 120.0
        b = 0.5 - th2 / 24.0 + th2 * th2 / 720.0
        c = 1.0 / 6.0 - th2 / 120.0 + th2 * th2 / 5040.0
    else:
        th = math.sqrt(th2)
        a = math.sin(th) / th
        b = (1.0 - math.cos(th)) / th2
        c = (th - math.sin(th)) / (th2 * th)
    # W = skew(w), W^2 = w w' - th2 I
    W = ((0.0, -w2, w1), (w2, 0.0, -w0), (-w1, w0, 0.0))
    w = (w0, w1, w2)
    v = (v0, v1, v2)
    for i in range(3):
        p = 0.0
        for j in range(3):
            W2 = w[i] * w[j] - (th2 if i == j else 0.0)
            e = 1.0 if i == j else 0.0
            out[i, j] = e + a * W[i][j] + b * W2
            p += (e + b * W[i][j] + c * W2) * v[j]
        out[i, 3] = p
    if out.shape[0] == 4:
        out[3, 0] = 0.0
        out[3, 1] = 0.0
        out[3, 2] = 0.0
        out[3, 3] = 1.0


@_jit_cache.one_signature(void(_IN2, float64[:]), _OPTS)  # (3, 4) views and (4, 4) arrays
def _log_into(g, out):  # pragma: no cover - compiled
    """``out = log(g)`` of a rigid motion, no checks: the core of :func:`log_one` (``g`` (3, 4) or (4, 4))."""
    a0 = g[2, 1] - g[1, 2]
    a1 = g[0, 2] - g[2, 0]
    a2 = g[1, 0] - g[0, 1]
    sin_th = 0.5 * math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    cos_th = 0.5 * (g[0, 0] + g[1, 1] + g[2, 2] - 1.0)
    th = math.atan2(sin_th, cos_th)
    if th < _SMALL:
        f = 0.5 + th * th / 12.0
        w0, w1, w2 = f * a0, f * a1, f * a2
    elif th <= _NEAR_PI:
        f = th / (2.0 * sin_th)
        w0, w1, w2 = f * a0, f * a1, f * a2
    else:
        # (R + R')/2 - cos I = (1 - cos) n n': the column of the largest diagonal.
        k = 0
        best = -1e300
        for d in range(3):
            val = g[d, d] - cos_th
            if val > best:
                best = val
                k = d
        c0 = 0.5 * (g[0, k] + g[k, 0]) - (cos_th if k == 0 else 0.0)
        c1 = 0.5 * (g[1, k] + g[k, 1]) - (cos_th if k == 1 else 0.0)
        c2 = 0.5 * (g[2, k] + g[k, 2]) - (cos_th if k == 2 else 0.0)
        nrm = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        n0, n1, n2 = c0 / nrm, c1 / nrm, c2 / nrm
        sgn = 1.0 if n0 * a0 + n1 * a1 + n2 * a2 >= 0.0 else -1.0
        w0, w1, w2 = sgn * th * n0, sgn * th * n1, sgn * th * n2
    th2 = w0 * w0 + w1 * w1 + w2 * w2
    th = math.sqrt(th2)
    if th < _LOG_SERIES:
        d = 1.0 / 12.0 + th2 / 720.0 + th2 * th2 / 30240.0 + th2 * th2 * th2 / 1209600.0
    else:
        d = (1.0 - th * math.sin(th) / (2.0 * (1.0 - math.cos(th)))) / th2
    # v = (I - W/2 + d W^2) p, W^2 = w w' - th2 I
    p0, p1, p2 = g[0, 3], g[1, 3], g[2, 3]
    wp = w0 * p0 + w1 * p1 + w2 * p2
    out[0] = w0
    out[1] = w1
    out[2] = w2
    out[3] = p0 - 0.5 * (w1 * p2 - w2 * p1) + d * (w0 * wp - th2 * p0)
    out[4] = p1 - 0.5 * (w2 * p0 - w0 * p2) + d * (w1 * wp - th2 * p1)
    out[5] = p2 - 0.5 * (w0 * p1 - w1 * p0) + d * (w2 * wp - th2 * p2)


# Compiled on first use, not at import: a process that imports this module for its cores (a background compile of
# the adaptive law's step) does not compile these too.
@_jit_cache.one_signature(int64(float64[::1], float64[:, ::1]), _OPTS)
def exp_one(s, out):  # pragma: no cover - compiled
    """``out = exp(s)`` for a (6,) screw; returns 1 if ``s`` is not finite, -1 on a wrong shape."""
    # The shapes are checked here, at the boundary: the loops below index
    # s[0..5] and out[0..3, 0..3] without bounds checks.
    if s.shape[0] != 6 or out.shape[0] != 4 or out.shape[1] != 4:
        return -1
    for k in range(6):
        if not math.isfinite(s[k]):
            return 1
    _exp_into(s, out)
    for i in range(3):
        for j in range(4):
            if not math.isfinite(out[i, j]):
                return 2  # overflow: se3.exp raises the error
    return 0


@_jit_cache.one_signature(int64(float64[:, ::1], float64[::1]), _OPTS)
def log_one(g, out):  # pragma: no cover - compiled
    """``out = log(g)`` for a (4, 4) pose, rotation angle in [0, pi]; 1 if not finite, -1 on a wrong shape."""
    if g.shape[0] != 4 or g.shape[1] != 4 or out.shape[0] != 6:
        return -1
    for i in range(4):
        for j in range(4):
            if not math.isfinite(g[i, j]):
                return 1
    # A rigid motion (as se3.check_pose, tolerance 1e-6): last row (0, 0, 0, 1),
    # R'R = I, det R > 0. Otherwise se3.log raises the error that says why.
    if (
        abs(g[3, 0]) > _POSE_TOL
        or abs(g[3, 1]) > _POSE_TOL
        or abs(g[3, 2]) > _POSE_TOL
        or abs(g[3, 3] - 1.0) > _POSE_TOL
    ):
        return 3
    for i in range(3):
        for j in range(3):
            d = g[0, i] * g[0, j] + g[1, i] * g[1, j] + g[2, i] * g[2, j] - (1.0 if i == j else 0.0)
            if abs(d) > _POSE_TOL:
                return 3
    det = (
        g[0, 0] * (g[1, 1] * g[2, 2] - g[1, 2] * g[2, 1])
        - g[0, 1] * (g[1, 0] * g[2, 2] - g[1, 2] * g[2, 0])
        + g[0, 2] * (g[1, 0] * g[2, 1] - g[1, 1] * g[2, 0])
    )
    if det < 0.0:
        return 3
    _log_into(g, out)
    for k in range(6):
        if not math.isfinite(out[k]):
            return 2  # overflow: se3.log raises the error
    return 0
