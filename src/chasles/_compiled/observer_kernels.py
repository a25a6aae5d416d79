"""Numba-compiled step of the generalised-momentum observer and its ``C(q, qd)^T qd`` (private).

:class:`chasles.estimate.MomentumObserver` calls :func:`observer_step_one` on every update (through
:mod:`chasles._compiled.observer`), :func:`chasles._compiled.observer.coriolis_transpose_rate` calls
:func:`coriolis_transpose_rate_one`. The methods are documented in :mod:`chasles.estimate.momentum`,
whose Python code stays the reference: ``p = A(q) qd`` (composite rigid bodies),
``s = C^T qd - g(q) - f(qd)`` with ``(C^T qd)_j = -h_j . [s_j, V_j]``, ``h_j = sum_{i >= j} N_i V_i``
(O(n), no Coriolis tensor), and the exact first-order-lag update of the residual ``r``.

``links`` are the packed links of :mod:`chasles._compiled.kernels`. Both kernels compile on their first
call (one explicit signature each), not when this module is imported.
"""

from __future__ import annotations

import math

import numpy as np
from numba import boolean, float64, int64, njit

from . import jit_cache as _jit_cache
from . import kernels as _kernels
from . import layout as _layout
from .kernels import (
    _OPTS,
    L_COUL,
    L_CVEL,
    L_VISC,
    OVERFLOW,
    W_BODY,
    WORK_WIDTH,
    _all_finite,
    _coulomb_shape,
    _cross,
    _inertia_times,
    _kinematics,
    _mass_matrix,
    _rnea,
)


def _anchor():
    """Locates this module's numba cache (see :func:`chasles._jit_cache.drop_if_dependencies_changed`)."""


_jit_cache.drop_if_dependencies_changed(_anchor, (_kernels, _layout))

#: Cold compile time of each kernel on the 2-core development machine, s (benchmarks/RESULTS.md).
OBSERVER_SECONDS = 6

_A1 = float64[::1]
_A2 = float64[:, ::1]


@njit(**_OPTS)
def _coriolis_transpose(work, qd, twists, out):  # pragma: no cover - compiled
    """``C(q, qd)^T qd`` into ``out`` (n,) from ``work`` after ``_kinematics(..., bodies=True)``.

    ``twists`` (n, 6) is scratch: the link twists ``V_j``, then their momenta ``N_j V_j``.
    """
    n = work.shape[0]
    Vw0 = Vw1 = Vw2 = Vv0 = Vv1 = Vv2 = 0.0
    for j in range(n):
        d = qd[j]
        Vw0 += work[j, 0] * d
        Vw1 += work[j, 1] * d
        Vw2 += work[j, 2] * d
        Vv0 += work[j, 3] * d
        Vv1 += work[j, 4] * d
        Vv2 += work[j, 5] * d
        twists[j, 0], twists[j, 1], twists[j, 2] = Vw0, Vw1, Vw2
        twists[j, 3], twists[j, 4], twists[j, 5] = Vv0, Vv1, Vv2
    h0 = h1 = h2 = h3 = h4 = h5 = 0.0
    for j in range(n - 1, -1, -1):
        Vw0, Vw1, Vw2 = twists[j, 0], twists[j, 1], twists[j, 2]
        Vv0, Vv1, Vv2 = twists[j, 3], twists[j, 4], twists[j, 5]
        m0, m1, m2, m3, m4, m5 = _inertia_times(work, j, W_BODY, Vw0, Vw1, Vw2, Vv0, Vv1, Vv2)
        h0 += m0
        h1 += m1
        h2 += m2
        h3 += m3
        h4 += m4
        h5 += m5
        sw0, sw1, sw2 = work[j, 0], work[j, 1], work[j, 2]
        sv0, sv1, sv2 = work[j, 3], work[j, 4], work[j, 5]
        # [s_j, V_j] = (sw x Vw, sw x Vv + sv x Vw)
        b0, b1, b2 = _cross(sw0, sw1, sw2, Vw0, Vw1, Vw2)
        c0, c1, c2 = _cross(sw0, sw1, sw2, Vv0, Vv1, Vv2)
        e0, e1, e2 = _cross(sv0, sv1, sv2, Vw0, Vw1, Vw2)
        out[j] = -(h0 * b0 + h1 * b1 + h2 * b2 + h3 * (c0 + e0) + h4 * (c1 + e1) + h5 * (c2 + e2))


@njit(**_OPTS)
def _first_nonfinite(a, b, c):  # pragma: no cover - compiled
    """1, 2 or 3: the first of ``a, b, c`` with a non-finite entry; 0 when all are finite."""
    if not _all_finite(a):
        return 1
    if not _all_finite(b):
        return 2
    return 0 if _all_finite(c) else 3


@njit(**_OPTS)
def _kinematics_and_coriolis(links, q, qd, c):  # pragma: no cover - compiled
    """The workspace of ``_kinematics(..., bodies=True)`` at ``q``, and ``C(q, qd)^T qd`` into ``c``."""
    n = links.shape[0]
    work = np.empty((n, WORK_WIDTH))
    _kinematics(links, q, work, True, np.empty((3, 4)))
    _coriolis_transpose(work, qd, np.empty((n, 6)), c)
    return work


@_jit_cache.lazy_kernel(
    int64(_A2, _A1, _A1, _A1), _OPTS, globals(), "the momentum observer's kernels", OBSERVER_SECONDS, group="observer"
)
def coriolis_transpose_rate_one(links, q, qd, out):  # pragma: no cover - compiled
    """``C(q, qd)^T qd`` into ``out``; 0, -1 on a wrong shape, 1 or 2 for a non-finite ``q`` or ``qd``, or
    :data:`OVERFLOW`."""
    n = links.shape[0]
    if q.shape[0] != n or qd.shape[0] != n or out.shape[0] != n:
        return -1
    bad = _first_nonfinite(q, qd, qd)
    if bad:
        return bad
    _kinematics_and_coriolis(links, q, qd, out)
    return 0 if _all_finite(out) else OVERFLOW


@_jit_cache.lazy_kernel(
    int64(_A2, _A1, _A1, _A1, _A1, _A1, float64, boolean, boolean, _A1, _A1, _A1),
    _OPTS,
    globals(),
    "the momentum observer's kernels",
    OBSERVER_SECONDS,
    group="observer",
)
def observer_step_one(links, q, qd, tau, gravity, gain, h, friction, start, p, s, r):  # pragma: no cover - compiled
    """One observer update in place: the momentum ``p`` and ``s = C^T qd - g - f`` at ``(q, qd)`` replace the
    previous ones, and (unless ``start``) ``r = exp(-K h) r + (1 - exp(-K h)) y / h`` with
    ``y = p - p_prev - tau h - h (s + s_prev) / 2``.

    Returns 0, -1 on a wrong shape, 1, 2 or 3 for a non-finite ``q``, ``qd`` or ``tau`` (nothing is
    changed then), or :data:`OVERFLOW` (a non-finite result, written).
    """
    n = links.shape[0]
    if q.shape[0] != n or qd.shape[0] != n or tau.shape[0] != n or gain.shape[0] != n or gravity.shape[0] != 3:
        return -1
    if p.shape[0] != n or s.shape[0] != n or r.shape[0] != n:
        return -1
    bad = _first_nonfinite(q, qd, tau)
    if bad:
        return bad
    c = np.empty(n)
    work = _kinematics_and_coriolis(links, q, qd, c)
    A = np.empty((n, n))
    _mass_matrix(links, work, A)
    zero = np.zeros(n)
    g = np.empty(n)
    _rnea(links, work, zero, zero, gravity, np.zeros(6), False, False, g)
    for i in range(n):
        x = 0.0
        for k in range(n):
            x += A[i, k] * qd[k]
        si = c[i] - g[i]
        if friction:
            si -= links[i, L_VISC] * qd[i] + links[i, L_COUL] * _coulomb_shape(qd[i], links[i, L_CVEL])
        if not start:
            y = x - p[i] - tau[i] * h - 0.5 * h * (si + s[i])
            decay = math.exp(-gain[i] * h)
            r[i] = decay * r[i] + (1.0 - decay) * (y / h)
        p[i] = x
        s[i] = si
    if not (_all_finite(p) and _all_finite(s) and _all_finite(r)):
        return OVERFLOW
    return 0
