"""Numba-compiled control step of a twist law that also returns its joint acceleration (private).

The limits of a law (:class:`chasles.control.Limits`) choose a joint acceleration close to the law's own
``qdd*``; :func:`law_step_qdd` is :func:`chasles._compiled.law_kernels.law_step_one` that writes
``qdd*`` too, so that the unconstrained torque and acceleration come from one compiled call (the
numbers of the unconstrained law, unchanged).
"""

from __future__ import annotations

import math

import numpy as np
from numba import float64, int64, njit

from . import jit_cache as _jit_cache
from . import kernels as _kernels
from . import law_kernels as _law_kernels
from . import law_layout as _law_layout
from . import layout as _layout
from . import obstacle_kernels as _obstacle_kernels
from . import obstacle_layout as _obstacle_layout
from . import program_kernels as _program_kernels
from . import program_layout as _program_layout
from . import se3_kernels as _se3_kernels
from . import small_qp as _small_qp
from . import timing as _timing
from .kernels import (
    _OPTS,
    SVD_ROWS,
    V_QDD,
    VEC_ROWS,
    WORK_WIDTH,
    _all_finite,
    _at,
    _compose_home,
    _kinematics,
    _mass_matrix,
)
from .law_layout import LAW_WIDTH, OVERFLOW
from .small_qp import _row_dot


def _anchor():
    """Locates this module's numba cache (see :func:`chasles._jit_cache.drop_if_dependencies_changed`)."""


_jit_cache.drop_if_dependencies_changed(
    _anchor,
    (
        _law_kernels,
        _kernels,
        _se3_kernels,
        _law_layout,
        _layout,
        _timing,
        _program_kernels,
        _program_layout,
        _obstacle_kernels,
        _obstacle_layout,
        _small_qp,
    ),
)

_A1 = float64[::1]
_A2 = float64[:, ::1]
_law_step = _law_kernels.law_step
_check_call = _law_kernels._check_call
_new_law_scratch = _law_kernels.new_law_scratch


@_jit_cache.lazy_kernel(
    int64(_A2, _A2, _A1, float64, _A1, _A1, _A1, _A1, _A1),
    _OPTS,
    globals(),
    "the control step of the twist laws with limits",
    _law_kernels.LAW_SECONDS,
)
def law_step_qdd(links, home, law, t, q, qd, tau, diag, qdd):  # pragma: no cover - compiled
    """:func:`chasles._compiled.law_kernels.law_step_one` that also writes the law's joint acceleration ``qdd`` (n,)."""
    return _law_step_qdd_into(links, home, law, t, q, qd, tau, diag, qdd)


@njit(**_OPTS)
def _law_step_qdd_into(links, home, law, t, q, qd, tau, diag, qdd):  # pragma: no cover - compiled
    """The body of :func:`law_step_qdd` (callable from other kernels)."""
    return _law_step_qdd_kept(
        links, home, law, t, q, qd, tau, diag, qdd, np.zeros((links.shape[0], WORK_WIDTH)), np.empty((3, 4))
    )


@njit(**_OPTS)
def _law_step_qdd_kept(links, home, law, t, q, qd, tau, diag, qdd, work, pose):  # pragma: no cover - compiled
    """:func:`_law_step_qdd_into` that keeps its kinematics: ``work`` (n, WORK_WIDTH) the joint screws and the
    links' inertias at ``q`` (``W_S``, ``W_BODY``: the law's step writes no other of their columns), ``pose``
    (3, 4) the product of exponentials, for the active step to reuse (:func:`_active_kept`)."""
    n = links.shape[0]
    short = law.shape[0] < _at(LAW_WIDTH, n) or qdd.shape[0] != n or home.shape[0] != 4 or home.shape[1] != 4
    bad = -1 if short else _check_call(n, t, q, qd, tau, diag)
    if bad == 0:
        square, vecs = np.zeros((n, n)), np.zeros((VEC_ROWS, n))
        scratch = _new_law_scratch(n)
        bad = _law_step(
            links, home, law, t, q, qd, work, square, vecs, pose, np.empty((SVD_ROWS, 6)), scratch, tau, diag
        )  # fmt: skip
        qdd[:] = vecs[V_QDD, :n]
        if bad == 0 and not (_all_finite(tau) and _all_finite(qdd)):
            bad = OVERFLOW
    return bad


@_jit_cache.lazy_kernel(
    int64(_A2, _A1, _A1, _A1, _A1, float64, float64),
    _OPTS,
    globals(),
    "the check of the limits",
    2,
)
def limits_hold(bounds, q, qd, qdd, tau, rate, h):  # pragma: no cover - compiled
    """1 if the law's own step ``(qdd, tau)`` keeps every joint row of ``bounds``, else 0.

    ``bounds`` (6, n): the rows lower, upper (limits minus margin), velocity, acceleration, tau_min,
    tau_max (``inf`` for none); the rows are those of :func:`chasles.control.limits.inequality_rows`
    (the position limits as the velocity damper of rate ``rate`` over the period ``h``).
    """
    return _limits_hold_into(bounds, q, qd, qdd, tau, rate, h)


@njit(**_OPTS)
def _limits_hold_into(bounds, q, qd, qdd, tau, rate, h):  # pragma: no cover - compiled
    """The body of :func:`limits_hold` (callable from other kernels)."""
    n = q.shape[0]
    k = h * (1.0 + 0.5 * rate * h)
    for i in range(n):
        a, v = qdd[i], qd[i]
        tol = 1e-9
        if not (
            tau[i] <= bounds[5, i] + tol * (1.0 + abs(bounds[5, i]))
            and tau[i] >= bounds[4, i] - tol * (1.0 + abs(bounds[4, i]))
        ):
            return 0
        if abs(a) > bounds[3, i] * (1.0 + tol) + tol:
            return 0
        vmax = bounds[2, i]
        if vmax < math.inf and (v + h * a > vmax + tol * (1.0 + vmax) or v + h * a < -vmax - tol * (1.0 + vmax)):
            return 0
        up, lo = bounds[1, i], bounds[0, i]
        if up < math.inf:
            top = (rate * (up - q[i]) - (1.0 + rate * h) * v) / k
            if a > top + tol * (1.0 + abs(top)):
                return 0
        if lo > -math.inf:
            bottom = (-rate * (q[i] - lo) - (1.0 + rate * h) * v) / k
            if a < bottom - tol * (1.0 + abs(bottom)):
                return 0
    return 1


@_jit_cache.lazy_kernel(
    int64(_A2, _A1, _A2, _A1, _A2, _A1, float64, _A1, int64[::1]),
    _OPTS,
    globals(),
    "the quadratic program of the limits",
    3,
)
def qp_solve(H, f, E, e, C, d, tol, x, active):  # pragma: no cover - compiled
    """``min 1/2 x' H x + f' x`` s.t. ``E x = e``, ``C x <= d`` (:func:`chasles.algorithms.qp.solve_qp`).

    The equalities are eliminated first: ``x = x_p + Z y`` with ``E x_p = e`` and ``Z`` a basis of
    the null space of ``E`` (from the SVD of ``E``), so they hold to round-off whatever ``y`` is; then
    Goldfarb & Idnani's dual active-set method (1983) on ``y``: from the unconstrained minimiser, add
    the most violated row while one is, each by a step that keeps the active rows independent and their
    multipliers >= 0 (:func:`chasles._compiled.small_qp.dual_active_set`). Writes the minimiser into
    ``x`` (n,) and 1 into ``active`` (m,) for the rows held; returns 1 (feasible), 0 (infeasible) or
    :data:`~chasles._compiled.small_qp.BREAKDOWN` (a working set singular to round-off).
    """
    return _qp_into(H, f, E, e, C, d, tol, x, active)


@njit(**_OPTS)
def _qp_into(H, f, E, e, C, d, tol, x, active):  # pragma: no cover - compiled
    """The body of :func:`qp_solve` (the null space by LAPACK's SVD; the active step's is :func:`_level_holds`)."""
    n, k, m = H.shape[0], E.shape[0], C.shape[0]
    xp = np.zeros(n)
    Z = np.eye(n)
    if k:
        U, S, Vt = np.linalg.svd(E)  # E (k, n) = U S Vt[:k]
        r = 0
        for i in range(S.shape[0]):
            if S[i] > 1e-12 * S[0]:
                r += 1
        for i in range(r):
            c = (U[:, i] @ e) / S[i]
            for j in range(n):
                xp[j] += c * Vt[i, j]
        Z = np.ascontiguousarray(np.ascontiguousarray(Vt[r:]).T)
        for i in range(k):
            if abs(E[i] @ xp - e[i]) > 1e-9 * (1.0 + abs(e[i])):
                x[:] = xp
                active[:] = 0
                return 0  # the equalities contradict one another
    p = Z.shape[1]
    if p == 0:
        x[:] = xp
        active[:] = 0
        for i in range(m):
            if C[i] @ xp > d[i] + tol * (1.0 + abs(d[i])):
                return 0
        return 1
    Zt = np.ascontiguousarray(Z.T)
    Hy = np.ascontiguousarray(Zt @ H @ Z)
    fy = Zt @ (H @ xp + f)
    Cy = np.ascontiguousarray(C @ Z)
    dy = d - C @ xp
    y = np.zeros(p)
    ok = _small_qp.dual_active_set(Hy, fy, Cy, dy, tol, y, active)
    x[:] = xp + Z @ y
    return ok


@_jit_cache.lazy_kernel(
    int64(_A2, _A1, _A1, _A2, _A1, _A1, float64, float64, _A2, _A1, int64[::1]),
    _OPTS,
    globals(),
    "the rows of the limits",
    2,
)
def limit_rows(bounds, q, qd, A, tau, qdd, rate, h, C, d, code):  # pragma: no cover - compiled
    """The finite rows ``C qdd <= d`` of the joint limits in ``bounds`` (see :func:`limits_hold`); their count.

    ``C`` (8 n, n) and ``d`` (8 n,) are filled from the top; ``code[r] = 8 joint + block`` names row
    ``r`` by its block: 0/1 position upper/lower (the velocity damper), 2/3 velocity upper/lower,
    4/5 acceleration upper/lower, 6/7 torque upper/lower (``tau = tau* + A (qdd - qdd*)``).
    """
    return _limit_rows_into(bounds, q, qd, A, tau, qdd, rate, h, C, d, code)


@njit(**_OPTS)
def _limit_rows_into(bounds, q, qd, A, tau, qdd, rate, h, C, d, code):  # pragma: no cover - compiled
    """The body of :func:`limit_rows` (callable from other kernels)."""
    n = q.shape[0]
    k = h * (1.0 + 0.5 * rate * h)
    m = 0
    rhs = np.empty(8)
    for i in range(n):
        Aqdd = 0.0
        for c in range(n):
            Aqdd += A[i, c] * qdd[c]
        up, lo, v, acc = bounds[1, i], bounds[0, i], bounds[2, i], bounds[3, i]
        rhs[0] = (rate * (up - q[i]) - (1.0 + rate * h) * qd[i]) / k if up < math.inf else math.inf
        rhs[1] = (rate * (q[i] - lo) + (1.0 + rate * h) * qd[i]) / k if lo > -math.inf else math.inf
        rhs[2] = (v - qd[i]) / h
        rhs[3] = (v + qd[i]) / h
        rhs[4] = acc
        rhs[5] = acc
        rhs[6] = bounds[5, i] - tau[i] + Aqdd
        rhs[7] = tau[i] - Aqdd - bounds[4, i]
        for b in range(8):
            if not rhs[b] < math.inf:
                continue
            sign = 1.0 if b % 2 == 0 else -1.0
            for c in range(n):
                C[m, c] = 0.0
            if b < 6:
                C[m, i] = sign
            else:
                for c in range(n):
                    C[m, c] = sign * A[i, c]
            d[m] = rhs[b]
            code[m] = 8 * i + b
            m += 1
    return m


#: The weight of a relaxed task row (:data:`chasles.control.limits.SOFT_WEIGHT`, kept equal by a test).
SOFT_WEIGHT = 1e4
#: The QP's relative tolerance (that of :func:`chasles.algorithms.qp.solve_qp`).
QP_TOL = 1e-9


@njit(**_OPTS)
def _tool_rows_into(links, home, pose, work, T):  # pragma: no cover - compiled
    """``T`` (6, n) = ``Ad(g^-1) J``, the tool-frame rows (:func:`chasles.control.limits._tool_rows`), from :func:`_kinematics`' ``pose`` and ``work``."""
    n = links.shape[0]
    g = np.empty((4, 4))
    _compose_home(pose, home, g)
    p0, p1, p2 = g[0, 3], g[1, 3], g[2, 3]
    for c in range(n):
        w0, w1, w2, v0, v1, v2 = work[c, 0], work[c, 1], work[c, 2], work[c, 3], work[c, 4], work[c, 5]
        u0, u1, u2 = v0 + (w1 * p2 - w2 * p1), v1 + (w2 * p0 - w0 * p2), v2 + (w0 * p1 - w1 * p0)
        for r in range(3):
            T[r, c] = g[0, r] * w0 + g[1, r] * w1 + g[2, r] * w2
            T[3 + r, c] = g[0, r] * u0 + g[1, r] * u1 + g[2, r] * u2


@njit(**_OPTS)
def _level_holds(A, T, qdd, scale, kept, soft, weight, C, d, x, active):  # pragma: no cover - compiled
    """One relaxation level's QP (the task rows ``kept`` as equalities, ``soft`` weighted): 1 if feasible.

    The null space of the equalities by :func:`chasles._compiled.small_qp.null_space`, the rest by
    :func:`chasles._compiled.small_qp.qp_small` (loops, no LAPACK); returns
    :data:`~chasles._compiled.small_qp.BREAKDOWN` where :func:`qp_solve` would raise.
    """
    n = A.shape[0]
    k = 0
    for j in range(kept.shape[0]):
        k += 1 if kept[j] >= 0 else 0
    mats, vecs = np.empty((n + k, n)), np.empty(k + n)  # H over E; e then f (two allocations, not four)
    H, E, e, f = mats[:n], mats[n:], vecs[:k], vecs[k:]
    for a in range(n):
        for b in range(n):
            H[a, b] = A[a, b]
    for j in range(soft.shape[0]):
        r = soft[j]
        if r < 0:
            continue
        c = SOFT_WEIGHT * weight[j] * scale / max(_row_dot(T, r, T[r]), 1e-12)
        for a in range(n):
            for b in range(n):
                H[a, b] += c * T[r, a] * T[r, b]
    k = 0
    for j in range(kept.shape[0]):
        if kept[j] >= 0:
            E[k] = T[kept[j]]
            e[k] = _row_dot(T, kept[j], qdd)
            k += 1
    for a in range(n):
        f[a] = -_row_dot(H, a, qdd)
    xp, Z = _small_qp.null_space(E, e)
    for i in range(k):
        if abs(_row_dot(E, i, xp) - e[i]) > 1e-9 * (1.0 + abs(e[i])):
            return 0  # the equalities contradict one another
    ok = _small_qp.qp_small(H, f, xp, Z, C, d, QP_TOL, x, active)
    if ok == _small_qp.BREAKDOWN:
        return ok
    # the answer checked in the original rows, as solve_qp does
    if not (ok and _all_finite(x)):
        return 0
    slack = 1e3 * QP_TOL
    for i in range(C.shape[0]):
        if not _row_dot(C, i, x) <= d[i] + slack * (1.0 + abs(d[i])):
            return 0
    for i in range(k):
        if not abs(_row_dot(E, i, x) - e[i]) <= slack * (1.0 + abs(e[i])):
            return 0
    return 1


@_jit_cache.lazy_kernel(
    int64(_A2, _A2, _A2, _A2, _A1, _A1, _A1, _A1, _A1, float64, float64, int64[:, ::1], int64[:, ::1], _A2,
          _A2, _A1, int64[::1], _A1, int64[::1], _A1, _A1, int64[::1]),
    _OPTS,
    globals(),
    "the active step of the limits",
    15,  # measured 14.6 CPU s after law_step_qdd (before the QP in loops)
)  # fmt: skip
def active_step(
    links, home, bounds, Co, do, q, qd, tau, qdd, rate, h, kept, soft, weight, C, d, code, x, active, out, miss, info
):  # pragma: no cover - compiled
    """:func:`_active_into` alone, given the law's step (for a caller with its own law step, through
    :func:`chasles.control.limits.constrained_step`; the twist laws take :func:`limited_step`)."""
    return _active_into(
        links, home, bounds, Co, do, q, qd, tau, qdd, rate, h, kept, soft, weight, C, d, code, x, active, out, miss, info
    )  # fmt: skip


@njit(**_OPTS)
def _active_into(
    links, home, bounds, Co, do, q, qd, tau, qdd, rate, h, kept, soft, weight, C, d, code, x, active, out, miss, info
):  # pragma: no cover - compiled
    """The step of :func:`chasles.control.limits.constrained_step` once the law's own step breaks a row, in one call.

    The mass matrix, the joint rows (:func:`limit_rows`) then the obstacles' rows ``Co``, ``do`` into
    ``C``, ``d``, ``code`` (capacity ``8 n + len(do)``), the tool-frame rows, and the relaxation levels
    (row ``l`` of ``kept``: the task rows held as equalities, ``-1`` padded; of ``soft``/``weight``: the
    soft rows and their weights) tried in order, each a QP (:func:`qp_solve`). Writes the acceleration
    ``x``, the indices of the active rows into ``active`` (the first ``info[1]``), the clipped torque
    ``out``, the task residual ``miss = T (x - qdd)`` (6,) and the row count ``info[0]``. Returns the
    first feasible level, ``-1`` when none is (the caller then takes its conflict path), or ``-2`` for a
    working set singular to round-off (where :func:`qp_solve` raises: the caller takes the Python path).
    """
    work = np.empty((links.shape[0], WORK_WIDTH))
    pose = np.empty((3, 4))
    _kinematics(links, q, work, True, pose)
    return _active_kept(
        links, home, bounds, Co, do, q, qd, tau, qdd, rate, h, kept, soft, weight, C, d, code, x, active, out, miss,
        info, work, pose,
    )  # fmt: skip


@njit(**_OPTS)
def _active_kept(
    links,
    home,
    bounds,
    Co,
    do,
    q,
    qd,
    tau,
    qdd,
    rate,
    h,
    kept,
    soft,
    weight,
    C,
    d,
    code,
    x,
    active,
    out,
    miss,
    info,
    work,
    pose,
):  # pragma: no cover - compiled
    """:func:`_active_into` given the kinematics at ``q`` (``work``'s screws and inertias, ``pose``)."""
    n = links.shape[0]
    A = np.empty((n, n))
    _mass_matrix(links, work, A)
    m = _limit_rows_into(bounds, q, qd, A, tau, qdd, rate, h, C, d, code)
    for r in range(do.shape[0]):
        C[m] = Co[r]
        d[m] = do[r]
        code[m] = -1 - r
        m += 1
    info[0] = m
    T = np.empty((6, n))
    _tool_rows_into(links, home, pose, work, T)  # the screws work[:, :6] and the pose of the mass matrix's pass
    scale = 0.0
    for i in range(n):
        scale += A[i, i]
    scale /= n
    Cm, dm = C[:m], d[:m]
    act = np.zeros(m, np.int64)
    for level in range(kept.shape[0]):
        ok = _level_holds(A, T, qdd, scale, kept[level], soft[level], weight[level], Cm, dm, x, act)
        if ok == _small_qp.BREAKDOWN:
            return -2  # a singular working set: the Python path decides (solve_qp's LinAlgError)
        if ok:
            held = 0
            for i in range(m):
                if act[i]:
                    active[held] = i
                    held += 1
            info[1] = held
            dx = x - qdd
            for i in range(n):
                acc = 0.0
                for c in range(n):
                    acc += A[i, c] * dx[c]
                out[i] = min(max(tau[i] + acc, bounds[4, i]), bounds[5, i])
            for r in range(6):
                miss[r] = _row_dot(T, r, dx)
            return level
    return -1


@_jit_cache.lazy_kernel(
    int64(_A2, _A2, _A1, _A1, _A1, float64, float64, _A2, _A1, _A2, _A1, _A2, _A1),
    _OPTS,
    globals(),
    "the check of the obstacles",
    4,
)
def obstacles_hold(links, table, q, qd, qdd, rate, h, scratch, dist, J, bias, C, d):  # pragma: no cover - compiled
    """The obstacles' rows ``C qdd <= d`` (:func:`chasles.control.limits.obstacle_rows`) into ``C``, ``d``; 1 if ``qdd`` keeps them.

    ``table`` from :func:`chasles.algorithms.obstacles.pack_obstacles` (k rows); ``scratch`` (n,
    ``SCRATCH_WIDTH``), ``dist``, ``J`` (k, n), ``bias`` its work arrays. A clearance that is not
    finite makes ``d`` NaN (the step then falls back to the law's acceleration, never a NaN).
    """
    return _obstacles_hold_into(links, table, q, qd, qdd, rate, h, scratch, dist, J, bias, C, d)


@njit(**_OPTS)
def _obstacles_hold_into(
    links, table, q, qd, qdd, rate, h, scratch, dist, J, bias, C, d
):  # pragma: no cover - compiled
    """The body of :func:`obstacles_hold` (callable from other kernels)."""
    n, rows = q.shape[0], table.shape[0]
    k = h * (1.0 + 0.5 * rate * h)
    for r in range(rows):
        dist[r] = 0.0
        bias[r] = 0.0
        for c in range(n):
            J[r, c] = 0.0
    if _obstacle_kernels.clearance_rows_one(links, table, q, qd, scratch, dist, J, bias):
        for r in range(rows):
            dist[r] = math.nan
    holds = 1
    for r in range(rows):
        rate_r, push = 0.0, 0.0
        for c in range(n):
            rate_r += J[r, c] * qd[c]
            C[r, c] = -J[r, c]
            push -= J[r, c] * qdd[c]
        d[r] = bias[r] + (rate * dist[r] + (1.0 + rate * h) * rate_r) / k
        if not push <= d[r] + 1e-9 * (1.0 + abs(d[r])):
            holds = 0
    return holds


#: :func:`limited_step`'s answer when the law's own step keeps every row (its torque stands).
HOLDS = -3
#: :func:`limited_step`'s answer when the law's step failed (its code in ``index[-1]``).
LAW_FAILED = -4


@_jit_cache.lazy_kernel(
    int64(_A2, _A2, _A1, float64, _A1, _A1, _A1, _A1, _A1, _A2, _A2, float64, float64, int64[:, ::1], _A1, int64[::1]),
    _OPTS,
    globals(),
    "the control step of the twist laws with limits",
    35,  # measured 36 CPU s cold (nothing cached) at load 2-4
)  # fmt: skip
def limited_step(
    links, home, law, t, q, qd, tau, diag, qdd, bounds, table, rate, h, levels, buffer, index
):  # pragma: no cover - compiled
    """One control step of a twist law with limits (:func:`chasles.control.limits.constrained_step`) in one call.

    The law's step (:func:`law_step_qdd`: ``tau``, ``qdd``, ``diag``), :func:`limits_hold`, then
    (``table`` with rows) :func:`obstacles_hold`, and when the law's step breaks a row, the active step
    (:func:`_active_into`, on the law's step's kinematics). The arrays are packed to keep the call short
    (each argument costs numba's dispatch some 50 ns): ``levels`` (2 L, 6) the relaxation levels' ``kept``
    rows over their ``soft`` rows; ``buffer`` flat (:func:`step_buffer_size`): ``weight`` (L, 6), the
    obstacles' ``scratch`` (n, ``SCRATCH_WIDTH``), ``J`` (2 k, n) their Jacobians over their rows ``Co``,
    then the clearances, their bias terms, ``do``, ``d`` (8 n + k), then ``x``, the clipped torque ``out``,
    ``miss``, then ``C`` (8 n + k, n); ``index`` (2 (8 n + k) + 3): ``code``, ``active`` (here the codes of
    the active rows), ``info`` (2) and the law's code. Returns :data:`HOLDS` when the law's step keeps every
    row, the level, ``-1`` or ``-2`` (:func:`_active_into`), or :data:`LAW_FAILED`.
    """
    n, k = links.shape[0], table.shape[0]
    m = 8 * n + k
    L = levels.shape[0] // 2
    work, pose = np.zeros((n, WORK_WIDTH)), np.empty((3, 4))
    bad = _law_step_qdd_kept(links, home, law, t, q, qd, tau, diag, qdd, work, pose)
    index[2 * m + 2] = bad
    if bad != 0:
        return LAW_FAILED
    holds = _limits_hold_into(bounds, q, qd, qdd, tau, rate, h)
    at = 6 * L
    weight = buffer[:at].reshape((L, 6))
    scratch = buffer[at : at + n * _obstacle_layout.SCRATCH_WIDTH].reshape((n, _obstacle_layout.SCRATCH_WIDTH))
    at += n * _obstacle_layout.SCRATCH_WIDTH
    J = buffer[at : at + 2 * k * n].reshape((2 * k, n))
    at += 2 * k * n
    rows = buffer[at : at + 3 * k + m]
    at += 3 * k + m
    Co = J[k:]
    do = rows[2 * k : 3 * k]
    if k:
        dist, bias = rows[:k], rows[k : 2 * k]
        holds = _obstacles_hold_into(links, table, q, qd, qdd, rate, h, scratch, dist, J[:k], bias, Co, do) and holds
    if holds:
        return HOLDS
    x, out, miss = buffer[at : at + n], buffer[at + n : at + 2 * n], buffer[at + 2 * n : at + 2 * n + 6]
    C = buffer[at + 2 * n + 6 : at + 2 * n + 6 + m * n].reshape((m, n))
    code, active, info = index[:m], index[m : 2 * m], index[2 * m : 2 * m + 2]
    level = _active_kept(
        links, home, bounds, Co, do, q, qd, tau, qdd, rate, h, levels[:L], levels[L:], weight, C, rows[3 * k :],
        code, x, active, out, miss, info, work, pose,
    )  # fmt: skip
    if level >= 0:
        for j in range(info[1]):  # the active rows by their codes, for the log
            active[j] = code[active[j]]
    return level


def step_buffer_size(n: int, k: int, levels: int) -> tuple[int, int]:
    """The length of :func:`limited_step`'s ``buffer`` for ``n`` joints, ``k`` obstacle rows and ``levels``
    relaxation levels, and where its ``x`` starts (``out`` at ``+ n``, ``miss`` at ``+ 2 n``)."""
    m = 8 * n + k
    start = 6 * levels + n * _obstacle_layout.SCRATCH_WIDTH + 2 * k * n + 3 * k + m
    return start + 2 * n + 6 + m * n, start
